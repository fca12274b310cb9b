"""Dependencies point one way: ``tools`` -> (``autopilot``, ``sitl``) -> ``core`` -> ``drivers``.

Every module's imports (module level and inside functions, relative ones resolved) are read
with ``ast``; an edge against the rule fails with the file and line (docs/scenarios.md, "Layers").
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("autopilot", "sitl", "core", "drivers", "tools")

#: what each package may import of the project's packages (besides itself)
ALLOWED = {
    "tools": {"autopilot", "sitl", "core", "drivers"},
    "autopilot": {"core", "drivers"},
    "sitl": {"core", "drivers"},
    "core": {"drivers"},
    "drivers": set(),
}

#: files exempt from the rule for now, each with the reason and its end
TEMPORARY: set[str] = set()


def _package_of(path: Path, root: Path) -> list[str]:
    """The package a module's relative imports start from, as a list of parts."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    return parts[:-1]          # a package's __init__ and a plain module alike


def imports_of(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """``(line, absolute module name)`` of every import in ``path``."""
    package = _package_of(path, root)
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
                if not node.module:  # from . import a, b: each is a module of the package
                    found += [(node.lineno, f"{name}.{alias.name}") for alias in node.names]
                    continue
            else:
                name = node.module or ""
            found.append((node.lineno, name))
    return found


def violations(root: Path = ROOT) -> list[str]:
    out = []
    for top in PACKAGES:
        for path in sorted((root / top).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            for line, name in imports_of(path, root):
                target = name.split(".")[0]
                if target not in PACKAGES or target == top or target in ALLOWED[top]:
                    continue
                if rel in TEMPORARY:
                    continue
                out.append(f"{rel}:{line}: {top} imports {name} ({top} may import "
                           f"{', '.join(sorted(ALLOWED[top])) or 'no project package'})")
    return out


def test_dependencies_point_one_way():
    bad = violations()
    assert not bad, "imports against the layering rule:\n" + "\n".join(bad)


def test_every_top_level_package_has_a_place_in_the_rule():
    tops = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests"}
    assert tops <= set(PACKAGES), f"packages the layering rule does not place: {sorted(tops - set(PACKAGES))}"
    for rel in TEMPORARY:
        assert (ROOT / rel).is_file(), f"{rel} is gone: drop it from TEMPORARY"


def test_the_checker_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "core" / "sub"
    pkg.mkdir(parents=True)
    for d in ("autopilot", "sitl", "drivers", "tools"):
        (tmp_path / d).mkdir()
    (tmp_path / "core" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("from .. import angles\n")
    (pkg / "m.py").write_text("import math\n\n\ndef f():\n    from ...autopilot import runner\n    return runner\n")
    (tmp_path / "drivers" / "x.py").write_text("from core.angles import wrap_pi\n")
    (tmp_path / "tools" / "y.py").write_text("import autopilot.runner, sitl\n")
    bad = violations(tmp_path)
    assert bad == ["core/sub/m.py:5: core imports autopilot (core may import drivers)",
                   "drivers/x.py:1: drivers imports core.angles (drivers may import no project package)"]
