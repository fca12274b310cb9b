"""Checks shared by the tests of reference trajectories."""

import pytest


def check_derivatives(ref, ts, h=1e-4, tol=1e-4):
    """Velocity, acceleration and jerk of ``ref.sample`` equal central differences."""
    for t in ts:
        a, b, r = ref.sample(t - h), ref.sample(t + h), ref.sample(t)
        assert (b.x_m - a.x_m) / (2 * h) == pytest.approx(r.vx_mps, abs=tol)
        assert (b.y_m - a.y_m) / (2 * h) == pytest.approx(r.vy_mps, abs=tol)
        assert (b.vx_mps - a.vx_mps) / (2 * h) == pytest.approx(r.ax_mps2, abs=tol)
        assert (b.vy_mps - a.vy_mps) / (2 * h) == pytest.approx(r.ay_mps2, abs=tol)
        assert (b.ax_mps2 - a.ax_mps2) / (2 * h) == pytest.approx(r.jx_mps3, abs=tol)
        assert (b.ay_mps2 - a.ay_mps2) / (2 * h) == pytest.approx(r.jy_mps3, abs=tol)
