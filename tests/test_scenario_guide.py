"""docs/scenario_guide.md's worked example is a scenario that loads, composes for both
processes, names a bad field as the page prints, and tracks when run (in process, 40 s)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from core.scenario import ScenarioError, load_scenario
from tools.cli import main as usv
from tools.compose import compose

GUIDE = Path(__file__).resolve().parent.parent / "docs" / "scenario_guide.md"


def _example(tmp_path: Path) -> Path:
    text = GUIDE.read_text()
    block = re.search(r"^```toml\n(# (\w+\.toml):.*?)^```", text, re.S | re.M)
    assert block, "docs/scenario_guide.md has no ```toml block starting with '# NAME.toml:'"
    path = tmp_path / block.group(2)
    path.write_text(block.group(1))
    return path


def test_the_example_loads_and_composes(tmp_path):
    path = _example(tmp_path)
    s = load_scenario(path)
    assert (s.name, s.vessel.name, s.controller) == ("harbour_square", "otter", "los_pid")
    assert s.trajectory_table["type"] == "waypoints"
    compose(s)  # both processes' parts are built: a bad field of either would raise here


def test_a_bad_field_gets_the_message_the_page_prints(tmp_path):
    path = _example(tmp_path)
    path.write_text(path.read_text().replace("\nspeed_mps = 1.5", "\nspeed_mp = 1.5"))
    printed = re.search(r"^usv run: error: harbour_square\.toml: (.*)$", GUIDE.read_text(), re.M)
    assert printed, "the page no longer prints the error line"
    with pytest.raises(ScenarioError) as err:
        compose(load_scenario(path))
    assert str(err.value) == f"{path}: {printed.group(1)}"


def test_the_example_runs_and_tracks(tmp_path, capsys):
    """40 s in process through ``usv sweep`` (the command the page prints). Measured:
    steady maximum error 0.238 m after 30 s with los_pid (0.380 m on the Otter file before it
    was made the reference model's reduction); the bound is the sweep's default
    acceptance, 1 m, so a refinement of the Otter's hull that keeps it tracking passes."""
    path = _example(tmp_path)
    assert (
        usv(["sweep", str(path), "--tf", "40", "--workers", "1", "--out", str(tmp_path / "sw")])
        == 0
    )
    with open(tmp_path / "sw" / "results.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "ok", row["message"]
    assert row["controller"] == "los_pid"
    assert float(row["steady_max_error_m"]) < 1.0
    assert 0.0 < float(row["miac_x_m"]) < 1.0 and 0.0 < float(row["miac_y_m"]) < 1.0
