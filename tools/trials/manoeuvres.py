"""The standard manoeuvres, steered by differential thrust (docs/trials.md).

Each trial starts from rest, runs a straight approach with both propellers at the
approach speed ``n_a`` until the surge speed is steady, then gives its orders. A twin
fixed-thruster boat has no rudder: the "rudder angle" is the differential thrust fraction

    delta = (T_port - T_stbd) / (T_port + T_stbd)

with the outer thruster held at the approach thrust and the inner one eased to
``T_a (1 - |delta|) / (1 + |delta|)`` (``delta > 0`` turns to starboard). ``|delta| = 1``
stops the inner propeller: that is the IMO "35 deg" (maximum rudder), so a rudder angle of
``A`` deg is ``delta = A / 35``.

Positions are taken in the approach frame at the order: ``along`` the original course and
``lateral`` to starboard of it; the heading change is from the heading at the order.
Everything here is a function of a :class:`tools.trials.plant.Boat` factory, so the same
trials run on any plant that steps under propeller speed commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from core.thrusters import ThrusterSpec

from .plant import Boat, TrialError

#: the differential that stands for one degree of rudder (35 deg = full differential)
DELTA_PER_RUDDER_DEG = 1.0 / 35.0
#: the IMO test speed: 85 % of the maximum propeller power (power ~ n^3)
TEST_POWER_FRACTION = 0.85
APPROACH_MIN_S = 20.0
APPROACH_MAX_S = 600.0
DEG = math.pi / 180.0

BoatFactory = Callable[[], Boat]


@dataclass
class Trace:
    """A manoeuvre's time series from its order (``t_s = 0``): every plant step."""

    t_s: list[float] = field(default_factory=list)
    along_m: list[float] = field(default_factory=list)
    lateral_m: list[float] = field(default_factory=list)
    heading_change_deg: list[float] = field(default_factory=list)
    u_mps: list[float] = field(default_factory=list)
    v_mps: list[float] = field(default_factory=list)
    r_degps: list[float] = field(default_factory=list)
    delta: list[float] = field(default_factory=list)
    path_m: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, dtype=float) for k, v in self.__dict__.items()}


class Run:
    """One manoeuvre on one boat: the approach, then orders, the trace in the approach frame."""

    def __init__(self, make_boat: BoatFactory, n_approach_radps: float) -> None:
        self.boat = make_boat()
        self.n_a = n_approach_radps
        port, stbd = self.boat.thrusters
        self._specs = (port, stbd)
        self.trace = Trace()
        self._approach()
        x = self.boat.state
        self.t0 = self.boat.t_s
        self.x0, self.y0, self.psi0 = x[0], x[1], x[2]
        self.speed0_mps = math.hypot(x[3], x[4])
        self._path = 0.0
        self._prev = (x[0], x[1])
        self.delta = 0.0
        self._record()

    def _approach(self) -> None:
        b = self.boat
        per_s = max(1, int(round(1.0 / b.dt_s)))
        history: list[float] = []
        while True:
            for _ in range(per_s):
                b.step(self.n_a, self.n_a)
            history.append(b.state[3])
            if b.t_s >= APPROACH_MIN_S and len(history) > 5:
                u5 = history[-6]
                if abs(b.state[3] - u5) <= 1e-3 * max(abs(u5), 0.1):
                    return
            if b.t_s >= APPROACH_MAX_S:
                return

    def commands(self, delta: float) -> tuple[float, float]:
        """Propeller speed commands (port, starboard) for the differential ``delta``."""
        port, stbd = self._specs
        d = min(1.0, abs(delta))
        if d == 0.0:
            return self.n_a, self.n_a
        outer, inner = (port, stbd) if delta > 0.0 else (stbd, port)
        t_in = outer.thrust_from_n(self.n_a) * (1.0 - d) / (1.0 + d)
        n_in = math.sqrt(t_in / inner.k_pos) if t_in > 0.0 else 0.0
        return (self.n_a, n_in) if delta > 0.0 else (n_in, self.n_a)

    @property
    def t_s(self) -> float:
        return self.boat.t_s - self.t0

    def heading_change_deg(self) -> float:
        return (self.boat.state[2] - self.psi0) / DEG

    def step(self, delta: Optional[float] = None, n: Optional[tuple[float, float]] = None) -> None:
        """One plant step under ``delta`` (or raw propeller commands ``n``)."""
        if n is None:
            self.delta = self.delta if delta is None else float(delta)
            n = self.commands(self.delta)
        self.boat.step(*n)
        x = self.boat.state
        self._path += math.hypot(x[0] - self._prev[0], x[1] - self._prev[1])
        self._prev = (x[0], x[1])
        self._record()

    def _record(self) -> None:
        x = self.boat.state
        dx, dy = x[0] - self.x0, x[1] - self.y0
        c, s = math.cos(self.psi0), math.sin(self.psi0)
        tr = self.trace
        tr.t_s.append(self.t_s)
        tr.along_m.append(dx * c + dy * s)
        tr.lateral_m.append(-dx * s + dy * c)
        tr.heading_change_deg.append((x[2] - self.psi0) / DEG)
        tr.u_mps.append(x[3])
        tr.v_mps.append(x[4])
        tr.r_degps.append(x[5] / DEG)
        tr.delta.append(self.delta)
        tr.path_m.append(self._path)

    def steps(self, seconds: float) -> int:
        return int(round(seconds / self.boat.dt_s))

    def cut(self) -> Trace:
        """The trace so far; a new one starts now (its time from now, the same frame)."""
        done = self.trace
        self.trace = Trace()
        self.t0 = self.boat.t_s
        self._record()
        return done


def _crossing(tr: Trace, key: str, level: float, start: int = 0) -> Optional[float]:
    """Fractional sample index where ``tr.key`` first reaches ``level`` (from either side) after ``start``."""
    y = getattr(tr, key)
    for i in range(max(start, 1), len(y)):
        a, b = y[i - 1] - level, y[i] - level
        if a == 0.0:
            return float(i - 1)
        if a * b < 0.0 or b == 0.0:
            return i - 1 + a / (a - b)
    return None


def _at(tr: Trace, key: str, idx: float) -> float:
    y = getattr(tr, key)
    i = int(math.floor(idx))
    if i >= len(y) - 1:
        return y[-1]
    f = idx - i
    return y[i] + f * (y[i + 1] - y[i])


# -- turning circle and pull-out ---------------------------------------------------------

TURN_MAX_S = 600.0
PULL_OUT_S = 60.0


@dataclass
class TurningCircle:
    side: str
    differential: float
    approach_speed_mps: float
    advance_m: Optional[float]
    transfer_m: Optional[float]
    tactical_diameter_m: Optional[float]
    time_to_90_deg_s: Optional[float]
    time_to_180_deg_s: Optional[float]
    steady_diameter_m: Optional[float]
    steady_yaw_rate_degps: Optional[float]
    steady_speed_mps: Optional[float]
    speed_loss: Optional[float]
    drift_angle_deg: Optional[float]
    trace: Trace = field(repr=False)


@dataclass
class PullOut:
    side: str
    differential: float
    yaw_rate_at_release_degps: float
    residual_yaw_rate_degps: float
    trace: Trace = field(repr=False)


def turning_circle(
    make_boat: BoatFactory, n_a: float, delta: float
) -> tuple[TurningCircle, PullOut]:
    """Turning circle at ``delta`` (until 540 deg of heading change or ``TURN_MAX_S``), then
    the pull-out: the differential removed for ``PULL_OUT_S``."""
    run = Run(make_boat, n_a)
    sign = 1.0 if delta > 0 else -1.0
    tmax = run.steps(TURN_MAX_S)
    for _ in range(tmax):
        run.step(delta)
        if sign * run.heading_change_deg() >= 540.0:
            break
    tr = run.cut()
    i90 = _crossing(tr, "heading_change_deg", 90.0 * sign)
    i180 = _crossing(tr, "heading_change_deg", 180.0 * sign)
    advance = transfer = tactical = t90 = t180 = None
    if i90 is not None:
        advance, transfer, t90 = (
            _at(tr, "along_m", i90),
            abs(_at(tr, "lateral_m", i90)),
            _at(tr, "t_s", i90),
        )
    if i180 is not None:
        tactical, t180 = abs(_at(tr, "lateral_m", i180)), _at(tr, "t_s", i180)
    steady = dict(
        steady_diameter_m=None,
        steady_yaw_rate_degps=None,
        steady_speed_mps=None,
        speed_loss=None,
        drift_angle_deg=None,
    )
    if i180 is not None and sign * tr.heading_change_deg[-1] >= 540.0:
        w = slice(int(math.ceil(i180)), len(tr.t_s))  # the last full turn, 180 -> 540 deg
        u, v, r = (np.asarray(getattr(tr, k)[w]) for k in ("u_mps", "v_mps", "r_degps"))
        speed = float(np.mean(np.hypot(u, v)))
        rate = float(np.mean(r))
        steady = dict(
            steady_diameter_m=2.0 * speed / abs(rate * DEG),
            steady_yaw_rate_degps=rate,
            steady_speed_mps=speed,
            speed_loss=1.0 - speed / run.speed0_mps,
            drift_angle_deg=float(np.mean(np.degrees(np.arctan2(v, u)))),
        )
    side = "starboard" if delta > 0 else "port"
    tc = TurningCircle(
        side, delta, run.speed0_mps, advance, transfer, tactical, t90, t180, trace=tr, **steady
    )
    r_release = run.boat.state[5] / DEG  # the pull-out: the same boat, its trace from the release
    for _ in range(run.steps(PULL_OUT_S)):
        run.step(0.0)
    residual = float(np.mean(run.trace.r_degps[-run.steps(5.0) :]))
    return tc, PullOut(side, delta, r_release, residual, run.trace)


# -- zig-zag -----------------------------------------------------------------------------

ZIGZAG_MAX_S = 300.0


@dataclass
class ZigZag:
    angle_deg: float
    differential: float
    approach_speed_mps: float
    first_overshoot_deg: Optional[float]
    second_overshoot_deg: Optional[float]
    initial_turning_time_s: Optional[float]
    initial_turning_distance_m: Optional[float]
    period_s: Optional[float]
    trace: Trace = field(repr=False)


def zigzag(make_boat: BoatFactory, n_a: float, angle_deg: float) -> ZigZag:
    """``angle/angle`` zig-zag, first to starboard: ``delta = angle / 35`` is reversed each
    time the heading change passes ``+-angle``; four executes (two periods)."""
    run = Run(make_boat, n_a)
    delta = min(1.0, angle_deg * DELTA_PER_RUDDER_DEG)
    sign = 1.0
    executes: list[int] = []
    peaks: list[float] = []
    extreme = 0.0
    for _ in range(run.steps(ZIGZAG_MAX_S)):
        run.step(sign * delta)
        psi = run.heading_change_deg()
        if executes:
            extreme = max(extreme, -sign * psi)  # beyond the last execute, towards it
        if sign * psi >= angle_deg:
            if executes:
                peaks.append(extreme - angle_deg)
            executes.append(len(run.trace.t_s) - 1)
            sign = -sign
            extreme = -math.inf
            if len(executes) == 4:  # three overshoots known, two periods
                break
    tr = run.trace
    # peaks[i]: the overshoot after execute i, known at execute i + 1
    first = peaks[0] if len(peaks) >= 1 else None
    second = peaks[1] if len(peaks) >= 2 else None
    i1 = _crossing(tr, "heading_change_deg", angle_deg)
    t1 = _at(tr, "t_s", i1) if i1 is not None else None
    d1 = _at(tr, "path_m", i1) if i1 is not None else None
    period = tr.t_s[executes[2]] - tr.t_s[executes[0]] if len(executes) >= 3 else None
    return ZigZag(angle_deg, delta, run.speed0_mps, first, second, t1, d1, period, tr)


# -- reverse spiral ------------------------------------------------------------------------

SPIRAL_POINTS = 11
SPIRAL_HOLD_S = 40.0
SPIRAL_MEAN_S = 15.0


@dataclass
class SpiralPoint:
    target_yaw_rate_degps: float
    yaw_rate_degps: float
    differential: float
    sweep: str


@dataclass
class ReverseSpiral:
    points: list[SpiralPoint]
    hysteresis_width: float
    trace: Trace = field(repr=False)


def reverse_spiral(make_boat: BoatFactory, n_a: float, r_full_degps: float) -> ReverseSpiral:
    """Bech's reverse spiral: a rate loop holds each yaw rate from ``+0.9 r_full`` to
    ``-0.9 r_full`` and back (``SPIRAL_POINTS`` each way, ``SPIRAL_HOLD_S`` each); the mean
    differential it needs over the last ``SPIRAL_MEAN_S`` is the point. A directionally
    unstable hull shows a differential that falls while the yaw rate rises: the width of
    that fall is the direct spiral's hysteresis loop (``hysteresis_width``, in delta)."""
    run = Run(make_boat, n_a)
    r_full = abs(r_full_degps) * DEG
    targets = list(np.linspace(0.9 * r_full, -0.9 * r_full, SPIRAL_POINTS))
    sweep = [(t, "down") for t in targets] + [(t, "up") for t in targets[::-1][1:]]
    kp = 2.0 / r_full  # delta per rad/s: full differential at half the full rate's error
    ti = 4.0  # integral time [s]
    dt = run.boat.dt_s
    integ = 0.0
    points = []
    n_mean = run.steps(SPIRAL_MEAN_S)
    for target, direction in sweep:
        ds, rs = [], []
        for _ in range(run.steps(SPIRAL_HOLD_S)):
            e = target - run.boat.state[5]
            if abs(kp * (e + integ / ti)) < 1.0 or (e + integ / ti) * e < 0.0:  # anti-windup
                integ += e * dt
            cmd = max(-1.0, min(1.0, kp * (e + integ / ti)))
            run.step(cmd)
            ds.append(cmd)
            rs.append(run.boat.state[5])
        points.append(
            SpiralPoint(
                target / DEG,
                float(np.mean(rs[-n_mean:])) / DEG,
                float(np.mean(ds[-n_mean:])),
                direction,
            )
        )
    down = sorted((p for p in points if p.sweep == "down"), key=lambda p: p.yaw_rate_degps)
    width = 0.0
    for i, p in enumerate(down):
        for q in down[i + 1 :]:
            width = max(width, p.differential - q.differential)
    return ReverseSpiral(points, width, run.trace)


# -- stopping ------------------------------------------------------------------------------

STOP_MAX_S = 300.0


@dataclass
class Stopping:
    approach_speed_mps: float
    head_reach_m: Optional[float]
    track_reach_m: Optional[float]
    lateral_deviation_m: Optional[float]
    time_to_stop_s: Optional[float]
    trace: Trace = field(repr=False)


def stopping(make_boat: BoatFactory, n_a: float) -> Stopping:
    """Full astern (both propellers at ``n_min``) from the approach until the surge speed
    is zero: head reach along the original course, track reach along the path."""
    run = Run(make_boat, n_a)
    port, stbd = run.boat.thrusters
    astern = (port.n_min_radps, stbd.n_min_radps)
    for _ in range(run.steps(STOP_MAX_S)):
        run.step(n=astern)
        run.trace.delta[-1] = math.nan
        if run.boat.state[3] <= 0.0:
            break
    tr = run.trace
    i = _crossing(tr, "u_mps", 0.0)
    if i is None:
        return Stopping(run.speed0_mps, None, None, None, None, tr)
    return Stopping(
        run.speed0_mps,
        _at(tr, "along_m", i),
        _at(tr, "path_m", i),
        _at(tr, "lateral_m", i),
        _at(tr, "t_s", i),
        tr,
    )


# -- the approach ----------------------------------------------------------------------------


def test_speed_command(port: ThrusterSpec, stbd: ThrusterSpec) -> float:
    """The IMO test condition's propeller speed: 85 % of the maximum propeller power
    (``P ~ n^3``), ``n = 0.85^(1/3) n_max`` of the weaker side."""
    return TEST_POWER_FRACTION ** (1.0 / 3.0) * min(port.n_max_radps, stbd.n_max_radps)


def command_for_speed(
    port: ThrusterSpec, stbd: ThrusterSpec, surge_drag_N: Callable[[float], float], speed_mps: float
) -> float:
    """The propeller speed (both) whose thrust balances the calm-water surge drag at
    ``speed_mps`` (``surge_drag_N(u)``, the resistance at steady straight motion)."""
    if not (speed_mps > 0.0 and math.isfinite(speed_mps)):
        raise TrialError(f"the approach speed must be a number > 0 m/s, got {speed_mps!r}")
    thrust = 0.5 * surge_drag_N(speed_mps)
    top = min(port.thrust_max_N, stbd.thrust_max_N)
    if thrust > top:
        lo, hi = 0.0, speed_mps
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if 0.5 * surge_drag_N(mid) <= top else (lo, mid)
        raise TrialError(
            f"an approach speed of {speed_mps:g} m/s is above the top speed, {lo:.2f} m/s at full ahead"
        )
    return max(math.sqrt(thrust / port.k_pos), math.sqrt(thrust / stbd.k_pos))
