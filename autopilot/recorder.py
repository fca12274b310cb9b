"""The record of the control steps: the running tracking figures, the per-step log and the
Rerun rows. A pure core (the sink is the recording's seam).

``Recorder.track(...)`` for each step that tracked a reference: the tracking metrics
(``core.metrics.TrackingMetrics``: MIAC, steady maximum error, saturated fraction; what
``summary.json`` reports) on the time since the first fix, then

* with ``keep_rows`` (runs with an end: lockstep) the full row of ``COLUMNS``
  (``autopilot.npz``); otherwise ``(t_s, wall_s, xd_m, yd_m)`` per step (32 bytes, 1.6 kB/s at
  50 Hz), so that a real-time run's truth can be paired on wall time without a recording;
* the signals, commands, rpm, navigation age and loop figures on the ``sim_time`` timeline
  when the sink records.
"""

from __future__ import annotations

from array import array

import numpy as np

from core.interface import SIGNALS, ControlOutput, Measurement, Reference
from core.metrics import TrackingMetrics
from core.recording import PATHS, SIGNAL_PATHS
from core.recording_sink import RecordingSink

#: a row's measurement (``Measurement``, in its order) and reference (``Reference``'s first six)
MEAS_COLUMNS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps", "v_dot_mps2")
REF_COLUMNS = ("xd_m", "yd_m", "vxd_mps", "vyd_mps", "axd_mps2", "ayd_mps2")
assert tuple(f for f in Measurement._fields) == MEAS_COLUMNS
assert tuple(Reference._fields[:6]) == ("x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2")
assert ControlOutput._fields == SIGNALS


def columns(n_esc: int) -> list[str]:
    """The columns of ``autopilot.npz`` (``data``)."""
    return (["t_s", *MEAS_COLUMNS, *REF_COLUMNS] + [f"sig_{s}" for s in SIGNALS]
            + [f"raw_{i}" for i in range(n_esc)] + [f"esc_rpm_{i}" for i in range(n_esc)] + ["nav_age_s"])


class Recorder:
    def __init__(self, n_esc: int, steady_after_s: float, keep_rows: bool, sink: RecordingSink) -> None:
        self.n_esc = int(n_esc)
        self.tracking = TrackingMetrics(steady_after_s)
        self.keep_rows = keep_rows
        # flat float buffers: no per-row Python objects for the garbage collector to walk
        self.rows = array("d")
        self.reference_wall = array("d")
        self.sink = sink
        n = self.n_esc
        self._rr_table = sink.series(
            [SIGNAL_PATHS[name] for name in SIGNALS]
            + [PATHS.thruster(i, "command") for i in range(n)]
            + [PATHS.thruster(i, "rpm") for i in range(n)]
            + [PATHS.nav_age, PATHS.loop_period, PATHS.loop_overruns, PATHS.reference_x, PATHS.reference_y])

    def track(self, now_s: float, t_from_fix_s: float, meas, ref, out, command, esc_rpm, age_s: float,
              wall_s: float, period_s: float, overruns: int) -> None:
        """One tracking step (module doc); ``command`` the values sent (RawCommand or forces)."""
        self.tracking.add(t_from_fix_s, out.x_e_m, out.y_e_m, out.saturated)
        raw = command if self.n_esc else ()
        if self.keep_rows:   # the named tuples in their field order: the columns
            rows = self.rows
            rows.append(now_s)
            rows.extend(meas)
            rows.extend(ref[:6])
            rows.extend(out)
            rows.extend(raw)
            rows.extend(esc_rpm)
            rows.append(age_s)
        else:
            self.reference_wall.extend((now_s, wall_s, ref.x_m, ref.y_m))
        sink = self.sink
        if sink.enabled:
            sink.set_time(now_s)
            self._rr_table.append((*out, *raw, *esc_rpm, age_s, period_s, overruns, ref.x_m, ref.y_m))
            if sink.map_due():
                sink.map(meas.x_m, meas.y_m, meas.psi_rad, target=(ref.x_m, ref.y_m))

    def data(self) -> np.ndarray:
        cols = columns(self.n_esc)
        return np.frombuffer(self.rows, dtype=float).reshape(-1, len(cols)) if self.rows else np.zeros((0, len(cols)))
