"""Vehicle modes, arming and commands: real MAVLink 2 wire round trips to VehicleModes.

Every message is packed by one pymavlink MAVLink object and parsed by another, so field
types, float32 rounding and addressing are those of the wire.
"""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.gcs import statustext, vehicle as vh
from autopilot.mavlink.enums import INT16_MAX, ROVER_MODES, mavlink
from autopilot.gcs.vehicle import MavResult as R
from autopilot.gcs.vehicle import Severity, VehicleContext, VehicleModes
from core.geodesy import Home, geodetic_from_ned, ned_from_geodetic
from mavlink_wire import GCS, OTHER_GCS, VEHICLE, Wire, carry, encoder

HOME = Home(59.9, 10.7, 2.0)

OK = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=10.0, y_m=-5.0,
                    psi_rad=0.5, mission_count=4)
NO_NAV = VehicleContext(nav_fresh=False, mission_valid=True, escs_reporting=True, x_m=10.0, y_m=-5.0)
NO_ESC = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=False, x_m=10.0, y_m=-5.0)
NO_MISSION = VehicleContext(nav_fresh=True, mission_valid=False, escs_reporting=True, x_m=10.0, y_m=-5.0)
NOTHING = VehicleContext()

MODE = {name: ROVER_MODES[name] for name in ("MANUAL", "HOLD", "AUTO", "RTL", "GUIDED")}
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
SET_MODE = mavlink.MAV_CMD_DO_SET_MODE


class VehicleWire(Wire):
    """A vehicle (VehicleModes) and ground stations joined by packed bytes."""

    def __init__(self, **kw):
        super().__init__()
        kw.setdefault("home", HOME)
        self.vm = VehicleModes(self.vehicle_mav, **kw)
        self.reply = None

    def send(self, msg, ctx=OK, sender=None):
        """GCS -> vehicle; returns what the vehicle answered, as the GCS parses it."""
        self.reply = self.vm.handle(self.to_vehicle(msg, sender), self.now, ctx)
        return self.to_gcs(self.reply)

    def poll(self, now, ctx=OK):
        self.now = now
        return self.to_gcs(self.vm.poll(now, ctx))

    # GCS-side builders
    def long(self, cmd, *params, target=VEHICLE, mav=None):
        p = list(params) + [0.0] * (7 - len(params))
        return (mav or self.gcs_mav).command_long_encode(target[0], target[1], cmd, 0, *p)

    def int_(self, cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0, frame=2, target=VEHICLE):
        return self.gcs_mav.command_int_encode(target[0], target[1], frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)

    def command(self, cmd, *params, ctx=OK, **kw):
        """Send a COMMAND_LONG; return (ack, [statustext texts])."""
        out = self.send(self.long(cmd, *params, **kw), ctx)
        return split(out)

    def arm(self, ctx=OK, force=False):
        return self.command(ARM, 1.0, vh.FORCE_MAGIC if force else 0.0, ctx=ctx)

    def mode(self, name, ctx=OK):
        return self.command(SET_MODE, 1.0, float(MODE[name]), ctx=ctx)

    def heartbeat(self, mav=None, mav_type=mavlink2.MAV_TYPE_GCS):
        mav = mav or self.gcs_mav
        return self.send(mav.heartbeat_encode(mav_type, 8, 0, 0, 4), sender=mav)


def split(out):
    acks = [m for m in out if m.get_type() == "COMMAND_ACK"]
    texts = [m.text for m in out if m.get_type() == "STATUSTEXT"]
    assert len(acks) + len(texts) == len(out)
    assert len(acks) <= 1
    return (acks[0] if acks else None), texts


def check_ack(ack, command, result, dest=GCS):
    assert ack is not None
    assert ack.command == command
    assert ack.result == result, f"result {ack.result}, expected {result}"
    assert (ack.target_system, ack.target_component) == dest


# --- arming -----------------------------------------------------------------------------------


def test_arm_with_all_checks_passing_and_disarm():
    w = VehicleWire()
    ack, texts = w.arm()
    check_ack(ack, ARM, R.ACCEPTED)
    assert texts == [] and w.vm.armed
    ack, texts = w.command(ARM, 0.0)
    check_ack(ack, ARM, R.ACCEPTED)
    assert not w.vm.armed
    events = w.vm.drain_events()
    assert [e.text for e in events] == ["Armed by GCS 255", "Disarmed by GCS 255"]
    assert all(e.severity == Severity.INFO and not e.announced for e in events)


@pytest.mark.parametrize("ctx, result, reason", [
    (NO_NAV, R.TEMPORARILY_REJECTED, "PreArm: navigation not fresh"),
    (NO_ESC, R.TEMPORARILY_REJECTED, "PreArm: ESCs not reporting"),
])
def test_arm_refused_by_each_prearm_check(ctx, result, reason):
    w = VehicleWire()
    ack, texts = w.arm(ctx)
    check_ack(ack, ARM, result)
    assert texts == [reason]
    assert not w.vm.armed
    (ev,) = w.vm.drain_events()
    assert ev.text == reason and ev.severity == Severity.WARNING and ev.announced


def test_arm_in_auto_needs_a_valid_mission():
    w = VehicleWire()
    check_ack(w.mode("AUTO")[0], SET_MODE, R.ACCEPTED)
    ack, texts = w.arm(NO_MISSION)
    check_ack(ack, ARM, R.FAILED)                 # the operator must upload one: not temporary
    assert texts == ["PreArm: no valid mission for AUTO"]
    # in MANUAL the mission does not matter
    w.mode("MANUAL")
    check_ack(w.arm(NO_MISSION)[0], ARM, R.ACCEPTED)


def test_every_failing_check_is_reported_and_failed_dominates():
    w = VehicleWire()
    w.mode("AUTO")
    ack, texts = w.arm(NOTHING)
    check_ack(ack, ARM, R.FAILED)
    assert texts == ["PreArm: navigation not fresh", "PreArm: ESCs not reporting",
                     "PreArm: no valid mission for AUTO"]


def test_force_arm_skips_checks_and_disarm_is_always_allowed():
    w = VehicleWire()
    ack, texts = w.arm(NOTHING, force=True)
    check_ack(ack, ARM, R.ACCEPTED)
    assert texts == [] and w.vm.armed
    (ev,) = w.vm.drain_events()
    assert "forced" in ev.text and ev.severity == Severity.WARNING
    check_ack(w.arm(NOTHING)[0], ARM, R.ACCEPTED)           # already armed
    check_ack(w.command(ARM, 0.0, ctx=NOTHING)[0], ARM, R.ACCEPTED)
    assert not w.vm.armed
    check_ack(w.command(ARM, 0.0, float(vh.FORCE_MAGIC), ctx=NOTHING)[0], ARM, R.ACCEPTED)  # disarmed already
    assert not w.vm.armed


def test_arm_with_a_bad_param1_is_denied():
    w = VehicleWire()
    ack, texts = w.command(ARM, 2.0)
    check_ack(ack, ARM, R.DENIED)
    assert texts == ["Arm: param1 2 must be 0 or 1"] and not w.vm.armed


def test_arming_checks_can_be_disabled():
    w = VehicleWire(arming_checks={"escs"})
    check_ack(w.arm(NO_NAV)[0], ARM, R.ACCEPTED)


def test_arming_in_hold_refreshes_the_hold_position():
    w = VehicleWire()
    assert w.vm.mode == "HOLD" and w.vm.hold_xy is None
    w.arm(VehicleContext(nav_fresh=True, escs_reporting=True, x_m=3.0, y_m=4.0))
    assert w.vm.hold_xy == (3.0, 4.0)


# --- modes ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, ctx, result, text", [
    ("MANUAL", NOTHING, R.ACCEPTED, None),
    ("GUIDED", OK, R.ACCEPTED, None),
    ("AUTO", OK, R.ACCEPTED, None),
    ("RTL", OK, R.ACCEPTED, None),
    ("GUIDED", NO_NAV, R.TEMPORARILY_REJECTED, "Mode GUIDED: navigation not fresh"),
    ("RTL", NO_NAV, R.TEMPORARILY_REJECTED, "Mode RTL: navigation not fresh"),
    ("AUTO", NO_NAV, R.TEMPORARILY_REJECTED, "Mode AUTO: navigation not fresh"),
    ("AUTO", NO_MISSION, R.FAILED, "Mode AUTO: no valid mission"),
])
@pytest.mark.parametrize("as_int", [False, True])
def test_mode_change_from_manual(name, ctx, result, text, as_int):
    w = VehicleWire(initial_mode="MANUAL")
    if as_int:
        ack, texts = split(w.send(w.int_(SET_MODE, 1.0, float(MODE[name])), ctx))
    else:
        ack, texts = w.mode(name, ctx)
    check_ack(ack, SET_MODE, result)
    assert texts == ([] if text is None else [text])
    assert w.vm.mode == (name if result == R.ACCEPTED else "MANUAL")
    events = w.vm.drain_events()
    if result == R.ACCEPTED and name != "MANUAL":
        assert [e.text for e in events] == [f"Mode {name} (was MANUAL): GCS 255"]
        assert w.vm.mode_changes == 1
    elif result != R.ACCEPTED:
        assert [(e.text, e.severity, e.announced) for e in events] == [(text, Severity.WARNING, True)]
        assert w.vm.mode_changes == 0
    else:  # MANUAL -> MANUAL: accepted, nothing happens
        assert events == [] and w.vm.mode_changes == 0


def test_hold_needs_navigation_and_records_where_it_was_entered():
    w = VehicleWire(initial_mode="MANUAL")
    ack, texts = w.mode("HOLD", NO_NAV)
    check_ack(ack, SET_MODE, R.TEMPORARILY_REJECTED)
    assert texts == ["Mode HOLD: navigation not fresh"]
    check_ack(w.mode("HOLD", OK)[0], SET_MODE, R.ACCEPTED)
    assert w.vm.hold_xy == (10.0, -5.0)
    assert w.vm.mode_number == 4


def test_guided_starts_at_the_current_position():
    w = VehicleWire()
    w.mode("GUIDED")
    assert w.vm.guided_target == (10.0, -5.0)


@pytest.mark.parametrize("base, custom, text", [
    (1.0, 5.0, "Mode LOITER not supported"),
    (1.0, 1.0, "Mode ACRO not supported"),
    (1.0, 99.0, "Mode 99 unknown"),
    (1.0, 4.5, "Mode: custom mode 4.5 invalid"),
    (0.0, 10.0, "Mode: base mode 0 lacks custom-mode flag"),
    (128.0, 10.0, "Mode: base mode 128 lacks custom-mode flag"),
])
def test_unsupported_modes_are_denied(base, custom, text):
    w = VehicleWire()
    ack, texts = w.command(SET_MODE, base, custom)
    check_ack(ack, SET_MODE, R.DENIED)
    assert texts == [text] and w.vm.mode == "HOLD"


def test_base_mode_bits_besides_custom_mode_are_ignored():
    w = VehicleWire()
    check_ack(w.command(SET_MODE, 1.0 + 128.0 + 64.0, 0.0)[0], SET_MODE, R.ACCEPTED)   # SAFETY_ARMED set
    assert w.vm.mode == "MANUAL" and not w.vm.armed


def test_same_mode_is_accepted_without_a_change():
    w = VehicleWire()
    w.mode("GUIDED")
    w.vm.drain_events()
    check_ack(w.mode("GUIDED", NO_NAV)[0], SET_MODE, R.ACCEPTED)
    assert w.vm.drain_events() == [] and w.vm.mode_changes == 1


def test_set_mode_message():
    w = VehicleWire()
    out = w.send(w.gcs_mav.set_mode_encode(VEHICLE[0], 1, MODE["MANUAL"]))
    ack, texts = split(out)
    check_ack(ack, vh.SET_MODE_MSG_ID, R.ACCEPTED)
    assert w.vm.mode == "MANUAL"
    ack, texts = split(w.send(w.gcs_mav.set_mode_encode(VEHICLE[0], 1, MODE["AUTO"]), NO_MISSION))
    check_ack(ack, vh.SET_MODE_MSG_ID, R.FAILED)
    assert texts == ["Mode AUTO: no valid mission"] and w.vm.mode == "MANUAL"
    assert w.send(w.gcs_mav.set_mode_encode(7, 1, MODE["AUTO"])) == []     # another vehicle's


def test_internal_set_mode_and_disarm():
    w = VehicleWire()
    w.arm()
    w.vm.drain_events()
    assert w.vm.set_mode("AUTO", 1.0, NO_MISSION) == (R.FAILED, ["Mode AUTO: no valid mission"])
    assert w.vm.set_mode("AUTO", 1.0, OK, reason="test") == (R.ACCEPTED, [])
    w.vm.disarm(2.0, "ESC fault")
    assert [e.text for e in w.vm.drain_events()] == ["Mode AUTO: no valid mission", "Mode AUTO (was HOLD): test",
                                                     "Disarmed by ESC fault"]


# --- other commands ---------------------------------------------------------------------------


def test_unknown_command_is_unsupported():
    w = VehicleWire()
    ack, texts = w.command(31000)
    check_ack(ack, 31000, R.UNSUPPORTED)
    assert texts == []
    ack, texts = split(w.send(w.int_(31001)))
    check_ack(ack, 31001, R.UNSUPPORTED)


def test_target_filtering_and_ack_to_the_sender():
    w = VehicleWire()
    assert w.send(w.long(ARM, 1.0, target=(2, 1))) == []            # another system
    assert w.send(w.long(ARM, 1.0, target=(1, 154))) == []          # another component of ours
    assert not w.vm.armed and not w.reply.handled
    ack, _ = split(w.send(w.long(ARM, 1.0, target=(0, 0), mav=w.other_gcs_mav), sender=w.other_gcs_mav))
    check_ack(ack, ARM, R.ACCEPTED, dest=OTHER_GCS)                  # broadcast; ack to that sender
    assert w.vm.armed
    ack, _ = split(w.send(w.long(ARM, 0.0, target=(1, 0))))
    check_ack(ack, ARM, R.ACCEPTED, dest=GCS)


@pytest.mark.parametrize("cmd", [mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_CMD_REQUEST_MESSAGE,
                                 mavlink.MAV_CMD_GET_HOME_POSITION, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT])
def test_stream_and_mission_commands_are_deferred_to_the_caller(cmd):
    w = VehicleWire()
    assert w.send(w.long(cmd, 33.0, 200000.0)) == []
    d = w.reply.deferred
    assert w.reply.handled and d is not None
    assert d.command == cmd and d.params[:2] == (33.0, 200000.0) and d.sender == GCS and d.frame is None
    ack = carry(w.vm.command_ack(d, R.ACCEPTED), w.vehicle_mav, w._to_gcs)
    check_ack(ack, cmd, R.ACCEPTED)
    w.send(w.int_(cmd, 1.0, x=5, frame=0))
    assert w.reply.deferred.params[4] == 5.0 and w.reply.deferred.frame == 0


def test_return_to_launch():
    w = VehicleWire(initial_mode="MANUAL")
    ack, texts = w.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, ctx=NO_NAV)
    check_ack(ack, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, R.TEMPORARILY_REJECTED)
    assert texts == ["Mode RTL: navigation not fresh"]
    check_ack(w.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)[0], mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, R.ACCEPTED)
    assert w.vm.mode == "RTL" and w.vm.rtl_xy == (0.0, 0.0)


def test_mission_start():
    w = VehicleWire()
    start = mavlink.MAV_CMD_MISSION_START
    ack, texts = w.command(start, 0.0, 0.0, ctx=NO_MISSION)
    check_ack(ack, start, R.FAILED)
    assert texts == ["Mission start: no valid mission"] and w.vm.take_mission_start() is None
    check_ack(w.command(start, 4.0)[0], start, R.DENIED)          # mission_count is 4
    check_ack(w.command(start, -1.0)[0], start, R.DENIED)
    check_ack(w.command(start, 1.5)[0], start, R.DENIED)
    check_ack(w.command(start, 0.0, 0.0)[0], start, R.ACCEPTED)
    assert w.vm.mode == "AUTO"
    assert w.vm.take_mission_start() == 0 and w.vm.take_mission_start() is None
    check_ack(w.command(start, 2.0)[0], start, R.ACCEPTED)        # already in AUTO: restart at 2
    assert w.vm.take_mission_start() == 2


def test_change_speed():
    w = VehicleWire()
    cs = mavlink.MAV_CMD_DO_CHANGE_SPEED
    ack, texts = w.command(cs, 1.0, 2.0)
    check_ack(ack, cs, R.FAILED)                                  # HOLD has no speed
    assert texts == ["Speed: not used in HOLD"]
    w.mode("AUTO")
    check_ack(w.command(cs, 1.0, 2.5)[0], cs, R.ACCEPTED)
    assert (w.vm.speed_mps, w.vm.speed_changes) == (2.5, 1)
    check_ack(w.command(cs, 0.0, -1.0)[0], cs, R.ACCEPTED)        # no change
    assert (w.vm.speed_mps, w.vm.speed_changes) == (2.5, 1)
    for bad in ((1.0, 0.0), (1.0, 21.0), (1.0, -3.0), (2.0, 1.0), (1.0, 1.0, 0.0, 1.0)):
        check_ack(w.command(cs, *bad)[0], cs, R.DENIED)
    assert w.vm.speed_mps == 2.5
    check_ack(w.command(cs, 1.0, -2.0)[0], cs, R.ACCEPTED)        # back to the default
    assert (w.vm.speed_mps, w.vm.speed_changes) == (None, 2)
    w.command(cs, 1.0, 1.5)
    w.mode("GUIDED")                                              # a mode change ends it (spec)
    assert (w.vm.speed_mps, w.vm.speed_changes) == (None, 4)


def test_condition_yaw_sets_the_heading_on_station_until_the_mode_changes():
    w = VehicleWire()
    cy = mavlink.MAV_CMD_CONDITION_YAW
    check_ack(w.command(cy, 90.0)[0], cy, R.ACCEPTED)                 # HOLD: absolute 90 deg
    assert w.vm.station_heading_rad == pytest.approx(math.pi / 2, abs=1e-6)
    check_ack(w.command(cy, 30.0, 0.0, -1.0, 1.0)[0], cy, R.ACCEPTED)  # 30 deg to port of 0.5 rad
    assert w.vm.station_heading_rad == pytest.approx(0.5 - math.radians(30.0), abs=1e-6)
    for bad in ((400.0,), (-1.0,), (10.0, 0.0, 0.0, 2.0)):
        check_ack(w.command(cy, *bad)[0], cy, R.DENIED)
    ack, texts = w.command(cy, 10.0, 0.0, 1.0, 1.0, ctx=VehicleContext(nav_fresh=True, mission_valid=True,
                                                                       escs_reporting=True))
    check_ack(ack, cy, R.TEMPORARILY_REJECTED)                         # relative, no heading known
    w.mode("AUTO")                                                     # a mode change ends it
    assert w.vm.station_heading_rad is None
    ack, texts = w.command(cy, 90.0)
    check_ack(ack, cy, R.FAILED)
    assert texts == ["Yaw: not used in AUTO"]


# --- manual inputs ----------------------------------------------------------------------------


def manual(w, x=0, y=0, z=0, r=0, target=VEHICLE[0]):
    return w.send(w.gcs_mav.manual_control_encode(target, x, y, z, r, 0))


def rc(w, ch1=65535, ch3=65535, target=VEHICLE):
    chans = [ch1, 65535, ch3] + [65535] * 5
    return w.send(w.gcs_mav.rc_channels_override_encode(target[0], target[1], *chans))


def test_manual_control_mapping_and_timeout():
    w = VehicleWire(initial_mode="MANUAL")
    assert manual(w, x=500, r=-250, y=900, z=100) == []
    assert w.vm.manual_demand(0.0) == (0.5, -0.25)
    manual(w, x=2000, r=-1000)
    assert w.vm.manual_demand(0.0) == (1.0, -1.0)                 # clipped
    manual(w, x=INT16_MAX, r=300)                              # invalid surge axis: kept
    assert w.vm.manual_demand(0.0) == (1.0, 0.3)
    assert w.vm.manual_demand(1.0) == (1.0, 0.3)                  # fresh up to the timeout
    assert w.vm.manual_demand(1.01) == (0.0, 0.0)
    manual(w, x=100, target=9)                                    # another vehicle's
    assert w.vm.manual_demand(0.5) == (1.0, 0.3)


def test_manual_axes_are_configurable():
    w = VehicleWire(manual_axes=("z", "y"))
    manual(w, x=500, y=-400, z=800, r=100)
    assert w.vm.manual_demand(0.0) == (0.8, -0.4)


def test_rc_override_mapping_release_ignore_and_timeout():
    w = VehicleWire(initial_mode="MANUAL")
    assert rc(w, ch1=1250, ch3=2000) == []
    assert w.vm.manual_demand(0.0) == (1.0, -0.5)
    rc(w, ch1=2100, ch3=900)
    assert w.vm.manual_demand(0.0) == (-1.0, 1.0)
    w.now = 0.8
    rc(w, ch1=65535, ch3=1750)                                    # steering: ignore this field
    assert w.vm.manual_demand(0.8) == (0.5, 1.0)
    assert w.vm.manual_demand(1.5) == (0.5, 0.0)                  # steering timed out on its own
    rc(w, ch1=65535, ch3=0)                                       # throttle released
    assert w.vm.manual_demand(0.8) == (0.0, 1.0)
    assert rc(w, ch3=2000, target=(1, 50)) == []                  # another component
    assert w.vm.manual_demand(0.8) == (0.0, 1.0)


def test_manual_input_loss_in_manual_is_a_failsafe_once():
    w = VehicleWire(initial_mode="MANUAL")
    w.arm()
    w.vm.drain_events()
    manual(w, x=600, r=0)
    assert w.poll(0.5) == []
    out = w.poll(1.2)
    assert [m.text for m in out] == ["Failsafe: manual input lost, stopping"]
    assert w.poll(1.5) == [] and w.poll(3.0) == []
    w.now = 3.0
    manual(w, x=600)
    assert w.vm.manual_demand(3.0) == (0.6, 0.0)
    assert [m.text for m in w.poll(4.5)] == ["Failsafe: manual input lost, stopping"]
    events = w.vm.drain_events()
    assert [e.severity for e in events] == [Severity.WARNING, Severity.WARNING] and all(e.announced for e in events)


def test_manual_input_loss_outside_manual_is_silent():
    w = VehicleWire()
    w.arm()
    manual(w, x=600)
    assert w.poll(2.0) == []
    assert w.vm.manual_demand(2.0) == (0.0, 0.0)


# --- GUIDED targets ---------------------------------------------------------------------------


def local(w, x, y, frame=1, mask=0, ctx=OK):
    msg = w.gcs_mav.set_position_target_local_ned_encode(0, *VEHICLE, frame, mask, x, y, 0.0, 0, 0, 0, 0, 0, 0, 0, 0)
    return w.send(msg, ctx)


def global_int(w, lat, lon, frame=6, mask=0):
    msg = w.gcs_mav.set_position_target_global_int_encode(0, *VEHICLE, frame, mask, int(round(lat * 1e7)),
                                                          int(round(lon * 1e7)), 0.0, 0, 0, 0, 0, 0, 0, 0, 0)
    return w.send(msg)


def guided(**kw):
    w = VehicleWire(**kw)
    w.mode("GUIDED")
    w.vm.drain_events()
    return w


def test_guided_target_local_ned():
    w = guided()
    seq = w.vm.guided_seq
    assert local(w, 120.0, -30.5) == [] and w.reply.handled
    assert w.vm.guided_target == (120.0, -30.5) and w.vm.guided_seq == seq + 1
    assert local(w, 1.0, 2.0, frame=8) == []                       # BODY_NED: absolute for positions
    assert w.vm.guided_target == (1.0, 2.0)
    local(w, 3.0, 4.0, frame=7)                                    # offset from the boat (10, -5)
    assert w.vm.guided_target == (13.0, -1.0)
    local(w, 10.0, 0.0, frame=9)                                   # 10 m ahead, heading 0.5 rad
    assert w.vm.guided_target == pytest.approx((10.0 + 10 * math.cos(0.5), -5.0 + 10 * math.sin(0.5)), abs=1e-5)
    local(w, 0.0, 2.0, frame=12)                                   # 2 m to starboard
    assert w.vm.guided_target == pytest.approx((10.0 - 2 * math.sin(0.5), -5.0 + 2 * math.cos(0.5)), abs=1e-5)


def test_guided_type_mask_position_bits():
    w = guided()
    local(w, 50.0, 60.0)
    for mask in (0b111, 0b001, 0b010, 0b110111000111):             # position (or half of it) ignored
        assert local(w, 1.0, 1.0, mask=mask) == []
        assert w.vm.guided_target == (50.0, 60.0)
    local(w, 70.0, 80.0, mask=0b110111111100)                      # only x, y used (z, v, a, yaw ignored)
    assert w.vm.guided_target == (70.0, 80.0)


def test_guided_target_global_int_goes_through_geodesy():
    w = guided()
    lat, lon, _ = geodetic_from_ned(250.0, -120.0, 0.0, HOME)
    global_int(w, lat, lon)
    n, e, _ = ned_from_geodetic(round(lat * 1e7) / 1e7, round(lon * 1e7) / 1e7, HOME.h0_m, HOME)
    assert w.vm.guided_target == pytest.approx((n, e), abs=1e-9)
    assert w.vm.guided_target == pytest.approx((250.0, -120.0), abs=0.02)   # 1e-7 deg quantisation
    global_int(w, lat + 0.001, lon, mask=0b011)                      # lat/lon ignored
    assert w.vm.guided_target == pytest.approx((n, e), abs=1e-9)


def test_guided_global_uses_the_function_passed_in():
    calls = []

    def fake(lat, lon, h, home):
        calls.append((lat, lon, h, home))
        return (1.0, 2.0, 0.0)

    w = guided(ned_from_geodetic=fake)
    global_int(w, 59.91, 10.71, frame=5)
    assert w.vm.guided_target == (1.0, 2.0)
    assert calls == [(pytest.approx(59.91), pytest.approx(10.71), HOME.h0_m, HOME)]


def test_guided_targets_refused_say_why_once():
    w = VehicleWire()                                                     # HOLD
    out = local(w, 5.0, 5.0)
    assert [m.text for m in out] == ["Target ignored: not in GUIDED (mode HOLD)"]
    assert local(w, 6.0, 6.0) == []                                # said once
    assert w.vm.guided_target is None
    w = guided(home=None)
    assert [m.text for m in global_int(w, 59.9, 10.7)] == ["Target ignored: no home for global targets"]
    assert [m.text for m in local(w, 1.0, 1.0, frame=4)] == ["Target ignored: frame 4 not supported"]
    assert [m.text for m in local(w, 1.0, 1.0, frame=7, ctx=NOTHING)] == [
        "Target ignored: offset needs a position"]
    assert w.vm.guided_target == (10.0, -5.0)
    ev = w.vm.drain_events()
    assert all(e.severity == Severity.WARNING and e.announced for e in ev) and len(ev) == 3
    local(w, 1.0, 1.0)
    assert w.vm.guided_target == (1.0, 1.0)
    assert len(local(w, 1.0, 1.0, frame=4)) == 1                   # said again after an accepted target


def test_guided_target_for_another_vehicle_is_ignored():
    w = guided()
    msg = w.gcs_mav.set_position_target_local_ned_encode(0, 3, 1, 1, 0, 9.0, 9.0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    assert w.send(msg) == [] and not w.reply.handled
    assert w.vm.guided_target == (10.0, -5.0)


# --- ground-station link ----------------------------------------------------------------------


def armed_in(mode, **kw):
    kw.setdefault("gcs_enable", "on")        # FS_GCS_ENABLE: off by default (tested below)
    kw.setdefault("gcs_action", "RTL")
    w = VehicleWire(**kw)
    w.arm()
    w.mode(mode)
    w.heartbeat()
    w.vm.drain_events()
    return w


def test_no_heartbeat_no_loss_and_other_vehicles_do_not_count():
    w = VehicleWire()
    w.arm()
    w.mode("AUTO")
    assert w.poll(100.0) == [] and not w.vm.gcs_lost(100.0)
    assert w.heartbeat(mav_type=mavlink2.MAV_TYPE_SURFACE_BOAT) == [] and not w.reply.handled
    assert w.vm.gcs_seen == {}


def test_gcs_loss_rtl_once_per_loss_and_recovery():
    w = armed_in("AUTO")
    assert w.vm.gcs_action == "RTL"
    assert w.poll(5.0) == [] and not w.vm.gcs_lost(5.0)
    out = w.poll(5.01)
    assert [m.text for m in out] == ["Failsafe: GCS link lost, RTL"]
    assert out[0].severity == Severity.CRITICAL
    assert w.vm.mode == "RTL"
    assert w.poll(6.0) == [] and w.poll(30.0) == []                # once per loss
    w.mode("AUTO")                                                 # the operator's command (no link needed here)
    assert w.poll(31.0) == [] and w.vm.mode == "AUTO"
    w.now = 32.0
    assert [m.text for m in w.heartbeat()] == ["GCS link regained (system 255) after 27.0 s"]
    assert w.poll(36.0) == []
    assert [m.text for m in w.poll(37.5)] == ["Failsafe: GCS link lost, RTL"]   # a second loss
    events = w.vm.drain_events()
    texts = [e.text for e in events]
    assert texts[:2] == ["Failsafe: GCS link lost, RTL", "Mode RTL (was AUTO): GCS failsafe"]
    assert "GCS link regained (system 255) after 27.0 s" in texts
    assert w.vm.stats["gcs_losses"] == 2
    counts = w.vm.failsafe_counts.summary(40.0)["gcs_lost"]      # the second loss still holds
    assert counts["entries"] == 2 and counts["active"]
    assert counts["total_s"] == pytest.approx(26.99 + 2.5) and counts["longest_s"] == pytest.approx(26.99)


def test_gcs_loss_hold_records_the_position():
    w = armed_in("GUIDED", gcs_action="HOLD")
    out = w.poll(6.0, VehicleContext(x_m=7.0, y_m=8.0))            # navigation stale: a failsafe is not refused
    assert [m.text for m in out] == ["Failsafe: GCS link lost, HOLD"]
    assert w.vm.mode == "HOLD" and w.vm.hold_xy == (7.0, 8.0)


def test_gcs_loss_continue():
    w = armed_in("AUTO", gcs_action="continue")
    assert [m.text for m in w.poll(6.0)] == ["Failsafe: GCS link lost, continuing in AUTO"]
    assert w.vm.mode == "AUTO"


def test_gcs_loss_while_disarmed_or_already_safe():
    w = VehicleWire(gcs_enable="on")
    w.mode("AUTO")
    w.heartbeat()
    assert [m.text for m in w.poll(6.0)] == ["GCS link lost (disarmed): no action"]
    assert w.vm.mode == "AUTO"
    w = armed_in("HOLD")
    assert [m.text for m in w.poll(6.0)] == ["Failsafe: GCS link lost, staying in HOLD"]
    assert w.vm.mode == "HOLD"


def test_gcs_failsafe_off_by_default_and_continue_in_auto():
    """FS_GCS_ENABLE 0 (the default, ArduPilot's): a ground station that appears and goes changes
    nothing; 2 keeps a mission going in AUTO and acts in the other modes."""
    w = armed_in("AUTO", gcs_enable="off")
    assert w.vm.gcs_enable == "off" and VehicleModes(w.vehicle_mav).gcs_enable == "off"
    assert w.poll(6.0) == [] and w.poll(600.0) == [] and not w.vm.gcs_lost(600.0) and w.vm.mode == "AUTO"
    w = armed_in("AUTO", gcs_enable="on_except_auto")
    assert [m.text for m in w.poll(6.0)] == ["Failsafe: GCS link lost, continuing in AUTO"]
    assert w.vm.mode == "AUTO"
    w = armed_in("GUIDED", gcs_enable="on_except_auto")
    assert [m.text for m in w.poll(6.0)] == ["Failsafe: GCS link lost, RTL"] and w.vm.mode == "RTL"


def test_gcs_loss_needs_every_gcs_silent_and_timeout_is_configurable():
    w = armed_in("AUTO", gcs_timeout_s=2.0)
    w.now = 1.5
    w.heartbeat(w.other_gcs_mav)
    assert w.vm.gcs_seen == {255: 0.0, 254: 1.5}
    assert w.poll(3.0) == []
    assert len(w.poll(3.6)) == 1 and w.vm.mode == "RTL"


# --- signing, STATUSTEXT, construction ---------------------------------------------------------


STATE_CHANGING = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE",
                  "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "PARAM_SET", "MISSION_COUNT",
                  "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "SETUP_SIGNING"}


@pytest.mark.parametrize("name", sorted(STATE_CHANGING))
def test_state_changing_messages_require_a_signature(name):
    assert vh.requires_signature(name)


@pytest.mark.parametrize("name", ["HEARTBEAT", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "MISSION_REQUEST_LIST",
                                  "MISSION_REQUEST_INT", "MISSION_ACK", "SYSTEM_TIME"])
def test_reads_and_heartbeats_need_no_signature(name):
    assert not vh.requires_signature(name)


def test_requires_signature_on_messages():
    m = encoder(GCS)
    assert vh.requires_signature(m.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert vh.requires_signature(m.setup_signing_encode(1, 1, bytes(32), 0))
    assert vh.requires_signature(m.param_set_encode(1, 1, b"X", 1.0, 9))
    for msg in (m.heartbeat_encode(6, 8, 0, 0, 4), m.param_request_list_encode(1, 1),
                m.mission_request_list_encode(1, 1, 0), m.mission_request_int_encode(1, 1, 0, 0),
                m.mission_ack_encode(1, 1, 0, 0), m.param_request_read_encode(1, 1, b"X", -1)):
        assert not vh.requires_signature(msg), msg.get_type()


def test_long_statustext_is_chunked_with_an_id():
    w = VehicleWire()
    text = "".join(chr(ord("a") + i % 26) for i in range(120))
    out = w.to_gcs(w.vm.statustext(text, Severity.WARNING))
    assert [m.chunk_seq for m in out] == [0, 1, 2]
    assert len({m.id for m in out}) == 1 and out[0].id != 0
    assert "".join(m.text for m in out) == text
    out2 = w.to_gcs(w.vm.statustext("x" * 100))
    assert [len(m.text) for m in out2] == [50, 50, 0]              # an empty chunk ends it
    assert out2[0].id != out[0].id
    (short,) = w.vm.statustext("short")
    assert (short.id, short.chunk_seq) == (0, 0)
    assert len(statustext.statustext_chunks("y" * 100000)) == statustext.STATUSTEXT_MAX_CHUNKS


@pytest.mark.parametrize("kw", [dict(initial_mode="LOITER"), dict(gcs_action="LAND"), dict(gcs_timeout_s=0),
                                dict(gcs_enable="maybe"), dict(battery_critical_action="land"),
                                dict(manual_timeout_s=math.nan), dict(arming_checks={"gps"}),
                                dict(manual_axes=("x", "q")), dict(rc_channels=(0, 1))])
def test_bad_configuration_is_refused(kw):
    with pytest.raises(ValueError):
        VehicleModes(encoder(VEHICLE), **kw)
