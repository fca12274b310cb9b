"""Waypoint paths: continuity, bounded speed/acceleration, derivatives, lawn-mower."""

import math

import numpy as np
import pytest
from reference_checks import check_derivatives

from autopilot.guidance.path import WaypointPath, lawnmower
from autopilot.guidance.trajectory import Circle, paper_circle


def test_circle_derivatives_and_paper_circle():
    check_derivatives(paper_circle(), [0.3, 17.0, 250.0])
    check_derivatives(Circle(20.0, 0.1, 5.0, -3.0, 1.0), [0.3, 17.0])
    c = paper_circle()
    for t in (0.0, 33.0, 500.0):
        r = c.sample(t)
        assert (r.x_m, r.y_m) == pytest.approx((300 * math.sin(0.03 * t), 300 * math.cos(0.03 * t)))
        assert math.hypot(r.vx_mps, r.vy_mps) == pytest.approx(9.0)
    with pytest.raises(ValueError):
        Circle(-1.0, 0.1)
    assert Circle.from_speed(10.0, 2.0, clockwise=False).omega_radps == pytest.approx(-0.2)


def test_path_is_continuous_with_bounded_speed_and_acceleration():
    pts = lawnmower(0.0, 0.0, 100.0, 20.0, 4)
    path = WaypointPath(pts, speed_mps=1.8, turn_radius_m=8.0)
    ts = np.arange(-5.0, path.duration_s + 5.0, 0.05)
    refs = [path.sample(float(t)) for t in ts]
    pos = np.array([(r.x_m, r.y_m) for r in refs])
    vel = np.array([(r.vx_mps, r.vy_mps) for r in refs])
    acc = np.array([(r.ax_mps2, r.ay_mps2) for r in refs])
    inside = (ts > 0) & (ts < path.duration_s)
    assert np.max(np.abs(np.linalg.norm(vel[inside], axis=1) - 1.8)) < 1e-9   # constant speed
    assert np.max(np.linalg.norm(acc, axis=1)) <= 1.8**2 / 8.0 + 1e-9         # U^2 / R
    assert np.max(np.linalg.norm(np.diff(pos[inside], axis=0), axis=1)) < 1.8 * 0.05 + 1e-6  # no jumps
    assert np.max(np.linalg.norm(np.diff(vel[inside], axis=0), axis=1)) < 1.8**2 / 8.0 * 0.05 + 1e-6
    check_derivatives(path, [3.0, 60.0, path.duration_s / 2 + 0.37])
    end = path.sample(path.duration_s + 1.0)
    assert (end.x_m, end.y_m, end.vx_mps) == pytest.approx((pts[-1][0], pts[-1][1], 0.0))


def test_path_length_accounts_for_fillets():
    # a right-angle corner with a radius-10 fillet: 2*(100 - 10) straight + pi/2 * 10 arc
    path = WaypointPath([(0, 0), (100, 0), (100, 100)], speed_mps=2.0, turn_radius_m=10.0)
    assert path.duration_s * 2.0 == pytest.approx(180.0 + math.pi * 5.0)
    mid = path.sample((90.0 + math.pi * 2.5) / 2.0)  # half-way round the arc
    assert math.hypot(mid.x_m - 90.0, mid.y_m - 10.0) == pytest.approx(10.0)


def test_lawnmower_pattern():
    pts = lawnmower(0.0, 0.0, 100.0, 20.0, 3)
    assert pts == [(0.0, 0.0), (100.0, 0.0), (100.0, 20.0), (0.0, 20.0), (0.0, 40.0), (100.0, 40.0)]
    with pytest.raises(ValueError):
        lawnmower(0, 0, 100, 20, 0)
    with pytest.raises(ValueError, match="two waypoints"):
        WaypointPath([(0, 0)], 1.0, 5.0)


def test_fillets_are_where_the_path_turns():
    """``fillets_m``: per waypoint, where its fillet arc begins and how long it is (a right
    angle with r = 10 m: it begins r tan(45 deg) = 10 m before the corner, r pi/2 long); the
    path is on the arc (|a| = v^2/r) exactly between those arc lengths."""
    path = WaypointPath([(0.0, 0.0), (100.0, 0.0), (100.0, 50.0), (100.0, 80.0)], speed_mps=1.0, turn_radius_m=10.0)
    (s0, a0), (s1, a1), (s2, a2), (s3, a3) = path.fillets_m
    assert (s0, a0, a2, a3) == (0.0, 0.0, 0.0, 0.0)
    assert s1 == pytest.approx(90.0) and a1 == pytest.approx(10.0 * math.pi / 2.0)
    assert s2 == pytest.approx(90.0 + a1 + 40.0) and s3 == pytest.approx(path.duration_s)
    on_arc = lambda s: math.hypot(path.sample(s).ax_mps2, path.sample(s).ay_mps2) == pytest.approx(0.1)  # noqa: E731
    assert not on_arc(s1 - 0.01) and on_arc(s1 + 0.01) and on_arc(s1 + a1 - 0.01) and not on_arc(s1 + a1 + 0.01)
    mid = path.sample(s1 + a1 / 2.0)
    assert math.hypot(mid.x_m - 100.0, mid.y_m) == pytest.approx(10.0 * (math.sqrt(2.0) - 1.0))
