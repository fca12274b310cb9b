"""A ground station that does what QGroundControl does with an ArduPilot boat, in its order,
and checks each of its expectations (QGroundControl's source, master of February 2026:
Vehicle/InitialConnectStateMachine, Vehicle/FTPManager, FactSystem/ParameterManager,
AutoPilotPlugins/APM/*Component, FirmwarePlugin/APM, MissionManager/PlanManager).

``QgcClient(port)`` listens where the vehicle sends (``--gcs udpout:127.0.0.1:PORT``), sends
QGC's 1 Hz heartbeat as system 255, component 190, and records every expectation with
``expect(name, ok, detail)``; ``report()`` is the table. Timing expectations are checked
against QGC's whole budget (its timeout times its tries) and their measured latency is
reported. The FTP download is QGC's own state machine (sequence numbers, 239-byte bursts,
missing blocks filled by ReadFile, ResetSessions at the end), and the parameter file is
parsed with QGC's rules (``num_params == total_params``, AP types 1..4).
"""

from __future__ import annotations

import collections
import math
import struct
import threading
import time
from dataclasses import dataclass

import drivers.mavlink_link  # noqa: F401  (MAVLINK20 before pymavlink)
from pymavlink.dialects.v20 import ardupilotmega as m2  # noqa: E402

from core.geodesy import Home, geodetic_from_ned, ned_from_geodetic  # noqa: E402
from drivers.mavlink_link import MavlinkLink  # noqa: E402

VEHICLE = (1, 1)
QGC = (255, 190)
ROVER = {"MANUAL": 0, "ACRO": 1, "STEERING": 3, "HOLD": 4, "LOITER": 5, "AUTO": 10, "RTL": 11, "GUIDED": 15}

# FTP (MAVLinkFTP.h)
_HDR = struct.Struct("<HBBBBBBI")
OPEN_RO, READ, RESET, BURST, ACK, NAK = 4, 5, 2, 15, 128, 129
ERR_EOF, ERR_FILE_NOT_FOUND = 6, 10

#: what QGC's toolbar, power and safety pages read (qgc.md), and the setup checks' parameters
PAGE_PARAMS = ("BATT_MONITOR", "BATT_LOW_VOLT", "BATT_LOW_MAH", "BATT_FS_LOW_ACT", "BATT_CRT_VOLT", "BATT_CRT_MAH",
               "BATT_FS_CRT_ACT", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_ACTION", "FS_THR_ENABLE", "ARMING_CHECK",
               "MODE1", "MODE2", "MODE3", "MODE4", "MODE5", "MODE6", "MODE_CH")
RCMAPS = ("RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_YAW", "RCMAP_THROTTLE")


@dataclass
class Expectation:
    name: str
    ok: bool
    detail: str


class QgcClient:
    def __init__(self, port: int, home: Home) -> None:
        self.home = home
        self.link = MavlinkLink(f"udpin:127.0.0.1:{port}", source_system=QGC[0], source_component=QGC[1])
        self.mav = self.link.mav
        self.expectations: list[Expectation] = []
        self.figures: dict[str, float] = {}
        self._msgs: collections.deque = collections.deque(maxlen=20000)      # (t, msg)
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self.mavlink1_frames = 0
        self.first_heartbeat_t: float | None = None
        self._rx = threading.Thread(target=self._receive, daemon=True)
        self._rx.start()
        self._ftp_seq = 0          # QGC's _expectedIncomingSeqNumber

    # -- plumbing ----------------------------------------------------------------------

    def close(self) -> None:
        self._stop.set()
        self._rx.join(5)
        self.link.close()

    def _receive(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_beat and self.first_heartbeat_t is not None:
                self.send(self.mav.heartbeat_encode(m2.MAV_TYPE_GCS, m2.MAV_AUTOPILOT_INVALID, 0, 0, m2.MAV_STATE_ACTIVE))
                next_beat = now + 1.0
            msg = self.link.recv(0.02)
            if msg is None:
                continue
            if msg.get_msgbuf()[0] != m2.PROTOCOL_MARKER_V2:
                self.mavlink1_frames += 1
            if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1 and self.first_heartbeat_t is None:
                self.first_heartbeat_t = time.monotonic()
            with self._cv:
                self._msgs.append((time.monotonic(), msg))
                self._cv.notify_all()

    def send(self, msg) -> None:
        self.link.send(msg)

    def wait(self, kind: str, cond=lambda m: True, timeout_s: float = 5.0, since: float | None = None):
        """The first ``kind`` message (received after ``since``) for which ``cond`` holds: (msg, t), or (None, None)."""
        end = time.monotonic() + timeout_s
        since = -math.inf if since is None else since
        with self._cv:
            while True:
                for t, m in self._msgs:
                    if t >= since and m.get_type() == kind and cond(m):
                        return m, t
                left = end - time.monotonic()
                if left <= 0:
                    return None, None
                self._cv.wait(min(left, 0.05))

    def received(self, kind: str, since: float = -math.inf) -> list:
        with self._cv:
            return [(t, m) for t, m in self._msgs if t >= since and m.get_type() == kind]

    def expect(self, name: str, ok: bool, detail: str = "") -> bool:
        self.expectations.append(Expectation(name, bool(ok), detail))
        return bool(ok)

    def report(self) -> str:
        lines = [f"{'ok' if e.ok else 'FAILED':6} {e.name}{': ' + e.detail if e.detail else ''}" for e in self.expectations]
        lines += [f"       {k} = {v:.3f}" for k, v in self.figures.items()]
        return "\n".join(lines)

    def command_long(self, cmd: int, *params: float):
        p = list(params) + [0.0] * (7 - len(params))
        t = time.monotonic()
        self.send(self.mav.command_long_encode(*VEHICLE, cmd, 0, *p))
        return t

    def command_ack(self, cmd: int, since: float, timeout_s: float = 3.0):
        return self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout_s, since)

    def boat_ned(self) -> tuple[float, float]:
        (pos, _t) = self.wait("GLOBAL_POSITION_INT", timeout_s=5.0, since=time.monotonic() - 0.5)
        n, e, _d = ned_from_geodetic(pos.lat / 1e7, pos.lon / 1e7, self.home.h0_m, self.home)
        return n, e

    # -- QGC's order ---------------------------------------------------------------------

    def connect(self) -> None:
        hb, _ = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, 90.0)
        self.expect("vehicle = HEARTBEAT from component 1", hb is not None)
        if hb is None:
            return
        self.expect("identity: ArduPilot (ArduRover plugin) boat",
                    (hb.autopilot, hb.type) == (m2.MAV_AUTOPILOT_ARDUPILOTMEGA, m2.MAV_TYPE_SURFACE_BOAT),
                    f"autopilot {hb.autopilot}, type {hb.type}")
        self.expect("mode from custom_mode (CUSTOM_MODE_ENABLED)",
                    hb.base_mode & m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and hb.custom_mode == ROVER["HOLD"],
                    f"base_mode {hb.base_mode}, custom_mode {hb.custom_mode} (HOLD)")
        for name in ("AUTOPILOT_VERSION", "AVAILABLE_MODES", "COMPONENT_METADATA", "COMPONENT_INFORMATION"):
            self._request_message(name)

    def _request_message(self, name: str) -> None:
        # (AVAILABLE_MODES and the COMPONENT_* messages are not in pymavlink 2.4.50's dialect)
        msg_id = {"AVAILABLE_MODES": 435, "COMPONENT_METADATA": 397, "COMPONENT_INFORMATION": 395}.get(
            name) or getattr(m2, f"MAVLINK_MSG_ID_{name}")
        for attempt in range(3):                       # 3 tries, an ack within 3 s each
            t = self.command_long(m2.MAV_CMD_REQUEST_MESSAGE, msg_id)
            ack, t_ack = self.command_ack(m2.MAV_CMD_REQUEST_MESSAGE, t, 3.0)
            if ack is not None:
                break
        if not self.expect(f"REQUEST_MESSAGE {name} acknowledged", ack is not None,
                           f"{(t_ack - t) * 1000:.0f} ms" if ack is not None else "no ack in 3 tries"):
            return
        if ack.result != m2.MAV_RESULT_ACCEPTED:
            self.expect(f"{name}: a non-ACCEPTED ack ends the request at once", name != "AUTOPILOT_VERSION",
                        f"result {ack.result}")
            return
        msg, t_msg = self.wait(name, timeout_s=1.0, since=t)
        self.expect(f"{name} within 1 s of its ACCEPTED ack", msg is not None)
        if name == "AUTOPILOT_VERSION" and msg is not None:
            caps = msg.capabilities
            need = ("MISSION_FENCE", "MISSION_RALLY", "MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_C_CAST", "FTP",
                    "MAVLINK2")
            missing = [b for b in need if not caps & getattr(m2, f"MAV_PROTOCOL_CAPABILITY_{b}")]
            self.expect("AUTOPILOT_VERSION capabilities (fence and rally tabs, FTP, C-cast)", not missing,
                        f"missing {missing}" if missing else "")
            kind = msg.flight_sw_version & 0xFF
            self.expect("no 'not running latest stable firmware' message",
                        kind != m2.FIRMWARE_VERSION_TYPE_OFFICIAL or (msg.flight_sw_version >> 24) >= 4,
                        f"version {msg.flight_sw_version >> 24}.{(msg.flight_sw_version >> 16) & 255}."
                        f"{(msg.flight_sw_version >> 8) & 255} type {kind}")

    # -- parameters over FTP (FTPManager, ParameterManager::_parseParamFile) ----------------

    def _ftp_send(self, opcode: int, session: int = 0, size: int = 0, offset: int = 0, data: bytes = b"",
                  retry: bool = False):
        if retry:
            self._ftp_seq -= 2                         # the same sequence number as before
        seq = (self._ftp_seq + 1) & 0xFFFF             # "outgoing is 1 past last incoming"
        self._ftp_seq = (self._ftp_seq + 2) & 0xFFFF
        payload = (_HDR.pack(seq, session, opcode, size, 0, 0, 0, offset) + data).ljust(251, b"\0")
        t = time.monotonic()
        self.send(self.mav.file_transfer_protocol_encode(0, *VEHICLE, list(payload)))
        return t

    def _ftp_reply(self, req_opcode: int, since: float, timeout_s: float = 1.0, seq_at_least: bool = False):
        def mine(m):
            seq, _s, _op, _size, req, *_ = _HDR.unpack_from(bytes(m.payload))
            good = seq >= self._ftp_seq if seq_at_least else seq == self._ftp_seq
            return m.target_system == QGC[0] and req == req_opcode and good
        m, _t = self.wait("FILE_TRANSFER_PROTOCOL", mine, timeout_s, since)
        if m is None:
            return None
        seq, session, opcode, size, req, burst, _pad, offset = _HDR.unpack_from(bytes(m.payload))
        return dict(seq=seq, session=session, opcode=opcode, size=size, burst=burst, offset=offset,
                    data=bytes(m.payload)[12:12 + size])

    def ftp_download(self, path: str) -> tuple[bytes | None, str]:
        """QGC's download: OpenFileRO, bursts of 239 bytes, holes filled by ReadFile, ResetSessions."""
        reply = None
        for _ in range(2):                             # QGC: a 1 s ack timeout, then the parameter manager retries
            t = self._ftp_send(OPEN_RO, size=len(path), data=path.encode())
            reply = self._ftp_reply(OPEN_RO, t)
            if reply is not None:
                break
        if reply is None:
            return None, "no reply to OpenFileRO"
        if reply["opcode"] == NAK:
            return None, f"NAK {reply['data'][0]}"
        session, size = reply["session"], struct.unpack("<I", reply["data"][:4])[0]
        buf, missing, expected = bytearray(size), [], 0
        while True:
            t = self._ftp_send(BURST, session, 239, expected)
            while True:                                # the burst's packets: seq counting on from the reply's
                r = self._ftp_reply(BURST, t, 1.0, seq_at_least=True)
                if r is None:
                    return None, "burst stalled"
                if r["opcode"] == NAK:
                    if r["data"][0] != ERR_EOF:
                        return None, f"burst NAK {r['data'][0]}"
                    break
                if r["offset"] > expected:
                    missing.append((expected, r["offset"] - expected))
                buf[r["offset"]:r["offset"] + r["size"]] = r["data"]
                expected = r["offset"] + r["size"]
                self._ftp_seq = r["seq"] if r["burst"] else (r["seq"] + 1) & 0xFFFF
                if r["burst"]:
                    break
            if r["opcode"] == NAK:
                break
        for offset, n in missing:                      # _fillMissingBlocks
            t = self._ftp_send(READ, session, min(239, n), offset)
            r = self._ftp_reply(READ, t)
            if r is None or r["opcode"] != ACK:
                return None, "missing block not filled"
            buf[offset:offset + r["size"]] = r["data"]
        t = self._ftp_send(RESET)
        if self._ftp_reply(RESET, t) is None:
            return None, "no ACK to ResetSessions"
        return bytes(buf[:expected]), f"{len(missing)} holes"

    @staticmethod
    def parse_param_file(data: bytes) -> dict[str, float] | None:
        """ParameterManager::_parseParamFile, rule for rule (None where it fails)."""
        if len(data) < 6:
            return None
        magic, num, total = struct.unpack_from("<HHH", data)
        if magic not in (0x671B, 0x671C) or num != total:
            return None
        out, i, last = {}, 6, b""
        while True:
            while i < len(data) and data[i] == 0:
                i += 1
            if i >= len(data):
                return out if len(out) == num else None
            ptype, flags = data[i] & 0x0F, data[i] >> 4
            name_len, common_len = (data[i + 1] >> 4) + 1, data[i + 1] & 0x0F
            if name_len + common_len > 16 or ptype not in (1, 2, 3, 4):
                return None
            name = last[:common_len] + data[i + 2:i + 2 + name_len]
            i += 2 + name_len
            fmt = {1: "<b", 2: "<h", 3: "<i", 4: "<f"}[ptype]
            (value,) = struct.unpack_from(fmt, data, i)
            i += struct.calcsize(fmt) * (2 if flags & 1 else 1)
            out[name.decode()] = value
            last = name

    def load_parameters(self) -> dict[str, float]:
        t0 = self.first_heartbeat_t
        data, how = self.ftp_download("@PARAM/param.pck")
        params = self.parse_param_file(data) if data is not None else None
        if self.expect("parameters over MAVLink FTP (@PARAM/param.pck), parsed as QGC parses it",
                       params is not None, how if params is None else f"{len(params)} parameters, {how}"):
            self.figures["connect_s (first HEARTBEAT to all parameters held, FTP)"] = time.monotonic() - t0
        data2, _how = self.ftp_download("@PARAM/param.pck?withdefaults=1")
        with_defaults = self.parse_param_file(data2) if data2 is not None else None
        self.expect("newer QGC's @PARAM/param.pck?withdefaults=1", with_defaults == params,
                    f"magic {struct.unpack_from('<H', data2)[0]:#x}" if data2 else "")
        _none, why = self.ftp_download("@PARAM/nothing.pck")
        self.expect("a file it has not: NAK FileNotFound at once (QGC falls back without waiting)",
                    why == f"NAK {ERR_FILE_NOT_FOUND}", why)
        return params or {}

    def parameter_protocol(self, ftp_params: dict[str, float]) -> None:
        """The fallback (PARAM_REQUEST_LIST) gives the same list; PARAM_SET is echoed in 1 s."""
        t = time.monotonic()
        self.send(self.mav.param_request_list_encode(*VEHICLE))
        first, t_first = self.wait("PARAM_VALUE", timeout_s=5.0, since=t)
        if not self.expect("PARAM_REQUEST_LIST: the first PARAM_VALUE within 5 s", first is not None):
            return
        end = time.monotonic() + 10.0
        while time.monotonic() < end and len({m.param_id for _, m in self.received("PARAM_VALUE", t)}) < first.param_count:
            time.sleep(0.05)
        values = {m.param_id: m for _, m in self.received("PARAM_VALUE", t)}
        types = {m.param_type for m in values.values()}
        self.figures["param_list_s (PARAM_REQUEST_LIST, all values)"] = max(tt for tt, _ in self.received("PARAM_VALUE", t)) - t
        self.expect("PARAM_REQUEST_LIST: every parameter, the same as the FTP file",
                    len(values) == first.param_count == len(ftp_params) and set(values) == set(ftp_params),
                    f"{len(values)} of {first.param_count}")
        self.expect("types UINT8..INT32 and REAL32 only", types <= {1, 2, 3, 4, 5, 6, 9}, f"{sorted(types)}")
        ints = [m for m in values.values() if m.param_type != m2.MAV_PARAM_TYPE_REAL32]
        self.expect("integers as plain float casts (ArduPilot)", all(m.param_value == float(int(m.param_value))
                                                                    and m.param_value == ftp_params[m.param_id]
                                                                    for m in ints))
        t = time.monotonic()
        self.send(self.mav.param_set_encode(*VEHICLE, b"LOS_K_ALONG", 0.3, m2.MAV_PARAM_TYPE_REAL32))
        echo, t_echo = self.wait("PARAM_VALUE", lambda m: m.param_id == "LOS_K_ALONG", 1.0, t)
        self.expect("PARAM_SET echoed by PARAM_VALUE within 1 s", echo is not None and abs(echo.param_value - 0.3) < 1e-6,
                    f"{(t_echo - t) * 1000:.0f} ms" if echo else "")

    def setup_checks(self, p: dict[str, float]) -> None:
        """No parameter a page reads is missing; QGC's setup checks pass (APM*Component)."""
        reads = list(PAGE_PARAMS) + list(RCMAPS) + ["INS_ACCOFFS_X", "INS_ACCOFFS_Y", "INS_ACCOFFS_Z",
                                                    "COMPASS_DEV_ID", "COMPASS_DEV_ID2", "COMPASS_DEV_ID3"]
        for m in RCMAPS:
            ch = int(p.get(m, 0))
            reads += [f"RC{ch}_MIN", f"RC{ch}_MAX", f"RC{ch}_TRIM"]
        for i, sfx in enumerate(("", "2", "3")):
            if p.get(f"COMPASS_DEV_ID{sfx}", 0):
                reads += [f"COMPASS_USE{sfx}"] + [f"COMPASS_OFS{sfx}_{a}" for a in "XYZ"]
        missing = sorted({n for n in reads if n not in p})
        self.expect("no 'Parameters are missing from firmware' popup", not missing, f"missing {missing}")
        radio = all(p.get(m, 0) > 0 for m in RCMAPS) and any(
            (p.get(f"RC{int(p[m])}_MIN"), p.get(f"RC{int(p[m])}_MAX"), p.get(f"RC{int(p[m])}_TRIM")) != (1100, 1900, 1500)
            for m in RCMAPS)
        self.expect("radio setup check passes (RCMAP_* mapped, a calibrated channel)", radio)
        accel = not all(p.get(f"INS_ACCOFFS_{a}", 0.0) == 0.0 for a in "XYZ")
        self.expect("accelerometer setup check passes (INS_ACCOFFS_* not all 0)", accel,
                    ", ".join(f"{p.get(f'INS_ACCOFFS_{a}', 0):.2f}" for a in "XYZ"))
        compass = all(not p.get(f"COMPASS_DEV_ID{s}", 0) or not p.get(f"COMPASS_USE{s}", 0)
                      or all(p.get(f"COMPASS_OFS{s}_{a}", 0.0) != 0.0 for a in "XYZ") for s in ("", "2", "3"))
        self.expect("compass setup check passes (no compass: COMPASS_DEV_ID* 0)", compass)
        self.expect("frame setup check passes (FRAME_CLASS non-zero where it exists)", p.get("FRAME_CLASS", 1) != 0)

    # -- plans (PlanManager) ---------------------------------------------------------------

    def download(self, mission_type: int) -> list | None:
        t = time.monotonic()
        self.send(self.mav.mission_request_list_encode(*VEHICLE, mission_type))
        count, _ = self.wait("MISSION_COUNT", lambda m: m.mission_type == mission_type, 1.5, t)
        if count is None:
            return None
        items = []
        for seq in range(count.count):
            t = time.monotonic()
            self.send(self.mav.mission_request_int_encode(*VEHICLE, seq, mission_type))
            item, _ = self.wait("MISSION_ITEM_INT", lambda m: m.seq == seq and m.mission_type == mission_type, 1.5, t)
            if item is None:
                return None
            items.append(item)
        self.send(self.mav.mission_ack_encode(*VEHICLE, m2.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def upload(self, items: list[tuple], mission_type: int = 0):
        """QGC's upload: MISSION_COUNT, then each MISSION_REQUEST_INT answered with MISSION_ITEM_INT."""
        t = time.monotonic()
        self.send(self.mav.mission_count_encode(*VEHICLE, len(items), mission_type))
        while True:
            req, _ = self.wait("MISSION_REQUEST_INT", lambda m: m.mission_type == mission_type, 1.5, t)
            ack, _ = self.wait("MISSION_ACK", lambda m: m.mission_type == mission_type, 0.0, t)
            if ack is not None:
                return ack
            if req is None:
                return None
            t = time.monotonic()
            frame, cmd, current, p, lat, lon, alt = items[req.seq]
            self.send(self.mav.mission_item_int_encode(*VEHICLE, req.seq, frame, cmd, current, 1, *p,
                                                       int(round(lat * 1e7)), int(round(lon * 1e7)), alt, mission_type))

    def plans(self) -> list:
        home_msg, _ = self.wait("HOME_POSITION", timeout_s=0.1)
        mission = self.download(0)
        self.expect("mission download: MISSION_REQUEST_INT / MISSION_ITEM_INT, mission_type checked",
                    mission is not None, f"{len(mission)} items" if mission is not None else "")
        if mission:
            home = mission[0]
            self.expect("item 0 is home (ArduPilot), shown as home, not as a waypoint",
                        home.command == m2.MAV_CMD_NAV_WAYPOINT and home.frame == m2.MAV_FRAME_GLOBAL
                        and abs(home.x - round(self.home.lat0_deg * 1e7)) <= 1, f"{home.x / 1e7:.7f} {home.y / 1e7:.7f}")
        for name, kind in (("fence", 1), ("rally", 2)):
            items = self.download(kind)
            self.expect(f"{name} loaded (its tab not greyed out)", items is not None)
        return mission or []

    # -- telemetry and streams ----------------------------------------------------------------

    def request_streams(self) -> float:
        t = time.monotonic()
        for stream in (m2.MAV_DATA_STREAM_RAW_SENSORS, m2.MAV_DATA_STREAM_EXTENDED_STATUS, m2.MAV_DATA_STREAM_RC_CHANNELS,
                       m2.MAV_DATA_STREAM_POSITION, m2.MAV_DATA_STREAM_EXTRA1, m2.MAV_DATA_STREAM_EXTRA2,
                       m2.MAV_DATA_STREAM_EXTRA3):
            self.send(self.mav.request_data_stream_encode(*VEHICLE, stream, 2, 1))
        for msg_id, name in ((m2.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                             (m2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE")):
            ts = self.command_long(m2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1_000_000)
            ack, _ = self.command_ack(m2.MAV_CMD_SET_MESSAGE_INTERVAL, ts)
            self.expect(f"SET_MESSAGE_INTERVAL {name} 1 Hz accepted", ack is not None and ack.result == 0,
                        f"result {ack.result}" if ack else "no ack")
        return t

    def telemetry(self, since: float) -> None:
        time.sleep(3.2)
        homes = self.received("HOME_POSITION", since + 0.5)
        self.expect("HOME_POSITION streamed at 1 Hz (home on the map; no stream re-requests)", 2 <= len(homes) <= 5,
                    f"{len(homes)} in 2.7 s")
        for kind in ("GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD", "GPS_RAW_INT", "BATTERY_STATUS", "SYS_STATUS"):
            self.expect(f"{kind} received", bool(self.received(kind, since)))
        ess = self.received("EXTENDED_SYS_STATE", since)
        self.expect("EXTENDED_SYS_STATE never says ON_GROUND (Go-to offered when armed)",
                    ess and all(m.landed_state != m2.MAV_LANDED_STATE_ON_GROUND for _, m in ess))

    # -- modes, arming, Go-to, mission --------------------------------------------------------------

    def set_mode(self, name: str) -> bool:
        for _attempt in range(3):                       # QGC waits 1.3 s for the heartbeat, 3 tries
            t = self.command_long(m2.MAV_CMD_DO_SET_MODE, m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ROVER[name])
            hb, t_hb = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and m.custom_mode == ROVER[name],
                                 1.3, t)
            if hb is not None:
                self.figures[f"mode_{name}_s"] = t_hb - t
                return True
        return False

    def arm(self) -> bool:
        end = time.monotonic() + 30.0
        while time.monotonic() < end:                   # until the ESCs report (the pre-arm check)
            t = self.command_long(m2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            ack, _ = self.command_ack(m2.MAV_CMD_COMPONENT_ARM_DISARM, t)
            if ack is not None and ack.result == 0:
                hb, _ = self.wait("HEARTBEAT", lambda m: m.base_mode & m2.MAV_MODE_FLAG_SAFETY_ARMED, 2.0, t)
                home, _ = self.wait("HOME_POSITION", timeout_s=0.5, since=t)
                self.expect("HOME_POSITION sent on arming", home is not None)
                return self.expect("armed: the heartbeat's SAFETY_ARMED bit, status ACTIVE ('flying')",
                                   hb is not None and hb.system_status == m2.MAV_STATE_ACTIVE)
            time.sleep(0.5)
        return self.expect("armed", False, "the arming command was never accepted")

    def goto(self, n: float, e: float) -> None:
        """Click-to-go: DO_REPOSITION (COMMAND_INT), then, until it has seen that ACCEPTED, also
        Guided and the MISSION_ITEM with current = 2 (APMFirmwarePlugin::guidedModeGotoLocation)."""
        lat, lon, _ = geodetic_from_ned(n, e, 0.0, self.home)
        t = time.monotonic()
        self.send(self.mav.command_int_encode(*VEHICLE, m2.MAV_FRAME_GLOBAL, m2.MAV_CMD_DO_REPOSITION, 0, 0, -1.0,
                                              m2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan,
                                              int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0))
        ack, _ = self.command_ack(m2.MAV_CMD_DO_REPOSITION, t)
        self.expect("Go-to: DO_REPOSITION accepted", ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED,
                    f"result {ack.result}" if ack else "no ack")
        self.expect("Go-to: in GUIDED", self.set_mode("GUIDED"))
        t = time.monotonic()
        self.send(self.mav.mission_item_encode(*VEHICLE, 0, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT, m2.MAV_CMD_NAV_WAYPOINT,
                                               2, 1, 0, 0, 0, 0, lat, lon, 0.0, 0))
        mack, t_ack = self.wait("MISSION_ACK", timeout_s=1.5, since=t)
        self.expect("Go-to: the guided MISSION_ITEM (current 2) answered by MISSION_ACK within 1.5 s",
                    mack is not None and mack.type == m2.MAV_MISSION_ACCEPTED,
                    f"{(t_ack - t) * 1000:.0f} ms" if mack else "none")
        start = self.boat_ned()
        d0 = math.hypot(n - start[0], e - start[1])
        end, d = time.monotonic() + 60.0, d0
        while time.monotonic() < end and d > 3.0:
            time.sleep(0.5)
            x, y = self.boat_ned()
            d = math.hypot(n - x, e - y)
        self.expect("Go-to: the boat goes there", d <= 3.0, f"{d0:.1f} m -> {d:.1f} m")

    def fly_plan(self, waypoints: list[tuple[float, float]]) -> None:
        """A QGC plan (its planned home as item 0, current 1; the waypoints after it), uploaded,
        downloaded as uploaded, started as QGC starts it, flown from item 1."""
        boat = self.boat_ned()
        planned_home = geodetic_from_ned(*boat, 0.0, self.home)[:2]
        items = [(m2.MAV_FRAME_GLOBAL, m2.MAV_CMD_NAV_WAYPOINT, 1, (0, 0, 0, 0), *planned_home, 0.0)]
        for n, e in waypoints:
            lat, lon, _ = geodetic_from_ned(n, e, 0.0, self.home)
            items.append((m2.MAV_FRAME_GLOBAL_RELATIVE_ALT, m2.MAV_CMD_NAV_WAYPOINT, 0, (0, 2.0, 0, math.nan), lat, lon,
                          0.0))
        ack = self.upload(items)
        self.expect("a QGC plan uploaded (home as item 0)", ack is not None and ack.type == m2.MAV_MISSION_ACCEPTED,
                    f"ack {ack.type}" if ack else "no ack")
        back = self.download(0) or []
        same = len(back) == len(items) and all(
            abs(b.x - round(it[4] * 1e7)) <= 1 and abs(b.y - round(it[5] * 1e7)) <= 1 and b.command == it[1]
            for b, it in zip(back[1:], items[1:]))
        self.expect("downloaded as it was uploaded (item 0: the vehicle's home)", same, f"{len(back)} items")
        self.set_mode("GUIDED")
        t = self.command_long(m2.MAV_CMD_MISSION_START, 0, 0)
        ack, _ = self.command_ack(m2.MAV_CMD_MISSION_START, t)
        self.expect("MISSION_START accepted (Guided, armed)", ack is not None and ack.result == 0)
        auto, _ = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and m.custom_mode == ROVER["AUTO"], 2.6, t)
        self.expect("in AUTO", auto is not None)
        done, _ = self.wait("MISSION_CURRENT", lambda m: m.mission_state == m2.MISSION_STATE_COMPLETE, 120.0, t)
        seqs = [m.seq for _, m in self.received("MISSION_CURRENT", t) if m.mission_state == m2.MISSION_STATE_ACTIVE]
        self.expect("the plan flown from item 1 (MISSION_CURRENT never 0 while active)", seqs and min(seqs) == 1,
                    f"active seqs {sorted(set(seqs))}")
        self.expect("every item flown, the mission complete at its last item (seq == total)",
                    done is not None and done.seq == done.total == len(waypoints),
                    f"seq {done.seq} total {done.total}" if done else "not complete")
        reached = [m.seq for _, m in self.received("MISSION_ITEM_REACHED", t)]
        self.expect("MISSION_ITEM_REACHED counts from item 1", reached and reached == list(range(1, len(waypoints) + 1)),
                    f"{reached}")

    def refused_mode(self) -> None:
        t = self.command_long(m2.MAV_CMD_DO_SET_MODE, m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ROVER["LOITER"])
        ack, _ = self.command_ack(m2.MAV_CMD_DO_SET_MODE, t)
        self.expect("a mode the boat has not (LOITER) refused", ack is not None and ack.result == m2.MAV_RESULT_DENIED)

    def mavlink2_only(self) -> None:
        self.expect("MAVLink 2 only (QGC drops MAVLink 1 frames)", self.mavlink1_frames == 0,
                    f"{self.mavlink1_frames} MAVLink 1 frames")
