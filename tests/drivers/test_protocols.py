"""The seams (``drivers/protocols.py``): the real MAVLink link, CAN bus and clocks satisfy
them, and so do the fakes the tests put in their place (``tests/fakes.py``)."""

from __future__ import annotations

import inspect
import uuid

import pytest

from autopilot.clock import LockstepClock, WallClock
from drivers.can_bus import CanConfig, open_bus
from drivers.mavlink_link import MavlinkLink, free_udp_port
from drivers.protocols import CanPort, Clock, MavlinkPort, MavlinkPublisher
from fakes import RecordingBus, RecordingLink

PROTOCOLS = (MavlinkPort, MavlinkPublisher, CanPort, Clock)


@pytest.fixture()
def link():
    real = MavlinkLink(f"udpin:127.0.0.1:{free_udp_port()}", source_system=1, source_component=1)
    yield real
    real.close()


@pytest.fixture()
def bus():
    b = open_bus(CanConfig("virtual", f"protocols-{uuid.uuid4().hex}"))
    yield b
    b.shutdown()


def test_the_real_mavlink_link_is_both_kinds_of_port(link):
    assert isinstance(link, MavlinkPort) and isinstance(link, MavlinkPublisher)


def test_the_real_can_bus_is_a_can_port(bus):
    assert isinstance(bus, CanPort)


@pytest.mark.parametrize("clock", [LockstepClock(), WallClock(2.0)], ids=["lockstep", "wall"])
def test_the_clocks_are_clocks(clock):
    assert isinstance(clock, Clock)


def test_the_fakes_satisfy_the_seams_they_stand_in_for():
    assert isinstance(RecordingLink(), MavlinkPort) and isinstance(RecordingLink(), MavlinkPublisher)
    assert isinstance(RecordingBus(), CanPort)


def test_a_fake_missing_a_member_fails():
    class NoRecv:
        mav, stats = None, {}

        def send(self, msg) -> None: ...

    assert not isinstance(NoRecv(), MavlinkPort) and not isinstance(object(), CanPort)


def _params(fn) -> list[tuple[str, object]]:
    return [(p.name, p.default) for p in list(inspect.signature(fn).parameters.values())[1:]]


@pytest.mark.parametrize("proto", PROTOCOLS, ids=lambda p: p.__name__)
def test_the_signatures_match(proto, link, bus):
    """isinstance checks only that the members exist: the methods' parameter names and
    defaults are compared here, for every object that stands for the seam."""
    objects = {
        MavlinkPort: (link, RecordingLink()),
        MavlinkPublisher: (link, RecordingLink()),
        CanPort: (bus, RecordingBus()),
        Clock: (LockstepClock(), WallClock()),
    }[proto]
    methods = [n for n, v in vars(proto).items() if inspect.isfunction(v) and not n.startswith("_")]
    assert methods
    for obj in objects:
        for name in methods:
            want = _params(getattr(proto, name))
            bound = inspect.signature(getattr(obj, name)).parameters.values()
            got = [(p.name, p.default) for p in bound][: len(want)]  # further optional ones allowed
            assert got == want, f"{type(obj).__name__}.{name}{got} is not {proto.__name__}.{name}{want}"
