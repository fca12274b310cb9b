"""Issue 11's done-when, through the real processes: a current pushes the boat out of the fence
and the breach triggers the action (FENCE_ACTION RTL: back to the rally point inside)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from autopilot.gcs import fence_items as fi
from autopilot.gcs.mission_files import save_plan
from autopilot.mavlink.mission_items import MissionItem
from core.geodesy import Home, geodetic_from_ned
from core.scenario import load_scenario
from tools.cli import main as usv

pytestmark = [pytest.mark.slow, pytest.mark.processes]

# the Otter, armed in MANUAL with the sticks left alone (nobody steers, zero thrust), in a
# 0.5 m/s current towards the east; the fence is a 30 m square round home, the rally point
# 10 m west of home
SCENARIO = """
name = "otter_fence"
description = "Otter drifting out of a fence in a current"
t_final_s = 100.0
control_rate_hz = 50.0
steady_after_s = 10.0

[vessel]
model = "otter"

[environment]
disturbance = "none"

[environment.current]
mean_speed_mps = 0.5
mean_direction_rad = 1.5707963267948966

[trajectory]
type = "circle"
radius_m = 30.0
speed_mps = 1.8
centre_y_m = 30.0
phase_rad = -1.5707963267948966

[sensors]
nav_rate_hz = 10.0

[autopilot]
start_mode = "MANUAL"
start_armed = true

[controller]
type = "los_pid"

[controller.los_pid]
rate_ff_coupling = false
"""
HALF_M = 15.0
RALLY_NE = (0.0, -10.0)


def test_a_current_pushes_the_boat_out_of_the_fence_and_rtl_brings_it_to_the_rally_point(tmp_path):
    scenario = tmp_path / "otter_fence.toml"
    scenario.write_text(SCENARIO)
    home = load_scenario(scenario).home
    assert isinstance(home, Home)

    def item(seq, cmd, n, e, mission_type, p1=0.0):
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, home)
        return MissionItem(seq, 0, cmd, param1=p1, x=lat, y=lon, mission_type=mission_type)

    corners = [(-HALF_M, -HALF_M), (HALF_M, -HALF_M), (HALF_M, HALF_M), (-HALF_M, HALF_M)]
    fence = [item(i, fi.POLYGON_INCLUSION, n, e, fi.MISSION_TYPE_FENCE, 4.0) for i, (n, e) in enumerate(corners)]
    rally = [item(0, fi.RALLY_POINT, *RALLY_NE, fi.MISSION_TYPE_RALLY)]
    plan = tmp_path / "fence.plan"
    save_plan(plan, [], fence=fence, rally=rally)
    params = tmp_path / "fence.parm"
    params.write_text("FENCE_ENABLE 1\nFENCE_ACTION 1\nRALLY_INCL_HOME 0\n")   # the rally point, not home
    out = tmp_path / "o"
    assert usv(["run", str(scenario), "--mission", str(plan), "--params", str(params), "--no-rerun",
                "--gcs", "none", "--out", str(out)]) == 0
    ap = json.loads((out / "autopilot.json").read_text())
    events = [text for _, text in ap["events"]]
    breaches = [t for t in events if t.startswith("Fence: fence breach")]
    assert len(breaches) == 1, events                         # the action once per breach
    assert "outside the inclusion polygon of fence item 0" in breaches[0] and breaches[0].endswith(": RTL")
    assert any(t.startswith("Mode RTL (was MANUAL): fence breach") for t in events)
    assert any(t.startswith("Fence: back inside after") for t in events)
    fs = ap["failsafes"]["fence_breach"]
    assert fs["entries"] == 1 and 0.0 < fs["total_s"] < 30.0
    # the truth: pushed east across the fence's eastern edge, then brought to the rally point
    z = np.load(out / "sitl.npz")
    t, x, y = z["t_s"], z["state"][:, 0], z["state"][:, 1]
    t_breach = next(t_ev for t_ev, text in ap["events"] if text.startswith("Fence: fence breach"))
    t_back = next(t_ev for t_ev, text in ap["events"] if text.startswith("Fence: back inside"))
    assert 20.0 < t_breach < 60.0 and y[t < t_breach].max() < HALF_M + 0.1      # drifted east until the breach
    assert y.max() > HALF_M                                                       # it did leave
    later = t > t_back
    assert np.all(np.abs(y[later]) < HALF_M) and np.all(np.abs(x[later]) < HALF_M)   # inside from then on
    assert np.hypot(x[later] - RALLY_NE[0], y[later] - RALLY_NE[1]).min() < 1.0      # at the rally point
