"""The in-process closed loop: controller and plant cores in one process, no sockets.

For tests, batch studies and ``usv reproduce``. Each control period: sample the
reference, form the measurement (the state plus the sway acceleration an ideal IMU
would report under the input currently held), step the controller, then advance the plant
over the period with the saturated input held (RK4, ``substeps``).
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path
from typing import Any, Callable, cast

import numpy as np

from core.interface import SIGNALS, Controller, Measurement, Reference
from sitl.dynamics import Hull
from core import metrics
from core.native import python_class
from core.scenario import Scenario
from core.vessel import VesselModel
from tools.compose import Composed, compose

REF_FIELDS = ("x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2")
assert Reference._fields[:6] == REF_FIELDS  # the runner logs whole references and keeps these columns


@python_class
@dataclass
class RunLog:
    """Every sample of one run, as arrays (one row per control step)."""

    scenario: str
    controller: str
    dt_s: float
    t_s: np.ndarray
    state: np.ndarray          # (N, 6) sitl.config.STATE_FIELDS
    ref: np.ndarray            # (N, 6) REF_FIELDS
    disturbance: np.ndarray    # (N, 3) true body-frame d_u [N], d_v [N], d_r [N m]
    signals: dict[str, np.ndarray] = field(default_factory=dict)  # ControlOutput fields
    diverged_at_s: float | None = None

    def summary(self, steady_after_s: float) -> dict[str, float]:
        s = self.signals
        return metrics.summary(self.t_s, s["x_e_m"], s["y_e_m"], s["tau_cu_N"], s["tau_u_N"],
                               s["tau_cr_Nm"], s["tau_r_Nm"], steady_after_s)

    def save(self, path: str | Path) -> None:
        arrays: dict[str, Any] = {"scenario": self.scenario, "controller": self.controller, "dt_s": self.dt_s,
                                  "t_s": self.t_s, "state": self.state, "ref": self.ref,
                                  "disturbance": self.disturbance}
        arrays.update({f"sig_{k}": v for k, v in self.signals.items()})
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "RunLog":
        with np.load(path) as z:
            sig = {k[4:]: z[k] for k in z.files if k.startswith("sig_")}
            return cls(str(z["scenario"]), str(z["controller"]), float(z["dt_s"]), z["t_s"], z["state"],
                       z["ref"], z["disturbance"], sig)


def run_inprocess(scenario: Scenario | Composed, controller: str | Controller | None = None,
                  t_final_s: float | None = None,
                  progress: Callable[[float], None] | None = None) -> RunLog:
    """Run ``scenario`` (optionally another controller or length) and return its log: the
    autopilot's controller and trajectory on the SITL's hull and environment."""
    both = scenario if isinstance(scenario, Composed) else compose(scenario)
    ap, sim = both.autopilot, both.sitl
    ctrl = controller if (controller is not None and not isinstance(controller, str)) else ap.make_controller(controller)
    env = sim.make_environment()
    hull = Hull(cast(VesselModel, sim.view.vessel), env)
    traj = ap.make_trajectory()
    dt = sim.view.dt_s
    n = int(round((t_final_s if t_final_s is not None else sim.view.t_final_s) / dt)) + 1
    x = list(sim.initial_state)
    tau_u = tau_r = 0.0
    # rows are kept as tuples and made arrays once at the end (cheaper than per-sample writes)
    states, refs, dists, outs = [], [], [], []
    forces_body, loads_at, rates, sample, step = env.forces_body, hull.loads, hull.rates, traj.sample, ctrl.step
    # a controller that knows the vessel's thrusters (asmc_extended) has its command allocated
    # as the two processes do; the others' forces are applied as commanded
    realise = getattr(ctrl, "realised_forces", None)
    diverged = None
    every = max(1, n // 100)
    substeps = sim.view.substeps
    with _gc_paused():  # the loop makes no reference cycles; the collector would rescan the growing log
        for k in range(n):
            t = k * dt
            ref = sample(t)
            forces = forces_body(t, x)
            loads = loads_at(t, x, forces)  # shared by the IMU's v_dot (input held) and the step's first stage
            out = step(Measurement(x[0], x[1], x[2], x[3], x[4], x[5], rates(x, loads, tau_u, tau_r)[4]), ref)
            states.append(x)
            refs.append(ref)      # a Reference: REF_FIELDS first (the columns kept at the end)
            dists.append(forces)
            outs.append(out)      # a ControlOutput: SIGNALS, in order
            tau_u, tau_r = out.tau_u_N, out.tau_r_Nm
            if realise is not None:
                tau_u, tau_r = realise(tau_u, tau_r)
            x = hull.step(t, x, tau_u, tau_r, dt, substeps, loads)
            x0, x1, x2, x3, x4, x5 = x
            if not (-1e9 < x0 < 1e9 and -1e9 < x1 < 1e9 and -1e9 < x2 < 1e9 and -1e9 < x3 < 1e9
                    and -1e9 < x4 < 1e9 and -1e9 < x5 < 1e9):  # also false for NaN
                diverged = t + dt
                break
            if progress is not None and k % every == 0:
                progress(t)
    m = len(states)
    t_arr = np.arange(n)[:m] * dt
    sig = dict(zip(SIGNALS, _table(outs, len(SIGNALS)).T.copy()))
    if progress is not None:
        progress(t_arr[-1])
    return RunLog(sim.view.name, ctrl.name, dt, t_arr, _table(states, 6), _table(refs, len(Reference._fields))[:, :6].copy(),
                  _table(dists, 3), sig, diverged)


@contextmanager
def _gc_paused():
    """The cyclic garbage collector paused (and restored as it was): a few % of a run."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _table(rows: list, width: int) -> np.ndarray:
    """Rows of ``width`` floats as an ``(len(rows), width)`` array (a flat read: faster than
    ``np.array`` on a list of named tuples)."""
    return np.fromiter(chain.from_iterable(rows), float, len(rows) * width).reshape(len(rows), width)
