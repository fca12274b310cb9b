"""The compiled cores' extensions (mypyc, from the listed modules' own ``.py`` sources):
used by ``setup.py`` when ``USV_COMPILE=1`` and by the test that compares them with the
pure-Python modules (tests/system/test_compiled_cores.py). docs/performance.md."""

import os
import runpy


def compiled_extensions(root: str = ".") -> list:
    """One optional extension per module of ``core/native.py``'s ``COMPILED_MODULES``
    (paths relative to ``root``, the source tree); raises ImportError without mypyc."""
    from mypyc.build import mypycify

    modules = runpy.run_path(os.path.join(root, "core", "native.py"))["COMPILED_MODULES"]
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
