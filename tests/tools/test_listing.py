"""``usv list``: one line per shipped scenario, vessel, controller and trajectory type, read
from the files and registries (a new file or registration appears without an edit here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.control.registry import CONTROLLERS, ENTRIES
from autopilot.guidance.config import build_trajectory, trajectory_types
from tools.cli import main as usv

ROOT = Path(__file__).resolve().parents[2]


def _json(capsys, *args: str) -> dict:
    assert usv(["list", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_every_shipped_file_and_registration_is_listed_with_a_description(capsys):
    found = _json(capsys)
    names = {kind: [r["name"] for r in rows] for kind, rows in found.items()}
    assert names["scenarios"] == sorted(
        p.stem for p in (ROOT / "core" / "scenarios").glob("*.toml")
    )
    assert names["vessels"] == sorted(
        p.stem
        for p in (ROOT / "core" / "vessels").glob("*.toml")
        if not p.stem.startswith("thrusters_")
    )  # thruster sets are not vessels
    assert names["controllers"] == list(ENTRIES)
    assert set(CONTROLLERS) <= set(names["controllers"])
    assert names["trajectories"] == list(trajectory_types())
    blank = [
        (kind, r["name"])
        for kind, rows in found.items()
        for r in rows
        if not r["description"].strip()
    ]
    assert not blank, f"listed without a description (add one where it is declared): {blank}"


def test_scenario_rows_say_what_the_file_runs(capsys):
    rows = {r["name"]: r for r in _json(capsys, "scenarios")["scenarios"]}
    paper = rows["paper_circle"]
    assert (paper["vessel"], paper["controller"], paper["trajectory"], paper["t_final_s"]) == (
        "cybership2_paper_twin",
        "asmc",
        "paper_circle",
        600.0,
    )
    assert rows["otter_survey"]["trajectory"] == "lawnmower"


def test_each_trajectory_type_lists_the_fields_its_builder_accepts(capsys):
    for row in _json(capsys, "trajectories")["trajectories"]:
        for field in row["fields"]:
            # a listed field is known to the builder: it may fail on a missing or bad value,
            # never as an unknown field
            try:
                build_trajectory({"type": row["name"], field: 1.0})
            except Exception as exc:  # noqa: BLE001 - any refusal but "unknown field"
                assert "unknown field" not in str(exc), (row["name"], field, exc)


def test_text_output_is_one_line_per_item(capsys):
    found = _json(capsys)
    assert usv(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln for ln in lines if not ln.startswith("  ")] == [f"{k}:" for k in found]
    assert len(lines) == len(found) + sum(len(rows) for rows in found.values())
    assert usv(["list", "controllers"]) == 0
    one = capsys.readouterr().out.splitlines()
    assert len(one) == len(ENTRIES) and one[0].startswith("asmc ")


def test_an_unknown_kind_is_refused_with_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        usv(["list", "boats"])
    assert exc.value.code == 2
    assert "invalid choice: 'boats'" in capsys.readouterr().err
