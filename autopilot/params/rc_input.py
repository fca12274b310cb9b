"""The RC input the vehicle takes, described with ArduPilot's parameters: which channel of
RC_CHANNELS_OVERRIDE carries which control (``RCMAP_*``), each channel's calibration
(``RCn_MIN``, ``RCn_TRIM``, ``RCn_MAX``), the flight-mode switch (``MODE_CH``, ``MODE1`` ..
``MODE6``) and the RC-receiver failsafe (``FS_THR_ENABLE``). Pure: declarations and the two
functions the manual inputs use (``RcChannel.normalised``, ``mode_switch_position``).

This boat has no RC receiver: RC arrives as RC_CHANNELS_OVERRIDE (or as MANUAL_CONTROL,
whose axes are already normalised and need no calibration) over MAVLink, so a lost link is
the manual-input timeout (``[manual]``, docs/vehicle.md), not a throttle failsafe, and
``FS_THR_ENABLE`` is 0 and read-only. Steering is ``RCMAP_ROLL`` and throttle
``RCMAP_THROTTLE``, as on ArduPilot Rover; the boat is underactuated (no lateral thrust, no
pitch), so the ``RCMAP_PITCH`` and ``RCMAP_YAW`` channels are read by nothing (Rover's
lateral input is ``RCMAP_YAW``; this hull has no sideways thruster).
"""

from __future__ import annotations

from dataclasses import dataclass

from core.fields import Param, check_fields, spec

#: channels with RCn_* parameters (RCMAP_* and MODE_CH name one of them)
RC_CHANNELS = 8
#: ArduPilot's valid pulse range for a mode switch (RC_Channel: outside it the switch is ignored)
_SWITCH_VALID_US = (900, 2200)
#: ArduPilot's six mode-switch bands, upper edges [us] (RC_Channel::read_6pos_switch)
_SWITCH_BANDS_US = (1230, 1360, 1490, 1620, 1749)


@dataclass(frozen=True, slots=True)
class RcChannel:
    """One RC channel's calibration (ArduPilot's ``RCn_MIN/TRIM/MAX``): a pulse at ``trim_us``
    is the centre (0), ``max_us`` full positive (ahead, starboard), ``min_us`` full negative;
    linear on each side, clipped. The defaults, 1000/1500/2000 us, are what
    RC_CHANNELS_OVERRIDE senders (MAVProxy's ``rc``, QGroundControl's virtual sticks) send."""

    min_us: int = spec(1000, "us", "Pulse of full negative input (astern, port)", ge=800, le=2200,
                       param=Param("MIN", 800, 2200))
    trim_us: int = spec(1500, "us", "Pulse of the centre (zero input)", ge=800, le=2200,
                        param=Param("TRIM", 800, 2200))
    max_us: int = spec(2000, "us", "Pulse of full positive input (ahead, starboard)", ge=800, le=2200,
                       param=Param("MAX", 800, 2200))

    def __post_init__(self) -> None:
        check_fields(self, "RC channel")
        if not self.min_us < self.trim_us < self.max_us:
            raise ValueError(f"RC channel needs MIN < TRIM < MAX, got {self.min_us} / {self.trim_us} / {self.max_us}")

    def normalised(self, pulse_us: float) -> float:
        """The pulse as an input in [-1, 1]."""
        d = pulse_us - self.trim_us
        x = d / (self.max_us - self.trim_us) if d >= 0 else d / (self.trim_us - self.min_us)
        return max(-1.0, min(1.0, float(x)))


@dataclass(frozen=True, slots=True)
class RcInput:
    """Which channel carries what (``RCMAP_*``, ``MODE_CH``), the modes of the mode switch's
    six positions (``MODE1`` .. ``MODE6``, Rover's mode numbers; a mode this vehicle has not
    is refused) and the RC-receiver failsafe (module doc)."""

    roll: int = spec(1, "", "RC channel of steering (ArduPilot Rover's RCMAP_ROLL)", ge=1, le=RC_CHANNELS,
                     param=Param("ROLL", 1, RC_CHANNELS))
    pitch: int = spec(2, "", "RC channel of pitch: read by nothing, a boat has no pitch input", ge=1, le=RC_CHANNELS,
                      param=Param("PITCH", 1, RC_CHANNELS))
    throttle: int = spec(3, "", "RC channel of throttle (surge)", ge=1, le=RC_CHANNELS,
                         param=Param("THROTTLE", 1, RC_CHANNELS))
    yaw: int = spec(4, "", "RC channel of Rover's lateral input: read by nothing, this hull has no sideways thrust",
                    ge=1, le=RC_CHANNELS, param=Param("YAW", 1, RC_CHANNELS))
    mode_channel: int = spec(0, "", "RC channel of the flight-mode switch (six positions: MODE1..MODE6); 0: none",
                             ge=0, le=RC_CHANNELS, param=Param("CH", 0, RC_CHANNELS, name="MODE_CH"))
    mode1: int = spec(0, "", "Mode at switch position 1 (pulse <= 1230 us), Rover's number", ge=0,
                      param=Param("1", 0, 255, name="MODE1"))
    mode2: int = spec(4, "", "Mode at position 2 (<= 1360 us)", ge=0, param=Param("2", 0, 255, name="MODE2"))
    mode3: int = spec(10, "", "Mode at position 3 (<= 1490 us)", ge=0, param=Param("3", 0, 255, name="MODE3"))
    mode4: int = spec(15, "", "Mode at position 4 (<= 1620 us)", ge=0, param=Param("4", 0, 255, name="MODE4"))
    mode5: int = spec(11, "", "Mode at position 5 (<= 1749 us)", ge=0, param=Param("5", 0, 255, name="MODE5"))
    mode6: int = spec(4, "", "Mode at position 6 (above 1749 us)", ge=0, param=Param("6", 0, 255, name="MODE6"))
    throttle_failsafe: int = spec(0, "", "RC-receiver (throttle) failsafe: 0, read-only; this boat has no RC receiver "
                                  "(RC arrives over MAVLink; its loss is the manual-input timeout)", ge=0, le=0,
                                  param=Param("THR_ENABLE", 0, 0, name="FS_THR_ENABLE"))

    def __post_init__(self) -> None:
        from autopilot.modes import mode_by_number

        check_fields(self, "RC input")
        if self.roll == self.throttle:
            raise ValueError(f"RCMAP_ROLL and RCMAP_THROTTLE must differ, both are {self.roll}")
        if self.mode_channel in (self.roll, self.throttle):
            raise ValueError(f"MODE_CH {self.mode_channel} is the steering or throttle channel")
        for i, number in enumerate(self.modes, start=1):
            if mode_by_number(number) is None:
                raise ValueError(f"MODE{i} {number} is not a mode of this vehicle")

    @property
    def modes(self) -> tuple[int, int, int, int, int, int]:
        return (self.mode1, self.mode2, self.mode3, self.mode4, self.mode5, self.mode6)


def mode_switch_position(pulse_us: int) -> int | None:
    """The mode switch's position 0..5 for a pulse (ArduPilot's bands), None outside the
    valid range."""
    if not _SWITCH_VALID_US[0] < pulse_us < _SWITCH_VALID_US[1]:
        return None
    for i, edge in enumerate(_SWITCH_BANDS_US):
        if pulse_us <= edge:
            return i
    return len(_SWITCH_BANDS_US)


__all__ = ["RC_CHANNELS", "RcChannel", "RcInput", "mode_switch_position"]
