"""``usv list [KIND] [--json]``: the shipped scenarios, vessels, controllers and trajectory
types, one line each.

Everything is read from where it is declared: the files of ``core/scenarios/`` and
``core/vessels/`` (their ``description``), the controller registry
(``autopilot/control/registry.py``) and the ``[trajectory]`` types of
``autopilot/guidance/config.py``. Nothing here is a list kept by hand.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from drivers import json_files

KINDS = ("scenarios", "vessels", "controllers", "trajectories")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", nargs="?", choices=KINDS, help="list one kind only (default: all four)")
    p.add_argument(
        "--json", action="store_true", help="print JSON (name, description and details of each)"
    )


def scenarios() -> list[dict[str, Any]]:
    from core.scenario import load_scenario, shipped_scenarios

    out = []
    for name in shipped_scenarios():
        s = load_scenario(name)
        out.append(
            {
                "name": name,
                "description": s.description,
                "vessel": s.vessel.name,
                "controller": s.controller,
                "trajectory": s.trajectory_table.get("type", "paper_circle"),
                "t_final_s": s.t_final_s,
            }
        )
    return out


def vessels() -> list[dict[str, Any]]:
    from core.vessel import load_vessel, shipped_vessels

    return [
        {"name": name, "description": load_vessel(name).description} for name in shipped_vessels()
    ]


def controllers() -> list[dict[str, Any]]:
    from autopilot.control.registry import ENTRIES

    return [
        {
            "name": e.name,
            "description": e.description,
            "ctrl_type": e.ctrl_type,
            "table": f"controller.{e.table}",
            "param_prefix": e.param_prefix,
        }
        for e in ENTRIES.values()
    ]


def trajectories() -> list[dict[str, Any]]:
    from autopilot.guidance.config import trajectory_types

    return [
        {"name": kind, "description": text, "fields": list(fields)}
        for kind, (text, fields) in trajectory_types().items()
    ]


def listing(kinds: tuple[str, ...] = KINDS) -> dict[str, list[dict[str, Any]]]:
    """``kind -> [{"name", "description", ...}]`` for each of ``kinds``."""
    readers = {
        "scenarios": scenarios,
        "vessels": vessels,
        "controllers": controllers,
        "trajectories": trajectories,
    }
    return {kind: readers[kind]() for kind in kinds}


def _detail(kind: str, row: dict[str, Any]) -> str:
    if kind == "scenarios":
        return (
            f"  [{row['vessel']}, {row['controller']}, {row['trajectory']}, {row['t_final_s']:g} s]"
        )
    if kind == "controllers":
        return (
            f"  [CTRL_TYPE {row['ctrl_type']}]"
            if row["ctrl_type"] is not None
            else "  [experimental: by name only]"
        )
    if kind == "trajectories":
        return f"  [{', '.join(row['fields'])}]" if row["fields"] else ""
    return ""


def format_listing(found: dict[str, list[dict[str, Any]]]) -> str:
    lines = []
    for kind, rows in found.items():
        if len(found) > 1:
            lines.append(f"{kind}:")
        width = max((len(r["name"]) for r in rows), default=0)
        indent = "  " if len(found) > 1 else ""
        lines += [
            f"{indent}{r['name']:<{width}}  {r['description']}{_detail(kind, r)}" for r in rows
        ]
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    found = listing((args.kind,) if args.kind else KINDS)
    sys.stdout.write((json_files.dumps(found) if args.json else format_listing(found)) + "\n")
    return 0
