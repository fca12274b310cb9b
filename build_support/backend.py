"""setuptools' build backend, plus mypyc (``mypy``) among the build requirements when the
compiled cores are built (``native_build.build_wanted``: a C compiler and the Python
headers, unless ``USV_COMPILE=0``; ``setup.py``, docs/performance.md)."""

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F401,F403  (every hook not redefined here)

from native_build import MYPYC, build_wanted


def _extra() -> list[str]:
    return [MYPYC] if build_wanted()[0] else []


def get_requires_for_build_wheel(config_settings=None):
    return _setuptools.get_requires_for_build_wheel(config_settings) + _extra()


def get_requires_for_build_editable(config_settings=None):
    return _setuptools.get_requires_for_build_editable(config_settings) + _extra()
