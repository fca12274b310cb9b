"""Simulated propellers and DroneCAN ESCs (SITL side), over ``core.thrusters``.

``Thruster`` integrates the propeller-speed lag exactly; ``EscEmulator`` decodes raw
commands, applies the command timeout of a real ESC and reports ``esc.Status`` figures.
The thrust curve, geometry and generalised forces are in ``core/thrusters.py``.
"""

from __future__ import annotations

from core.native import python_class

import math
from dataclasses import dataclass
from numbers import Real
from typing import Any, Sequence

from core.fields import is_integer
from core.thrusters import AMBIENT_K, RAW_MAX, ThrusterSpec, esc_speed_cmd, thrust_curve


class Thruster:
    """Propeller speed state of one thruster: ``n_dot = (n_cmd - n) / T_n``."""

    def __init__(self, spec: ThrusterSpec, n_radps: float = 0.0) -> None:
        self.spec = spec
        self.n_radps = float(n_radps)
        # the spec's figures read once (a frozen spec: they do not change)
        self._esc = (spec.n_max_radps, -spec.n_min_radps, spec.deadband_raw)
        self._lag: tuple[float, float] = (-1.0, 1.0)   # (dt_s, exp(-dt / T_n)) of the last step

    def step(self, cmd_raw: int, dt_s: float) -> float:
        """Hold ``cmd_raw`` for ``dt_s`` seconds; return the new speed [rad/s].

        Exact solution of the first-order lag over the step (stable for any ``dt_s``):
        ``n(t + dt) = n_cmd + (n(t) - n_cmd) exp(-dt / T_n)``; ``T_n = 0`` jumps to
        ``n_cmd``. The speed is kept inside ``[n_min, n_max]``.
        """
        if not dt_s >= 0.0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s!r}")
        sp = self.spec
        n_max, n_min_abs, deadband = self._esc
        # sp.n_cmd_from_raw(cmd_raw), its figures read once
        n_cmd = esc_speed_cmd(max(-RAW_MAX, min(RAW_MAX, int(cmd_raw))), n_max, n_min_abs, deadband)
        if sp.time_constant_s <= 0.0:
            n = n_cmd
        else:
            if self._lag[0] != dt_s:
                self._lag = (dt_s, math.exp(-dt_s / sp.time_constant_s))
            n = n_cmd + (self.n_radps - n_cmd) * self._lag[1]
        self.n_radps = min(sp.n_max_radps, max(sp.n_min_radps, n))
        return self.n_radps

    def thrust_N(self) -> float:
        sp = self.spec
        return thrust_curve(self.n_radps, sp.k_pos, sp.k_neg)


@python_class
@dataclass(frozen=True, slots=True)
class EscStatus:
    """Fields of ``uavcan.equipment.esc.Status`` (rpm signed, negative in reverse)."""

    esc_index: int
    error_count: int
    voltage_V: float
    current_A: float
    temperature_K: float
    rpm: int
    power_rating_pct: int


def _valid_raw(v: Any) -> bool:
    if type(v) is int:   # the common case (a decoded RawCommand's), before the ABC check
        return -RAW_MAX <= v <= RAW_MAX
    return is_integer(v) and -RAW_MAX <= int(v) <= RAW_MAX


class EscEmulator:
    """A bank of ESCs + propellers fed by ``uavcan.equipment.esc.RawCommand``.

    ``command(raw_values, now_s)`` when a RawCommand arrives: accepted only if it has
    exactly one int value per thruster, each in [-8191, 8191]; otherwise the whole message
    is rejected, ``rejected_count`` and every ESC's ``error_count`` go up by one and the
    previous command stays in force. It never raises.

    ``step(now_s, dt_s)``: if no command has been accepted yet, or the last one is older
    than ``command_timeout_s`` at ``now_s`` (``now_s - t_last > timeout``), the command
    is zero (a real ESC stops when commands stop) and ``timed_out`` is True; then every
    propeller is advanced ``dt_s`` with the command in force. Each transition into the
    timed-out state after a command was received counts once in ``timeout_count`` and in
    every ESC's ``error_count``.
    """

    def __init__(self, specs: Sequence[ThrusterSpec], command_timeout_s: float = 0.3) -> None:
        if not specs:
            raise ValueError("EscEmulator needs at least one thruster")
        if not command_timeout_s > 0.0:
            raise ValueError("command_timeout_s must be > 0")
        self.specs = tuple(specs)
        self.thrusters = [Thruster(s) for s in self.specs]
        self.command_timeout_s = float(command_timeout_s)
        self._cmd = [0] * len(self.specs)
        self._last_cmd_s: float | None = None
        self.timed_out = True
        self.accepted_count = 0
        self.rejected_count = 0
        self.timeout_count = 0
        self._errors = [0] * len(self.specs)
        self._temp_K = [AMBIENT_K] * len(self.specs)
        self._thermal: tuple = (-1.0, ())    # (dt_s, exp(-dt / tau_th) per thruster) of the last step
        self._thrusts = tuple(th.thrust_N() for th in self.thrusters)

    @property
    def last_command_s(self) -> float | None:
        """Simulated time of the last accepted command (None before the first)."""
        return self._last_cmd_s

    def command(self, raw_values: Any, now_s: Any) -> bool:
        """Accept or reject one RawCommand (see class doc); return whether accepted (the
        inputs typed ``Any``: the compiled build refuses what the pure-Python one does)."""
        try:
            ok = (len(raw_values) == len(self.specs)
                  and all(_valid_raw(v) for v in raw_values)
                  and isinstance(now_s, Real) and math.isfinite(now_s))
        except TypeError:
            ok = False
        if not ok:
            self.rejected_count += 1
            self._errors = [e + 1 for e in self._errors]
            return False
        self._cmd = [int(v) for v in raw_values]
        self._last_cmd_s = float(now_s)
        self.accepted_count += 1
        return True

    def active_command(self, now_s: float) -> tuple[int, ...]:
        """The command the ESCs act on at ``now_s`` (zero when timed out); updates ``timed_out``."""
        stale = self._last_cmd_s is None or now_s - self._last_cmd_s > self.command_timeout_s
        if stale and not self.timed_out:
            self.timeout_count += 1
            self._errors = [e + 1 for e in self._errors]
        self.timed_out = stale
        return tuple(0 for _ in self._cmd) if stale else tuple(self._cmd)

    def step(self, now_s: float, dt_s: float) -> None:
        """Advance propellers and ESC temperatures by ``dt_s`` with the command at ``now_s``."""
        cmd = self.active_command(now_s)
        if self._thermal[0] != dt_s:
            self._thermal = (dt_s, tuple(math.exp(-dt_s / sp.thermal_time_constant_s) for sp in self.specs))
        decay = self._thermal[1]
        temp = self._temp_K
        thrusts = []
        for i, (th, c) in enumerate(zip(self.thrusters, cmd)):
            th.step(c, dt_s)
            sp = th.spec
            thrust = th.thrust_N()
            thrusts.append(thrust)
            p_ideal = sp.ideal_power_W(thrust)
            p_loss = p_ideal / sp.efficiency - p_ideal        # electrical_power_W - ideal_power_W
            target = AMBIENT_K + sp.thermal_resistance_K_per_W * p_loss
            temp[i] = target + (temp[i] - target) * decay[i]
        self._thrusts = tuple(thrusts)

    def thrusts_N(self) -> tuple[float, ...]:
        """The propellers' thrusts [N] (after the last ``step``)."""
        return self._thrusts

    def status(self, i: int) -> EscStatus:
        """``uavcan.equipment.esc.Status`` figures of ESC ``i`` from the present state."""
        th = self.thrusters[i]
        sp = th.spec
        thrust = th.thrust_N()
        p_e = sp.electrical_power_W(thrust)
        pct = int(round(100.0 * p_e / sp.electrical_power_max_W))
        return EscStatus(
            esc_index=i,
            error_count=self._errors[i],
            voltage_V=sp.voltage_nominal_V,
            current_A=sp.current_A(thrust),
            temperature_K=self._temp_K[i],
            rpm=int(round(th.n_radps * 60.0 / (2.0 * math.pi))),
            power_rating_pct=max(0, min(127, pct)),
        )
