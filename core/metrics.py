"""Performance indices of a tracking run: MIAC (eq 53), steady-state error, saturation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def steady_start(steady_after_s: float, t_final_s: float) -> float:
    """Where the steady state starts for a run of ``t_final_s``: the scenario's
    ``steady_after_s``, or half the run when the run is not longer than that."""
    return steady_after_s if t_final_s > steady_after_s else 0.5 * t_final_s


def miac(t_s: np.ndarray, err: np.ndarray, t0_s: float | None = None, tf_s: float | None = None) -> float:
    """Eq (53): ``1/(tf - t0) * integral |e| dt`` (trapezoidal rule on the samples)."""
    t = np.asarray(t_s, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    lo = t[0] if t0_s is None else t0_s
    hi = t[-1] if tf_s is None else tf_s
    sel = (t >= lo) & (t <= hi)
    t, e = t[sel], e[sel]
    if t.size < 2 or t[-1] <= t[0]:
        raise ValueError("miac needs at least two samples spanning a positive time")
    return float(np.trapezoid(e, t) / (t[-1] - t[0]))


def steady_max_error(t_s: np.ndarray, x_e: np.ndarray, y_e: np.ndarray, after_s: float) -> float:
    """Largest position-error norm ``sqrt(xe^2 + ye^2)`` at or after ``after_s``."""
    t = np.asarray(t_s)
    sel = t >= after_s
    if not np.any(sel):
        raise ValueError(f"no samples after {after_s} s")
    return float(np.max(np.hypot(np.asarray(x_e)[sel], np.asarray(y_e)[sel])))


def saturated_fraction(tau_c_u: np.ndarray, tau_u: np.ndarray, tau_c_r: np.ndarray, tau_r: np.ndarray) -> float:
    """Fraction of control steps where either commanded force was clipped by eq (2)."""
    sat = (np.asarray(tau_c_u) != np.asarray(tau_u)) | (np.asarray(tau_c_r) != np.asarray(tau_r))
    return float(np.mean(sat)) if sat.size else 0.0


def summary(t_s, x_e, y_e, tau_cu, tau_u, tau_cr, tau_r, steady_after_s: float) -> dict[str, float]:
    """The four numbers ``usv reproduce`` and ``usv run`` report for one controller."""
    return {
        "miac_x_m": miac(t_s, x_e),
        "miac_y_m": miac(t_s, y_e),
        "steady_max_error_m": steady_max_error(t_s, x_e, y_e, steady_after_s),
        "saturated_fraction": saturated_fraction(tau_cu, tau_u, tau_cr, tau_r),
    }


class TrackingMetrics:
    """The same four numbers as :func:`summary`, accumulated one control step at a time in
    constant memory (for long real-time runs): trapezoidal MIAC, the largest error at or
    after ``steady_after_s``, the fraction of saturated steps."""

    def __init__(self, steady_after_s: float) -> None:
        self.steady_after_s = float(steady_after_s)
        self.n = 0
        self.n_saturated = 0
        self.t0: float | None = None
        self.t_last: float | None = None
        self._ex = self._ey = 0.0
        self._ix = self._iy = 0.0
        self.steady_max_error_m = float("nan")

    def add(self, t_s: float, x_e_m: float, y_e_m: float, saturated: Any) -> None:
        ax, ay = abs(x_e_m), abs(y_e_m)
        t_last = self.t_last
        if t_last is None:
            self.t0 = t_s
        else:
            h = t_s - t_last
            self._ix += 0.5 * h * (self._ex + ax)
            self._iy += 0.5 * h * (self._ey + ay)
        self.t_last, self._ex, self._ey = t_s, ax, ay
        self.n += 1
        self.n_saturated += bool(saturated)
        if t_s >= self.steady_after_s:
            e = math.hypot(x_e_m, y_e_m)
            if not e <= self.steady_max_error_m:  # also replaces the initial NaN
                self.steady_max_error_m = e

    def summary(self) -> dict[str, float]:
        t0, t1 = self.t0, self.t_last
        span = (t1 - t0) if self.n >= 2 and t0 is not None and t1 is not None else 0.0
        return {
            "miac_x_m": self._ix / span if span > 0 else float("nan"),
            "miac_y_m": self._iy / span if span > 0 else float("nan"),
            "steady_max_error_m": self.steady_max_error_m,
            "saturated_fraction": self.n_saturated / self.n if self.n else 0.0,
        }


def thrust_reversals(t_s: np.ndarray, commands: np.ndarray) -> tuple[int, float]:
    """``(reversals, shortest interval [s])`` of thruster commands ``(N, n_thrusters)``: a
    reversal is a change of sign between nonzero commands of one thruster (zeros between
    them do not end it); the interval is between two reversals of the same thruster
    (``inf`` with fewer than two)."""
    t = np.asarray(t_s, dtype=float)
    cmd = np.asarray(commands, dtype=float).reshape(len(t), -1)
    count, shortest = 0, math.inf
    for col in cmd.T:
        idx = np.nonzero(col)[0]
        s = np.sign(col[idx])
        at = t[idx[1:][s[1:] != s[:-1]]]
        count += len(at)
        if len(at) > 1:
            shortest = min(shortest, float(np.min(np.diff(at))))
    return count, shortest


def station_keeping_figures(t_s, x_m, y_m, psi_rad, commands, hold_xy, upstream_rad: float,
                            after_s: float) -> dict[str, float]:
    """Issue 10 item 1d's figures of a HOLD run: the largest distance from ``hold_xy`` and
    heading error from ``upstream_rad`` (the direction the flow comes from) at or after
    ``after_s``, and the thrust reversals over the whole run (``thrust_reversals``)."""
    t = np.asarray(t_s, dtype=float)
    sel = t >= after_s
    dist = np.hypot(np.asarray(x_m)[sel] - hold_xy[0], np.asarray(y_m)[sel] - hold_xy[1])
    err = np.abs(np.angle(np.exp(1j * (np.asarray(psi_rad)[sel] - upstream_rad))))
    n, shortest = thrust_reversals(t, commands)
    return {"max_distance_m": float(dist.max()), "max_heading_error_deg": float(np.degrees(err.max())),
            "thrust_reversals": n, "shortest_reversal_interval_s": shortest}
