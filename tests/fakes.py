"""Fakes of the seams (``drivers/protocols.py``): a MAVLink link and a CAN bus that keep
what they are sent and receive nothing. ``tests/drivers/test_protocols.py`` checks that they
satisfy the same Protocols as the real objects."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


class RecordingLink:
    """A MAVLink link nobody is on: it keeps what it is sent and receives nothing (a ground
    station that only listens, a navigation link a test feeds by other means)."""

    def __init__(self, system: int = 1, component: int = 1) -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
        self.sent: list = []
        self.stats: dict[str, int] = {}

    def send(self, msg) -> None:
        self.sent.append(msg)

    def send_many(self, msgs) -> None:
        self.sent.extend(msgs)

    def recv(self, timeout_s: float = 0.0):  # noqa: ARG002
        return None

    def close(self) -> None:
        pass

    def texts(self) -> list[str]:
        """The STATUSTEXTs sent, in order."""
        return [m.text for m in self.sent if m.get_type() == "STATUSTEXT"]


class RecordingBus:
    """A CAN bus nobody is on: it keeps the frames it is sent and receives nothing."""

    def __init__(self) -> None:
        self.sent: list = []

    def send(self, msg, timeout: float | None = None) -> None:  # noqa: ARG002
        self.sent.append(msg)

    def recv(self, timeout: float | None = None):  # noqa: ARG002
        return None

    def shutdown(self) -> None:
        pass
