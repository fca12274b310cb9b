"""Which navigation messages to believe. Pure core: fed messages (duck-typed, as the
estimator reads them) and the caller's time, no sockets, no clock.

The estimator takes only the configured source (``limits.source``: system, component;
other senders are counted as ``foreign`` and listed in ``foreign_senders``);
``signature_problem(msg)``: with ``require_signed``, the message must be signed
(``get_signed()``, true once pymavlink checked the signature).

``NavTrust.check(kind, stamp_s, now_s, ...)`` on a parsed message of the source:

* ``future`` / ``stale_stamp``: its time stamp is more than ``max_ahead_s`` ahead of, or
  ``max_behind_s`` behind, the source's clock (its latest ``SYSTEM_TIME`` carried to
  ``now_s``; without one, the offset of its last accepted fix). A source heard again after
  a silence longer than ``max_behind_s`` (a stalled SITL, a queue let go) is *resuming*:
  its clock may have stood still, so until its next ``SYSTEM_TIME`` (without one: its next
  accepted fix) stamps behind by up to the silence more are its backlog, taken and counted
  in ``backlog`` (``resumed`` counts the resumptions), not refused;
* ``jump``: the position moved farther since the last accepted fix than the boat can:
  ``max_speed_mps * dt + 8.5 * accuracy + quantum`` (``dt`` the larger of the stamps' and
  the receive times' difference; ``accuracy`` the 1-sigma position error, the source's
  ``GPS_RAW_INT.h_acc`` when it sends one, capped at ``accuracy_max_m``, else
  ``accuracy_m``; 8.5 sigma = 6 sigma of the difference of two independent fixes);
* ``frozen``: the same lat/lon for ``frozen_s`` or longer while the boat moves (the
  displacement its reported velocity integrates to over the span, or the heading change
  its IMU gyro integrates to, is far above what one position quantum hides, and a mean
  rate over the span; signed sums, so noise at rest averages out).

A rejection returns its reason (the caller counts it). ``condition(now_s)`` is the
navigation failsafe's reason while the source keeps being rejected (``reject_count`` or
more rejections within ``reject_window_s``), else None. docs/trust.md.
"""

from __future__ import annotations

from core.native import python_class

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

#: one 1e-7 deg step of latitude is 1.1 cm; the jump allowance adds a few of them
_QUANTUM_M = 0.05
#: the jump allowance in position sigmas: 6 sigma of the difference of two fixes (6 sqrt 2)
_JUMP_SIGMAS = 8.5
#: "moving" for the frozen check: the reported velocity covers this much over the span ...
_FROZEN_DISTANCE_M = 1.0
#: ... or the IMU gyro turns the boat this much over it; over long spans also at least these
#: mean rates (the random walk of integrated noise grows as sqrt(span), a real motion as span)
_FROZEN_TURN_RAD = 0.1
_FROZEN_SPEED_MPS = 0.1
_FROZEN_RATE_RADPS = 0.01
#: a HIGHRES_IMU time_usec above this is UNIX time, not time since boot (not compared)
_EPOCH_USEC = 1.0e15

#: the rejections of the source's own messages (the estimator counts them in its ``stats``)
REASONS = ("unsigned", "future", "stale_stamp", "jump", "frozen")
_TEXT = {"unsigned": "unsigned", "future": "time stamp ahead of the source's clock",
         "stale_stamp": "time stamp far behind the source's clock", "jump": "position jump beyond the boat's speed",
         "frozen": "position frozen while the boat moves"}


@python_class
@dataclass(frozen=True, slots=True)
class TrustLimits:
    """What a believable navigation source is (``[autopilot] nav_*`` fields)."""

    source: tuple[int, int] | None = (1, 220)   # (system, component); None: any sender
    require_signed: bool = False
    max_speed_mps: float = 20.0
    accuracy_m: float = 1.0
    accuracy_max_m: float = 10.0
    max_ahead_s: float = 0.25
    max_behind_s: float = 2.0
    frozen_s: float = 1.0
    reject_count: int = 3
    reject_window_s: float = 1.0


class NavTrust:
    """Plausibility of one navigation source (module doc)."""

    def __init__(self, limits: TrustLimits | None = None) -> None:
        self.limits = limits if limits is not None else TrustLimits()
        self._recent: deque[tuple[float, str]] = deque()
        self._clock: tuple[float, float] | None = None     # (source stamp, our time) of its SYSTEM_TIME
        self._fix_offset_s: float | None = None            # stamp - our time of the last accepted fix
        self._fix: tuple[float, float, float, float] | None = None  # (stamp, rx, n, e) last accepted fix
        self._frozen_since: tuple[float, int, int] | None = None   # (rx, lat, lon) where the freeze began
        self._frozen_dn_m = self._frozen_de_m = 0.0
        self._frozen_turn_rad = 0.0
        self._last_fix_rx_s: float | None = None
        self._imu: tuple[float, float] | None = None  # (rx, zgyro) of the last IMU sample
        self._h_acc_m: float | None = None
        self._heard_s: float | None = None    # our time of the source's last message
        self._resume_s = 0.0                   # while resuming: how long the source was silent
        self.foreign_senders: set[tuple[int, int]] = set()
        self.resumed = 0
        self.backlog = 0

    # -- who sent it -------------------------------------------------------------------

    def signature_problem(self, msg: Any) -> str | None:
        """``unsigned`` for an unsigned message when signatures are required, else None."""
        if self.limits.require_signed:
            signed = getattr(msg, "get_signed", None)
            if signed is None or not signed():
                return "unsigned"
        return None

    def reject(self, reason: str, now_s: float) -> str:
        """Note a rejection of the source's message (``reason`` one of ``REASONS``); returns it."""
        self._recent.append((now_s, reason))
        return reason

    # -- the source's clock and side information ----------------------------------------

    def _heard(self, now_s: float) -> None:
        """A message of the source at ``now_s``; after a silence of more than ``max_behind_s``
        the source is resuming (module doc)."""
        last, self._heard_s = self._heard_s, now_s
        if last is not None and now_s - last > self.limits.max_behind_s:
            self._resume_s = now_s - last
            self.resumed += 1

    def note_clock(self, stamp_s: float, now_s: float) -> None:
        """The source's ``SYSTEM_TIME`` (its ``time_boot_ms`` in s) received at ``now_s``."""
        self._heard(now_s)
        self._clock = (stamp_s, now_s)
        self._resume_s = 0.0

    def note_accuracy(self, h_acc_m: float) -> None:
        """The source's reported horizontal accuracy (``GPS_RAW_INT.h_acc``; 0: unknown)."""
        self._h_acc_m = h_acc_m if h_acc_m > 0.0 else None

    def note_imu(self, zgyro_radps: float, now_s: float) -> None:
        """An accepted IMU sample: its yaw rate feeds the frozen check."""
        if self._imu is not None and self._frozen_since is not None:
            dt = now_s - self._imu[0]
            if 0.0 < dt <= 1.0:
                self._frozen_turn_rad += 0.5 * (zgyro_radps + self._imu[1]) * dt
        self._imu = (now_s, zgyro_radps)

    # -- plausibility ------------------------------------------------------------------

    def stamp_problem(self, stamp_s: float, now_s: float, usec: bool = False) -> str | None:
        """``future`` or ``stale_stamp`` for a time stamp far from the source's clock."""
        self._heard(now_s)
        if usec and stamp_s * 1e6 > _EPOCH_USEC:
            return None
        lim = self.limits
        if self._clock is not None:
            ahead = stamp_s - (self._clock[0] + (now_s - self._clock[1]))
        elif self._fix_offset_s is not None:
            ahead = (stamp_s - now_s) - self._fix_offset_s
        else:
            return None
        if ahead > lim.max_ahead_s:
            return "future"
        if ahead < -lim.max_behind_s:
            if ahead < -(lim.max_behind_s + self._resume_s):
                return "stale_stamp"
            self.backlog += 1
        return None

    def position_problem(self, stamp_s: float, now_s: float, n_m: float, e_m: float, lat_e7: int, lon_e7: int,
                         vn_mps: float, ve_mps: float) -> str | None:
        """``future``, ``stale_stamp``, ``jump`` or ``frozen`` for a position fix, else None."""
        why = self.stamp_problem(stamp_s, now_s)
        if why is not None:
            return why
        lim = self.limits
        fix = self._fix
        if fix is not None:
            dt = max(stamp_s - fix[0], now_s - fix[1], 0.0)
            acc = min(self._h_acc_m, lim.accuracy_max_m) if self._h_acc_m is not None else lim.accuracy_m
            if math.hypot(n_m - fix[2], e_m - fix[3]) > lim.max_speed_mps * dt + _JUMP_SIGMAS * acc + _QUANTUM_M:
                return "jump"
        if self._frozen_check(now_s, lat_e7, lon_e7, vn_mps, ve_mps):
            return "frozen"
        return None

    def _frozen_check(self, now_s: float, lat_e7: int, lon_e7: int, vn_mps: float, ve_mps: float) -> bool:
        since = self._frozen_since
        last_rx = self._last_fix_rx_s
        self._last_fix_rx_s = now_s
        if since is None or (since[1], since[2]) != (lat_e7, lon_e7):
            self._frozen_since = (now_s, lat_e7, lon_e7)
            self._frozen_dn_m = self._frozen_de_m = 0.0
            self._frozen_turn_rad = 0.0
            return False
        if last_rx is not None and 0.0 < now_s - last_rx <= 1.0:
            self._frozen_dn_m += vn_mps * (now_s - last_rx)
            self._frozen_de_m += ve_mps * (now_s - last_rx)
        span = now_s - since[0]
        return (span >= self.limits.frozen_s
                and (math.hypot(self._frozen_dn_m, self._frozen_de_m) >= max(_FROZEN_DISTANCE_M, _FROZEN_SPEED_MPS * span)
                     or abs(self._frozen_turn_rad) >= max(_FROZEN_TURN_RAD, _FROZEN_RATE_RADPS * span)))

    def accept_fix(self, stamp_s: float, now_s: float, n_m: float, e_m: float) -> None:
        """The fix was used: it is the next one's reference."""
        self._fix = (stamp_s, now_s, n_m, e_m)
        self._fix_offset_s = stamp_s - now_s
        if self._clock is None:
            self._resume_s = 0.0   # the offset is the source's clock: re-based

    # -- the failsafe ------------------------------------------------------------------

    def condition(self, now_s: float) -> str | None:
        """The failsafe's reason while the source keeps being rejected, else None."""
        recent, lim = self._recent, self.limits
        while recent and now_s - recent[0][0] > lim.reject_window_s:
            recent.popleft()
        if len(recent) < lim.reject_count:
            return None
        # the most frequent reason in the window (ties: the earliest): a stable text while
        # the attack lasts, so the failsafe is one event, not one per changing count
        counts: dict[str, int] = {}
        for _, r in recent:
            counts[r] = counts.get(r, 0) + 1
        return f"navigation source rejected: {_TEXT[max(counts, key=counts.__getitem__)]}"
