"""HOLD on the Otter in a steady 0.5 m/s current through both processes (issue 10 item 1d):
``usv run otter_hold_current`` (lockstep) with the current flowing 0, 90, 180 and 270 deg
clockwise of the bow at entry. From 60 s on (the SITL's truth) the distance from the hold
point and the heading error from upstream stay within the figures measured (MEASURED, a
lockstep run gives them to the last digit) plus 10 % (at least 0.05 m and 0.5 deg: a
figure of 0 has no 10 %), and no thruster command reverses within 1 s of its last reversal
(the CAN commands the autopilot sent)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.metrics import station_keeping_figures
from core.scenario import SCENARIO_DIR
from tools.cli import main as usv

pytestmark = [pytest.mark.slow, pytest.mark.processes]

SHIPPED_LINE = "mean_direction_rad = 0.0"
#: flow direction clockwise of the bow [deg] -> (max distance [m], max heading error [deg]) from 60 s,
#: measured on the Otter as its reference has it (docs/hull_model.md), 22 December 2026; a change to
#: the Otter's hull moves them: measure again
MEASURED = {0: (0.2527065040236325, 1.4084150623110305), 90: (0.6549259105810937, 3.074602532419538),
            180: (0.046440167324883944, 0.0), 270: (0.6549259105807349, 3.074602532419566)}
MARGIN = 0.10


def _bound(measured: float, floor: float) -> float:
    return max(measured * (1.0 + MARGIN), measured + floor)


def _figures(out: Path, flow_to_rad: float) -> dict:
    ap = np.load(out / "autopilot.npz")
    cols, data = list(ap["columns"]), ap["data"]
    sitl = np.load(out / "sitl.npz")
    hold = (data[0, cols.index("xd_m")], data[0, cols.index("yd_m")])   # the point HOLD holds
    st = sitl["state"]
    f = station_keeping_figures(sitl["t_s"], st[:, 0], st[:, 1], st[:, 2], np.zeros((len(st), 1)), hold,
                                flow_to_rad + math.pi, 60.0)
    commands = data[:, [cols.index("raw_0"), cols.index("raw_1")]]
    ff = station_keeping_figures(data[:, 0], data[:, 1], data[:, 2], data[:, 3], commands, hold, 0.0, 0.0)
    f["thrust_reversals"], f["shortest_reversal_interval_s"] = ff["thrust_reversals"], ff["shortest_reversal_interval_s"]
    return f


def test_hold_in_a_steady_current_through_both_processes(tmp_path, capsys):
    text = (SCENARIO_DIR / "otter_hold_current.toml").read_text()
    assert SHIPPED_LINE in text
    failures = []
    for rel_deg in (0, 90, 180, 270):
        flow_to = math.radians(rel_deg)     # the bow is north at entry
        path = tmp_path / f"hold_{rel_deg}.toml"
        path.write_text(text.replace(SHIPPED_LINE, f"mean_direction_rad = {flow_to!r}"))
        out = tmp_path / f"run_{rel_deg}"
        assert usv(["run", str(path), "--out", str(out), "--gcs", "none", "--no-rerun"]) == 0
        f = _figures(out, flow_to)
        with capsys.disabled():
            print(f"\nusv run otter_hold_current, flow {rel_deg} deg clockwise of the bow: "
                  f"distance {f['max_distance_m']:.2f} m, heading error {f['max_heading_error_deg']:.1f} deg "
                  f"(from 60 s), {f['thrust_reversals']} reversals, shortest interval "
                  f"{f['shortest_reversal_interval_s']:.2f} s")
        dist, head = MEASURED[rel_deg]
        if not (f["max_distance_m"] <= _bound(dist, 0.05) and f["max_heading_error_deg"] <= _bound(head, 0.5)
                and f["shortest_reversal_interval_s"] >= 1.0):
            failures.append((rel_deg, f))
    assert not failures
