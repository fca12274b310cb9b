"""The build: the hot-path modules (``core/native.py``'s list) compiled with mypyc from their
own ``.py`` sources where the machine has a C compiler and the Python headers, each
extension optional (a failed compile: the pure-Python modules); ``USV_COMPILE=0``: pure
Python only. build_support/native_build.py, docs/performance.md."""

import os
import sys

from setuptools import setup

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "build_support"))

from native_build import setup_arguments  # noqa: E402

setup(**setup_arguments())
