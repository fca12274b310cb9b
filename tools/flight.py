"""How a run was flown (issue 18 item 2), for reporting: ``summary.json`` ``flight``, the
sweeps' rows, ``usv review``.

Over the steady window (``t >= steady_after_s``):

- ``max_abs_r_radps``: the largest yaw rate (the SITL's truth through the processes, the
  plant's state in process);
- ``yaw_rate_demand_p99_radps``: the 99th percentile of the yaw-rate demand, the steady yaw
  rate the *commanded* yaw moment would hold on the vessel's yaw damping (linear,
  quadratic and eq (51)'s terms of its file: ``yaw_rate_demand``), whatever the law;
- ``yaw_at_limit_fraction``: the fraction of steps with the realised yaw moment at 99 % of
  what the thrusters can make on that side (the box of eq (2) and the allocator's range);
- ``reversals_per_s``: thrust reversals of the busiest thruster per second (a reversal: a
  sign change between nonzero commands, ``core.metrics.thrust_reversals``);

and over the whole run ``energy_Wh`` (drawn from the cells: the battery model of
``sitl/battery.py``) and ``energy_Wh_per_km`` (per km over ground; None below 10 m).
A run is ``admissible`` when ``max_abs_r_radps < r_max`` (the vessel file's
``[limits] r_max_radps``: its steady turn at full differential thrust), the yaw moment is at
its limit under 10 % of the window and the reversals are under 1 per s.
Nothing here is seen by the autopilot.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from core import metrics

KEYS = ("max_abs_r_radps", "yaw_rate_demand_p99_radps", "yaw_at_limit_fraction", "reversals_per_s",
        "energy_Wh", "energy_Wh_per_km", "admissible")
#: admissibility: yaw moment at its limit under this fraction of the window, reversals under this rate
YAW_LIMIT_FRACTION_MAX = 0.10
REVERSALS_PER_S_MAX = 1.0
#: the yaw moment counts as at its limit from this fraction of the realisable moment on
AT_LIMIT = 0.99


def yaw_resistance_Nm(vessel, r):
    """The moment that holds the hull at yaw rate ``r`` in calm water [N m]: linear,
    quadratic and eq (51) yaw damping of the vessel file (array-valued)."""
    r = np.asarray(r, dtype=float)
    q, k = vessel.quadratic[2], vessel.cubic[2]
    return (vessel.d33 * r + vessel.d33_quad * np.abs(r) * r + q * vessel.d33 * r * r
            + k * vessel.d33 * r * r * r)


def yaw_rate_demand(vessel, tau_Nm):
    """The steady yaw rate of the yaw moment(s) ``tau_Nm`` on ``yaw_resistance_Nm`` (bisection)."""
    tau = np.asarray(tau_Nm, dtype=float)
    lo, hi = np.full(tau.shape, -1.0), np.full(tau.shape, 1.0)
    for _ in range(60):                    # bracket: the resistance grows at least linearly
        grow = (yaw_resistance_Nm(vessel, hi) < tau) | (yaw_resistance_Nm(vessel, lo) > tau)
        if not grow.any():
            break
        lo, hi = np.where(grow, 2.0 * lo, lo), np.where(grow, 2.0 * hi, hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        below = yaw_resistance_Nm(vessel, mid) < tau
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def yaw_limits_Nm(vessel) -> tuple[float, float]:
    """``(to port < 0, to starboard > 0)``: the realisable yaw moment, box and thrusters."""
    lo, hi = vessel.tau_r_Nm
    if len(vessel.thrusters) >= 2:
        from autopilot.allocation import TwinThrusterAllocator

        a_lo, a_hi = TwinThrusterAllocator(vessel.thrusters).yaw_range_Nm()
        lo, hi = max(lo, a_lo), min(hi, a_hi)
    return lo, hi


def steady_turn_radps(vessel, t_s: float = 120.0, dt_s: float = 0.02) -> float:
    """The vessel's steady turn at full differential thrust, measured open loop in process:
    from rest, the thrusters at the largest yaw moment they realise (with no surge force
    asked), ``t_s`` of calm water, the final yaw rate; the smaller of the two directions
    [rad/s]. What ``[limits] r_max_radps`` of a vessel file states (``usv trials`` measures
    the same on a boat)."""
    from sitl.dynamics import Hull

    rates = []
    for tau_r in yaw_limits_Nm(vessel):
        tau_u, tau_r_real = 0.0, tau_r
        if len(vessel.thrusters) >= 2:
            from autopilot.allocation import TwinThrusterAllocator
            from core.thrusters import generalised_forces

            specs = vessel.thrusters
            res = TwinThrusterAllocator(specs).allocate(0.0, tau_r)
            tau_u, tau_r_real = generalised_forces([s.steady_thrust_from_raw(c) for s, c in zip(specs, res.raw)],
                                                   specs)
        hull, x = Hull(vessel), [0.0] * 6
        for k in range(int(round(t_s / dt_s))):
            x = hull.step(k * dt_s, x, tau_u, tau_r_real, dt_s)
        rates.append(abs(x[5]))
    return min(rates)


def figures(t_s, r_radps, tau_cr_Nm, tau_r_Nm, commands, vessel, steady_after_s: float,
            energy_Wh: float | None = None, distance_m: float | None = None) -> dict:
    """The ``KEYS`` of one run (module doc) from its per-step arrays; ``commands`` the
    thruster commands ``(N, n)`` at the same steps."""
    t = np.asarray(t_s, dtype=float)
    sel = t >= steady_after_s
    if not np.any(sel):
        sel = np.ones(t.shape, dtype=bool)
    r = np.asarray(r_radps, dtype=float)[sel]
    lo, hi = yaw_limits_Nm(vessel)
    tr = np.asarray(tau_r_Nm, dtype=float)[sel]
    at_limit = (tr >= AT_LIMIT * hi) | (tr <= AT_LIMIT * lo)
    demand = np.abs(yaw_rate_demand(vessel, np.asarray(tau_cr_Nm, dtype=float)[sel]))
    cmd = np.asarray(commands, dtype=float).reshape(len(t), -1)[sel]
    ts = t[sel]
    span = float(ts[-1] - ts[0]) if ts.size > 1 else 0.0
    busiest = max((metrics.thrust_reversals(ts, cmd[:, [i]])[0] for i in range(cmd.shape[1])), default=0)
    out = {
        "max_abs_r_radps": float(np.max(np.abs(r))) if r.size else math.nan,
        "yaw_rate_demand_p99_radps": float(np.percentile(demand, 99.0)) if demand.size else math.nan,
        "yaw_at_limit_fraction": float(np.mean(at_limit)) if at_limit.size else 0.0,
        "reversals_per_s": busiest / span if span > 0 else 0.0,
        "energy_Wh": energy_Wh,
        "energy_Wh_per_km": (energy_Wh / (distance_m / 1000.0)
                             if energy_Wh is not None and distance_m is not None and distance_m >= 10.0 else None),
        "r_max_radps": vessel.r_max_radps if math.isfinite(vessel.r_max_radps) else None,
    }
    out["admissible"] = admissible(out)
    return out


def admissible(f: dict) -> bool:
    """The issue's admissibility of a run's ``figures``."""
    r_max = f.get("r_max_radps")
    return bool(f["max_abs_r_radps"] < (r_max if r_max is not None else math.inf)
                and f["yaw_at_limit_fraction"] < YAW_LIMIT_FRACTION_MAX
                and f["reversals_per_s"] < REVERSALS_PER_S_MAX)


def distance_m(x_m, y_m) -> float:
    """The track's length over ground [m]."""
    return float(np.sum(np.hypot(np.diff(np.asarray(x_m, float)), np.diff(np.asarray(y_m, float)))))


def battery_energy_Wh(t_s, thrusts_N, vessel) -> float | None:
    """The energy the battery model draws from the cells for these thrusts (and the hotel
    load) over the run [Wh]; None without a ``[battery]``."""
    if vessel.battery is None or not vessel.thrusters:
        return None
    from sitl.battery import Battery, propulsion_power_W

    bat = Battery(vessel.battery)
    t = np.asarray(t_s, dtype=float)
    th = np.asarray(thrusts_N, dtype=float).reshape(len(t), -1)
    for k in range(len(t) - 1):
        bat.step(propulsion_power_W(th[k], vessel.thrusters) + vessel.battery.hotel_power_W, t[k + 1] - t[k])
    return float(bat.stats["drawn_Wh"])


def from_logs(out: Path, vessel) -> dict | None:
    """The figures of a run in ``out`` (``autopilot.npz``, ``autopilot.json``, ``sitl.npz``,
    ``sitl.json``); None when a log is missing."""
    try:
        ap = np.load(out / "autopilot.npz")
        sitl = np.load(out / "sitl.npz")
        ap_doc = json.loads((out / "autopilot.json").read_text())
    except (OSError, ValueError):
        return None
    energy = None
    try:
        energy = json.loads((out / "sitl.json").read_text()).get("battery", {}).get("drawn_Wh")
    except (OSError, ValueError):
        pass
    return from_arrays(list(ap["columns"]), ap["data"], ap_doc.get("t_start_s"), ap_doc.get("steady_after_s", 0.0),
                       sitl["t_s"], sitl["state"], energy, vessel)


def from_arrays(columns, data, t_start_s: float | None, steady_after_s: float, sitl_t_s, sitl_state,
                energy_Wh: float | None, vessel) -> dict | None:
    """:func:`from_logs` on the logs' arrays (an in-process run has them in memory): the
    autopilot's per-step log, the SITL's truth and the energy its battery drew."""
    cols = list(columns)
    if data.shape[0] < 2:
        return None
    steady = (t_start_s or 0.0) + steady_after_s
    raw = data[:, [i for i, c in enumerate(cols) if c.startswith("raw_")]]
    t_ap = data[:, 0]
    # the yaw rate from the truth, on the autopilot's steps (lockstep: the same instants)
    r = np.interp(t_ap, sitl_t_s, sitl_state[:, 5])
    return figures(t_ap, r, data[:, cols.index("sig_tau_cr_Nm")], data[:, cols.index("sig_tau_r_Nm")], raw,
                   vessel, steady, energy_Wh, distance_m(sitl_state[:, 0], sitl_state[:, 1]))
