"""The seams between the processes and their hardware, as typed Protocols: a MAVLink link, a
CAN bus, a clock. The real objects (``drivers.mavlink_link.MavlinkLink``, python-can's buses
from ``drivers.can_bus.open_bus``, ``autopilot.clock``'s clocks) and the tests' fakes
(``tests/fakes.py``) satisfy them; ``tests/drivers/test_protocols.py`` checks both, so a fake
cannot drift from what it stands in for; the runners (``autopilot.runner.AutopilotRunner``,
``sitl.runner.SitlRunner``) take their links and clock as these types. They are runtime-checkable: ``isinstance`` checks
that the members exist (not their signatures; a type checker checks those).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class MavlinkPort(Protocol):
    """A MAVLink endpoint as a process uses it: the navigation link, a ground-station link.

    ``mav`` is pymavlink's ``MAVLink`` object of this end (its ``*_encode`` methods build the
    messages to send; its system and component ids are this end's); ``stats`` the link's
    counters (names to integers), reported in the process's JSON.
    """

    mav: Any
    stats: dict[str, int]

    def send(self, msg: Any) -> None:
        """Send one message (a pymavlink ``MAVLink_message``)."""
        ...

    def recv(self, timeout_s: float = 0.0) -> Any | None:
        """The next message accepted, or None when none came within ``timeout_s``."""
        ...


@runtime_checkable
class MavlinkPublisher(Protocol):
    """A MAVLink endpoint that publishes bursts: the SITL's navigation source."""

    mav: Any
    stats: dict[str, int]

    def send(self, msg: Any) -> None:
        """Send one message."""
        ...

    def send_many(self, msgs: Sequence[Any]) -> None:
        """Send several messages in order, in as few writes as the transport allows."""
        ...


@runtime_checkable
class CanPort(Protocol):
    """A CAN bus as the processes use it: python-can's ``BusABC`` interface, reduced to the
    two calls the processes make (frames are ``can.Message``)."""

    def send(self, msg: Any, timeout: float | None = None) -> None:
        """Send one frame."""
        ...

    def recv(self, timeout: float | None = None) -> Any | None:
        """The next frame, or None when none came within ``timeout`` seconds."""
        ...


@runtime_checkable
class Clock(Protocol):
    """The one time source of a run: lockstep on simulated time, or the wall clock.

    ``now()`` is the run's time [s]; ``tick(t_s)`` is the simulator's tick (lockstep: the
    time advances to it; wall clock: ignored); ``receive_timeout(next_deadline_s)`` how long
    [wall s] the loop may wait for input before its next step is due; ``tolerance_s`` how
    early [s] a deadline counts as due (lockstep: half the tick's millisecond; None: the
    schedule's own).
    """

    lockstep: bool
    tolerance_s: float | None

    def now(self) -> float: ...

    def tick(self, t_s: float) -> None: ...

    def receive_timeout(self, next_deadline_s: float) -> float: ...
