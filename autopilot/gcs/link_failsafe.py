"""The ground-station link: who was heard when, and what a loss of it does.

``GcsLink`` keeps the time of the last HEARTBEAT of type MAV_TYPE_GCS per system id; its
``silence_s(now)`` feeds the ``gcs_lost`` check of ``autopilot/failsafe.py`` (lost when no
GCS has been heard for ``gcs_timeout_s``, ArduPilot's FS_GCS_TIMEOUT, after one was heard).
``gcs_loss_response`` is what the vehicle does once per loss (``FS_GCS_ACTION``): RTL
(ArduPilot Rover's default) or HOLD past the mode checks, unless the mode stays on a GCS
loss (HOLD, RTL); "continue" keeps the mode; disarmed, a loss is only reported. The next
GCS heartbeat ends the loss (the mode is not restored).
"""

from __future__ import annotations

import math

from .mavlink_enums import Severity, mavlink

GCS_ACTIONS = ("continue", "HOLD", "RTL")
#: the FS_GCS_ACTION parameter's values (``autopilot.params.settings.GcsFailsafe.action``) as actions
GCS_ACTION_OF_PARAM = {"continue": "continue", "hold": "HOLD", "rtl": "RTL"}
MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS


class GcsLink:
    def __init__(self) -> None:
        self.seen: dict[int, float] = {}

    def heard(self, sysid: int, now_s: float) -> None:
        self.seen[sysid] = max(now_s, self.seen.get(sysid, -math.inf))

    def silence_s(self, now_s: float) -> float | None:
        """Time since the last GCS heartbeat; None when no GCS has been heard."""
        return now_s - max(self.seen.values()) if self.seen else None


def gcs_loss_response(action: str, armed: bool, mode) -> tuple[str, Severity, str | None]:
    """(text, severity, mode to change to or None) for a GCS loss in ``mode`` (a ``Mode``)."""
    if not armed:
        return "GCS link lost (disarmed): no action", Severity.WARNING, None
    if action == "continue":
        return f"Failsafe: GCS link lost, continuing in {mode.name}", Severity.CRITICAL, None
    if mode.stays_on_gcs_loss:
        return f"Failsafe: GCS link lost, staying in {mode.name}", Severity.CRITICAL, None
    return f"Failsafe: GCS link lost, {action}", Severity.CRITICAL, action
