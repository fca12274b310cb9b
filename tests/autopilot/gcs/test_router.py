"""The inbound MAVLink router (autopilot/gcs/router.py): one registration per message, and
the signing policy derived from it."""

import pytest

from autopilot.gcs import router, vehicle
from autopilot.params.service import ParamService
from autopilot.gcs.mission_protocol import MissionService
from autopilot.gcs.router import INBOUND, Router
from autopilot.gcs.vehicle import VehicleModes
from mavlink_wire import VEHICLE, encoder

MAV = encoder(VEHICLE)


def test_every_message_a_service_handles_is_registered_to_it():
    """A service's new message that is not registered never reaches it, so the registration
    (and with it the signing decision) cannot be skipped."""
    assert VehicleModes(MAV).messages == INBOUND.messages("vehicle")
    assert MissionService(MAV).messages == INBOUND.messages("missions")
    assert ParamService.messages == INBOUND.messages("params")
    assert INBOUND.messages("link") == {"SETUP_SIGNING"}


def test_signing_is_derived_from_the_registrations():
    at_least = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE",
                "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "PARAM_SET", "MISSION_COUNT",
                "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "SETUP_SIGNING"}
    assert at_least <= vehicle.SIGNED_MESSAGES == router.SIGNED_MESSAGES
    assert vehicle.SIGNED_MESSAGES - at_least == {"MISSION_WRITE_PARTIAL_LIST"}
    assert vehicle.requires_signature is router.requires_signature
    assert not INBOUND.requires_signature("SYSTEM_TIME")          # not routed: no service, no signature


def test_a_registration_is_one_line_and_needs_a_decision():
    r = Router()
    r.register("vehicle", "DO_SOMETHING", changes_state=True)
    assert r.requires_signature("DO_SOMETHING")
    with pytest.raises(TypeError):
        r.register("vehicle", "OTHER")                                    # changes_state is required
    with pytest.raises(ValueError, match="already routed"):
        r.register("params", "DO_SOMETHING", changes_state=False)
    with pytest.raises(ValueError, match="nothing is routed"):
        r.bind({"telemetry": print})


def test_the_vehicle_commands_are_registrations():
    from autopilot.gcs import commands
    from autopilot.mavlink.enums import mavlink

    assert set(commands.COMMANDS) == {mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE,
                                      mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_MISSION_START,
                                      mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_DO_SET_HOME,
                                      mavlink.MAV_CMD_DO_REPOSITION,
                                      mavlink.MAV_CMD_CONDITION_YAW}
    assert not set(commands.COMMANDS) & vehicle.DEFERRED_COMMANDS
    with pytest.raises(ValueError, match="twice"):
        commands.command(mavlink.MAV_CMD_DO_SET_MODE)(lambda *a: None)
