"""MAVLink FTP (autopilot/gcs/ftp.py) and the packed parameter file (autopilot/params/packed.py):
the state machine over packed bytes (no sockets), then pymavlink's real ``mavftp`` client
(the one MAVProxy's ``ftp`` and ``param ftp`` use) against the vehicle's ground-station
services on a loopback UDP link."""

from __future__ import annotations

import struct
import threading
import time

import pytest

import drivers.mavlink_link  # noqa: F401  (MAVLINK20 before pymavlink)
from pymavlink import mavutil  # noqa: E402
from pymavlink.mavftp import MAVFTP, FtpError  # noqa: E402

from autopilot.gcs import ftp as F  # noqa: E402
from autopilot.gcs.station import GroundStation  # noqa: E402
from autopilot.gcs.telemetry import VehicleState  # noqa: E402
from autopilot.gcs.vehicle import VehicleContext  # noqa: E402
from autopilot.params.apply import build_param_table  # noqa: E402
from autopilot.params.encoding import to_float32  # noqa: E402
from autopilot.params.packed import MAGIC, MAGIC_WITH_DEFAULTS, file_options, pack_params  # noqa: E402
from core.geodesy import Home  # noqa: E402
from drivers.mavlink_link import MavlinkLink, free_udp_port  # noqa: E402
from mavlink_wire import GCS, OTHER_GCS, Wire  # noqa: E402

HOME = Home(63.4305, 10.3951, 0.0)
PARAMS = "@PARAM/param.pck"


def decoded(data: bytes) -> dict:
    """The parameter file as pymavlink's decoder (MAVProxy's ``param ftp``) reads it."""
    pdata = MAVFTP.ftp_param_decode(data)
    assert pdata is not None
    return {name.decode(): value for name, value, _type in pdata.params}


class FtpWire(Wire):
    def __init__(self, **config) -> None:
        super().__init__()
        self.table = build_param_table()
        self.server = F.FtpServer(self.vehicle_mav, {PARAMS: lambda q: pack_params(self.table, **file_options(q))},
                                  config=F.FtpConfig(**config))
        self.seq = {GCS: 0, OTHER_GCS: 0}

    def request(self, opcode, *, session=0, size=None, offset=0, data=b"", sender=GCS, seq=None):
        """One request from ``sender``; the replies, decoded."""
        mav = self.gcs_mav if sender == GCS else self.other_gcs_mav
        if seq is None:
            seq = self.seq[sender]
            self.seq[sender] += 2
        size = len(data) if size is None else size
        payload = (F.HEADER.pack(seq, session, opcode, size, 0, 0, 0, offset) + data).ljust(F.PAYLOAD_LEN, b"\0")
        msg = mav.file_transfer_protocol_encode(0, 1, 1, list(payload))
        out = self.server.handle(self.to_vehicle(msg, mav), self.now)
        return [F.Request.unpack(bytes(m.payload)) for m in self.to_gcs(out)], self.to_gcs(out)

    def open(self, path=PARAMS, **kw):
        (reply,), _ = self.request(F.OP_OPEN_RO, data=path.encode(), **kw)
        return reply

    def burst(self, session, size=80, offset=0, **kw):
        replies, _ = self.request(F.OP_BURST_READ, session=session, size=size, offset=offset, **kw)
        return replies


def nak(reply) -> int:
    assert reply.opcode == F.OP_NAK, reply
    return reply.data[0]


# -- the packed file ---------------------------------------------------------------------------


def test_the_packed_file_holds_every_parameter_as_its_readers_decode_it():
    table = build_param_table()
    data = pack_params(table)
    assert struct.unpack("<HHH", data[:6]) == (MAGIC, len(table), len(table))
    values = decoded(data)
    assert list(values) == list(table)                                   # index order, every one
    for spec in table.specs:
        assert values[spec.name] == (table.get(spec.name) if spec.is_integer else to_float32(table.get(spec.name)))
    assert len(data) < 12 * len(table)                                   # the shared name prefixes are packed


def test_with_defaults_adds_the_default_of_each_changed_parameter_only():
    table = build_param_table()
    assert table.set("LOS_K_ALONG", 0.3).ok and table.set("FENCE_ENABLE", 1).ok
    data = pack_params(table, with_defaults=True)
    assert struct.unpack("<H", data[:2]) == (MAGIC_WITH_DEFAULTS,)
    pdata = MAVFTP.ftp_param_decode(data)
    changed = {n.decode(): (v, d) for (n, v, _), (_, d, _) in zip(pdata.params, pdata.defaults) if v != d}
    assert changed == {"LOS_K_ALONG": (to_float32(0.3), 0.25), "FENCE_ENABLE": (1, 0)}
    # flagged records carry two values: 8 bytes more than without defaults
    assert len(data) == len(pack_params(table)) + 4 + 4


def test_start_and_count_select_a_slice_and_bad_queries_are_refused():
    table = build_param_table()
    part = pack_params(table, **file_options({"start": "10", "count": "5"}))
    assert struct.unpack("<HHH", part[:6]) == (MAGIC, 5, len(table))
    assert list(decoded(part)) == list(table)[10:15]
    for query in ({"withdefaults": "2"}, {"start": "x"}, {"count": "70000"}, {"start": "-1"}):
        with pytest.raises(ValueError):
            file_options(query)
    with pytest.raises(ValueError, match="past"):
        pack_params(table, start=len(table))
    assert file_options({"other": "1"}) == {}                            # ignored, as ArduPilot ignores it


# -- the protocol, no sockets ------------------------------------------------------------------


def test_an_unknown_file_is_a_file_not_found_nak_at_once():
    """What makes QGroundControl fall back to PARAM_REQUEST_LIST without waiting."""
    w = FtpWire()
    reply = w.open("@PARAM/nothing.pck")
    assert nak(reply) == F.ERR_FILE_NOT_FOUND and reply.size == 1 and reply.req_opcode == F.OP_OPEN_RO
    assert reply.seq == 1 and w.server.sessions == 0


def test_open_burst_read_to_the_end_and_terminate():
    w = FtpWire()
    expected = pack_params(w.table)
    ack = w.open()
    assert ack.opcode == F.OP_ACK and ack.size == 4 and struct.unpack("<I", ack.data[:4])[0] == len(expected)
    sid = ack.session
    replies = w.burst(sid, size=80)
    data = [r for r in replies if r.opcode == F.OP_ACK]
    assert [r.seq for r in replies] == list(range(3, 3 + len(replies)))   # request seq + 1, then counting on
    assert all(r.size == 80 for r in data[:-1]) and data[-1].size == len(expected) % 80 and data[-1].burst_complete
    assert [r.offset for r in data] == list(range(0, len(expected), 80))
    assert nak(replies[-1]) == F.ERR_EOF and replies[-1].offset == len(expected)    # then EOF, as ArduPilot
    assert b"".join(r.data[:r.size] for r in data) == expected
    assert decoded(expected) == decoded(b"".join(r.data[:r.size] for r in data))
    (done,), _ = w.request(F.OP_TERMINATE, session=sid)
    assert done.opcode == F.OP_ACK and w.server.sessions == 0
    (again,), _ = w.request(F.OP_TERMINATE, session=sid)
    assert nak(again) == F.ERR_INVALID_SESSION


def test_read_file_at_offsets_and_past_the_end():
    w = FtpWire()
    content = pack_params(w.table)
    sid = w.open().session
    (r,), _ = w.request(F.OP_READ, session=sid, size=100, offset=239)
    assert r.opcode == F.OP_ACK and r.offset == 239 and r.data[:r.size] == content[239:339]
    (r,), _ = w.request(F.OP_READ, session=sid, size=0, offset=0)          # 0: the most a packet carries
    assert r.size == 239
    (r,), _ = w.request(F.OP_READ, session=sid, size=10, offset=len(content))
    assert nak(r) == F.ERR_EOF
    (r,), _ = w.request(F.OP_READ, session=sid + 1, size=10)
    assert nak(r) == F.ERR_INVALID_SESSION


def test_the_file_is_a_snapshot_taken_at_open():
    w = FtpWire()
    sid = w.open().session
    assert w.table.set("LOS_K_ALONG", 0.3).ok
    data = b"".join(r.data[:r.size] for r in w.burst(sid, size=239) if r.opcode == F.OP_ACK)
    assert decoded(data)["LOS_K_ALONG"] == to_float32(0.25)
    data = b"".join(r.data[:r.size] for r in w.burst(w.open().session, size=239) if r.opcode == F.OP_ACK)
    assert decoded(data)["LOS_K_ALONG"] == to_float32(0.3)


def test_a_burst_is_bounded_and_continues_from_the_next_offset():
    w = FtpWire(burst_max_packets=3)
    content = pack_params(w.table)
    sid = w.open().session
    first = w.burst(sid, size=50)
    assert len(first) == 3 and first[-1].burst_complete and all(r.opcode == F.OP_ACK for r in first)
    rest = w.burst(sid, size=50, offset=150)
    assert rest[0].offset == 150 and rest[0].data[:50] == content[150:200]


def test_a_repeated_request_gets_the_same_reply_and_acts_once():
    w = FtpWire()
    first = w.open(seq=40)
    again = w.open(seq=40)
    assert (again.session, again.seq, again.data) == (first.session, first.seq, first.data)
    assert w.server.sessions == 1 and w.server.stats["repeats"] == 1


def test_sessions_are_bounded_owned_and_reclaimed():
    w = FtpWire(max_sessions=2, reclaim_after_s=3.0, session_timeout_s=20.0)
    a, b = w.open(), w.open()
    assert {a.session, b.session} == {0, 1}
    assert nak(w.open()) == F.ERR_NO_SESSIONS
    (r,), _ = w.request(F.OP_READ, session=a.session, size=10, sender=OTHER_GCS)
    assert nak(r) == F.ERR_INVALID_SESSION                              # another ground station's session
    w.now = 2.0
    w.burst(b.session)                                                  # b stays busy
    w.now = 4.0
    c = w.open()                                                        # a, idle for 4 s, is taken
    assert c.opcode == F.OP_ACK and c.session == a.session and w.server.sessions == 2
    (reset,), _ = w.request(F.OP_RESET)
    assert reset.opcode == F.OP_ACK and w.server.sessions == 0
    w.open()
    w.now = 30.0
    w.server.poll(w.now)
    assert w.server.sessions == 0 and w.server.stats["sessions_expired"] == 2


@pytest.mark.parametrize("opcode", sorted(F.WRITE_OPCODES))
def test_it_is_read_only(opcode):
    w = FtpWire()
    (r,), _ = w.request(opcode, data=PARAMS.encode())
    assert nak(r) == F.ERR_FILE_PROTECTED and r.req_opcode == opcode


def test_bad_requests_get_their_nak_codes():
    w = FtpWire()
    (r,), _ = w.request(99)
    assert nak(r) == F.ERR_UNKNOWN_COMMAND
    (r,), _ = w.request(F.OP_READ, size=240)
    assert nak(r) == F.ERR_INVALID_DATA_SIZE
    r = w.open(PARAMS + "?withdefaults=2")
    assert nak(r) == F.ERR_FAIL_ERRNO and r.size == 2 and r.data[1] == 22          # EINVAL
    (r,), _ = w.request(F.OP_NONE)
    assert r.opcode == F.OP_ACK
    assert w.server.handle(w.to_vehicle(w.gcs_mav.file_transfer_protocol_encode(0, 7, 1, [0] * 251)), 0.0) == []


def test_list_directory_and_crc32():
    w = FtpWire()
    (r,), _ = w.request(F.OP_LIST, data=b"/")
    assert r.data[:r.size] == b"D@PARAM\0"
    (r,), _ = w.request(F.OP_LIST, data=b"@PARAM")
    assert r.data[:r.size] == f"Fparam.pck\t{len(pack_params(w.table))}\0".encode()
    (r,), _ = w.request(F.OP_LIST, data=b"@PARAM", offset=1)
    assert nak(r) == F.ERR_EOF
    (r,), _ = w.request(F.OP_LIST, data=b"@SYS")
    assert nak(r) == F.ERR_FILE_NOT_FOUND
    (r,), _ = w.request(F.OP_CRC32, data=PARAMS.encode())
    assert struct.unpack("<I", r.data[:4])[0] == F.crc32(pack_params(w.table))


def _crc32_bitwise(data: bytes) -> int:
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


def test_crc32_is_ardupilots():
    for data in (b"", b"123456789", bytes(range(256)) * 3):
        assert F.crc32(data) == _crc32_bitwise(data)


# -- pymavlink's mavftp client on loopback ----------------------------------------------------


class Vehicle(threading.Thread):
    """The vehicle's ground-station services on a UDP link, as the autopilot runs them."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.link = MavlinkLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
        self.table = build_param_table()
        self.station = GroundStation(self.link.mav, HOME, self.table)
        self.stop = threading.Event()

    def run(self) -> None:
        ctx, state = VehicleContext(), VehicleState()
        while not self.stop.is_set():
            msg = self.link.recv(0.01)
            now = time.monotonic()
            if msg is not None and msg.get_type() in ("FILE_TRANSFER_PROTOCOL", "PARAM_SET"):
                for out in self.station.handle(msg, now, ctx, state):
                    self.link.send(out)


@pytest.fixture
def vehicle_and_client(tmp_path):
    port = free_udp_port()
    vehicle = Vehicle(port)
    vehicle.start()
    client = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                                        dialect="ardupilotmega")
    try:
        ftp = MAVFTP(client, 1, 1)                  # sends ResetSessions and waits for its ACK
        yield vehicle, ftp
    finally:
        vehicle.stop.set()
        vehicle.join(5)
        vehicle.link.close()
        client.close()


def test_pymavlink_mavftp_downloads_every_parameter_with_defaults(vehicle_and_client, tmp_path):
    vehicle, ftp = vehicle_and_client
    assert vehicle.table.set("LOS_K_ALONG", 0.3).ok
    values, defaults = tmp_path / "values.parm", tmp_path / "defaults.parm"
    assert ftp.cmd_getparams([str(values), str(defaults)], sort_type="none").error_code == FtpError.Success
    assert ftp.process_ftp_reply("getparams", timeout=10).error_code == FtpError.Success
    got = dict(line.split() for line in values.read_text().splitlines())
    assert list(got) == list(vehicle.table)
    for name in vehicle.table:
        assert float(got[name]) == pytest.approx(float(vehicle.table.get(name)), rel=1e-6, abs=1e-6), name
    dflt = dict(line.split() for line in defaults.read_text().splitlines())
    assert float(dflt["LOS_K_ALONG"]) == pytest.approx(0.25) and float(got["LOS_K_ALONG"]) == pytest.approx(0.3)
    assert vehicle.station.ftp.sessions == 0                          # the client terminated its session


def test_pymavlink_mavftp_lists_and_reads(vehicle_and_client):
    vehicle, ftp = vehicle_and_client
    assert ftp.cmd_list(["@PARAM"]).error_code == FtpError.Success          # (it waits for the replies)
    assert [(e.name, e.size_b) for e in ftp.list_result] == [("param.pck", len(pack_params(vehicle.table)))]
    assert ftp.read(PARAMS, size=60000) == pack_params(vehicle.table)


@pytest.mark.slow      # pymavlink's client ends a refused operation after its 3.7 s idle detection
def test_pymavlink_mavftp_is_refused_what_it_may_not_do(vehicle_and_client, tmp_path):
    vehicle, ftp = vehicle_and_client
    ftp.cmd_get(["@PARAM/missing.pck", str(tmp_path / "m.pck")])
    assert ftp.process_ftp_reply("OpenFileRO", timeout=10).error_code == FtpError.FileNotFound
    local = tmp_path / "x.txt"
    local.write_text("RC1_MIN 900\n")
    assert ftp.cmd_put([str(local), "@PARAM/x.txt"]).error_code == FtpError.Success
    assert ftp.process_ftp_reply("CreateFile", timeout=10).error_code == FtpError.FileProtected
    assert vehicle.table.get("RC1_MIN") == 1000
