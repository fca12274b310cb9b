"""The Otter hull (core/vessels/otter.toml) against Fossen's reference model, measured with the
reference's own code and checked in as data (tests/sitl/data/reference_otter_steady.json,
with the reference's commit): the project's plant core under the same propeller commands,
from rest, 90 s at dt 0.005 s, must hold the 3-DOF reduction's steady surge speed, yaw rate
and turning diameter within 5 % and its sway velocity within 10 % on every command.
The zig-zag overshoots are compared through ``usv trials`` (tests/tools/test_trials_reference.py).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from core.vessel import load_vessel
from sitl.dynamics import Hull
from tools.trials.plant import PlantBoat

DATA = json.loads((Path(__file__).parent / "data" / "reference_otter_steady.json").read_text())
OTTER = load_vessel("otter")
MOVING = [row for row in DATA["steady"] if (row["n_port_radps"], row["n_stbd_radps"]) != (0, 0)]


def _steady(n_port: float, n_stbd: float) -> tuple[float, float, float, float | None]:
    boat = PlantBoat(OTTER, DATA["dt_s"])
    for _ in range(int(round(DATA["t_s"] / DATA["dt_s"]))):
        boat.step(n_port, n_stbd)
    _, _, _, u, v, r = boat.state
    return u, v, r, (2.0 * math.hypot(u, v) / abs(r) if abs(r) > 1e-6 else None)


@pytest.fixture(scope="module")
def ours() -> dict:
    return {
        (row["n_port_radps"], row["n_stbd_radps"]): _steady(
            row["n_port_radps"], row["n_stbd_radps"]
        )
        for row in MOVING
    }


def test_the_data_is_the_reference_at_its_commit():
    assert DATA["reference"]["repository"] == "cybergalactic/PythonVehicleSimulator"
    assert len(DATA["reference"]["commit"]) == 40
    kinds = {
        (
            row["n_port_radps"] > row["n_stbd_radps"],
            row["n_port_radps"] == row["n_stbd_radps"],
            row["n_port_radps"] < 0,
            row["n_stbd_radps"] < 0,
        )
        for row in MOVING
    }
    # straight ahead at several speeds, turns both ways, a spin, astern
    assert len([r for r in MOVING if r["n_port_radps"] == r["n_stbd_radps"] > 0]) >= 4
    assert len([r for r in MOVING if r["n_port_radps"] > r["n_stbd_radps"] >= 0]) >= 4
    assert any(r["n_port_radps"] < r["n_stbd_radps"] for r in MOVING)
    assert any(r["n_port_radps"] > 0 > r["n_stbd_radps"] for r in MOVING)
    assert any(r["n_port_radps"] == r["n_stbd_radps"] < 0 for r in MOVING)
    assert len(kinds) >= 4


@pytest.mark.slow
@pytest.mark.parametrize(
    "row", MOVING, ids=lambda r: f"{r['n_port_radps']:g},{r['n_stbd_radps']:g}"
)
def test_steady_state_matches_the_reduction(ours, row):
    """Measured: within 0.1 % on every figure (RK4 at 0.005 s against the reference's Euler)."""
    u, v, r, diameter = ours[(row["n_port_radps"], row["n_stbd_radps"])]
    ref = row["reduction_3dof"]
    assert u == pytest.approx(ref["u_mps"], rel=0.05)
    if abs(ref["r_radps"]) < 1e-9:  # straight: no sway, no yaw
        assert abs(v) < 1e-9 and abs(r) < 1e-9
        return
    assert r == pytest.approx(ref["r_radps"], rel=0.05)
    assert v == pytest.approx(ref["v_mps"], rel=0.10)
    assert diameter == pytest.approx(ref["turning_diameter_m"], rel=0.05)


def test_the_payload_term_g0_is_the_whole_6dof_difference():
    """docs/hull_model.md: the 6-DOF reference without its payload term g_0 equals the 3-DOF
    reduction (to 4 digits); with it the hull sinks 3.4-5.2 cm and trims 1.5-2.4 deg bow
    down (at rest too), and the weight's surge component adds 0.08-0.13 m/s ahead (0.08 m/s
    astern less)."""
    heave, pitch, du = [], [], []
    for row in DATA["steady"]:
        six, no_g0, red = (
            row["reference_6dof"],
            row["reference_6dof_without_g0"],
            row["reduction_3dof"],
        )
        for k in ("u_mps", "v_mps", "r_radps"):
            assert no_g0[k] == pytest.approx(red[k], rel=1e-4, abs=1e-4)
        assert abs(no_g0["heave_m"]) < 2e-4 and abs(no_g0["pitch_rad"]) < 1e-3
        heave.append(six["heave_m"])
        pitch.append(math.degrees(six["pitch_rad"]))
        du.append(six["u_mps"] - red["u_mps"])
    assert 0.034 < min(heave) and max(heave) < 0.052
    assert -2.5 < min(pitch) and max(pitch) < -1.4  # bow down
    assert 0.07 < min(du) and max(du) < 0.14  # always towards the bow
    at_rest = DATA["steady"][0]
    assert (at_rest["n_port_radps"], at_rest["n_stbd_radps"]) == (0, 0)
    assert at_rest["reference_6dof"]["u_mps"] == pytest.approx(
        0.083, abs=0.001
    )  # it drifts ahead with no thrust


def test_crossflow_closed_form_is_the_strip_integral():
    """Hull.crossflow against a fine trapezoidal quadrature of the strip integral, and the
    reference's 21-station rule over L = 2 m against the exact integral over 2.1 m (within
    0.5 %, the figure the vessel file states)."""
    hull = Hull(OTTER)
    k, cl = OTTER.crossflow_gain, OTTER.crossflow_length_m
    rng = np.random.default_rng(3)
    for v, r in [
        (0.3, 0.0),
        (0.0, 0.3),
        (-0.2, 0.3),
        (0.2, 0.1),
        (0.5, -0.9),
        *rng.uniform(-1, 1, (20, 2)),
    ]:
        x = np.linspace(-cl / 2, cl / 2, 200001)
        w = v + x * r
        y_q, n_q = -k * np.trapezoid(np.abs(w) * w, x), -k * np.trapezoid(x * np.abs(w) * w, x)
        y, n = hull.crossflow(float(v), float(r))
        assert y == pytest.approx(y_q, rel=1e-7, abs=1e-9) and n == pytest.approx(
            n_q, rel=1e-7, abs=1e-9
        )
        xs = np.linspace(-1.0, 1.0, 21)  # gnc.crossFlowDrag: 21 stations, each weighted L/20
        ws = v + xs * r
        y_s, n_s = -k * 0.1 * np.sum(np.abs(ws) * ws), -k * 0.1 * np.sum(xs * np.abs(ws) * ws)
        assert y == pytest.approx(y_s, rel=0.005, abs=2e-3 * k) and n == pytest.approx(
            n_s, rel=0.005, abs=2e-3 * k
        )


def test_the_nominal_model_carries_the_crossflow_limits():
    nm = OTTER.nominal_model()
    k, cl = OTTER.crossflow_gain, OTTER.crossflow_length_m
    assert nm.d22_quad == pytest.approx(k * cl)
    assert nm.d33_quad == pytest.approx(OTTER.d33_quad + k * cl**4 / 32)
    assert nm.yaw_coupling == "uv" and nm.m23 == 12.25


def test_straight_motion_is_unstable_above_1_19_mps():
    """docs/hull_model.md: linearised about straight motion at u, the sway-yaw system is
    stable while det N(u) = d22 (d33 + m23 u) - m11 (m22 - m11) u^2 > 0, i.e. below 1.19 m/s
    (the Munk moment); the reference's own pull-out (the data's 103.9/80 turn) keeps turning."""
    vs = OTTER
    a = vs.m11 * (vs.m22 - vs.m11)
    u_crit = (vs.d22 * vs.m23 + math.sqrt((vs.d22 * vs.m23) ** 2 + 4 * a * vs.d22 * vs.d33)) / (
        2 * a
    )
    assert u_crit == pytest.approx(1.188, abs=0.001)
    hull = Hull(vs)
    for u, stable in ((1.1, True), (1.3, False)):
        x = [0.0, 0.0, 0.0, u, 1e-4, 0.0]
        for _ in range(3000):  # 60 s, thrust holding the speed
            x = hull.step(0.0, x, vs.d11 * u, 0.0, 0.02)
        assert (abs(x[5]) < 1e-4) == stable
