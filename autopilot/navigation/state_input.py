"""The ideal full-state navigation source into the controller's ``Measurement``. Pure core:
fed messages and the caller's time, no sockets, no clock.

The source (``[sensors] model = "state"``: the paper's full-state feedback, which no real
boat has) sends one ``V2_EXTENSION`` per fix whose ``message_type`` is
``drivers.mavlink_records.STATE_MESSAGE_TYPE`` and whose payload is its sample time
``time_usec`` and the state ``x, y, psi, u, v, r`` with the sway acceleration ``v_dot`` as
float64: ``measurement`` is that state as sent (nothing converted, extrapolated or
wrapped), while it is no older than ``max_age_s`` in the caller's clock. As the GNSS/INS
estimator: only the trusted source's messages count (``trust.py``: its sender, signature
and ``SYSTEM_TIME`` clock; a stamp out of order is refused), and every rejection is a
counter in ``stats``, never an exception.
"""

from __future__ import annotations

import math
from typing import Any

from core.interface import Measurement
from drivers.mavlink_records import STATE_MESSAGE_TYPE, state_values

from .estimator import _Reject, is_foreign
from .trust import NavTrust


#: the messages the autopilot reads from a full-state source (the state, the ``SYSTEM_TIME``
#: lockstep clock); the navigation link decodes only these and the source's ``HEARTBEAT``
MESSAGES = ("V2_EXTENSION", "SYSTEM_TIME")


class StateInput:
    def __init__(self, *, max_age_s: float, trust: NavTrust) -> None:
        if not max_age_s > 0.0:
            raise ValueError(f"navigation: max_age_s must be > 0, got {max_age_s!r}")
        self.max_age_s = float(max_age_s)
        self.trust = trust
        self.source = trust.limits.source
        self._state: tuple[Measurement, float, float] | None = None   # (measurement, stamp, t_rx)
        self.stats: dict[str, int] = {k: 0 for k in ("state", "ignored", "foreign", "unsigned", "out_of_order",
                                                     "nonfinite", "malformed")}

    def is_foreign(self, msg: Any) -> bool:
        return is_foreign(msg, self.source, self.trust)

    def feed(self, msg: Any, now_s: float, from_source: bool = False) -> bool:
        """Take one received message at ``now_s``; True if it was used (``from_source``: the
        caller has found it is the source's). Never raises."""
        try:
            kind = msg.get_type()
            if kind not in MESSAGES:
                raise _Reject("ignored")
            if not from_source and self.is_foreign(msg):
                raise _Reject("foreign")
            if self.trust.signature_problem(msg) is not None:
                raise _Reject(self.trust.reject("unsigned", now_s))
            if kind == "SYSTEM_TIME":
                self.trust.note_clock(msg.time_boot_ms * 1e-3, now_s)
                return True
            if msg.message_type != STATE_MESSAGE_TYPE:
                raise _Reject("ignored")
            t_usec, *values = state_values(msg.payload)
            if not all(math.isfinite(v) for v in values):
                raise _Reject("nonfinite")
            stamp_s = t_usec * 1e-6
            if self._state is not None and stamp_s < self._state[1]:
                raise _Reject("out_of_order")
            self._state = (Measurement(*values), stamp_s, float(now_s))
            self.stats["state"] += 1
            return True
        except _Reject as rej:
            self.stats[rej.args[0]] += 1
        except Exception:  # noqa: BLE001 - a malformed message of any kind
            self.stats["malformed"] += 1
        return False

    def age_s(self, now_s: float) -> float:
        """Age of the latest state in the caller's clock; ``inf`` before the first."""
        return math.inf if self._state is None else max(0.0, float(now_s) - self._state[2])

    def measurement(self, now_s: float) -> Measurement | None:
        """The latest state, or ``None`` before the first and while it is older than ``max_age_s``."""
        if self._state is None or not self.age_s(now_s) <= self.max_age_s:
            return None
        return self._state[0]
