"""Dependencies point one way: ``tools`` -> (``autopilot``, ``sitl``) -> ``core`` -> ``drivers``;
inside ``autopilot`` its rooms (sub-packages and top-level modules) are ordered too
(``AUTOPILOT_LEVELS``), and no modules of the project import each other in a cycle.

Every module's imports (module level, inside functions and under ``TYPE_CHECKING``, relative
ones resolved) are read with ``ast``; an edge against the rule fails with the file and line
(docs/architecture.md, "The layers").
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

#: the autopilot's rooms, lowest first. A module may import its own room, the rooms of its
#: level and the levels below; ``autopilot`` itself (its ``__init__``) is below them all.
AUTOPILOT_LEVELS: tuple[tuple[str, ...], ...] = (
    # the MAVLink vocabulary every layer speaks: enums and Rover's modes, mission items
    ("mavlink",),
    # the cores of a control step: laws, allocation, navigation, references, the clocks
    ("control", "allocation", "reversal_guard", "navigation", "guidance", "clock"),
    # what the boat does and when it stops: vehicle modes, failsafes, monitors, the configuration
    ("modes", "failsafe", "failsafe_events", "battery_monitor", "can_monitor", "outside", "config"),
    # the MAVLink parameters over all of the above
    ("params",),
    # the ground station's services, and the geofence a ground station uploads
    ("gcs", "geofence"),
    # the step's stages and the setup that builds them
    ("setup", "failsafe_stage", "mode_stage", "gcs_stage", "can_intake", "command",
     "recorder"),
    # the process: one step, the runner's loop, the command line
    ("step", "runner", "cli", "__main__"),
)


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


def _modules(root: Path, top: str) -> dict[str, Path]:
    out = {}
    for path in sorted((root / top).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _module_of(name: str, modules: dict[str, Path]) -> str | None:
    """The project module an import name belongs to (``a.b`` of ``a.b.Class``)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def module_imports(path: Path, modules: dict[str, Path], root: Path = ROOT) -> list[tuple[int, str]]:
    """``(line, project module)`` of every import in ``path``: ``from a.b import c`` is the
    module ``a.b.c`` when there is one, else ``a.b``."""
    package = _package_of(path, root)
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - (node.level - 1)]) if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            names = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]
        else:
            continue
        found += [(node.lineno, m) for n in names if (m := _module_of(n, modules))]
    return found


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def autopilot_violations(root: Path = ROOT) -> list[str]:
    level = {room: i for i, rooms in enumerate(AUTOPILOT_LEVELS) for room in rooms}
    modules = _modules(root, "autopilot")
    out = []
    for module, path in modules.items():
        room = _room(module)
        if room is None:
            continue
        if room not in level:
            out.append(f"{path.relative_to(root).as_posix()}: autopilot room {room!r} has no place in AUTOPILOT_LEVELS")
            continue
        for line, target in module_imports(path, modules, root):
            other = _room(target) if target.startswith("autopilot.") else None
            if other is None or other == room or level.get(other, -1) <= level[room]:
                continue
            out.append(f"{path.relative_to(root).as_posix()}:{line}: {room} imports {target} "
                       f"({other} is above {room} in AUTOPILOT_LEVELS)")
    return out


def import_cycles(root: Path = ROOT) -> list[list[str]]:
    """The project's modules that import each other in a cycle (strongly connected components
    of more than one module), each sorted."""
    modules = {k: v for top in PACKAGES for k, v in _modules(root, top).items()}
    edges = {m: {t for _, t in module_imports(p, modules, root) if t != m} for m, p in modules.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while (w := stack.pop()) != v:
                comp.append(w)
            if comp:
                cycles.append(sorted([v, *comp]))

    for v in sorted(modules):
        if v not in index:
            visit(v)
    return cycles


def test_the_autopilot_rooms_point_one_way():
    bad = autopilot_violations()
    assert not bad, "imports against AUTOPILOT_LEVELS:\n" + "\n".join(bad)


def test_no_import_cycles():
    cycles = import_cycles()
    assert not cycles, "modules that import each other: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_every_level_names_rooms_that_exist():
    rooms = {_room(m) for m in _modules(ROOT, "autopilot")} - {None}
    listed = [r for rooms_ in AUTOPILOT_LEVELS for r in rooms_]
    assert len(listed) == len(set(listed)), "a room is listed twice in AUTOPILOT_LEVELS"
    assert set(listed) <= rooms, f"AUTOPILOT_LEVELS names rooms that do not exist: {sorted(set(listed) - rooms)}"


def test_the_room_checker_and_the_cycle_finder_see_back_edges(tmp_path):
    for d in PACKAGES:
        (tmp_path / d).mkdir()
    (tmp_path / "autopilot" / "modes").mkdir()
    (tmp_path / "autopilot" / "modes" / "__init__.py").write_text("")
    (tmp_path / "autopilot" / "modes" / "hold.py").write_text("def f():\n    from autopilot.gcs import station\n")
    (tmp_path / "autopilot" / "gcs").mkdir()
    (tmp_path / "autopilot" / "gcs" / "__init__.py").write_text("")
    (tmp_path / "autopilot" / "gcs" / "station.py").write_text("from autopilot.modes import hold\n")
    assert autopilot_violations(tmp_path) == [
        "autopilot/modes/hold.py:2: modes imports autopilot.gcs.station (gcs is above modes in AUTOPILOT_LEVELS)"]
    assert import_cycles(tmp_path) == [["autopilot.gcs.station", "autopilot.modes.hold"]]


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
