"""The in-process run: a scenario's SITL step and autopilot step in one process, joined by
the in-memory link (``tools/loopback.py``) in the lockstep order of ``usv run``: the same
stages (navigation source, navigation intake, failsafes, modes, controller, allocation,
actuator, battery, hull), the same messages, the same numbers.

For campaigns (``usv sweep``), ``usv reproduce``, tests and benchmarks. ``run_inprocess``
returns the run's ``RunLog``: per autopilot step that tracked (its time, the state the SITL
had then, the reference, the true disturbance, the controller's signals) and ``figures``,
the ``summary.json`` figures of the same scenario's ``usv run --lockstep`` (the autopilot's
tracking figures, the truth's and how it was flown, ``flight``, computed by the same code:
docs/campaigns.md).
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from autopilot.recorder import REF_COLUMNS, columns
from autopilot.step import AutopilotStep
from core import metrics
from core.interface import SIGNALS, Controller, Reference
from core.native import python_class
from core.scenario import Scenario
from sitl.step import SitlStep
from tools import flight, truth
from tools.compose import Composed, compose
from tools.loopback import Loopback

REF_FIELDS = ("x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2")
assert Reference._fields[:6] == REF_FIELDS  # the runner logs whole references and keeps these columns

#: the figures of ``summary.json`` a run gives (``figures``): the autopilot's, then the truth's
FIGURES = ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction")
TRUTH_FIGURES = ("miac_x_m", "miac_y_m", "steady_max_error_m")


@python_class
@dataclass
class RunLog:
    """Every tracking step of one run, as arrays (one row per control step that tracked)."""

    scenario: str
    controller: str
    dt_s: float
    t_s: np.ndarray
    state: np.ndarray          # (N, 6) sitl.config.STATE_FIELDS
    ref: np.ndarray            # (N, 6) REF_FIELDS
    disturbance: np.ndarray    # (N, 3) true body-frame d_u [N], d_v [N], d_r [N m]
    signals: dict[str, np.ndarray] = field(default_factory=dict)  # ControlOutput fields
    diverged_at_s: float | None = None
    #: the ``summary.json`` figures of this run (``FIGURES`` and ``truth``: ``TRUTH_FIGURES``, samples)
    figures: dict[str, Any] = field(default_factory=dict)

    def summary(self, steady_after_s: float) -> dict[str, float]:
        """The four figures from the logged arrays (``core.metrics.summary``: ``usv reproduce``'s
        Table 3); ``figures`` are ``usv run``'s (the autopilot's running metrics)."""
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


def _quiet(line: str) -> None:
    pass


def run_inprocess(scenario: Scenario | Composed, controller: str | Controller | None = None,
                  t_final_s: float | None = None,
                  progress: Callable[[float], None] | None = None) -> RunLog:
    """Run ``scenario`` (optionally another controller or length) in process (module doc)
    and return its log."""
    both = scenario if isinstance(scenario, Composed) else compose(scenario)
    ap_setup, sim_setup = both.autopilot, both.sitl
    tf = t_final_s if t_final_s is not None else sim_setup.view.t_final_s
    autopilot = AutopilotStep(ap_setup, controller, keep_rows=True, t_final_s=tf, log=_quiet)
    sitl = SitlStep(sim_setup)
    dt = sim_setup.view.dt_s
    n = int(round(tf / dt))
    link = Loopback(sitl, autopilot, n)
    with _gc_paused():  # the loop makes no reference cycles; the collector would rescan the growing logs
        link.run(progress, max(1, (n + 1) // 100))
    rec = autopilot.recorder
    cols = columns(rec.n_esc)
    data = rec.data()
    plant = sitl.log.arrays()
    figures: dict[str, Any] = {"t_start_s": autopilot.t_start, **autopilot.recorder.tracking.summary()}
    figures["truth"] = (truth.from_arrays(cols, data, plant["t_s"], plant["state"], autopilot.t_start,
                                          autopilot.steady_after_s) if autopilot.t_start is not None else None)
    battery = sitl.summary().get("battery") or {}
    figures["flight"] = flight.from_arrays(cols, data, autopilot.t_start, autopilot.steady_after_s, plant["t_s"],
                                           plant["state"], battery.get("drawn_Wh"), sim_setup.view.vessel)
    figures["failsafes"] = autopilot.failsafe_counts()
    figures["failsafe_steps"] = autopilot.counters["failsafe_steps"]
    ia, ib = truth.pair_times(data[:, 0], plant["t_s"])
    idx = {c: i for i, c in enumerate(cols)}
    t_arr = data[ia, 0]
    sig = {name: data[ia, idx[f"sig_{name}"]].copy() for name in SIGNALS}
    if progress is not None and len(plant["t_s"]):
        progress(float(plant["t_s"][-1]))
    return RunLog(sim_setup.view.name, autopilot.control.name, dt, t_arr.copy(), plant["state"][ib].copy(),
                  data[ia][:, [idx[c] for c in REF_COLUMNS]].copy(), plant["disturbance"][ib].copy(), sig,
                  link.diverged_at_s, figures)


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


