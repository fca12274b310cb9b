"""DroneCAN codec: round trips, wire-format cross-checks against the dronecan stack, fuzzing."""

from __future__ import annotations

import math
import random
import time
import uuid
import warnings

import can
import dronecan
import pytest
from dronecan.transport import Frame, Transfer

from drivers.can_bus import CanConfig, open_bus
from drivers.dronecan_codec import (
    DEFAULT_RAW_COMMAND_PRIORITY,
    ESC_STATUS_DTID,
    EVENT_COUNTERS,
    FRAME_DISPOSITIONS,
    NODE_STATUS_DTID,
    RAW_COMMAND_DTID,
    Decoder,
    EscStatus,
    NodeStatus,
    RawCommand,
    TransferIdCounter,
    encode_esc_status,
    encode_node_status,
    encode_raw_command,
)

uavcan = dronecan.uavcan


def feed_all(decoder: Decoder, frames, now_s=None):
    """Feed frames; return the decoded messages (Nones dropped)."""
    out = [decoder.feed(f, now_s) for f in frames]
    return [m for m in out if m is not None]


def decode_one(frames):
    decoded = feed_all(Decoder(), frames)
    assert len(decoded) == 1, decoded
    return decoded[0]


def dispositions_add_up(decoder: Decoder) -> bool:
    stats = decoder.stats
    return stats["frames"] == sum(stats[k] for k in FRAME_DISPOSITIONS)


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """Independent CRC-16-CCITT (poly 0x1021, init 0xFFFF, no reflection), for the cross-check."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def float16(x: float) -> float:
    import struct

    return struct.unpack("<e", struct.pack("<e", x))[0]


# --- wire layout, independent of dronecan ----------------------------------------------------


def test_can_id_layout_and_tail_byte():
    (frame,) = encode_raw_command([8191], source_node_id=10, transfer_id=5, priority=7)
    assert frame.is_extended_id and not frame.is_remote_frame and not frame.is_fd
    assert frame.arbitration_id == (7 << 24) | (1030 << 8) | (0 << 7) | 10
    # int14 8191 = 0x1FFF little endian, last byte's 6 bits left-aligned (libcanard): FF 7C.
    assert bytes(frame.data) == bytes([0xFF, 0x7C, 0xC0 | 5])  # start|end, toggle 0, tid 5
    assert frame.dlc == 3


def test_node_status_golden_bytes():
    (frame,) = encode_node_status(100, health=1, mode=0, vendor_specific_status_code=0xBEEF,
                                  source_node_id=20, transfer_id=0)
    assert frame.arbitration_id == (24 << 24) | (341 << 8) | 20
    # uptime u32 LE | health(2) mode(3) sub_mode(3) MSB first | vendor u16 LE | tail
    assert bytes(frame.data).hex() == "64000000" "40" "efbe" "c0"


@pytest.mark.parametrize("dtype", [uavcan.equipment.esc.RawCommand, uavcan.equipment.esc.Status,
                                   uavcan.protocol.NodeStatus])
def test_transfer_crc_is_ccitt_seeded_with_the_signature(dtype):
    assert crc16_ccitt(b"123456789") == 0x29B1
    signature = dtype.get_data_type_signature().to_bytes(8, "little")
    assert crc16_ccitt(signature) == dtype.base_crc


def test_multi_frame_crc_and_toggles_match_the_spec():
    frames = encode_esc_status(3, 1234, 24.5, 12.25, 300.0, 55, 7, source_node_id=20, transfer_id=9)
    assert [f.dlc for f in frames] == [8, 8, 3]
    tails = [f.data[-1] for f in frames]
    assert tails == [0x80 | 9, 0x20 | 9, 0x40 | 9]  # start; toggle; end (toggle back to 0)
    stream = b"".join(bytes(f.data[:-1]) for f in frames)
    crc, payload = stream[0] | (stream[1] << 8), stream[2:]
    assert len(payload) == 14  # 110 bits
    signature = uavcan.equipment.esc.Status.get_data_type_signature().to_bytes(8, "little")
    assert crc == crc16_ccitt(signature + payload)


# --- round trips ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cmds, n_frames",
    [
        ([8191], 1),
        ([-8191, 0], 1),
        ([-8191, 0, 8191, 1234], 1),
        ([-8191, 0, 8191, 1, -1, 4096, -4096, 7], 3),
        ([(-1) ** i * i * 431 for i in range(20)], 6),
    ],
)
def test_raw_command_round_trip(cmds, n_frames):
    frames = encode_raw_command(cmds, source_node_id=11, transfer_id=17)
    assert len(frames) == n_frames
    msg = decode_one(frames)
    assert isinstance(msg, RawCommand) and msg.kind == "raw_command"
    assert msg.cmd == tuple(cmds)
    assert (msg.source_node_id, msg.transfer_id, msg.priority) == (11, 17, DEFAULT_RAW_COMMAND_PRIORITY)


def test_raw_command_clamps_and_rounds():
    msg = decode_one(encode_raw_command([9000, -9000, 8191.4, -0.6, 1e9], 1, 0))
    assert msg.cmd == (8191, -8191, 8191, -1, 8191)


@pytest.mark.parametrize("bad", [[float("nan")], [0, float("inf")], [-math.inf], [], list(range(21)), ["x"]])
def test_raw_command_rejects(bad):
    with pytest.raises(ValueError):
        encode_raw_command(bad, 1, 0)


@pytest.mark.parametrize("kwargs", [dict(source_node_id=0), dict(source_node_id=128), dict(transfer_id=32),
                                    dict(transfer_id=-1), dict(priority=32), dict(source_node_id=True)])
def test_header_fields_are_checked(kwargs):
    args = dict(source_node_id=1, transfer_id=0) | kwargs
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        encode_raw_command([0], **args)


def test_esc_status_round_trip_exact_values():
    frames = encode_esc_status(esc_index=3, rpm=-1234, voltage=24.5, current=12.25, temperature_K=300.0,
                               power_rating_pct=55, error_count=70000, source_node_id=20, transfer_id=31)
    assert len(frames) == 3
    msg = decode_one(frames)
    assert msg == EscStatus(source_node_id=20, transfer_id=31, priority=msg.priority, timestamp_s=0.0,
                            esc_index=3, rpm=-1234, voltage=24.5, current=12.25, temperature_K=300.0,
                            power_rating_pct=55, error_count=70000)
    assert msg.kind == "esc_status"


def test_esc_status_float16_precision_and_saturation():
    rng = random.Random(7)
    for _ in range(200):
        v, i, t = rng.uniform(0, 60), rng.uniform(-200, 200), rng.uniform(250, 400)
        msg = decode_one(encode_esc_status(rng.randrange(32), rng.randrange(-(1 << 17), 1 << 17), v, i, t,
                                           rng.randrange(128), rng.randrange(1 << 32), 5, rng.randrange(32)))
        for sent, got in ((v, msg.voltage), (i, msg.current), (t, msg.temperature_K)):
            assert abs(got - sent) <= abs(sent) * 2**-11 + 1e-7
            assert got == pytest.approx(float16(sent), abs=abs(sent) * 2**-10)
    msg = decode_one(encode_esc_status(0, 10**9, 1e6, -1e6, 0.0, 1000, 2**40, 5, 0))
    assert (msg.rpm, msg.voltage, msg.current, msg.power_rating_pct, msg.error_count) == (
        (1 << 17) - 1, 65504.0, -65504.0, 127, 2**32 - 1)


@pytest.mark.parametrize("kwargs", [dict(esc_index=32), dict(voltage=float("nan")), dict(current=math.inf),
                                    dict(temperature_K=float("nan")), dict(error_count=1.5), dict(rpm="fast")])
def test_esc_status_rejects(kwargs):
    args = dict(esc_index=0, rpm=0, voltage=12.0, current=0.0, temperature_K=300.0, power_rating_pct=0,
                error_count=0, source_node_id=5, transfer_id=0) | kwargs
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        encode_esc_status(**args)


def test_node_status_round_trip():
    frames = encode_node_status(uptime_sec=123456, health=2, mode=3, vendor_specific_status_code=0xABCD,
                                source_node_id=127, transfer_id=4, sub_mode=5)
    assert len(frames) == 1
    msg = decode_one(frames)
    assert isinstance(msg, NodeStatus) and msg.kind == "node_status"
    assert (msg.uptime_sec, msg.health, msg.mode, msg.sub_mode, msg.vendor_specific_status_code) == (
        123456, 2, 3, 5, 0xABCD)
    assert (msg.source_node_id, msg.transfer_id) == (127, 4)


@pytest.mark.parametrize("kwargs", [dict(health=4), dict(mode=8), dict(uptime_sec=-1), dict(sub_mode=-1),
                                    dict(vendor_specific_status_code=1 << 16), dict(uptime_sec=1.5)])
def test_node_status_rejects(kwargs):
    args = dict(uptime_sec=0, health=0, mode=0, vendor_specific_status_code=0, source_node_id=1,
                transfer_id=0) | kwargs
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        encode_node_status(**args)


def test_transfer_id_counter_wraps_per_type():
    ids = TransferIdCounter()
    assert [ids.next(RAW_COMMAND_DTID) for _ in range(33)] == list(range(32)) + [0]
    assert ids.next(NODE_STATUS_DTID) == 0


# --- cross-checks with the dronecan stack ------------------------------------------------------


def to_dronecan_transfer(frames) -> Transfer:
    transfer = Transfer()
    transfer.from_frames([Frame(f.arbitration_id, f.data) for f in frames])
    return transfer


def test_dronecan_parser_accepts_our_frames():
    t = to_dronecan_transfer(encode_raw_command([-8191, 0, 8191, 1, 2, 3, 4, 5], 10, 3, priority=0))
    assert list(t.payload.cmd) == [-8191, 0, 8191, 1, 2, 3, 4, 5]
    assert (t.source_node_id, t.transfer_id, t.transfer_priority, t.data_type_id) == (10, 3, 0, 1030)
    t = to_dronecan_transfer(encode_esc_status(3, 1234, 24.5, 12.25, 300.0, 55, 7, 20, 5))
    p = t.payload
    assert (p.esc_index, p.rpm, p.voltage, p.current, p.temperature, p.power_rating_pct, p.error_count) == (
        3, 1234, 24.5, 12.25, 300.0, 55, 7)
    t = to_dronecan_transfer(encode_node_status(99, 1, 2, 77, 30, 6))
    assert (t.payload.uptime_sec, t.payload.health, t.payload.mode, t.payload.vendor_specific_status_code) == (
        99, 1, 2, 77)


def test_decoder_reads_dronecan_transfer_frames():
    def frames_of(payload, **kw):
        transfer = Transfer(payload=payload, **kw)
        return [can.Message(arbitration_id=f.message_id, data=f.bytes, is_extended_id=True)
                for f in transfer.to_frames()]

    msg = decode_one(frames_of(uavcan.equipment.esc.RawCommand(cmd=list(range(-10, 10))),
                               source_node_id=3, transfer_id=30, transfer_priority=1))
    assert msg.cmd == tuple(range(-10, 10)) and (msg.source_node_id, msg.transfer_id, msg.priority) == (3, 30, 1)


@pytest.fixture
def dronecan_node_on_virtual_bus(request):
    """A real dronecan node (its python-can driver) and one of our buses on a fresh virtual channel."""
    channel = f"dronecan-{uuid.uuid4().hex}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # dronecan's driver passes bustype=
        node = dronecan.make_node(channel, bustype="virtual", bitrate=1_000_000, node_id=42)
    request.addfinalizer(node.close)
    bus = open_bus(CanConfig("virtual", channel))
    request.addfinalizer(bus.shutdown)
    return node, bus


def spin_until(node, predicate, timeout_s=2.0):
    """Poll the node with spin(0): dronecan's python-can driver passes receive timeouts in ms
    to python-can (seconds), so spin(t > 0) on an idle bus blocks ~1000x longer than asked."""
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        node.spin(0)
        time.sleep(0.001)
    return predicate()


def test_dronecan_node_receives_our_frames(dronecan_node_on_virtual_bus):
    node, bus = dronecan_node_on_virtual_bus
    got = []
    for dtype in (uavcan.equipment.esc.RawCommand, uavcan.equipment.esc.Status, uavcan.protocol.NodeStatus):
        node.add_handler(dtype, lambda e: got.append(e))
    frames = (encode_raw_command([-8191, 0, 8191, 100, -100, 5, 6, 7], 10, 3)
              + encode_raw_command([1, 2], 10, 4)
              + encode_esc_status(2, -777, 14.75, 3.5, 301.0, 40, 2, 11, 0)
              + encode_node_status(55, 0, 0, 9, 11, 1))
    for frame in frames:
        bus.send(frame)
    assert spin_until(node, lambda: len(got) >= 4), got
    raw8, raw2, status, node_status = got[:4]
    assert list(raw8.message.cmd) == [-8191, 0, 8191, 100, -100, 5, 6, 7]
    assert (raw8.transfer.source_node_id, raw8.transfer.transfer_id) == (10, 3)
    assert list(raw2.message.cmd) == [1, 2]
    m = status.message
    assert (m.esc_index, m.rpm, m.voltage, m.current, m.temperature, m.power_rating_pct, m.error_count) == (
        2, -777, 14.75, 3.5, 301.0, 40, 2)
    assert (node_status.message.uptime_sec, node_status.message.vendor_specific_status_code) == (55, 9)


def test_decoder_reads_dronecan_node_broadcasts(dronecan_node_on_virtual_bus):
    node, bus = dronecan_node_on_virtual_bus
    node.broadcast(uavcan.equipment.esc.RawCommand(cmd=[8191, -8191, 0, 42, 1, 2, 3, 4]))
    node.broadcast(uavcan.equipment.esc.Status(esc_index=7, rpm=-500, voltage=12.0, current=1.5,
                                               temperature=310.0, power_rating_pct=10, error_count=3))
    node.broadcast(uavcan.protocol.NodeStatus(uptime_sec=5, health=1, mode=2, vendor_specific_status_code=3))
    decoder, decoded = Decoder(), []
    deadline = time.monotonic() + 2.0
    while len(decoded) < 3 and time.monotonic() < deadline:
        frame = bus.recv(timeout=0.05)
        if frame is not None and (msg := decoder.feed(frame)) is not None:
            decoded.append(msg)
    by_kind = {m.kind: m for m in decoded}
    assert by_kind["raw_command"].cmd == (8191, -8191, 0, 42, 1, 2, 3, 4)
    assert by_kind["raw_command"].source_node_id == 42
    s = by_kind["esc_status"]
    assert (s.esc_index, s.rpm, s.voltage, s.current, s.temperature_K, s.power_rating_pct, s.error_count) == (
        7, -500, 12.0, 1.5, 310.0, 10, 3)
    n = by_kind["node_status"]
    assert (n.uptime_sec, n.health, n.mode, n.vendor_specific_status_code) == (5, 1, 2, 3)
    assert decoder.stats["crc_error"] == 0 and dispositions_add_up(decoder)


# --- the decoder's rejections ------------------------------------------------------------------


def msg_like(frame: can.Message, **changes) -> can.Message:
    fields = dict(arbitration_id=frame.arbitration_id, data=bytes(frame.data), is_extended_id=True,
                  timestamp=frame.timestamp)
    fields.update(changes)
    return can.Message(**fields)


def status_frames(transfer_id=0, node=20):
    return encode_esc_status(1, 100, 12.0, 1.0, 300.0, 5, 0, node, transfer_id)


@pytest.mark.parametrize(
    "frame, counter",
    [
        (can.Message(arbitration_id=0x123, data=b"\xc0", is_extended_id=False), "standard_id"),
        (can.Message(arbitration_id=0x704060A, is_error_frame=True, data=b""), "error_frame"),
        (can.Message(arbitration_id=0x704060A, is_remote_frame=True, dlc=3), "remote_frame"),
        (can.Message(arbitration_id=0x704060A, data=b"\xc0", is_fd=True), "fd_frame"),
        (can.Message(arbitration_id=0x704060A, data=b""), "malformed"),
        (can.Message(arbitration_id=0x704060A, data=b"\x00\xc0", dlc=8), "malformed"),
        (can.Message(arbitration_id=0x704060A, data=bytes(9)), "malformed"),
        (can.Message(arbitration_id=0x3FFFFFFF, data=b"\xc0"), "malformed"),
        (can.Message(arbitration_id=(7 << 24) | (1234 << 8) | 10, data=b"\xc0"), "unknown_type"),
        (can.Message(arbitration_id=(7 << 24) | (1 << 16) | (1 << 15) | (5 << 8) | 0x80 | 10, data=b"\xc0"),
         "service_frame"),
        (can.Message(arbitration_id=(7 << 24) | (1030 << 8) | 0, data=b"\xc0"), "anonymous"),
        (can.Message(arbitration_id=0x704060A, data=b"\x01\xc0"), "bad_length"),  # 1 byte: no int14 count
        (can.Message(arbitration_id=0x704060A, data=b"\x00\x00\xe0"), "bad_toggle"),  # start with toggle set
        (can.Message(arbitration_id=0x704060A, data=b"\x00\x00\x40"), "unexpected_frame"),  # end, no start
        (None, "not_a_message"),
        (b"\x07\x04\x06\x0a", "not_a_message"),
    ],
)
def test_rejected_frames_are_counted(frame, counter):
    decoder = Decoder()
    assert decoder.feed(frame) is None
    assert decoder.stats[counter] == 1 and decoder.stats["frames"] == 1
    assert dispositions_add_up(decoder)


def test_crc_error():
    frames = status_frames()
    bad = msg_like(frames[1], data=bytes([frames[1].data[0] ^ 0x01]) + bytes(frames[1].data[1:]))
    decoder = Decoder()
    assert feed_all(decoder, [frames[0], bad, frames[2]]) == []
    assert decoder.stats["crc_error"] == 1
    assert decoder.pending_transfers == 0


def test_missing_middle_frame_is_a_toggle_error_then_expires():
    frames = status_frames()
    decoder = Decoder(transfer_timeout_s=0.5)
    assert feed_all(decoder, [frames[0], frames[2]], now_s=0.0) == []
    assert decoder.stats["bad_toggle"] == 1 and decoder.pending_transfers == 1
    assert decoder.expire(now_s=1.0) == 1 and decoder.stats["expired"] == 1
    assert decoder.pending_transfers == 0


def test_duplicated_frame_is_ignored_like_libcanard():
    f = status_frames()
    decoder = Decoder()
    (msg,) = feed_all(decoder, [f[0], f[1], f[1], f[2]])
    assert msg.rpm == 100 and decoder.stats["bad_toggle"] == 1


def test_stale_partial_transfer_expires_by_frame_timestamps():
    f = [msg_like(frame, timestamp=t) for frame, t in zip(status_frames(), (10.0, 10.1, 12.0))]
    decoder = Decoder(transfer_timeout_s=1.0)
    assert feed_all(decoder, f) == []
    assert decoder.stats["expired"] == 1 and decoder.stats["unexpected_frame"] == 1


def test_new_start_restarts_and_interleaved_nodes_reassemble_separately():
    a, b = status_frames(transfer_id=1, node=20), status_frames(transfer_id=1, node=21)
    decoder = Decoder()
    decoded = feed_all(decoder, [a[0], b[0], a[1], b[1], a[0], a[1], b[2], a[2]])
    assert [m.source_node_id for m in decoded] == [21, 20]
    assert decoder.stats["restarted"] == 1


def test_wrong_transfer_id_or_priority_in_continuation():
    f = status_frames(transfer_id=3)
    other_tid = msg_like(f[1], data=bytes(f[1].data[:-1]) + bytes([(f[1].data[-1] & 0xE0) | 4]))
    other_prio = msg_like(f[1], arbitration_id=f[1].arbitration_id ^ (1 << 24))
    decoder = Decoder()
    assert feed_all(decoder, [f[0], other_tid, other_prio]) == []
    assert decoder.stats["unexpected_frame"] == 2
    (msg,) = feed_all(decoder, [f[1], f[2]])  # the real transfer still completes
    assert msg.transfer_id == 3


def test_short_frame_inside_a_transfer_is_malformed():
    f = status_frames()
    decoder = Decoder()
    assert feed_all(decoder, [f[0], msg_like(f[1], data=bytes(f[1].data[3:])), f[2]]) == []
    assert decoder.stats["malformed"] == 1 and decoder.pending_transfers == 0


def test_overlong_transfer_is_dropped():
    first, *rest = encode_raw_command(list(range(20)), 10, 0)  # 35 bytes: the longest RawCommand
    middle = rest[0]
    decoder = Decoder()
    frames = [first] + [msg_like(middle, data=bytes(middle.data[:-1]) + bytes([(i % 2) << 5]))
                        for i in range(1, 8)]
    assert feed_all(decoder, frames) == []
    assert decoder.stats["too_long"] == 1 and decoder.pending_transfers == 0


# --- fuzz ----------------------------------------------------------------------------------------


def test_fuzz_never_raises_counts_everything_and_recovers():
    rng = random.Random(0xD20CA)
    valid = [
        encode_raw_command([rng.randrange(-8191, 8192) for _ in range(n)], rng.randrange(1, 128), tid)
        for tid, n in enumerate((1, 2, 4, 5, 8, 13, 20))
    ] + [status_frames(transfer_id=t, node=rng.randrange(1, 128)) for t in range(4)] + [
        encode_node_status(rng.randrange(1 << 32), 0, 0, 0, rng.randrange(1, 128), t) for t in range(3)
    ]
    known_ids = [RAW_COMMAND_DTID, ESC_STATUS_DTID, NODE_STATUS_DTID]

    def random_frame():
        kind = rng.random()
        if kind < 0.01:
            return rng.choice([None, 42, b"\x00\xc0", "frame"])
        if kind < 0.35:  # anything at all
            data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 10)))
            return can.Message(
                arbitration_id=rng.getrandbits(29) if rng.random() < 0.9 else rng.getrandbits(11),
                is_extended_id=rng.random() < 0.9, data=data,
                dlc=len(data) if rng.random() < 0.95 else rng.randrange(0, 16),
                is_error_frame=rng.random() < 0.02, is_remote_frame=rng.random() < 0.02,
                is_fd=rng.random() < 0.02)
        if kind < 0.6:  # a known type with random content: exercises reassembly
            can_id = (rng.randrange(32) << 24) | (rng.choice(known_ids) << 8) | rng.randrange(1, 4)
            data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 9)))
            return can.Message(arbitration_id=can_id, data=data)
        frame = rng.choice(rng.choice(valid))  # a mutated valid frame
        data, can_id = bytearray(frame.data), frame.arbitration_id
        mutation = rng.randrange(5)
        if mutation == 0:
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif mutation == 1:
            can_id ^= 1 << rng.randrange(29)
        elif mutation == 2:
            data = data[: rng.randrange(len(data) + 1)]
        elif mutation == 3:
            data[-1] = rng.getrandbits(8)
        return can.Message(arbitration_id=can_id, data=bytes(data))

    decoder = Decoder(transfer_timeout_s=1.0)
    n_feeds = 0
    t0 = time.perf_counter()
    for i in range(20_000):
        if rng.random() < 0.1:  # sometimes a whole valid transfer, maybe with a frame dropped/duplicated
            frames = list(rng.choice(valid))
            if len(frames) > 1 and rng.random() < 0.5:
                j = rng.randrange(len(frames))
                frames = frames[:j] + frames[j + 1:] if rng.random() < 0.5 else frames[:j + 1] + frames[j:]
        else:
            frames = [random_frame()]
        for frame in frames:
            decoder.feed(frame, now_s=i * 1e-3)
            n_feeds += 1
    elapsed_s = time.perf_counter() - t0

    stats = decoder.stats
    assert stats["frames"] == n_feeds >= 20_000
    assert dispositions_add_up(decoder)
    assert stats["internal_error"] == 0
    assert set(stats) == set(FRAME_DISPOSITIONS) | set(EVENT_COUNTERS)
    for name in ("malformed", "unknown_type", "crc_error", "bad_toggle", "standard_id", "error_frame",
                 "remote_frame", "unexpected_frame", "bad_length", "decoded", "not_a_message", "expired"):
        assert stats[name] > 0, name
    assert decoder.pending_transfers <= 127 * 3

    for frames in valid:  # a valid transfer after all that garbage still decodes
        (msg,) = feed_all(decoder, frames, now_s=100.0)
        assert msg.transfer_id == frames[0].data[-1] & 0x1F
    print(f"fuzz: {n_feeds} frames in {elapsed_s:.2f} s; stats {stats}")


# --- equivalence with dronecan's own encoder and decoder ---------------------------------------
# The codec reuses dronecan value objects, memoises payloads and deserialises without
# Transfer.from_frames; these tests hold it to what dronecan itself produces, frame by frame.

import threading  # noqa: E402

import numpy as np  # noqa: E402
from dronecan.dsdl.common import crc16_from_bytes  # noqa: E402

from drivers import dronecan_codec as codec  # noqa: E402


def dronecan_frames(payload, source_node_id, transfer_id, priority):
    """The reference: a fresh dronecan value in a fresh Transfer, framed by dronecan."""
    transfer = Transfer(transfer_id=transfer_id, source_node_id=source_node_id, payload=payload,
                        transfer_priority=priority, service_not_message=False, canfd=False)
    return [(f.message_id, bytes(f.bytes)) for f in transfer.to_frames()]


def as_tuples(frames):
    for f in frames:
        assert isinstance(f, can.Message)
        assert f.is_extended_id and not f.is_fd and not f.is_remote_frame and not f.is_error_frame
        assert f.dlc == len(f.data) and isinstance(f.data, bytearray)
    return [(f.arbitration_id, bytes(f.data)) for f in frames]


def reference_clamp(v, low=-8191, high=8191):
    """The codec's documented rounding and saturation (float, round half to even, clip)."""
    return max(low, min(high, int(round(float(v)))))


def random_cmd_value(rng):
    kind = rng.random()
    if kind < 0.1:
        return rng.choice([0, 0.0, -0.0, 8191, -8191, 8191.5, -8191.5, 0.5, -0.5, 1.5, 2.5, 1e9, -1e300])
    if kind < 0.2:
        return rng.choice([np.float64(rng.uniform(-9000, 9000)), np.int64(rng.randrange(-9000, 9000)),
                           np.float32(rng.uniform(-9000, 9000)), True, False])
    if kind < 0.3:
        return rng.randrange(-9000, 9000)
    return rng.uniform(-9000, 9000)


def test_raw_command_frames_equal_dronecan_for_random_commands():
    rng = random.Random(0x1030)
    history = []
    for i in range(3000):
        if history and rng.random() < 0.3:  # repeats: the memo and the reused values
            cmds = rng.choice(history)
        else:
            n = rng.choice([1, 2, 2, 2, 3, 4, 5, 8, 13, 20]) if rng.random() < 0.9 else rng.randrange(1, 21)
            cmds = [random_cmd_value(rng) for _ in range(n)]
            if rng.random() < 0.3 and history:  # change only one value of an earlier command
                cmds = list(rng.choice(history))
                cmds[rng.randrange(len(cmds))] = random_cmd_value(rng)
            history.append(cmds)
        node, tid, prio = rng.randrange(1, 128), rng.randrange(32), rng.randrange(32)
        ours = as_tuples(encode_raw_command(tuple(cmds) if i % 2 else cmds, node, tid, prio))
        ref = dronecan_frames(uavcan.equipment.esc.RawCommand(cmd=[reference_clamp(v) for v in cmds]),
                              node, tid, prio)
        assert ours == ref, (cmds, node, tid, prio)


def test_raw_command_memo_bound_and_default_priority(monkeypatch):
    monkeypatch.setattr(codec, "_MEMO_MAX", 5)
    rng = random.Random(5)
    for _ in range(200):
        cmds = [rng.randrange(-8191, 8192), rng.randrange(-3, 4)]
        ours = as_tuples(encode_raw_command(cmds, 10, 3))
        assert ours == dronecan_frames(uavcan.equipment.esc.RawCommand(cmd=cmds), 10, 3,
                                       DEFAULT_RAW_COMMAND_PRIORITY)
        assert len(codec._RAW_PAYLOAD_MEMO) <= 5


def random_status_args(rng, last=None):
    def pick(name, fresh):
        return last[name] if last is not None and rng.random() < 0.5 else fresh()

    return dict(
        esc_index=pick("esc_index", lambda: rng.randrange(4)),
        rpm=pick("rpm", lambda: rng.choice([rng.uniform(-2e5, 2e5), rng.randrange(-(1 << 18), 1 << 18), 0.5, -0.0])),
        voltage=pick("voltage", lambda: rng.choice([24.0, 12.6, rng.uniform(0, 70000), np.float32(13.1)])),
        current=pick("current", lambda: rng.choice([0.0, -0.0, rng.uniform(-100, 100), -1e6, 1e-8, -1e-8])),
        temperature_K=pick("temperature_K", lambda: rng.choice([293.15, rng.uniform(250, 400), 1e5])),
        power_rating_pct=pick("power_rating_pct", lambda: rng.choice([rng.uniform(-10, 200), 0, 127, 127.5])),
        error_count=pick("error_count", lambda: rng.choice([0, rng.randrange(1 << 34), -5, np.int64(77)])),
    )


def reference_status(a):
    return uavcan.equipment.esc.Status(
        error_count=max(0, min(0xFFFFFFFF, int(a["error_count"]))),
        voltage=float(a["voltage"]), current=float(a["current"]), temperature=float(a["temperature_K"]),
        rpm=reference_clamp(a["rpm"], -(1 << 17), (1 << 17) - 1),
        power_rating_pct=reference_clamp(a["power_rating_pct"], 0, 127),
        esc_index=int(a["esc_index"]))


def test_esc_status_frames_equal_dronecan_for_random_values():
    rng = random.Random(1034)
    last = None
    for _ in range(1500):
        a = random_status_args(rng, last)
        last = a
        node, tid, prio = rng.randrange(1, 128), rng.randrange(32), rng.randrange(32)
        ours = as_tuples(encode_esc_status(**a, source_node_id=node, transfer_id=tid, priority=prio))
        assert ours == dronecan_frames(reference_status(a), node, tid, prio), a


def test_esc_status_negative_zero_is_not_taken_for_zero():
    for current in (0.0, -0.0, 0.0, -0.0, -0.0, 0.0):
        ours = as_tuples(encode_esc_status(0, 0, 12.0, current, 300.0, 0, 0, 5, 1))
        ref = dronecan_frames(uavcan.equipment.esc.Status(error_count=0, voltage=12.0, current=current,
                                                          temperature=300.0, rpm=0, power_rating_pct=0,
                                                          esc_index=0), 5, 1, codec.DEFAULT_ESC_STATUS_PRIORITY)
        assert ours == ref


def test_node_status_frames_equal_dronecan_for_random_values():
    rng = random.Random(341)
    for _ in range(1000):
        a = dict(uptime_sec=rng.choice([0, rng.randrange(1 << 32), rng.randrange(1 << 40), 5]),
                 health=rng.randrange(4), mode=rng.choice([0, 1, 2, 3, 7]), sub_mode=rng.randrange(8),
                 vendor_specific_status_code=rng.choice([0, rng.randrange(1 << 16)]))
        node, tid, prio = rng.randrange(1, 128), rng.randrange(32), rng.randrange(32)
        ours = as_tuples(encode_node_status(**a, source_node_id=node, transfer_id=tid, priority=prio))
        ref = dronecan_frames(uavcan.protocol.NodeStatus(**(a | {"uptime_sec": min(a["uptime_sec"], 0xFFFFFFFF)})),
                              node, tid, prio)
        assert ours == ref, a


def test_failed_encodes_leave_no_state_behind():
    good = as_tuples(encode_raw_command([100, -100], 10, 3))
    for bad in ([100, float("nan")], [1e9, "x"]):
        with pytest.raises(ValueError):
            encode_raw_command(bad, 10, 3)
    with pytest.raises(ValueError):
        encode_raw_command([5, 6], 10, 32)
    with pytest.raises(ValueError):
        encode_esc_status(1, 10, 12.0, math.nan, 300.0, 0, 0, 5, 0)
    assert as_tuples(encode_raw_command([100, -100], 10, 3)) == good
    assert as_tuples(encode_raw_command([5, 6], 10, 31)) == dronecan_frames(
        uavcan.equipment.esc.RawCommand(cmd=[5, 6]), 10, 31, DEFAULT_RAW_COMMAND_PRIORITY)


def test_encoders_are_thread_safe():
    errors = []

    def work(seed):
        rng = random.Random(seed)
        try:
            for _ in range(300):
                cmds = [rng.randrange(-8191, 8192) for _ in range(rng.choice([2, 2, 8]))]
                assert as_tuples(encode_raw_command(cmds, 10, 1)) == dronecan_frames(
                    uavcan.equipment.esc.RawCommand(cmd=cmds), 10, 1, DEFAULT_RAW_COMMAND_PRIORITY)
                a = random_status_args(rng)
                assert as_tuples(encode_esc_status(**a, source_node_id=9, transfer_id=2)) == dronecan_frames(
                    reference_status(a), 9, 2, codec.DEFAULT_ESC_STATUS_PRIORITY)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(seed,)) for seed in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


@pytest.mark.parametrize("fast", [True, False])
def test_transfer_crc_equals_dronecan_crc(monkeypatch, fast):
    if not fast:
        monkeypatch.setattr(codec, "_fast_crc16_ccitt", None)
    rng = random.Random(0xCC17)
    seeds = [t.base_crc for t in (uavcan.equipment.esc.RawCommand, uavcan.equipment.esc.Status,
                                  uavcan.protocol.NodeStatus)] + [0, 0xFFFF]
    for _ in range(500):
        data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 64)))
        seed = rng.choice(seeds + [rng.getrandbits(16)])
        assert codec.transfer_crc(data, seed) == crc16_from_bytes(data, initial=seed)
        assert codec.transfer_crc(bytearray(data), seed) == crc16_from_bytes(data, initial=seed)


def frames_of_payload(dtype, payload, source_node_id, transfer_id, priority):
    """Frames dronecan makes for raw payload bytes (any bytes, valid or not)."""
    transfer = Transfer(transfer_id=transfer_id, source_node_id=source_node_id, transfer_priority=priority)
    transfer.payload = bytes(payload)
    transfer.data_type_id = dtype.default_dtid
    transfer.data_type_crc = dtype.base_crc
    return [can.Message(arbitration_id=f.message_id, data=bytes(f.bytes), is_extended_id=True, timestamp=1.5)
            for f in transfer.to_frames()]


def reference_decode(frames):
    """What dronecan's Transfer.from_frames makes of the frames, in the codec's terms."""
    t = Transfer()
    t.from_frames([Frame(f.arbitration_id, f.data) for f in frames])
    p = t.payload
    common = dict(source_node_id=t.source_node_id, transfer_id=t.transfer_id, priority=t.transfer_priority,
                  timestamp_s=float(frames[-1].timestamp))
    if t.data_type_id == RAW_COMMAND_DTID:
        return RawCommand(cmd=tuple(int(v) for v in p.cmd), **common)
    if t.data_type_id == ESC_STATUS_DTID:
        return EscStatus(esc_index=int(p.esc_index), rpm=int(p.rpm), voltage=float(p.voltage),
                         current=float(p.current), temperature_K=float(p.temperature),
                         power_rating_pct=int(p.power_rating_pct), error_count=int(p.error_count), **common)
    return NodeStatus(uptime_sec=int(p.uptime_sec), health=int(p.health), mode=int(p.mode),
                      sub_mode=int(p.sub_mode), vendor_specific_status_code=int(p.vendor_specific_status_code),
                      **common)


def same_message(a, b):
    """Dataclass equality, with NaN equal to NaN and -0.0 told from 0.0 (float16 decodes)."""
    if type(a) is not type(b):
        return False
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, float):
            if not (math.isnan(x) and math.isnan(y)) and (x != y or math.copysign(1, x) != math.copysign(1, y)):
                return False
        elif x != y or type(x) is not type(y):
            return False
        if isinstance(x, tuple) and not all(type(v) is int for v in x):
            return False
    return True


@pytest.mark.parametrize("dtype", [uavcan.equipment.esc.RawCommand, uavcan.equipment.esc.Status,
                                   uavcan.protocol.NodeStatus])
def test_decoder_equals_dronecan_from_frames_on_random_payloads(dtype):
    rng = random.Random(dtype.default_dtid)
    decoder = Decoder()
    lengths = sorted(decoder._types[dtype.default_dtid].valid_lengths)
    payloads = []
    for _ in range(1500):
        if payloads and rng.random() < 0.2:
            payload = rng.choice(payloads)  # repeats: the memo
        else:
            n = rng.choice(lengths) if rng.random() < 0.9 else rng.randrange(0, max(lengths) + 3)
            payload = bytes(rng.getrandbits(8) for _ in range(n))
            payloads.append(payload)
        if not payload:
            continue
        frames = frames_of_payload(dtype, payload, rng.randrange(1, 128), rng.randrange(32), rng.randrange(32))
        got = feed_all(decoder, frames)
        if len(payload) not in decoder._types[dtype.default_dtid].valid_lengths:
            assert got == []
            continue
        try:
            ref = reference_decode(frames)
        except Exception:  # noqa: BLE001 - dronecan cannot deserialise it: neither can we
            assert got == []
            continue
        assert len(got) == 1 and same_message(got[0], ref), (payload, got, ref)
    assert dispositions_add_up(decoder) and decoder.stats["internal_error"] == 0


def test_decoder_equals_dronecan_on_encoded_traffic(monkeypatch):
    monkeypatch.setattr(codec, "_MEMO_MAX", 7)  # the memo is cleared over and over
    rng = random.Random(77)
    decoder = Decoder()
    for i in range(1500):
        kind = rng.random()
        if kind < 0.6:
            frames = encode_raw_command([random_cmd_value(rng) for _ in range(rng.choice([2, 2, 4, 7, 20]))],
                                        rng.randrange(1, 128), rng.randrange(32), rng.randrange(32))
        elif kind < 0.9:
            frames = encode_esc_status(**random_status_args(rng), source_node_id=rng.randrange(1, 128),
                                       transfer_id=rng.randrange(32))
        else:
            frames = encode_node_status(rng.randrange(1 << 32), rng.randrange(4), rng.randrange(8), rng.randrange(1 << 16),
                                        rng.randrange(1, 128), rng.randrange(32), sub_mode=rng.randrange(8))
        frames = [msg_like(f, timestamp=i * 0.01) for f in frames]
        (msg,) = feed_all(decoder, frames)
        assert same_message(msg, reference_decode(frames))
    assert decoder.stats["decoded"] == 1500 and decoder.pending_transfers == 0


def test_decoder_reused_values_survive_deserialize_errors():
    decoder = Decoder()
    good = encode_raw_command([1, -2, 3], 10, 1)
    # a RawCommand payload of 1 byte passes no length check; force the deserialiser to fail
    spec = decoder._types[RAW_COMMAND_DTID]
    with pytest.raises(ValueError, match="Not enough bits"):
        spec.fields(b"\x01")
    (msg,) = feed_all(decoder, good)
    assert msg.cmd == (1, -2, 3)
    bad_ts = can.Message(arbitration_id=good[0].arbitration_id, data=bytes(good[0].data), timestamp=None)
    assert decoder.feed(bad_ts, now_s=0.0) is None and decoder.stats["deserialize_error"] == 1
    assert decoder.feed(bad_ts) is None and decoder.stats["internal_error"] == 1
    (msg,) = feed_all(decoder, good)
    assert msg.cmd == (1, -2, 3) and dispositions_add_up(decoder)


def test_message_filters_pass_only_the_listed_message_types():
    """python-can's filters from message_filters: a bus reading only RawCommand (the SITL's
    ESCs) sees no status, no node status, no service frame, whatever the source node."""
    from drivers.dronecan_codec import DECODED_DTIDS, message_filters

    channel = f"filters-{uuid.uuid4()}"
    with can.Bus(interface="virtual", channel=channel) as tx, can.Bus(interface="virtual", channel=channel) as rx, \
            can.Bus(interface="virtual", channel=channel) as every:
        rx.set_filters(message_filters([RAW_COMMAND_DTID]))
        every.set_filters(message_filters(DECODED_DTIDS))
        sent = (encode_raw_command([100, -100], 10, 0) + encode_raw_command([5, 5], 33, 1)
                + encode_esc_status(0, 1000, 12.0, 1.0, 300.0, 50, 0, 20, 0) + encode_node_status(1, 0, 0, 0, 20, 0))
        service = can.Message(arbitration_id=(RAW_COMMAND_DTID & 0xFF) << 16 | 0x80 | 10, data=b"\xc0",
                              is_extended_id=True)
        unknown = can.Message(arbitration_id=(1000 << 8) | 10, data=b"\xc0", is_extended_id=True)
        for f in (*sent, service, unknown):
            tx.send(f)

        def drain(bus):
            got = []
            while (m := bus.recv(0.05)) is not None:
                got.append(m)
            return got

        got = drain(rx)
        assert [(m.arbitration_id >> 8) & 0xFFFF for m in got] == [RAW_COMMAND_DTID, RAW_COMMAND_DTID]
        assert {m.arbitration_id & 0x7F for m in got} == {10, 33}
        assert len(drain(every)) == len(sent)   # the decoder's four types; neither the service nor the unknown frame
