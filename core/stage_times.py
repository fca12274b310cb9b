"""What each stage of a loop's step costs: a running histogram per stage, in constant
memory, fed laps of a clock the caller owns (``lap``, ``pending``) and closed once a step
(``commit``: each stage's time in that step is one sample; a stage entered twice in a step
is summed, a stage that did not run is no sample), or whole durations (``add``).

No allocation per step: the counts live in one preallocated ``array('q')`` of
``len(names) * BINS`` bins, log-spaced with 16 bins per octave (each bin 1/16 of an octave
wide: a percentile is within +-3 % of the sample it names; durations below 32 ns are
exact). ``summary()`` gives p50, p99, the mean and the maximum per stage [us];
``window_means_us()`` the mean of each stage since its last call (the recording's timing
series, a few scalars at a low rate). The clock is the caller's (``time.perf_counter_ns``
in a process's runner); without one (``clock_ns=None``) ``lap`` does nothing: an
in-process campaign pays one test per stage.
"""

from __future__ import annotations

from array import array
from typing import Callable

#: bins per stage: 16 per octave up to 2^40 ns (18 minutes)
BINS = 16 * 37

#: the autopilot's step (``autopilot.runner``, ``autopilot.step``): receive (the MAVLink
#: and CAN input between two steps, waits left out), navigation (the measurement),
#: failsafes (with parameters, battery and the modes' context), modes (arming, mission
#: progress, mode requests), guidance (the pilot's reference), control, allocation (with
#: the reversal guard and the command's encoding), CAN out, telemetry (the ground-station
#: stage) and recording
AUTOPILOT_STAGES = ("receive", "navigation", "failsafes", "modes", "guidance", "control", "allocation", "can_out",
                    "telemetry", "recording")
AP_RECEIVE, AP_NAVIGATION, AP_FAILSAFES, AP_MODES, AP_GUIDANCE, AP_CONTROL, AP_ALLOCATION, AP_CAN_OUT, \
    AP_TELEMETRY, AP_RECORDING = range(10)
#: the SITL's step (``sitl.runner``, ``sitl.step``): receive (the CAN commands, waits left
#: out), navigation (the sensor messages and the tick), MAVLink out, CAN feedback, actuator,
#: battery, truth log, recording, hull (and environment)
SITL_STAGES = ("receive", "navigation", "mavlink_out", "can_feedback", "actuator", "battery", "truth_log",
               "recording", "hull")
SITL_RECEIVE, SITL_NAVIGATION, SITL_MAVLINK_OUT, SITL_CAN_FEEDBACK, SITL_ACTUATOR, SITL_BATTERY, SITL_TRUTH_LOG, \
    SITL_RECORDING, SITL_HULL = range(9)


def _bin(ns: int) -> int:
    if ns < 32:
        return ns if ns > 0 else 0
    s = ns.bit_length() - 5
    b = 16 * s + (ns >> s)
    return b if b < BINS else BINS - 1


def _bin_mid_ns(b: int) -> float:
    """The middle of bin ``b`` [ns] (its value for b < 32)."""
    if b < 32:
        return float(b)
    s = b // 16 - 1
    m = b - 16 * s
    return ((m << s) + ((m + 1) << s)) / 2.0


class StageTimes:
    def __init__(self, names: tuple[str, ...], clock_ns: Callable[[], int] | None = None) -> None:
        self.names = tuple(names)
        self.n = len(self.names)
        self.clock_ns = clock_ns
        self.enabled = clock_ns is not None
        self.counts = array("q", bytes(8 * BINS * self.n))
        self.total_ns = array("q", bytes(8 * self.n))
        self.max_ns = array("q", bytes(8 * self.n))
        self.samples = array("q", bytes(8 * self.n))
        self._window_ns = array("q", bytes(8 * self.n))
        self._window_n = array("q", bytes(8 * self.n))
        self._step_ns = array("q", bytes(8 * self.n))
        self._ran = array("b", bytes(self.n))
        self._t = 0

    def start(self) -> None:
        """The start of the next lap (a step's start, or the end of a wait)."""
        clock = self.clock_ns
        if clock is not None:
            self._t = clock()

    def lap(self, i: int) -> None:
        """Stage ``i`` ran from the last ``start``/``lap`` to now (this step's sample)."""
        clock = self.clock_ns
        if clock is not None:
            now = clock()
            self._step_ns[i] += now - self._t
            self._ran[i] = 1
            self._t = now

    def pending(self, i: int, ns: int) -> None:
        """``ns`` more of stage ``i`` in this step (measured by the caller)."""
        self._step_ns[i] += ns
        self._ran[i] = 1

    def commit(self) -> None:
        """The end of a step: each stage that ran is one sample of its time in the step."""
        if not self.enabled:      # no clock: nothing lapped (an in-process campaign's step)
            return
        ran = self._ran
        step = self._step_ns
        for i in range(self.n):
            if ran[i]:
                self.add(i, step[i])
                step[i] = 0
                ran[i] = 0

    def add(self, i: int, ns: int) -> None:
        """One run of stage ``i`` that took ``ns`` nanoseconds."""
        self.counts[i * BINS + _bin(ns)] += 1
        self.total_ns[i] += ns
        self.samples[i] += 1
        self._window_ns[i] += ns
        self._window_n[i] += 1
        if ns > self.max_ns[i]:
            self.max_ns[i] = ns

    def quantile_us(self, i: int, q: float) -> float | None:
        """The ``q`` quantile of stage ``i`` [us] (the sample of rank ceil(q n)); None before any."""
        n = self.samples[i]
        if n == 0:
            return None
        rank = max(1, int(-(-q * n // 1)))
        seen = 0
        base = i * BINS
        counts = self.counts
        for b in range(BINS):
            seen += counts[base + b]
            if seen >= rank:
                return min(_bin_mid_ns(b), float(self.max_ns[i])) / 1000.0
        return self.max_ns[i] / 1000.0

    def summary(self) -> dict:
        """Per stage: ``p50``, ``p99``, ``mean``, ``max`` [us] and ``samples``."""
        out: dict = {}
        for i, name in enumerate(self.names):
            n = self.samples[i]
            out[name] = {"p50": _round(self.quantile_us(i, 0.5)), "p99": _round(self.quantile_us(i, 0.99)),
                         "mean": _round(self.total_ns[i] / n / 1000.0) if n else None,
                         "max": _round(self.max_ns[i] / 1000.0) if n else None, "samples": n}
        return out

    def window_means_us(self) -> list[float]:
        """Each stage's mean [us] since the last call (NaN for a stage that did not run); resets."""
        out = []
        for i in range(self.n):
            n = self._window_n[i]
            out.append(self._window_ns[i] / n / 1000.0 if n else float("nan"))
            self._window_ns[i] = 0
            self._window_n[i] = 0
        return out


def _round(x: float | None) -> float | None:
    return None if x is None else round(x, 2)
