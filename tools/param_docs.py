"""``python -m tools.param_docs [--check]``: regenerate the generated parts of docs/parameters.md.

The MAVLink parameter table (the paper scenario's defaults) and one table per scenario TOML
table, all from the field declarations (``core.fields.spec``) and the controller registry.
The generated text sits between ``<!-- generated: NAME -->`` and ``<!-- end: NAME -->``
markers; the prose around it is hand-written. ``--check`` exits 1 when the file is stale
(``tests/tools/test_param_docs.py`` does the same).
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
from pathlib import Path

from autopilot.config import AutopilotConfig
from autopilot.control import registry
from autopilot.params.apply import build_param_table
from autopilot.params.bindings import BINDINGS, GROUPS
from autopilot.params.configs import effective_configs
from autopilot.params.docs import markdown_table
from autopilot.params.encoding import format_value
from core.geodesy import Home
from core.scenario.file import DesignFields, ModelError, RunFields
from core.fields import FieldSpec, default_of, schema_rows
from sitl.environment import config as env_config
from core.battery import BatterySpec
from core.thrusters import ThrusterSpec
from core.vessel import VesselModel
from sitl.config import EnvironmentFields, InitialState, SitlConfig
from sitl.sensors import SensorConfig

DOC = Path(__file__).resolve().parent.parent / "docs" / "parameters.md"


def _param_names() -> dict[tuple[type, str], str]:
    """``(class, dotted field) -> parameter id``."""
    classes = {g.member: g.cls for g in GROUPS}
    return {(classes[b.target], ".".join(b.path)): b.name for b in BINDINGS}


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return format_value(v)
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if dataclasses.is_dataclass(v):
        return "{" + ", ".join(f"{f.name} = {_value(getattr(v, f.name))}" for f in dataclasses.fields(v)) + "}"
    return "-"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ") or "-"


_HEAD = ["| Field | Default | Unit | Rule | Parameter | Description |", "|---|---|---|---|---|---|"]


def _row(key: str, default: object, spec: FieldSpec, param: str | None) -> str:
    shown = "required" if default is dataclasses.MISSING else _value(default)
    return (f"| `{key}` | {_cell(shown)} | {_cell(spec.unit)} | {_cell(spec.rule())} | "
            f"{f'`{param}`' if param else '-'} | {_cell(spec.doc)} |")


def fields_table(cls: type) -> str:
    """One row per declared field of ``cls``: TOML key (``FieldSpec.key`` where the file names
    it otherwise), default, unit, rule, parameter, description."""
    names = _param_names()
    rows = [_row(s.key or dotted, default_of(f), s, names.get((cls, dotted))) for dotted, f, s, _ in schema_rows(cls)]
    return "\n".join(_HEAD + rows) + "\n"


def environment_table(name: str) -> str:
    rows = [_row(f.key, dataclasses.MISSING if f.default is env_config._REQUIRED else f.default, f.spec, None)
            for f in env_config.schema(name)]
    return "\n".join(_HEAD + rows) + "\n"


def sections() -> dict[str, str]:
    """The generated blocks, by marker name."""
    from tools.compose import load_composed

    ap = load_composed("paper_circle").autopilot
    v = ap.view
    configs = effective_configs(v.controller, model=v.model, box=v.force_box, controller_table=v.controller_table,
                                smc_gains=ap.smc_gains(), autopilot=ap.config, trajectory=ap.make_trajectory(),
                                control_rate_hz=v.control_rate_hz)
    out = {"mavlink": markdown_table(build_param_table(configs), with_exclusions=True)}
    tables = []
    for table in registry.tables():
        e = registry.table_entry(table)
        users = ", ".join(f"`{n}`" for n, x in registry.ENTRIES.items() if x.table == table)
        tables.append((f"[controller.{table}]", f"`{e.params_type.__name__}`, used by {users}", e.params_type))
    tables = [("top level", "`core.scenario.file.RunFields`, the scenario file's own scalars", RunFields),
              ("[home]", "`core.geodesy.Home`, the origin of the NED frame for both processes", Home)] + tables
    tables += [("[autopilot.design]", "`core.scenario.file.DesignFields`, the disturbance bound the robust "
                "design assumes (docs/scenarios.md)", DesignFields),
               ("[autopilot.model_error]", "`core.scenario.file.ModelError`, factors on the nominal model the "
                "autopilot's controllers are built with; the simulated hull is unchanged (docs/scenarios.md)",
                ModelError),
               ("[autopilot]", "`AutopilotConfig`, the autopilot process", AutopilotConfig),
               ("[sitl]", "`SitlConfig`, the simulator process", SitlConfig),
               ("[initial_state]", "`sitl.config.InitialState`, where the run starts", InitialState),
               ("[environment]", "`sitl.config.EnvironmentFields`, the keys besides its sub-tables",
                EnvironmentFields),
               ("[sensors]", "`SensorConfig`, the simulated navigation sensors", SensorConfig),
               ("vessel file", "`core.vessel.VesselModel`: a file in `core/vessels/` (keys `section.key`)",
                VesselModel),
               ("[[thrusters]] (vessel file)", "`core.thrusters.ThrusterSpec`, one table per thruster in ESC "
                "index order", ThrusterSpec),
               ("[battery] (vessel file)", "`core.battery.BatterySpec`, the pack the SITL simulates "
                "(`sitl/battery.py`); none: no battery", BatterySpec)]
    blocks = [f"### `{name}`\n\n{what}.\n\n{fields_table(cls)}" for name, what, cls in tables]
    blocks += [f"### `[environment.{name}]`\n\nThe simulator's {name} model (`seed`: an optional integer, "
               f"else derived from the scenario's).\n\n{environment_table(name)}" for name in env_config.COMPONENT_NAMES]
    out["fields"] = "\n".join(blocks)
    return out


def render(text: str) -> str:
    """``text`` with every generated block replaced by its current content."""
    for name, body in sections().items():
        pattern = re.compile(rf"(<!-- generated: {name} -->\n).*?(<!-- end: {name} -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"{DOC}: no '<!-- generated: {name} -->' ... '<!-- end: {name} -->' block")
        text = pattern.sub(lambda m: m.group(1) + "\n" + body + "\n" + m.group(2), text)
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.param_docs", description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/parameters.md is stale")
    args = p.parse_args(argv)
    old = DOC.read_text()
    new = render(old)
    if args.check:
        if new != old:
            print(f"{DOC} is stale: run python -m tools.param_docs", file=sys.stderr)
            return 1
        return 0
    if new != old:
        DOC.write_text(new)
    print(f"{DOC}: {'updated' if new != old else 'up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
