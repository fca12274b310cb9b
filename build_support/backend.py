"""setuptools' build backend, plus mypyc (``mypy``) among the build requirements when
``USV_COMPILE=1`` asks for the compiled cores (``setup.py``, docs/performance.md)."""

import os

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F401,F403  (every hook not redefined here)

MYPYC = "mypy==2.4.1"


def _extra() -> list[str]:
    return [MYPYC] if os.environ.get("USV_COMPILE", "") == "1" else []


def get_requires_for_build_wheel(config_settings=None):
    return _setuptools.get_requires_for_build_wheel(config_settings) + _extra()


def get_requires_for_build_editable(config_settings=None):
    return _setuptools.get_requires_for_build_editable(config_settings) + _extra()
