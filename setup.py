"""The build: pure Python by default; ``USV_COMPILE=1`` also compiles the hot-path modules
(``core/native.py``'s list) with mypyc from their own ``.py`` sources, each extension
optional (no compiler: a warning and the pure-Python modules). docs/performance.md."""

import os
import runpy
import sys

from setuptools import setup

ext_modules = []
if os.environ.get("USV_COMPILE", "") == "1":
    modules = runpy.run_path(os.path.join("core", "native.py"))["COMPILED_MODULES"]
    try:
        from mypyc.build import mypycify
    except ImportError:
        print("USV_COMPILE=1 but mypyc is not importable: installing the pure-Python modules", file=sys.stderr)
    else:
        # types are read from the whole tree, errors reported for the compiled modules only
        flags = ["--follow-imports=silent", "--ignore-missing-imports"]
        ext_modules = mypycify(flags + [m.replace(".", "/") + ".py" for m in modules], opt_level="3",
                               group_name="usv_cores")
        for ext in ext_modules:
            ext.optional = True  # a failed compile leaves that module pure Python
            # IEEE double arithmetic as the interpreter's: no a*b+c contracted into one
            # rounding (FMA), no fast-math; the bit-identity test holds the build to it
            ext.extra_compile_args = [*ext.extra_compile_args, "-ffp-contract=off", "-fno-fast-math"]

setup(ext_modules=ext_modules)
