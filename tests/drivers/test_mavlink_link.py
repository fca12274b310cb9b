"""MavlinkLink over loopback UDP (and TCP): exchange, garbage robustness, close."""

from __future__ import annotations

import os
import random
import socket
import time

import pytest

from drivers.can_bus import find_free_port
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


def _drain(link: MavlinkLink) -> None:
    """Read until the link's socket is empty (and nothing is left decoded)."""
    import select

    while select.select([link], [], [], 0.0)[0] or link.pending():
        link.recv(0.0)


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
            if i % 50 == 49:  # let the receiver keep up (loopback buffers are finite): drain the socket
                _drain(server)   # (recv(0.0) alone stops after DRAIN_LIMIT_S of garbage on a busy machine)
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
    port = find_free_port(HOST)
    with MavlinkLink(f"tcpin:{HOST}:{port}") as server, \
            MavlinkLink(f"tcp:{HOST}:{port}", source_system=255, source_component=190) as client:
        client.send(_boat_heartbeat(client))
        hb = _recv_type(server, "HEARTBEAT")
        assert hb is not None and hb.get_srcSystem() == 255
        server.send(_boat_heartbeat(server))
        assert _recv_type(client, "HEARTBEAT") is not None


# --- the single-frame datagram fast path equals pymavlink's parse_char -------------------------

import struct  # noqa: E402

from pymavlink import mavutil  # noqa: E402


def _frame(ml, msgid: int, payload: bytes, *, seq=0, sysid=1, compid=1, v1=False, incompat=0, signature=b"",
           crc_extra=None, bad_crc=False) -> bytes:
    """A MAVLink frame built by hand (the test's oracle input, not pymavlink's packer)."""
    if v1:
        header = bytes([0xFE, len(payload), seq, sysid, compid, msgid & 0xFF])
    else:
        header = bytes([0xFD, len(payload), incompat, 0, seq, sysid, compid]) + struct.pack("<I", msgid)[:3]
    if crc_extra is None:
        crc_extra = ml.mavlink_map[msgid].crc_extra if msgid in ml.mavlink_map else 0
    crc = ml.x25crc(header[1:] + payload + bytes([crc_extra])).crc
    if bad_crc:
        crc ^= 0x5A5A
    return header + payload + struct.pack("<H", crc) + signature


def _norm(x, depth=0):
    """Values for comparison: floats by their bits, objects by their attributes."""
    if isinstance(x, float):
        return ("f", struct.pack("<d", x))
    if isinstance(x, (list, tuple)):
        return type(x), [_norm(v, depth + 1) for v in x]
    if isinstance(x, dict):
        return {k: _norm(v, depth + 1) for k, v in x.items()}
    if isinstance(x, (bytes, bytearray)):
        return type(x), bytes(x)
    if hasattr(x, "__dict__") and depth < 3:
        return type(x), _norm(vars(x), depth + 1)
    return x


def _parser_state(mav):
    return (bytes(mav.buf[mav.buf_index:]), mav.expected_length, mav.have_prefix_error, mav.total_bytes_received,
            mav.total_packets_received, mav.total_receive_errors, mav.signing.sig_count)


def _datagrams(rng, ml):
    ids = sorted(ml.mavlink_map)
    hot = [ml.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, ml.MAVLINK_MSG_ID_ATTITUDE, ml.MAVLINK_MSG_ID_HIGHRES_IMU,
           ml.MAVLINK_MSG_ID_SYSTEM_TIME, ml.MAVLINK_MSG_ID_HEARTBEAT]
    for msgid in ids + hot * 50:
        size = ml.mavlink_map[msgid].unpacker.size
        payload = bytes(rng.getrandbits(8) for _ in range(size))
        kw = dict(seq=rng.randrange(256), sysid=rng.randrange(256), compid=rng.randrange(256))
        yield _frame(ml, msgid, payload, **kw)
        yield _frame(ml, msgid, payload.rstrip(b"\x00")[: rng.randrange(1, size + 1)] or b"\x00", **kw)  # trimmed
        k = rng.random()
        if k < 0.1:
            yield _frame(ml, msgid, payload, bad_crc=True, **kw)
        elif k < 0.2 and msgid < 256:
            yield _frame(ml, msgid, payload, v1=True, **kw)
        elif k < 0.25:
            yield _frame(ml, msgid, payload, incompat=1, signature=bytes(rng.getrandbits(8) for _ in range(13)), **kw)
        elif k < 0.3:
            yield _frame(ml, msgid, payload, incompat=rng.choice([2, 3, 0x80]), **kw)
        elif k < 0.35:
            yield _frame(ml, msgid, payload, **kw) + _frame(ml, rng.choice(hot), bytes(8), **kw)  # two frames
        elif k < 0.4:
            f = _frame(ml, msgid, payload, **kw)
            yield f[: rng.randrange(1, len(f))] if rng.random() < 0.5 else f + bytes([rng.getrandbits(8)])
        elif k < 0.45:
            yield _frame(ml, rng.randrange(1 << 24), payload, **kw)  # unknown id (most likely)
        elif k < 0.5:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 40)))
        elif k < 0.52:
            yield bytes([rng.choice([0xFD, 0xFE])]) + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 4)))


@pytest.fixture()
def parsers():
    """A link, and two robust pymavlink parsers: the reference and the link's."""
    ml = mavutil.mavlink
    ref, fast = ml.MAVLink(None), ml.MAVLink(None)
    ref.robust_parsing = fast.robust_parsing = True
    with MavlinkLink(f"udpin:{HOST}:{free_udp_port()}") as link:
        yield link, ref, fast


def test_split_datagram_equals_parse_char(parsers):
    """A datagram of several frames (the SITL's burst) cut by the link and decoded frame by
    frame gives parse_char's messages and parser state; anything but clean frames is left
    to parse_char (None)."""
    ml = mavutil.mavlink
    rng = random.Random(0xFE)
    link, ref, fast = parsers
    singles = [d for d in _datagrams(rng, ml) if d]
    split = 0
    for i in range(3000):
        data = b"".join(rng.choice(singles) for _ in range(rng.randint(1, 6))) if i else singles[0]
        got = link._split_datagram(fast, data)
        if got is None:
            continue
        want = [ref.parse_char(data)]
        while want[-1] is not None:
            want.append(ref.parse_char(b""))
        assert [_norm(m) for m in got] == [_norm(m) for m in want[:-1]], data.hex()
        assert _parser_state(fast) == _parser_state(ref), data.hex()
        split += 1
    assert split > 500 and ref.total_receive_errors > 0 and ref.signing.sig_count > 0


def test_accept_only_skips_frames_before_decoding_and_a_selector_waits_on_the_link(udp_pair):
    import selectors

    server, client, port = udp_pair
    enc = client.mav
    burst = [enc.heartbeat_encode(6, 8, 0, 0, 4), enc.attitude_encode(1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
             enc.param_request_list_encode(1, 1), enc.system_time_encode(0, 20)]
    with pytest.raises(ValueError, match="NOT_A_MESSAGE"):
        server.accept_only(["ATTITUDE", "NOT_A_MESSAGE"])
    server.accept_only(["ATTITUDE", "SYSTEM_TIME"])
    with selectors.DefaultSelector() as sel:
        sel.register(server, selectors.EVENT_READ)
        assert sel.select(0.05) == [] and not server.pending()
        client.send_many(burst)                       # one datagram of four frames
        assert [k.fileobj for k, _ in sel.select(2.0)] == [server]
        got = [server.recv(0.0).get_type()]
        assert server.pending() and sel.select(0.0) == []   # the rest is decoded, the socket empty
        got.append(server.recv(0.0).get_type())
    assert got == ["ATTITUDE", "SYSTEM_TIME"] and server.recv(0.0) is None and not server.pending()
    assert server.stats["filtered"] == 2 and server.stats["received"] == 2 and server.stats["bad_data"] == 0
    client.send(burst[2])                              # a datagram of a filtered frame only
    assert server.recv(0.2) is None and server.stats["filtered"] == 3
    server.accept_only(None)
    client.send_many(burst)
    assert [_recv_type(server, k, 1.0).get_type() for k in ("HEARTBEAT", "ATTITUDE")] == ["HEARTBEAT", "ATTITUDE"]


def test_without_bookkeeping_the_messages_are_the_same():
    """bookkeeping=False skips pymavlink's post_message: the same messages, no per-system state."""
    port = free_udp_port()
    with MavlinkLink(f"udpin:{HOST}:{port}", bookkeeping=False) as lean, \
            MavlinkLink(f"udpout:{HOST}:{port}", source_system=7, source_component=220) as tx:
        tx.send_many([tx.mav.attitude_encode(5, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0), tx.mav.system_time_encode(0, 5)])
        got = [_recv_type(lean, "ATTITUDE"), lean.recv(0.5)]
        assert [m.get_type() for m in got] == ["ATTITUDE", "SYSTEM_TIME"] and got[0].time_boot_ms == 5
        assert got[0].get_srcSystem() == 7 and lean.connection.sysid_state.get(7) is None


def test_recv_blocks_on_the_socket_until_its_deadline(udp_pair):
    """recv(timeout) waits on the socket, not in a polling loop: a silent half second costs
    (almost) no CPU, and a message that comes ends the wait at once."""
    import threading

    server, client, port = udp_pair
    c0, t0 = time.process_time(), time.monotonic()
    assert server.recv(0.5) is None
    assert time.monotonic() - t0 >= 0.5 and time.process_time() - c0 < 0.05
    threading.Timer(0.1, lambda: client.send(client.mav.system_time_encode(0, 1))).start()
    t0 = time.monotonic()
    msg = server.recv(5.0)
    assert msg is not None and msg.get_type() == "SYSTEM_TIME" and time.monotonic() - t0 < 2.0


def test_split_datagram_leaves_a_parser_with_a_callback_or_strict_parsing_to_parse_char():
    ml = mavutil.mavlink
    enc = ml.MAVLink(None, srcSystem=3, srcComponent=4)
    data = enc.attitude_encode(7, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0).pack(enc)
    with MavlinkLink(f"udpin:{HOST}:{free_udp_port()}") as link:
        mav = ml.MAVLink(None)
        mav.robust_parsing = True
        assert [m.time_boot_ms for m in link._split_datagram(mav, data)] == [7]
        mav.set_callback(lambda m: None)
        assert link._split_datagram(mav, data) is None
        assert link._split_datagram(ml.MAVLink(None), data) is None   # strict: parse_char raises on garbage


def test_two_frames_in_one_datagram_and_connection_bookkeeping(udp_pair):
    server, client, port = udp_pair
    enc = client.mav
    frames = enc.attitude_encode(1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0).pack(enc)
    frames += enc.system_time_encode(0, 1234).pack(enc)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.sendto(frames, (HOST, port))
        first = _recv_type(server, "ATTITUDE")
        second = server.recv(0.5)
    assert first is not None and second is not None and second.get_type() == "SYSTEM_TIME"
    assert server.stats["received"] == 2 and server.stats["bad_data"] == 0
    conn = server.connection
    seen = conn.sysid_state[255].messages  # pymavlink's post_message ran (the client is system 255)
    assert set(seen) >= {"ATTITUDE", "SYSTEM_TIME"} and conn.last_seq[(255, 190)] == second.get_seq()
    assert conn.mav.total_packets_received == 2 and len(conn.clients) == 1
    client.send(enc.attitude_encode(2, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0))
    msg = _recv_type(server, "ATTITUDE")
    assert msg.time_boot_ms == 2 and seen["ATTITUDE"] is msg and msg._timestamp > 0
    assert conn.mav.total_packets_received == 3 and conn.mav.buf_len() == 0


def test_signing_refuses_unsigned_and_wrongly_signed_state_changes():
    from autopilot.gcs.vehicle import requires_signature
    from drivers.mavlink_link import passphrase_key

    port = free_udp_port()
    key = passphrase_key("sea trial")
    with MavlinkLink(f"udpin:127.0.0.1:{port}") as boat, \
            MavlinkLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190) as gcs:
        boat.enable_signing(key, requires_signature)
        assert boat.signing

        def deliver(msg):
            gcs.send(msg)
            got = []
            t0 = time.monotonic()
            while time.monotonic() - t0 < 0.3:
                m = boat.recv(0.05)
                if m is not None:
                    got.append(m.get_type())
            return got

        set_msg = lambda: gcs.mav.param_set_encode(1, 1, b"ASMC_LAMBDA", 3.0, 9)  # noqa: E731
        assert deliver(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4)) == ["HEARTBEAT"]   # unsigned, harmless: in
        assert deliver(set_msg()) == []                                              # unsigned state change: out
        gcs.enable_signing(passphrase_key("wrong"))
        assert deliver(set_msg()) == []                                              # wrong key: out
        gcs.enable_signing(key)
        assert deliver(set_msg()) == ["PARAM_SET"]                                  # signed: in
        assert boat.stats["bad_data"] >= 2
