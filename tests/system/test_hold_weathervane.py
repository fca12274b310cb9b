"""``asmc_extended`` keeping station through both processes (issue 18 item 1): ``usv run`` of
``otter_hold_current`` with ``--controller asmc_extended``, a steady current of 0.25, 0.5 or
0.75 m/s flowing 0, 90, 180 or 270 deg clockwise of the bow at entry and a steady 6 m/s wind
from the north-east. From 60 s on (the SITL's truth): within 1 m of the hold point, the
heading within 10 deg of the weathervane direction (``tools.truth.weathervane_rad``: the
heading with no sway force from current and wind); no thruster command reversing within
1 s of its last reversal (the CAN commands the autopilot sent). The controller is never
told the current or the wind: it reads them from its own observer."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.metrics import station_keeping_figures
from core.scenario import SCENARIO_DIR, load_scenario
from tools.cli import main as usv
from tools.compose import compose
from tools.truth import weathervane_rad

SHIPPED_LINES = ("mean_speed_mps = 0.5", "mean_direction_rad = 0.0")
WIND = """
[environment.wind]
speed_mps = 6.0
direction_rad = 0.7854          # from the north-east, steady
gust_sigma_mps = 0.0

[sitl]
lockstep_timeout_s = 60.0       # a loaded host must not turn a stall into a failsafe
"""


def hold_scenario(tmp: Path, speed_mps: float, rel_deg: float) -> Path:
    text = (SCENARIO_DIR / "otter_hold_current.toml").read_text()
    for line in SHIPPED_LINES:
        assert line in text
    text = text.replace(SHIPPED_LINES[0], f"mean_speed_mps = {speed_mps!r}")
    text = text.replace(SHIPPED_LINES[1], f"mean_direction_rad = {math.radians(rel_deg)!r}")
    text = text.replace("[trajectory]", WIND.strip() + "\n\n[trajectory]", 1)
    path = tmp / f"hold_{speed_mps:g}_{rel_deg:g}.toml"
    path.write_text(text)
    return path


def hold_figures(scenario: Path, out: Path) -> dict:
    """The station-keeping figures of a finished run in ``out``."""
    ap = np.load(out / "autopilot.npz")
    cols, data = list(ap["columns"]), ap["data"]
    sitl = np.load(out / "sitl.npz")
    hold = (data[0, cols.index("xd_m")], data[0, cols.index("yd_m")])
    sim = compose(load_scenario(scenario)).sitl
    vane = weathervane_rad(sim.view.vessel, sim.make_environment())
    st = sitl["state"]
    f = station_keeping_figures(sitl["t_s"], st[:, 0], st[:, 1], st[:, 2], np.zeros((len(st), 1)), hold, vane, 60.0)
    commands = data[:, [cols.index("raw_0"), cols.index("raw_1")]]
    ff = station_keeping_figures(data[:, 0], data[:, 1], data[:, 2], data[:, 3], commands, hold, 0.0, 0.0)
    f["thrust_reversals"], f["shortest_reversal_interval_s"] = ff["thrust_reversals"], ff["shortest_reversal_interval_s"]
    f["weathervane_deg"] = math.degrees(vane)
    return f


def run_hold(tmp: Path, speed_mps: float, rel_deg: float, controller: str = "asmc_extended") -> dict:
    path = hold_scenario(tmp, speed_mps, rel_deg)
    out = tmp / f"run_{speed_mps:g}_{rel_deg:g}_{controller}"
    assert usv(["run", str(path), "--out", str(out), "--gcs", "none", "--no-rerun",
                "--controller", controller]) == 0
    return hold_figures(path, out)


def _line(speed, rel, f) -> str:
    return (f"current {speed:.2f} m/s, {rel:3d} deg of the bow: distance {f['max_distance_m']:.2f} m, heading "
            f"{f['max_heading_error_deg']:.1f} deg off {f['weathervane_deg']:.1f} deg, "
            f"{f['thrust_reversals']} reversals, shortest {f['shortest_reversal_interval_s']:.2f} s")


@pytest.mark.slow
@pytest.mark.processes
def test_asmc_extended_weathervanes_through_both_processes(tmp_path, capsys):
    failures = []
    for speed in (0.25, 0.5, 0.75):
        for rel in (0, 90, 180, 270):
            f = run_hold(tmp_path, speed, rel)
            with capsys.disabled():
                print("\nusv run otter_hold_current --controller asmc_extended, " + _line(speed, rel, f))
            if not (f["max_distance_m"] <= 1.0 and f["max_heading_error_deg"] <= 10.0
                    and f["shortest_reversal_interval_s"] >= 1.0):
                failures.append((speed, rel, f))
    assert not failures
