"""Tracking figures from the simulator's truth, for reporting only.

The autopilot's figures (``miac_x_m`` ...) are computed from its own estimate of where the
boat is; a SITL run also knows where the boat really is (``sitl.npz`` and the SITL's
``/position/true/*`` entities). Here the same figures (eq 53 MIAC per axis, the steady-state
maximum error) are computed from the true position minus the autopilot's reference at each
control step: ``{"miac_x_m", "miac_y_m", "steady_max_error_m", "samples"}``. Nothing here is
ever seen by the autopilot.

Steps are paired on simulated time in lockstep runs (both processes step on the SITL's
ticks: exact) and on wall time in real-time runs (the truth interpolated at the instant the
autopilot stepped), from the per-process logs (``autopilot.npz`` ``reference_wall``,
``sitl.npz`` ``wall_s``: no recording needed) or from the recording.
"""

from __future__ import annotations

import math

import numpy as np

from core import metrics
from core.recording import PATHS

_PAIR_TOL_S = 1e-6


def truth_figures(t_s, x_m, y_m, xd_m, yd_m, steady_after_s: float) -> dict | None:
    """Eq (53) MIAC of the true position errors and their steady-state maximum (NaN with no
    sample after ``steady_after_s``); None with fewer than two samples."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 2 or not t[-1] > t[0]:
        return None
    x_e = np.asarray(x_m, dtype=float) - np.asarray(xd_m, dtype=float)
    y_e = np.asarray(y_m, dtype=float) - np.asarray(yd_m, dtype=float)
    steady = (metrics.steady_max_error(t, x_e, y_e, steady_after_s) if np.any(t >= steady_after_s) else math.nan)
    return {"miac_x_m": metrics.miac(t, x_e), "miac_y_m": metrics.miac(t, y_e), "steady_max_error_m": steady,
            "samples": int(t.size)}


def pair_times(t_a, t_b, tol_s: float = _PAIR_TOL_S) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(ia, ib)`` of the samples of ``t_a`` and ``t_b`` (ascending) at the same time."""
    a, b = np.asarray(t_a, dtype=float), np.asarray(t_b, dtype=float)
    if not a.size or not b.size:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    j = np.clip(np.searchsorted(b, a), 1, b.size - 1) if b.size > 1 else np.zeros(a.size, dtype=int)
    if b.size > 1:
        j = np.where(np.abs(b[j - 1] - a) <= np.abs(b[j] - a), j - 1, j)
    ok = np.abs(b[j] - a) <= tol_s
    return np.flatnonzero(ok), j[ok]


def from_logs(autopilot_npz, sitl_npz, t_start_s: float, steady_after_s: float) -> dict | None:
    """Lockstep: the autopilot's per-step reference (``autopilot.npz``) against the SITL's
    state at the same simulated time (``sitl.npz``); times from ``t_start_s`` as the
    autopilot's own figures."""
    ap, sitl = np.load(autopilot_npz), np.load(sitl_npz)
    return from_arrays([str(c) for c in ap["columns"]], ap["data"], sitl["t_s"], sitl["state"], t_start_s,
                       steady_after_s)


def from_arrays(columns, data, sitl_t_s, sitl_state, t_start_s: float, steady_after_s: float) -> dict | None:
    """:func:`from_logs` on the logs' arrays (an in-process run has them in memory)."""
    cols = list(columns)
    t_ap = data[:, cols.index("t_s")]
    ia, ib = pair_times(t_ap, sitl_t_s)
    return truth_figures(t_ap[ia] - t_start_s, sitl_state[ib, 0], sitl_state[ib, 1], data[ia, cols.index("xd_m")],
                         data[ia, cols.index("yd_m")], steady_after_s)


def on_wall_time(t_s, wall_s, xd_m, yd_m, true_wall_s, x_m, y_m, steady_after_s: float,
                 t_origin_s: float = 0.0) -> dict | None:
    """Real time: each autopilot step (its time ``t_s`` and wall instant ``wall_s``, its reference
    ``xd_m, yd_m``) against the truth interpolated at that wall instant; only the steps inside
    the truth's span count."""
    t, wall = np.asarray(t_s, dtype=float), np.asarray(wall_s, dtype=float)
    tw, tx, ty = (np.asarray(a, dtype=float) for a in (true_wall_s, x_m, y_m))
    if not tw.size:
        return None
    sel = (wall >= tw[0]) & (wall <= tw[-1])
    x = np.interp(wall[sel], tw, tx)
    y = np.interp(wall[sel], tw, ty)
    return truth_figures(t[sel] - t_origin_s, x, y, np.asarray(xd_m, dtype=float)[sel],
                         np.asarray(yd_m, dtype=float)[sel], steady_after_s)


def from_wall_logs(autopilot_npz, sitl_npz, t_start_s: float, steady_after_s: float) -> dict | None:
    """Real time without a recording: the autopilot's ``reference_wall`` rows (t_s, monotonic
    wall s, xd_m, yd_m) against the SITL's state at the monotonic instant it was sent
    (``sitl.npz`` ``wall_s``; one machine, one monotonic clock); None when either is missing."""
    ap, sitl = np.load(autopilot_npz), np.load(sitl_npz)
    if "reference_wall" not in ap.files or "wall_s" not in sitl.files:
        return None
    ref, wall, state = ap["reference_wall"], sitl["wall_s"], sitl["state"]
    ok = np.isfinite(wall)
    return on_wall_time(ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3], wall[ok], state[ok, 0], state[ok, 1],
                        steady_after_s, t_start_s)


def from_recording(rec, steady_after_s: float, t_origin_s: float = 0.0) -> dict | None:
    """The same from a run's recording: the autopilot's ``/position/reference/*`` and the
    SITL's ``/position/true/*``; None when the recording holds no truth."""
    need = (PATHS.reference_x, PATHS.reference_y, PATHS.true_x, PATHS.true_y)
    if any(p not in rec.series or not len(rec.series[p]) for p in need):
        return None
    rx, ry, tx, ty = (rec.series[p] for p in need)
    if len(rx) != len(ry) or len(tx) != len(ty):
        return None
    if rec.meta.get("autopilot", {}).get("mode") == "realtime":
        if rx.wall is None or tx.wall is None:
            return None
        return on_wall_time(rx.t, rx.wall, rx.values, ry.values, tx.wall, tx.values, ty.values, steady_after_s,
                            t_origin_s)
    ia, ib = pair_times(rx.t, tx.t)
    return truth_figures(rx.t[ia] - t_origin_s, tx.values[ib], ty.values[ib], rx.values[ia], ry.values[ia],
                         steady_after_s)


def weathervane_rad(vessel, environment, t_s: float = 0.0) -> float:
    """The weathervane direction of the simulated environment at ``t_s`` (reporting only):
    the heading at which a boat at rest meets no sway force (the current's drag on the hull
    and the wind's force both along the bow) and is pushed astern, so that thrust along the
    bow alone holds it. Found on a 0.5 deg grid of headings, then by bisection on the sway
    force; the environment's stochastic states are read, not advanced."""
    from sitl.dynamics import Hull

    hull = Hull(vessel, environment)

    def forces(psi: float) -> tuple[float, float]:
        c, s, uc, vc, a_u, du, rhs_v, a_r, dr = hull.loads(t_s, [0.0, 0.0, psi, 0.0, 0.0, 0.0])
        return a_u + du, rhs_v

    grid = np.radians(np.arange(-180.0, 180.0, 0.5))
    fv = np.array([forces(p)[1] for p in grid])
    best, best_fu = None, 0.0
    for i in range(len(grid)):
        j = (i + 1) % len(grid)
        if fv[i] == 0.0 or fv[i] * fv[j] < 0.0:
            lo, hi = grid[i], grid[i] + math.radians(0.5)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if forces(mid)[1] * fv[i] > 0.0 else (lo, mid)
            psi = 0.5 * (lo + hi)
            f_u = forces(psi)[0]
            if f_u < best_fu:            # pushed astern the most: the bow into the resultant
                best, best_fu = psi, f_u
    if best is None:
        raise ValueError("no heading without sway force in this environment (calm water?)")
    return float(math.atan2(math.sin(best), math.cos(best)))
