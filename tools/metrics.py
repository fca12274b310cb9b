"""Performance indices of a tracking run: MIAC (eq 53), steady-state error, saturation."""

from __future__ import annotations

import numpy as np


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
