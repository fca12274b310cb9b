"""The build: pure Python by default; ``USV_COMPILE=1`` also compiles the hot-path modules
(``core/native.py``'s list) with mypyc from their own ``.py`` sources, each extension
optional (no compiler: a warning and the pure-Python modules). docs/performance.md."""

import os
import sys

from setuptools import setup

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "build_support"))

ext_modules = []
if os.environ.get("USV_COMPILE", "") == "1":
    try:
        from native_build import compiled_extensions

        ext_modules = compiled_extensions()
    except ImportError as exc:
        print(f"USV_COMPILE=1 but mypyc is not importable ({exc}): the pure-Python modules only", file=sys.stderr)

setup(ext_modules=ext_modules)
