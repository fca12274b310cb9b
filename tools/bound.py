"""The smallest steady tracking error any admissible control can reach (issue 18 item 2).

An independent bound for a scenario's cell, not a controller: a trajectory optimisation
with perfect knowledge of the plant (the vessel file's full model: inertia with ``m23``,
linear, quadratic and eq (51) damping, Coriolis), of the disturbance (eq (52), a function
of time; a constant current) and of the reference, by direct multiple shooting (CasADi,
IPOPT): over a window of ``window_s`` (200 s) from ``t0_s`` (the scenario's steady start),
``N`` intervals with the thrust of each thruster held, RK4 inside each interval,

    minimise    E
    subject to  |p(t) - p_d(t)|^2 <= E^2           at every node and RK4 stage (the largest error)
                x_{k+1} = RK4(x_k, T_k)               (continuity)
                T_min,i <= T_i <= T_max,i,  tau in the box of eq (2)
                u(t) >= 0                             (forward speed only)
                |r(t)| <= r_max                       (the vessel's admissible yaw rate)

with the initial state free: every trajectory a controller flies in its steady state is
feasible over any window, so no controller's steady maximum error over that window can be
below the optimum ``E*``: a lower bound. The admissibility conditions on the yaw moment at
its limit (under 10 % of the window) and on reversals (under 1 per s) are relaxed (left
out), which only lowers the bound. The optimal thrusts are then replayed through the
project's own plant (``sitl.dynamics.Hull``, RK4 at the control period, the scenario's
environment) from the optimal initial state: ``replay_max_error_m`` checks the model.

    python -m tools.bound paper_envelope --set trajectory.radius_m=300 --set trajectory.speed_mps=1

needs ``pip install 'usv-asmc[bound]'`` (casadi). Reference and figures: docs/bound.md.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from drivers import json_files


@dataclass(frozen=True)
class BoundResult:
    error_m: float               # E*: the smallest largest error over the window
    replay_max_error_m: float    # the optimal thrusts through sitl.dynamics.Hull
    window_s: float
    t0_s: float
    intervals: int
    max_abs_r_radps: float
    r_max_radps: float
    yaw_at_limit_fraction: float
    max_sideslip_deg: float
    min_u_mps: float
    status: str
    wall_s: float
    model_defect_m: float = math.nan   # largest one-interval position gap, optimiser vs Hull
    states: np.ndarray | None = None   # (6, N + 1) optimal states at the nodes
    thrusts_N: np.ndarray | None = None  # (n, N) optimal thrusts
    t_s: np.ndarray | None = None

    def as_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if not isinstance(v, np.ndarray) and v is not None}


def _casadi():
    try:
        import casadi
    except ImportError:
        raise SystemExit("tools.bound needs casadi: pip install 'usv-asmc[bound]'") from None
    return casadi


def plant_rhs(ca, vessel, disturbance):
    """The plant of ``sitl.dynamics.Hull`` as a CasADi function ``f(x, tau, t)`` (current:
    ``disturbance`` provides ``current_ned`` constant or not at all)."""
    x = ca.SX.sym("x", 6)
    tau = ca.SX.sym("tau", 2)
    t = ca.SX.sym("t")
    psi, u, v, r = x[2], x[3], x[4], x[5]
    c, s = ca.cos(psi), ca.sin(psi)
    vc_n, vc_e = disturbance.current
    uc = vc_n * c + vc_e * s
    vc = -vc_n * s + vc_e * c
    ur, vr = u - uc, v - vc
    vs = vessel
    q, k = vs.quadratic, vs.cubic
    du, dv, dr = disturbance.forces(ca, t)
    yaw_c = ur * r if vs.yaw_coupling == "ur" else (ur * vr if vs.yaw_coupling == "uv" else 0.0)
    a_u = ((vs.m22 * vr + vs.m23 * r) * r - vs.d11 * ur - vs.d11_quad * ca.fabs(ur) * ur
           - q[0] * vs.d11 * ur * ur - k[0] * vs.d11 * ur ** 3)
    rhs_v = (-vs.m11 * ur * r - vs.d22 * vr - vs.d23 * r - vs.d22_quad * ca.fabs(vr) * vr
             - q[1] * vs.d22 * vr * vr - k[1] * vs.d22 * vr ** 3 + dv)
    a_r = ((vs.m11 - vs.m22) * yaw_c - vs.m23 * ur * r - vs.d33 * r - vs.d32 * vr - vs.d33_quad * ca.fabs(r) * r
           - q[2] * vs.d33 * r * r - k[2] * vs.d33 * r ** 3)
    det = vs.m22 * vs.m33 - vs.m23 * vs.m32
    rhs_u = a_u + tau[0] + du
    rhs_r = a_r + tau[1] + dr
    xdot = ca.vertcat(u * c - v * s, u * s + v * c, r, rhs_u / vs.m11 + r * vc,
                      (vs.m33 * rhs_v - vs.m23 * rhs_r) / det - r * uc, (vs.m22 * rhs_r - vs.m32 * rhs_v) / det)
    return ca.Function("f", [x, tau, t], [xdot])


class _Environment:
    """What the optimisation knows of the scenario's environment: eq (52) as a function of
    time (``[environment] disturbance = "paper"``) and a constant current (its mean)."""

    def __init__(self, sim) -> None:
        env = sim.view.environment_table if hasattr(sim.view, "environment_table") else {}
        self.paper_gain = None
        kind = env.get("disturbance", "none")
        if kind == "paper":
            self.paper_gain = float(env.get("disturbance_gain", 1.0))
        elif kind != "none":
            raise SystemExit(f"tools.bound: disturbance {kind!r} is not modelled (paper or none)")
        cur = env.get("current")
        self.current = (0.0, 0.0)
        if cur:
            vm, d = float(cur.get("mean_speed_mps", 0.0)), float(cur.get("mean_direction_rad", 0.0))
            self.current = (vm * math.cos(d), vm * math.sin(d))
        if env.get("wind") or env.get("waves"):
            raise SystemExit("tools.bound: wind and waves are not modelled")

    def forces(self, ca, t):
        if self.paper_gain is None:
            return 0.0, 0.0, 0.0
        g = self.paper_gain
        return (g * (1 + 1.5 * ca.sin(0.2 * t) + 0.5 * ca.cos(0.5 * t)),
                g * (1 + 1.2 * ca.sin(0.1 * t) + 0.1 * ca.cos(0.4 * t)),
                g * (1 + 1.3 * ca.sin(0.5 * t) + 0.2 * ca.cos(0.3 * t)))


def solve(both, window_s: float = 200.0, t0_s: float | None = None, intervals: int = 400, substeps: int = 5,
          r_max_radps: float | None = None, reverse: bool = False, verbose: bool = False) -> BoundResult:
    """The bound of the composed scenario ``both`` (module doc); ``reverse`` lifts ``u >= 0``."""
    ca = _casadi()
    wall0 = time.perf_counter()
    ap, sim = both.autopilot, both.sitl
    vessel = sim.view.vessel
    env = _Environment(sim)
    traj = ap.make_trajectory()
    t0 = float(both.scenario.steady_after_s if t0_s is None else t0_s)
    r_max = float(vessel.r_max_radps if r_max_radps is None else r_max_radps)
    specs = vessel.thrusters
    n_th = len(specs)
    if n_th < 2:
        raise SystemExit(f"tools.bound: vessel {vessel.name} has no twin thrusters")
    f = plant_rhs(ca, vessel, env)
    N, h = intervals, window_s / intervals
    ts = t0 + h * np.arange(N + 1)
    refs = [traj.sample(float(t)) for t in ts]
    X = ca.MX.sym("X", 6, N + 1)
    T = ca.MX.sym("T", n_th, N)
    E = ca.MX.sym("E")
    ys = np.array([-sp.y_m for sp in specs])
    g, lbg, ubg = [], [], []
    # one interval: RK4 with the thrusts held
    xk, tk, Tk = ca.MX.sym("xk", 6), ca.MX.sym("tk"), ca.MX.sym("Tk", n_th)
    tau = ca.vertcat(ca.sum1(Tk), ca.dot(ca.DM(ys), Tk))
    hs = h / substeps
    y = xk
    inner = []          # (u, r) inside the interval: the bounds hold there too
    for j in range(substeps):
        tj = tk + j * hs
        k1 = f(y, tau, tj)
        k2 = f(y + 0.5 * hs * k1, tau, tj + 0.5 * hs)
        k3 = f(y + 0.5 * hs * k2, tau, tj + 0.5 * hs)
        k4 = f(y + hs * k3, tau, tj + hs)
        y = y + hs / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if j < substeps - 1:
            inner += [y[0], y[1], y[3], y[5]]
    step = ca.Function("step", [xk, tk, Tk], [y, tau, ca.vertcat(*inner) if inner else ca.DM.zeros(0)])
    box = vessel.force_box()
    n_in = substeps - 1
    r_hi = r_max if math.isfinite(r_max) else ca.inf
    for k in range(N):
        nxt, tau_k, mid = step(X[:, k], ts[k], T[:, k])
        g += [X[:, k + 1] - nxt, tau_k]
        lbg += [0.0] * 6 + [box.tau_u_min_N, box.tau_r_min_Nm]
        ubg += [0.0] * 6 + [box.tau_u_max_N, box.tau_r_max_Nm]
        for j in range(n_in):          # inside the interval: the error, u >= 0 and |r| bounds too
            rf = traj.sample(float(ts[k] + (j + 1) * hs))
            ex, ey, uj, rj = mid[4 * j] - rf.x_m, mid[4 * j + 1] - rf.y_m, mid[4 * j + 2], mid[4 * j + 3]
            g += [ex * ex + ey * ey - E * E, uj, rj]
            lbg += [-ca.inf, -ca.inf if reverse else 0.0, -r_hi]
            ubg += [0.0, ca.inf, r_hi]
    for k in range(N + 1):
        ex, ey = X[0, k] - refs[k].x_m, X[1, k] - refs[k].y_m
        g += [ex * ex + ey * ey - E * E]
        lbg += [-ca.inf]
        ubg += [0.0]
    lbx_x = np.full((6, N + 1), -np.inf)
    ubx_x = np.full((6, N + 1), np.inf)
    if not reverse:
        lbx_x[3, :] = 0.0
    if math.isfinite(r_max):
        lbx_x[5, :], ubx_x[5, :] = -r_max, r_max
    t_lo = np.array([[sp.thrust_min_N] * N for sp in specs])
    t_hi = np.array([[sp.thrust_max_N] * N for sp in specs])
    # a little cost on thrust changes: among the optimal trajectories, a smooth one
    dT = T[:, 1:] - T[:, :-1]
    scale = max(sp.thrust_max_N for sp in specs)
    obj = E + 1e-6 * ca.sumsqr(dT) / (scale * scale)
    w = ca.vertcat(ca.vec(X), ca.vec(T), E)
    lbx = np.concatenate([lbx_x.flatten(order="F"), t_lo.flatten(order="F"), [0.0]])
    ubx = np.concatenate([ubx_x.flatten(order="F"), t_hi.flatten(order="F"), [np.inf]])
    # initial guess: on the reference, bow along its velocity, the drag's thrust
    x0 = np.zeros((6, N + 1))
    for k, rf in enumerate(refs):
        spd = math.hypot(rf.vx_mps, rf.vy_mps)
        x0[:, k] = [rf.x_m, rf.y_m, math.atan2(rf.vy_mps, rf.vx_mps) if spd > 0 else 0.0, spd, 0.0, 0.0]
    x0[2, :] = np.unwrap(x0[2, :])
    guess_T = np.full((n_th, N), vessel.d11 * math.hypot(refs[0].vx_mps, refs[0].vy_mps) / n_th)
    w0 = np.concatenate([x0.flatten(order="F"), guess_T.flatten(order="F"), [1.0]])
    nlp = {"x": w, "f": obj, "g": ca.vertcat(*g)}
    opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": False, "ipopt.max_iter": 3000,
            "ipopt.tol": 1e-8}
    solver = ca.nlpsol("bound", "ipopt", nlp, opts)
    sol = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=np.array(lbg, dtype=float), ubg=np.array(ubg, dtype=float))
    status = solver.stats()["return_status"]
    wv = np.array(sol["x"]).flatten()
    Xs = wv[: 6 * (N + 1)].reshape((6, N + 1), order="F")
    Ts = wv[6 * (N + 1): 6 * (N + 1) + n_th * N].reshape((n_th, N), order="F")
    e_star = max(0.0, float(wv[-1]))     # IPOPT may end a hair below its bound 0
    tau_r = ys @ Ts
    lo, hi = box.tau_r_min_Nm, box.tau_r_max_Nm
    at_lim = float(np.mean((tau_r >= 0.99 * hi) | (tau_r <= 0.99 * lo)))
    slip = np.degrees(np.abs(np.arctan2(Xs[4], Xs[3])))
    replay = replay_max_error(both, Xs[:, 0], Ts, ts)
    defect = model_defect(both, Xs, Ts, ts)
    return BoundResult(e_star, replay, window_s, t0, N, float(np.max(np.abs(Xs[5]))), r_max, at_lim,
                       float(np.max(slip)), float(np.min(Xs[3])), status, time.perf_counter() - wall0,
                       defect, Xs, Ts, ts)


def replay_max_error(both, x0, thrusts, ts) -> float:
    """The thrusts ``(n, N)`` held over the intervals of ``ts`` through ``sitl.dynamics.Hull``
    (RK4 at the control period, the scenario's environment) from ``x0``: the largest error."""
    from core.thrusters import generalised_forces
    from sitl.dynamics import Hull

    ap, sim = both.autopilot, both.sitl
    vessel = sim.view.vessel
    hull = Hull(vessel, sim.make_environment())
    traj = ap.make_trajectory()
    dt = sim.view.dt_s
    x = [float(v) for v in x0]
    t, worst = float(ts[0]), 0.0
    for k in range(thrusts.shape[1]):
        tau_u, tau_r = generalised_forces(list(thrusts[:, k]), vessel.thrusters)
        n = int(round((ts[k + 1] - ts[k]) / dt))
        for _ in range(n):
            rf = traj.sample(t)
            worst = max(worst, math.hypot(x[0] - rf.x_m, x[1] - rf.y_m))
            x = hull.step(t, x, tau_u, tau_r, dt, sim.view.substeps)
            t += dt
    return worst


def model_defect(both, states, thrusts, ts) -> float:
    """The largest position gap after one interval between the optimiser's node and
    ``sitl.dynamics.Hull`` stepped from the previous node with that interval's thrusts [m]."""
    from core.thrusters import generalised_forces
    from sitl.dynamics import Hull

    sim = both.sitl
    vessel = sim.view.vessel
    dt = sim.view.dt_s
    worst = 0.0
    for k in range(thrusts.shape[1]):
        hull = Hull(vessel, sim.make_environment())
        tau_u, tau_r = generalised_forces(list(thrusts[:, k]), vessel.thrusters)
        x, t = [float(v) for v in states[:, k]], float(ts[k])
        for _ in range(int(round((ts[k + 1] - ts[k]) / dt))):
            x = hull.step(t, x, tau_u, tau_r, dt, sim.view.substeps)
            t += dt
        worst = max(worst, math.hypot(x[0] - states[0, k + 1], x[1] - states[1, k + 1]))
    return worst


def main(argv: list[str] | None = None) -> int:
    from tools.campaign.cases import read_scenario_data, scenario_from_data
    from tools.campaign.cases import set_key
    from tools.campaign.grid import SweepError, parse_value
    from tools.compose import compose

    p = argparse.ArgumentParser(prog="python -m tools.bound", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="scenario name or .toml path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--window", type=float, default=200.0, help="window [s] (200)")
    p.add_argument("--t0", type=float, default=None, help="window start [s] (the scenario's steady start)")
    p.add_argument("--intervals", type=int, default=400, help="shooting intervals (400)")
    p.add_argument("--substeps", type=int, default=5, help="RK4 steps per interval (5)")
    p.add_argument("--r-max", type=float, default=None, help="admissible yaw rate [rad/s] (the vessel file's)")
    p.add_argument("--reverse", action="store_true", help="allow u < 0 (reversing)")
    p.add_argument("--verbose", action="store_true")
    args = p.parse_args(argv)
    try:
        data, src, base = read_scenario_data(args.scenario)
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise SweepError(f"--set: expected KEY=VALUE, got {item!r}")
            set_key(data, key.strip(), parse_value(value, f"--set {key}"))
        both = compose(scenario_from_data(data, src, base))
    except (ValueError, OSError) as exc:
        print(f"python -m tools.bound: {exc}", file=sys.stderr)
        return 2
    res = solve(both, args.window, args.t0, args.intervals, args.substeps, r_max_radps=args.r_max, reverse=args.reverse,
                verbose=args.verbose)
    print(json_files.dumps(res.as_dict(), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
