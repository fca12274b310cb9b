"""The compiled cores' build (mypyc, from the listed modules' own ``.py`` sources): whether
this machine builds them, their extensions, and the ``build_ext`` that records the sources
it compiled. Used by ``setup.py`` and ``backend.py`` (the build requirements) and by the test
that compares them with the pure-Python modules (tests/system/test_compiled_cores.py).
docs/performance.md."""

import json
import os
import runpy
import shutil
import sys
import sysconfig

from setuptools.command.build_ext import build_ext

#: the mypyc that builds them (a build requirement when they are built)
MYPYC = "mypy==2.4.1"


def _native(root: str = ".") -> dict:
    return runpy.run_path(os.path.join(root, "core", "native.py"))


def build_wanted() -> tuple[bool, str]:
    """(build the compiled cores?, why): ``USV_COMPILE=0`` never, ``USV_COMPILE=1`` always
    (a failed compile still leaves the pure-Python modules), otherwise (the default) when
    there is a C compiler and the interpreter's headers."""
    choice = os.environ.get("USV_COMPILE", "")
    if choice == "0":
        return False, "USV_COMPILE=0"
    if choice == "1":
        return True, "USV_COMPILE=1"
    cc = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()
    if not cc or shutil.which(cc[0]) is None:
        return False, f"no C compiler ({cc[0] if cc else 'CC'} not found)"
    include = sysconfig.get_paths().get("include") or ""
    if not os.path.exists(os.path.join(include, "Python.h")):
        return False, f"no Python headers ({include}/Python.h; e.g. apt install python3-dev)"
    return True, "a C compiler and the Python headers"


def compiled_extensions(root: str = ".") -> list:
    """One optional extension per module of ``core/native.py``'s ``COMPILED_MODULES``
    (paths relative to ``root``, the source tree); raises ImportError without mypyc."""
    from mypyc.build import mypycify

    native = _native(root)
    modules = native["COMPILED_MODULES"]
    # the sources as mypyc reads them now: the build records them (BuildCores)
    BuildCores.sources = {m: native["source_digest"](os.path.join(root, *m.split(".")) + ".py") for m in modules}
    # types are read from the whole tree, errors reported for the compiled modules only
    flags = ["--follow-imports=silent", "--ignore-missing-imports"]
    exts = mypycify(flags + [os.path.join(root, *m.split(".")) + ".py" for m in modules], opt_level="3",
                    group_name="usv_cores")
    for ext in exts:
        ext.optional = True  # a failed compile (no compiler) leaves that module pure Python
        # IEEE double arithmetic as the interpreter's: no a*b+c contracted into one rounding
        # (FMA, the default on some targets), no fast-math
        ext.extra_compile_args = [*ext.extra_compile_args, "-ffp-contract=off", "-fno-fast-math"]
    return exts


class BuildCores(build_ext):
    """``build_ext`` that writes ``core/native_sources.json`` beside the built extensions:
    the sha256 of each source compiled (``core.native.install_guard`` runs the extensions
    only while the sources beside them are those). Without every extension built it
    writes nothing (the guard then runs the pure-Python modules)."""

    sources: dict = {}

    def run(self) -> None:
        super().run()
        native = _native(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        if not self.sources or not all(os.path.exists(self.get_ext_fullpath(e.name)) for e in self.extensions):
            print("usv: the compiled cores were not all built: the pure-Python modules will run", file=sys.stderr)
            return
        path = os.path.join(os.path.dirname(self.get_ext_fullpath("core.interface")), native["MANIFEST"])
        with open(path, "w") as f:
            json.dump({"sources": self.sources}, f, indent=1, sort_keys=True)


def setup_arguments(root: str = ".") -> dict:
    """``setup()``'s extension arguments: the compiled cores when wanted and mypyc is
    importable, else none (a line on stderr says why)."""
    wanted, why = build_wanted()
    if not wanted:
        print(f"usv: the pure-Python modules only ({why})", file=sys.stderr)
        return {}
    try:
        return {"ext_modules": compiled_extensions(root), "cmdclass": {"build_ext": BuildCores}}
    except ImportError as exc:
        print(f"usv: mypyc is not importable ({exc}): the pure-Python modules only", file=sys.stderr)
        return {}
