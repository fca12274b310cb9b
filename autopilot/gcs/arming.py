"""Pre-arm checks: what must hold before the vehicle arms (unless the arming is forced).

``prearm_failures(checks, mode, ctx)`` lists each failing check with its MAV_RESULT kind
and reason; each becomes a "PreArm: <reason>" STATUSTEXT (as ArduPilot reports them), and
the ACK is FAILED if any of them is a FAILED kind, else TEMPORARILY_REJECTED. Checks (the
``arming_checks`` a vehicle is built with, all by default):

- ``nav``: navigation fresh (TEMPORARILY_REJECTED: clears when the source comes up);
- ``escs``: the ESCs report (TEMPORARILY_REJECTED);
- ``mission``: a valid mission when the mode needs one (AUTO; FAILED: upload one).

``ARMING_CHECK`` (``ArmingSettings``) is ArduPilot's bitmask choosing them: bit 0 (1) all
checks, else GPS (8) ``nav``, SYSTEM (8192) ``escs``, MISSION (16384) ``mission``, 0 none;
ArduPilot's other bits name sensors this vehicle has not and check nothing here.
"""

from __future__ import annotations

from typing import Any, Iterable

from autopilot.mavlink.enums import MavResult
from autopilot.params.settings import ARMING_CHECKS, ArmingSettings  # noqa: F401  (declared with the parameters)

#: ARM_DISARM param2 that forces arming (skips the pre-arm checks) or disarming
FORCE_MAGIC = 21196


def arming_checks(checks: Iterable[str]) -> frozenset[str]:
    """``checks`` validated (ValueError naming the unknown ones)."""
    checks = frozenset(checks)
    if not checks <= ARMING_CHECKS:
        raise ValueError(f"unknown arming checks {sorted(checks - ARMING_CHECKS)}; known: {sorted(ARMING_CHECKS)}")
    return checks


def prearm_failures(checks: frozenset[str], mode: Any, ctx: Any) -> list[tuple[MavResult, str]]:
    """The checks of ``checks`` that fail for ``mode`` (a ``Mode``) and ``ctx`` (a
    ``VehicleContext``), each with its result kind and reason."""
    fails: list[tuple[MavResult, str]] = []
    if "nav" in checks and not ctx.nav_fresh:
        fails.append((MavResult.TEMPORARILY_REJECTED, "navigation not fresh"))
    if "escs" in checks and not ctx.escs_reporting:
        fails.append((MavResult.TEMPORARILY_REJECTED, "ESCs not reporting"))
    if "mission" in checks and mode.requires_mission and not ctx.mission_valid:
        fails.append((MavResult.FAILED, f"no valid mission for {mode.name}"))
    return fails


def arming_result(fails: list[tuple[MavResult, str]]) -> MavResult:
    """The ACK for a refused arming: FAILED if any failure is of that kind."""
    return MavResult.FAILED if any(r == MavResult.FAILED for r, _ in fails) else MavResult.TEMPORARILY_REJECTED
