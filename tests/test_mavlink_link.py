"""MavlinkLink over loopback UDP (and TCP): exchange, garbage robustness, close."""

from __future__ import annotations

import os
import random
import socket
import time

import pytest

from drivers.mavlink_link import MavlinkLink, free_udp_port

HOST = "127.0.0.1"


def _recv_type(link: MavlinkLink, kind: str, timeout_s: float = 2.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = link.recv(0.05)
        if msg is not None and msg.get_type() == kind:
            return msg
    return None


def _boat_heartbeat(link: MavlinkLink):
    from pymavlink import mavutil

    ml = mavutil.mavlink
    return link.mav.heartbeat_encode(ml.MAV_TYPE_SURFACE_BOAT, ml.MAV_AUTOPILOT_GENERIC,
                                     ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, ml.MAV_STATE_STANDBY)


@pytest.fixture()
def udp_pair():
    port = free_udp_port()
    server = MavlinkLink(f"udpin:{HOST}:{port}", source_system=1, source_component=1)
    client = MavlinkLink(f"udpout:{HOST}:{port}", source_system=255, source_component=190)
    yield server, client, port
    client.close()
    server.close()


def test_env_and_dialect_are_mavlink2_ardupilotmega(udp_pair):
    from pymavlink import mavutil

    server, _, _ = udp_pair
    assert "MAVLINK20" in os.environ
    assert mavutil.current_dialect == "ardupilotmega"
    assert server.connection.WIRE_PROTOCOL_VERSION == "2.0"


def test_udp_exchange_heartbeat_and_global_position_int(udp_pair):
    server, client, _ = udp_pair
    # udpin learns its peer from the first datagram it receives, so the client speaks first
    client.send(_boat_heartbeat(client))
    hb = _recv_type(server, "HEARTBEAT")
    assert hb is not None
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (255, 190)
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 frame marker
    from pymavlink import mavutil
    assert hb.type == mavutil.mavlink.MAV_TYPE_SURFACE_BOAT

    server.send(_boat_heartbeat(server))
    gpi = server.mav.global_position_int_encode(123456, 634305000, 103951000, 5000, 0, 150, -75, 0, 9000)
    server.send(gpi)
    hb2 = _recv_type(client, "HEARTBEAT")
    got = _recv_type(client, "GLOBAL_POSITION_INT")
    assert hb2 is not None and (hb2.get_srcSystem(), hb2.get_srcComponent()) == (1, 1)
    assert got is not None
    assert (got.time_boot_ms, got.lat, got.lon, got.alt, got.vx, got.vy, got.hdg) == \
        (123456, 634305000, 103951000, 5000, 150, -75, 9000)
    assert server.stats["sent"] == 2 and client.stats["received"] == 2
    assert server.stats["bad_data"] == 0 and client.stats["bad_data"] == 0


def test_recv_timeout_returns_none(udp_pair):
    server, _, _ = udp_pair
    t0 = time.monotonic()
    assert server.recv(0.05) is None
    assert 0.04 <= time.monotonic() - t0 < 0.5
    assert server.recv(0.0) is None


def test_1000_garbage_datagrams_are_counted_and_do_not_raise(udp_pair):
    server, client, port = udp_pair
    rng = random.Random(1234)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        sent = 0
        for i in range(1000):
            n = rng.randint(1, 300)
            data = bytearray(rng.getrandbits(8) for _ in range(n))
            if i % 10 == 0:  # make some look like MAVLink 2 / 1 frames with bad contents
                data[0] = 0xFD if i % 20 == 0 else 0xFE
            raw.sendto(bytes(data), (HOST, port))
            sent += 1
            if i % 50 == 49:  # let the receiver keep up (loopback buffers are finite)
                while server.recv(0.0) is not None:
                    pass
        # a valid message after the garbage still gets through
        client.send(_boat_heartbeat(client))
        hb = _recv_type(server, "HEARTBEAT")
        while server.recv(0.01) is not None:
            pass
    assert hb is not None
    assert sent == 1000
    # every garbage datagram yields at least one BAD_DATA (or an unknown-id frame)
    assert server.stats["bad_data"] + server.stats["unknown"] >= 1000
    assert server.stats["received"] == 1
    assert server.stats["io_errors"] == 0


def test_garbage_interleaved_with_valid_messages_loses_none(udp_pair):
    server, client, port = udp_pair
    rng = random.Random(99)
    got = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        for i in range(100):
            # a truncated frame header that pymavlink alone would glue onto the next datagram
            raw.sendto(bytes([0xFD, 200]) + bytes(rng.getrandbits(8) for _ in range(20)), (HOST, port))
            client.send(server.mav.attitude_encode(i, 0.0, 0.0, 0.1 * i, 0.0, 0.0, 0.0))
            msg = _recv_type(server, "ATTITUDE", 1.0)
            if msg is not None and msg.time_boot_ms == i:
                got += 1
    assert got == 100
    assert server.stats["truncated"] >= 99


def test_close_twice_and_context_manager():
    port = free_udp_port()
    with MavlinkLink(f"udpin:{HOST}:{port}") as link:
        assert not link.closed
    assert link.closed
    link.close()
    link.close()
    assert link.recv(0.01) is None
    with pytest.raises(RuntimeError):
        link.send(_boat_heartbeat(link))


def test_send_rejects_unpackable_fields(udp_pair):
    _, client, _ = udp_pair
    bad = client.mav.global_position_int_encode(0, 0, 0, 0, 0, 40000, 0, 0, 0)  # vx > int16
    with pytest.raises(ValueError):
        client.send(bad)


def test_invalid_arguments():
    with pytest.raises(ValueError):
        MavlinkLink("")
    with pytest.raises(ValueError):
        MavlinkLink(f"udpin:{HOST}:{free_udp_port()}", source_system=256)


def test_tcp_exchange():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        port = s.getsockname()[1]
    with MavlinkLink(f"tcpin:{HOST}:{port}") as server, \
            MavlinkLink(f"tcp:{HOST}:{port}", source_system=255, source_component=190) as client:
        client.send(_boat_heartbeat(client))
        hb = _recv_type(server, "HEARTBEAT")
        assert hb is not None and hb.get_srcSystem() == 255
        server.send(_boat_heartbeat(server))
        assert _recv_type(client, "HEARTBEAT") is not None
