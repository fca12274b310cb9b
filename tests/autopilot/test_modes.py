"""The mode registry and the mode classes (autopilot/modes/): a mode is one class and one
registration, and everything that names modes asks the registry."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot import modes
from autopilot.config import AutopilotConfig
from autopilot.mavlink.enums import ROVER_MODES, MavResult
from autopilot.gcs.pilot import Pilot
from autopilot.gcs.telemetry import Telemetry, VehicleState
from autopilot.gcs.vehicle import VehicleContext, VehicleModes
from autopilot.guidance.trajectory import paper_circle
from autopilot.modes import registry
from autopilot.modes.hold import HoldMode
from mavlink_wire import GCS, VEHICLE, encoder

HOME = None          # no mission, no position messages: nothing here needs a home
OK = VehicleContext(nav_fresh=True, mission_valid=True, escs_reporting=True, x_m=3.0, y_m=4.0, psi_rad=0.0)


def test_the_five_modes_with_rover_numbers_from_pymavlink():
    assert modes.mode_names() == ("MANUAL", "HOLD", "AUTO", "GUIDED", "RTL")
    assert {n: modes.mode(n).number for n in modes.mode_names()} == {
        "MANUAL": 0, "HOLD": 4, "AUTO": 10, "GUIDED": 15, "RTL": 11}
    assert modes.mode_by_number(15).name == "GUIDED" and modes.mode_by_number(5) is None
    assert modes.mode("LOITER") is None


def test_what_each_mode_needs_to_be_entered():
    no_nav = VehicleContext(mission_valid=True)
    no_mission = VehicleContext(nav_fresh=True)
    assert modes.mode("MANUAL").entry_refusal(VehicleContext()) is None
    for name in ("HOLD", "GUIDED", "RTL", "AUTO"):
        assert modes.mode(name).entry_refusal(no_nav) == (MavResult.TEMPORARILY_REJECTED, "navigation not fresh")
    assert modes.mode("AUTO").entry_refusal(no_mission) == (MavResult.FAILED, "no valid mission")
    assert [n for n in modes.mode_names() if modes.mode(n).uses_speed] == ["AUTO", "GUIDED", "RTL"]
    assert [n for n in modes.mode_names() if modes.mode(n).accepts_targets] == ["GUIDED"]
    assert [n for n in modes.mode_names() if modes.mode(n).uses_sticks] == ["MANUAL"]
    assert [n for n in modes.mode_names() if modes.mode(n).stays_on_gcs_loss] == ["HOLD", "RTL"]


def test_registration_is_checked():
    class Bogus(HoldMode):
        name = "HOVER"

    with pytest.raises(ValueError, match="not an ArduPilot Rover mode"):
        modes.register_mode(Bogus)
    with pytest.raises(ValueError, match="twice"):
        modes.register_mode(HoldMode)


def test_a_new_mode_is_one_class_and_one_registration(monkeypatch):
    """A LOITER (hold here, GUIDED targets accepted) registered in a test: the vehicle, the
    pilot, telemetry and the start-mode check all take it without another edit."""
    monkeypatch.setattr(registry, "_MODES", dict(registry._MODES))

    class LoiterMode(HoldMode):
        name = "LOITER"
        accepts_targets = True

    modes.register_mode(LoiterMode)
    mav = encoder(VEHICLE)
    gcs = encoder(GCS)
    vm = VehicleModes(mav)
    cmd = gcs.command_long_encode(1, 1, m2.MAV_CMD_DO_SET_MODE, 0, 1, ROVER_MODES["LOITER"], 0, 0, 0, 0, 0)
    (ack,) = vm.handle(m2.MAVLink(None).parse_buffer(cmd.pack(gcs))[0], 0.0, OK)
    assert ack.result == MavResult.ACCEPTED and vm.mode == "LOITER" and vm.hold_xy == (3.0, 4.0)
    d = Pilot(paper_circle(), HOME, speed_mps=2.0, turn_radius_m=5.0).decide(
        0.0, (0.0, 0.0), vm.mode, True, hold_xy=vm.hold_xy)
    assert (d.kind, d.reference.x_m, d.reference.y_m) == ("track", 3.0, 4.0)
    hb = Telemetry(mav, HOME).build("HEARTBEAT", 0.0, VehicleState(mode="LOITER"))
    assert hb.custom_mode == 5
    assert AutopilotConfig(start_mode="LOITER").start_mode == "LOITER"
    with pytest.raises(ValueError, match="MANUAL, HOLD, AUTO, GUIDED, RTL or LOITER"):
        AutopilotConfig(start_mode="ACRO")


def test_unknown_mode_names_are_idle_and_reported_as_hold():
    p = Pilot(paper_circle(), HOME, speed_mps=2.0, turn_radius_m=5.0)
    assert p.decide(0.0, (0.0, 0.0), "ACRO", True).kind == "idle"
    mav = encoder(VEHICLE)
    assert Telemetry(mav, HOME).build("HEARTBEAT", 0.0, VehicleState(mode="NONE")).custom_mode == 4
