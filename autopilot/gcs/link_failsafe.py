"""The ground-station link: who was heard when, and what a loss of it does.

``GcsLink`` keeps the time of the last HEARTBEAT of type MAV_TYPE_GCS per system id; its
``silence_s(now)`` feeds the ``gcs_lost`` check of ``autopilot/failsafe.py`` (lost when no
GCS has been heard for ``gcs_timeout_s``, ArduPilot's FS_GCS_TIMEOUT, after one was heard),
only while ``FS_GCS_ENABLE`` is on (off: no GCS is ever lost, ArduPilot's default).
``gcs_loss_response`` is what the vehicle does once per loss (``FS_ACTION``): RTL or HOLD
past the mode checks, unless the mode stays on a GCS loss (HOLD, RTL) or
``FS_GCS_ENABLE`` 2 keeps a mission going in AUTO; "continue" (FS_ACTION 0) keeps the
mode; disarmed, a loss is only reported. The next GCS heartbeat ends the loss (the mode is
not restored).
"""

from __future__ import annotations

import math

from autopilot.mavlink.enums import Severity, mavlink
from autopilot.params.settings import FS_ACTIONS, GCS_ENABLES  # noqa: F401  (declared with the parameters)

GCS_ACTIONS = ("continue", "HOLD", "RTL")
#: FS_ACTION values as the vehicle's actions
GCS_ACTION_OF_PARAM = {"none": "continue", "rtl": "RTL", "hold": "HOLD"}
MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS


class GcsLink:
    def __init__(self) -> None:
        self.seen: dict[int, float] = {}

    def heard(self, sysid: int, now_s: float) -> None:
        self.seen[sysid] = max(now_s, self.seen.get(sysid, -math.inf))

    def silence_s(self, now_s: float) -> float | None:
        """Time since the last GCS heartbeat; None when no GCS has been heard."""
        return now_s - max(self.seen.values()) if self.seen else None


def gcs_loss_response(action: str, armed: bool, mode, enable: str = "on") -> tuple[str, Severity, str | None]:
    """(text, severity, mode to change to or None) for a GCS loss in ``mode`` (a ``Mode``)."""
    if not armed:
        return "GCS link lost (disarmed): no action", Severity.WARNING, None
    if action == "continue" or (enable == "on_except_auto" and mode.name == "AUTO"):
        return f"Failsafe: GCS link lost, continuing in {mode.name}", Severity.CRITICAL, None
    if mode.stays_on_gcs_loss:
        return f"Failsafe: GCS link lost, staying in {mode.name}", Severity.CRITICAL, None
    return f"Failsafe: GCS link lost, {action}", Severity.CRITICAL, action
