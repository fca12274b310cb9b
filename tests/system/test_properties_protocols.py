"""Property tests (hypothesis) for the protocol handlers: the DroneCAN decoder, the MAVLink
mission protocol and the parameter service.

The contract checked: whatever arrives (random frames, random field values that fit the
wire, mutated valid sessions), the handler never raises, answers with messages of its
protocol, and keeps its state valid (a mission that validates, a current item inside it,
every parameter in its range). The decoder's own guard against internal exceptions is not
allowed to fire: ``internal_error`` stays 0.
"""

from __future__ import annotations

import math
import struct

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import drivers.mavlink_link  # noqa: F401  (sets MAVLINK20 before pymavlink is imported)
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from autopilot.gcs import fence_items as fi  # noqa: E402
from autopilot.mavlink import mission_items as mi  # noqa: E402
from autopilot.mavlink.mission_items import MissionItem, validate_mission  # noqa: E402
from autopilot.gcs.mission_protocol import MissionService  # noqa: E402
from autopilot.params.apply import build_param_table  # noqa: E402
from autopilot.params.service import ParamResponse, ParamService  # noqa: E402
from drivers.dronecan_codec import (FRAME_DISPOSITIONS, Decoder, DecodedMessage, encode_esc_status,  # noqa: E402
                                    encode_node_status, encode_raw_command)

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
VEHICLE = (1, 1)
GCS = (255, 190)

u8 = st.integers(0, 255)
u16 = st.integers(0, 65535)
i32 = st.integers(-2**31, 2**31 - 1)
f32 = st.one_of(st.floats(width=32, allow_nan=True, allow_infinity=True),
                st.sampled_from([0.0, -1.0, -2.0, 1.0, 3.4e38, -3.4e38, 1e-45, math.nan, math.inf]))


# -- DroneCAN decoder ---------------------------------------------------------------------

def _frame(can_id, data, ts, *, ext=True, remote=False, error=False, fd=False, dlc=None):
    return can.Message(arbitration_id=can_id, data=data, timestamp=ts, is_extended_id=ext,
                       is_remote_frame=remote, is_error_frame=error, is_fd=fd,
                       dlc=len(data) if dlc is None else dlc, check=False)


RANDOM_FRAME = st.builds(
    _frame, st.integers(0, 0x1FFFFFFF), st.binary(max_size=8), st.floats(0, 1e6),
    ext=st.booleans(), remote=st.booleans(), error=st.booleans(), fd=st.booleans(),
    dlc=st.one_of(st.none(), st.integers(0, 15)))


@st.composite
def _valid_frames(draw):
    kind = draw(st.sampled_from(["raw", "esc", "node"]))
    node = draw(st.integers(1, 127))
    tid = draw(st.integers(0, 31))
    if kind == "raw":
        cmds = draw(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=20))
        return encode_raw_command(cmds, node, tid)
    if kind == "esc":
        return encode_esc_status(draw(st.integers(0, 31)), draw(st.floats(-1e7, 1e7)), draw(st.floats(0, 100)),
                                 draw(st.floats(-100, 100)), draw(st.floats(0, 500)), draw(st.floats(0, 100)),
                                 draw(st.integers(0, 2**32 - 1)), node, tid)
    return encode_node_status(draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 3)), draw(st.integers(0, 7)),
                              draw(u16), node, tid)


@st.composite
def _mutated_stream(draw):
    frames = []
    for _ in range(draw(st.integers(1, 4))):
        frames.extend(draw(_valid_frames()))
    for _ in range(draw(st.integers(0, 4))):
        action = draw(st.sampled_from(["flip", "drop", "dup", "swap", "junk", "truncate"]))
        i = draw(st.integers(0, len(frames) - 1)) if frames else 0
        if action == "flip" and frames:
            data = bytearray(frames[i].data)
            if data:
                j = draw(st.integers(0, len(data) - 1))
                data[j] ^= 1 << draw(st.integers(0, 7))
            frames[i] = _frame(frames[i].arbitration_id ^ draw(st.sampled_from([0, 1, 0x80, 0x100, 1 << 24])),
                               bytes(data), frames[i].timestamp)
        elif action == "drop" and frames:
            del frames[i]
        elif action == "dup" and frames:
            frames.insert(i, frames[i])
        elif action == "swap" and len(frames) > 1:
            frames[i], frames[-1] = frames[-1], frames[i]
        elif action == "truncate" and frames and len(frames[i].data) > 1:
            frames[i] = _frame(frames[i].arbitration_id, bytes(frames[i].data[:-2]) + frames[i].data[-1:],
                               frames[i].timestamp)
        else:
            frames.insert(i, draw(RANDOM_FRAME))
    return frames


def _feed_all(frames, **kw):
    dec = Decoder(**kw)
    for f in frames:
        out = dec.feed(f)
        assert out is None or isinstance(out, DecodedMessage)
        if out is not None:
            for v in vars(out).values() if hasattr(out, "__dict__") else ():
                if isinstance(v, float):
                    assert math.isfinite(v) or math.isnan(v)
    stats = dec.stats
    assert stats["internal_error"] == 0, dec.last_error
    assert stats["frames"] == len(frames) == sum(stats[d] for d in FRAME_DISPOSITIONS)
    return dec


@FAST
@given(st.lists(st.one_of(RANDOM_FRAME, st.integers(), st.none(), st.binary(max_size=8)), max_size=30))
def test_decoder_random_frames_and_objects(frames):
    _feed_all(frames)


@FAST
@given(_mutated_stream())
def test_decoder_mutated_valid_streams(frames):
    _feed_all(frames)


@FAST
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=20), st.integers(1, 127), st.integers(0, 31))
def test_decoder_round_trip_raw_command(cmds, node, tid):
    dec = Decoder()
    outs = [dec.feed(f) for f in encode_raw_command(cmds, node, tid)]
    got = outs[-1]
    assert got is not None and all(o is None for o in outs[:-1])
    assert list(got.cmd) == [max(-8191, min(8191, round(c))) for c in cmds]
    assert got.source_node_id == node and got.transfer_id == tid


# -- MAVLink mission protocol -------------------------------------------------------------

VALID = [
    MissionItem(0, 6, mi.NAV_WAYPOINT, param2=3.0, x=59.9141234, y=10.7531987),
    MissionItem(1, 2, mi.DO_CHANGE_SPEED, param1=1.0, param2=2.5, param3=-1.0),
    MissionItem(2, 3, mi.NAV_LOITER_TURNS, param1=2.0, param3=-40.0, x=59.9152001, y=10.7549999),
    MissionItem(3, 2, mi.DO_JUMP, param1=0.0, param2=3.0),
    MissionItem(4, 2, mi.NAV_RETURN_TO_LAUNCH),
]
COMMANDS = st.one_of(st.sampled_from([mi.NAV_WAYPOINT, mi.DO_CHANGE_SPEED, mi.NAV_LOITER_TURNS, mi.NAV_LOITER_TIME,
                                      mi.DO_JUMP, mi.NAV_RETURN_TO_LAUNCH, mi.NAV_LOITER_UNLIM, 0, 65535,
                                      fi.POLYGON_INCLUSION, fi.POLYGON_EXCLUSION, fi.CIRCLE_INCLUSION,
                                      fi.CIRCLE_EXCLUSION, fi.FENCE_RETURN_POINT, fi.RALLY_POINT]), u16)
#: mission types a GCS sends: MISSION, FENCE, RALLY, and what the vehicle refuses
TYPES = st.sampled_from([0, 0, 1, 1, 2, 3, 255])
#: a fence: an inclusion square, an exclusion circle inside it, an exclusion triangle
_SQ = [(59.9130, 10.7520), (59.9160, 10.7520), (59.9160, 10.7560), (59.9130, 10.7560)]
VALID_FENCE = ([MissionItem(i, 6, fi.POLYGON_INCLUSION, param1=4.0, x=la, y=lo, mission_type=1)
                for i, (la, lo) in enumerate(_SQ)]
               + [MissionItem(4, 6, fi.CIRCLE_EXCLUSION, param1=30.0, x=59.9145, y=10.7540, mission_type=1)]
               + [MissionItem(5 + i, 6, fi.POLYGON_EXCLUSION, param1=3.0, x=la, y=lo, mission_type=1)
                  for i, (la, lo) in enumerate([(59.9132, 10.7522), (59.9134, 10.7522), (59.9134, 10.7525)])])


def _wire(msg, packer):
    parser = mavlink2.MAVLink(None)
    parsed = parser.parse_buffer(msg.pack(packer))
    assert parsed and len(parsed) == 1
    return parsed[0]


def _item_msg(mav, seq, frame, command, current, auto, p, x, y, z, mtype=0, as_int=True):
    if as_int:
        return mav.mission_item_int_encode(*VEHICLE, seq, frame, command, current, auto, *p, x, y, z, mtype)
    return mav.mission_item_encode(*VEHICLE, seq, frame, command, current, auto, *p, x, y, z, mtype)


@st.composite
def _gcs_message(draw, mav):
    kind = draw(st.sampled_from(["count", "item", "item", "item", "request_list", "request", "ack", "clear",
                                 "set_current", "partial", "other_target"]))
    if kind == "count":
        return mav.mission_count_encode(*VEHICLE, draw(st.one_of(st.integers(0, 8), u16)), draw(TYPES))
    if kind == "item":
        as_int = draw(st.booleans())
        xy = i32 if as_int else f32
        return _item_msg(mav, draw(st.one_of(st.integers(0, 8), u16)), draw(st.sampled_from([0, 2, 3, 6, 10, 255])),
                         draw(COMMANDS), draw(u8), draw(u8), [draw(f32) for _ in range(4)], draw(xy), draw(xy),
                         draw(f32), draw(st.sampled_from([0, 0, 1, 1, 2])), as_int)
    if kind == "request_list":
        return mav.mission_request_list_encode(*VEHICLE, draw(TYPES))
    if kind == "request":
        seq = draw(st.one_of(st.integers(0, 8), u16))
        if draw(st.booleans()):
            return mav.mission_request_int_encode(*VEHICLE, seq, draw(TYPES))
        return mav.mission_request_encode(*VEHICLE, seq, draw(TYPES))
    if kind == "ack":
        return mav.mission_ack_encode(*VEHICLE, draw(u8), draw(st.sampled_from([0, 1, 2])))
    if kind == "clear":
        return mav.mission_clear_all_encode(*VEHICLE, draw(TYPES))
    if kind == "set_current":
        return mav.mission_set_current_encode(*VEHICLE, draw(st.one_of(st.integers(0, 8), u16)))
    if kind == "partial":
        return mav.mission_write_partial_list_encode(*VEHICLE, draw(st.integers(-5, 5)), draw(st.integers(-5, 5)), 0)
    return mav.mission_count_encode(draw(u8), draw(u8), draw(u16), 0)


def _session_checks(svc):
    ok, _, text = validate_mission(svc.mission)
    assert ok, text
    for check, mission_type in ((fi.validate_fence, 1), (fi.validate_rally, 2)):   # each plan stays valid
        ok, _, text = check(svc.plan(mission_type))
        assert ok, text
        assert all(it.mission_type == mission_type for it in svc.plan(mission_type))
    assert svc.current_seq == 0 or 0 <= svc.current_seq < len(svc.mission)


@st.composite
def _session(draw):
    """A GCS session: random messages from two GCSs, with polls at increasing times."""
    gcs = [mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1]),
           mavlink2.MAVLink(None, srcSystem=254, srcComponent=190)]
    steps = []
    for _ in range(draw(st.integers(1, 25))):
        if draw(st.integers(0, 4)) == 0:
            steps.append(("poll", draw(st.floats(0, 2.0))))
        else:
            mav = gcs[draw(st.integers(0, 1))]
            steps.append(("msg", _wire(draw(_gcs_message(mav)), mav)))
    return steps


def _run_session(steps, mission=VALID, fence=()):
    vehicle_mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
    svc = MissionService(vehicle_mav, mission=mission)
    svc.install(fence, 1)
    now = 0.0
    for kind, what in steps:
        if kind == "poll":
            now += what
            out = svc.poll(now)
        else:
            out = svc.handle(what, now)
        assert isinstance(out, list)
        for m in out:
            _wire(m, vehicle_mav)  # every answer packs for the wire
        _session_checks(svc)
    return svc


@FAST
@given(_session())
def test_mission_service_random_sessions(steps):
    _run_session(steps)


@st.composite
def _mutated_upload(draw, plan=VALID, mission_type=0):
    """A valid upload of ``plan`` with a few of its items' fields replaced by wrong values."""
    mav = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    steps = [("msg", _wire(mav.mission_count_encode(*VEHICLE, len(plan), mission_type), mav))]
    bad = set(draw(st.lists(st.integers(0, len(plan) - 1), max_size=3)))
    for it in plan:
        fields = dict(seq=it.seq, frame=it.frame, command=it.command, current=0, auto=1,
                      p=[it.param1, it.param2, it.param3, it.param4], x=mi.int_xy(it)[0], y=mi.int_xy(it)[1],
                      z=it.z)
        if it.seq in bad:
            key = draw(st.sampled_from(["seq", "frame", "command", "p", "x", "y", "z", "current"]))
            if key == "p":
                fields["p"][draw(st.integers(0, 3))] = draw(f32)
            elif key in ("x", "y"):
                fields[key] = draw(i32)
            elif key == "z":
                fields[key] = draw(f32)
            elif key in ("frame", "current"):
                fields[key] = draw(u8)
            else:
                fields[key] = draw(u16)
        steps.append(("msg", _wire(_item_msg(mav, fields["seq"], fields["frame"], fields["command"], fields["current"],
                                             fields["auto"], fields["p"], fields["x"], fields["y"], fields["z"],
                                             mission_type), mav)))
    steps.append(("msg", _wire(mav.mission_set_current_encode(*VEHICLE, draw(st.integers(0, 7))), mav)))
    return bad, steps


@FAST
@given(_mutated_upload())
def test_mission_service_mutated_uploads(case):
    bad, steps = case
    svc = _run_session(steps, mission=())
    if not bad:
        assert len(svc.mission) == len(VALID)


@FAST
@given(_mutated_upload(VALID_FENCE, 1))
def test_mission_service_mutated_fence_uploads(case):
    """A fence upload with wrong fields: accepted only if still a valid fence (else the old
    one stays); the MISSION plan is never touched."""
    bad, steps = case
    svc = _run_session(steps, fence=VALID_FENCE[:4])
    assert len(svc.mission) == len(VALID)
    if not bad:
        assert len(svc.plan(1)) == len(VALID_FENCE)
    else:
        assert len(svc.plan(1)) in (4, len(VALID_FENCE))


# -- parameter service --------------------------------------------------------------------

PARAM_NAMES = list(build_param_table())
PARAM_ID = st.one_of(st.sampled_from(PARAM_NAMES).map(str.encode), st.binary(max_size=16),
                     st.sampled_from([b"", b"\xff" * 16, b"CTRL_TYPE\x00junk", b"ctrl_type", b"A" * 16]))


@st.composite
def _param_message(draw, mav):
    kind = draw(st.sampled_from(["set", "set", "set", "read", "list", "other"]))
    target = draw(st.sampled_from([VEHICLE, VEHICLE, (0, 0), (1, 0), (2, 1), (1, 7)]))
    if kind == "set":
        return mav.param_set_encode(*target, draw(PARAM_ID), draw(f32), draw(st.integers(0, 10)))
    if kind == "read":
        return mav.param_request_read_encode(*target, draw(PARAM_ID), draw(st.integers(-32768, 32767)))
    if kind == "list":
        return mav.param_request_list_encode(*target)
    return mav.heartbeat_encode(draw(u8), draw(u8), 0, 0, 0)


@FAST
@given(st.data())
def test_param_service_random_messages(data):
    table = build_param_table()
    vehicle_mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
    svc = ParamService(table, vehicle_mav)
    gcs = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    now = 0.0
    for _ in range(data.draw(st.integers(1, 20))):
        if data.draw(st.integers(0, 4)) == 0:
            now += data.draw(st.one_of(st.floats(-1, 5), st.sampled_from([math.nan, math.inf])))
            out = svc.poll(now)
        else:
            resp = svc.handle(_wire(data.draw(_param_message(gcs)), gcs))
            assert isinstance(resp, ParamResponse)
            out = list(resp.messages) if hasattr(resp, "messages") else []
        for m in out:
            _wire(m, vehicle_mav)
    for name in table:
        v = table.get(name)
        assert math.isfinite(v) and table.check(name, v)[0] is not None, (name, v)


@FAST
@given(st.sampled_from(PARAM_NAMES), f32)
def test_param_set_reply_is_the_value_in_force(name, value):
    table = build_param_table()
    vehicle_mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
    svc = ParamService(table, vehicle_mav)
    gcs = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    resp = svc.handle(_wire(gcs.param_set_encode(*VEHICLE, name.encode(), value, 9), gcs))
    (reply,) = resp.messages
    echoed = _wire(reply, vehicle_mav)
    held = table.get(name)
    spec = table.spec(name)
    if spec.is_integer:
        assert struct.unpack("<i", struct.pack("<f", echoed.param_value))[0] == held or echoed.param_value == held
    else:
        assert echoed.param_value == held
    if not resp.set_result.ok:
        assert resp.set_result.reason.strip() and resp.set_result.reason.startswith(name)


# -- the ground station: router, vehicle commands and modes, telemetry --------------------

from autopilot.mavlink.enums import ROVER_MODES, mavlink  # noqa: E402
from autopilot.gcs.station import GroundStation, StationEvents  # noqa: E402
from autopilot.gcs.telemetry import VehicleState  # noqa: E402
from autopilot.gcs.vehicle import VehicleContext  # noqa: E402
from core.geodesy import Home  # noqa: E402

HOME = Home(63.4305, 10.3951, 0.0)
CMDS = st.one_of(st.sampled_from([mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE,
                                  mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_MISSION_START,
                                  mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                  mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_GET_HOME_POSITION,
                                  mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, mavlink.MAV_CMD_DO_REPOSITION,
                                  mavlink.MAV_CMD_NAV_LOITER_UNLIM, 21196]), u16)
CMD_PARAM = st.one_of(f32, st.sampled_from([0.0, 1.0, 21196.0, 2989.0, 4.0, 10.0, 11.0, 15.0, 242.0, 33.0, -1.0]))
i16 = st.integers(-32768, 32767)


@st.composite
def _station_message(draw, mav):
    kind = draw(st.sampled_from(["long", "long", "int", "mode", "heartbeat", "manual", "rc", "target_global",
                                 "target_local", "signing", "mission", "param"]))
    tgt = draw(st.sampled_from([VEHICLE, VEHICLE, (0, 0), (1, 0), (2, 1)]))
    if kind == "long":
        return mav.command_long_encode(*tgt, draw(CMDS), draw(u8), *[draw(CMD_PARAM) for _ in range(7)])
    if kind == "int":
        return mav.command_int_encode(*tgt, draw(st.sampled_from([0, 3, 5, 6, 255])), draw(CMDS), draw(u8), draw(u8),
                                      *[draw(CMD_PARAM) for _ in range(4)], draw(i32), draw(i32), draw(f32))
    if kind == "mode":
        return mav.set_mode_encode(tgt[0], draw(st.sampled_from([0, 1, 129, 255])),
                                   draw(st.one_of(st.sampled_from(sorted(ROVER_MODES.values())), st.integers(0, 2**32 - 1))))
    if kind == "heartbeat":
        return mav.heartbeat_encode(draw(st.sampled_from([6, 1, 10, 0])), draw(st.sampled_from([8, 3, 0])),
                                    draw(u8), draw(st.integers(0, 2**32 - 1)), draw(u8))
    if kind == "manual":
        return mav.manual_control_encode(tgt[0], draw(i16), draw(i16), draw(i16), draw(i16), draw(u16))
    if kind == "rc":
        return mav.rc_channels_override_encode(*tgt, *[draw(u16) for _ in range(8)])
    if kind == "target_global":
        return mav.set_position_target_global_int_encode(draw(st.integers(0, 2**32 - 1)), *tgt,
                                                         draw(st.sampled_from([0, 5, 6, 11])), draw(u16), draw(i32),
                                                         draw(i32), *[draw(f32) for _ in range(7)], draw(f32), draw(f32))
    if kind == "target_local":
        return mav.set_position_target_local_ned_encode(draw(st.integers(0, 2**32 - 1)), *tgt,
                                                        draw(st.sampled_from([0, 1, 7, 8, 9])), draw(u16),
                                                        *[draw(f32) for _ in range(9)], draw(f32), draw(f32))
    if kind == "signing":
        return mav.setup_signing_encode(*tgt, draw(st.binary(min_size=32, max_size=32)), draw(st.integers(0, 2**48)))
    if kind == "mission":
        return draw(_gcs_message(mav))
    return draw(_param_message(mav))


CTX = st.builds(VehicleContext, nav_fresh=st.booleans(), mission_valid=st.booleans(), escs_reporting=st.booleans(),
                x_m=st.one_of(st.floats(-1e4, 1e4), st.just(math.nan)), y_m=st.floats(-1e4, 1e4),
                psi_rad=st.floats(-10, 10), mission_count=st.one_of(st.none(), st.integers(0, 5)))


@FAST
@given(st.data())
def test_ground_station_random_sessions(data):
    vehicle_mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
    table = build_param_table()
    station = GroundStation(vehicle_mav, HOME, table, mission=VALID)
    gcs = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    state = VehicleState()
    now = 0.0
    for _ in range(data.draw(st.integers(1, 25))):
        ctx = data.draw(CTX)
        if data.draw(st.integers(0, 4)) == 0:
            now += data.draw(st.floats(0, 10))
            out = station.poll(now, ctx, state)
        else:
            out = station.handle(_wire(data.draw(_station_message(gcs)), gcs), now, ctx, state)
        assert isinstance(out, list)
        for m in out:
            _wire(m, vehicle_mav)        # every answer packs for the wire
        assert station.vehicle.mode in ROVER_MODES
        _session_checks(station.missions)
        assert isinstance(station.drain_events(), StationEvents)
    for name in table:
        assert table.check(name, table.get(name))[0] is not None
