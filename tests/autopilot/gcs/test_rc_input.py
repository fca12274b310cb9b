"""The RC input described by ArduPilot's parameters (autopilot/params/rc_input.py), and the other
vehicle settings QGroundControl's setup pages read, each changing what it names: RCMAP_* pick
the channels of RC_CHANNELS_OVERRIDE, RCn_MIN/TRIM/MAX calibrate them, MODE_CH/MODE1..6 are
the mode switch, ARMING_CHECK chooses the pre-arm checks, COMPASS_* are read-only zeros."""

from __future__ import annotations

import dataclasses

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.gcs.arming import ArmingSettings
from autopilot.params.rc_input import RcChannel, RcInput, mode_switch_position
from autopilot.gcs.vehicle import VehicleContext, vehicle_settings
from autopilot.params.apply import apply_changes, build_param_table
from autopilot.params.configs import ParamConfigs
from mavlink_wire import VEHICLE
from test_vehicle import OK, VehicleWire

IGNORE = 65535


def override(w, ctx=OK, **chans):
    """RC_CHANNELS_OVERRIDE with channels ``chN=us`` (others: ignore)."""
    values = [chans.get(f"ch{n}", IGNORE) for n in range(1, 9)]
    return w.send(w.gcs_mav.rc_channels_override_encode(*VEHICLE, *values), ctx=ctx)


def configured(**params):
    """A vehicle with the settings of a parameter table after ``params``."""
    configs = apply_changes(ParamConfigs(), params).configs
    w = VehicleWire(initial_mode="MANUAL")
    for key, value in vehicle_settings(configs).items():
        setattr(w.vm, key, value)
    return w


def test_the_defaults_are_what_the_vehicle_always_took():
    w = configured()
    assert w.vm.rc_channels == (3, 1)                               # throttle 3, steering 1 (RCMAP_ROLL)
    override(w, ch1=1250, ch3=2000)
    assert w.vm.manual_demand(0.0) == (1.0, -0.5)                   # (us - 1500) / 500
    cal = RcChannel()
    assert [cal.normalised(us) for us in (900, 1000, 1250, 1500, 1750, 2000, 2100)] == \
        [-1.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1.0]


def test_rcmap_moves_the_controls_to_other_channels():
    w = configured(RCMAP_ROLL=2, RCMAP_THROTTLE=4)
    override(w, ch1=2000, ch2=1750, ch3=1000, ch4=1250)
    assert w.vm.manual_demand(0.0) == (-0.5, 0.5)
    with pytest.raises(ValueError, match="must differ"):
        RcInput(roll=3, throttle=3)
    table = build_param_table()
    assert not table.set("RCMAP_THROTTLE", 1).ok                    # the steering channel: refused
    assert not table.set("RCMAP_ROLL", 9).ok


def test_calibration_changes_the_input_on_that_channel_only():
    w = configured(RC1_MIN=1100, RC1_TRIM=1520, RC1_MAX=1940)
    override(w, ch1=1940, ch3=1750)
    assert w.vm.manual_demand(0.0) == (0.5, 1.0)
    override(w, ch1=1310)
    assert w.vm.manual_demand(0.0)[1] == pytest.approx(-0.5)
    override(w, ch1=1520)
    assert w.vm.manual_demand(0.0)[1] == 0.0
    with pytest.raises(ValueError, match="MIN < TRIM < MAX"):
        RcChannel(1500, 1400, 1900)
    table = build_param_table()
    assert not table.set("RC1_TRIM", 2100).ok and not table.set("RC3_MAX", 700).ok


def test_qgroundcontrols_radio_check_passes_because_the_calibration_is_not_its_placeholder():
    """APMRadioComponent: every RCMAP_* > 0, and for a mapped channel MIN/MAX/TRIM not all at
    1100/1900/1500 -- this vehicle takes 1000..2000 us, so that holds without any setup."""
    t = build_param_table()
    for m in ("RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_YAW", "RCMAP_THROTTLE"):
        ch = t.get(m)
        assert ch > 0 and (t.get(f"RC{ch}_MIN"), t.get(f"RC{ch}_MAX"), t.get(f"RC{ch}_TRIM")) == (1000, 2000, 1500)


def test_the_mode_switch_takes_modes_by_position():
    assert [mode_switch_position(us) for us in (900, 1000, 1231, 1360, 1491, 1620, 1750, 2199, 2200)] == \
        [None, 0, 1, 1, 3, 3, 5, 5, None]
    w = configured(MODE_CH=5, MODE1=0, MODE3=10, MODE6=15)
    assert override(w, ch5=1000) == [] and w.vm.mode == "MANUAL"            # position 1: MANUAL already
    out = override(w, ch5=1900)                                             # position 6: GUIDED
    assert w.vm.mode == "GUIDED" and out == []
    override(w, ch5=1910)                                                   # the same position: nothing
    assert w.vm.mode == "GUIDED" and w.vm.mode_changes == 1
    out = override(w, dataclasses.replace(OK, mission_valid=False), ch5=1450)   # position 3: AUTO, refused
    assert w.vm.mode == "GUIDED" and "Mode AUTO" in "".join(m.text for m in out)
    override(w, ch5=0)                                                      # released: no position
    assert w.vm.mode == "GUIDED"
    w = configured()                                                        # MODE_CH 0: no switch
    override(w, ch5=1900, ch8=1900)
    assert w.vm.mode == "MANUAL"
    table = build_param_table()
    assert not table.set("MODE2", 5).ok                                     # ACRO: not a mode of this boat
    assert not table.set("MODE_CH", 1).ok                                   # the steering channel


def test_arming_check_chooses_the_pre_arm_checks():
    assert ArmingSettings().checks == {"nav", "escs", "mission"}
    assert ArmingSettings(check=0).checks == set()
    assert ArmingSettings(check=8 | 16384).checks == {"nav", "mission"}
    assert ArmingSettings(check=2 | 4).checks == set()                      # baro, compass: nothing to check
    w = configured(ARMING_CHECK=8)                                          # navigation only
    assert w.arm(ctx=dataclasses.replace(OK, escs_reporting=False))[0].result == mavlink2.MAV_RESULT_ACCEPTED
    w = configured()
    result = w.arm(ctx=dataclasses.replace(OK, escs_reporting=False))[0].result
    assert result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED


def test_no_compass_read_only_zeros_and_no_throttle_failsafe():
    t = build_param_table()
    for name in ("COMPASS_DEV_ID", "COMPASS_DEV_ID2", "COMPASS_DEV_ID3", "COMPASS_USE", "COMPASS_USE2",
                 "COMPASS_USE3", "FS_THR_ENABLE"):
        assert t.get(name) == 0
        r = t.set(name, 1)
        assert not r.ok and t.get(name) == 0 and name in r.reason


def test_ins_accoffs_calibrate_the_imu_the_estimator_reads():
    from autopilot.navigation import NavEstimator
    from core.geodesy import Home
    configs = apply_changes(ParamConfigs(), {"INS_ACCOFFS_Y": 0.25}).configs
    assert configs.autopilot.accel_offsets_mps2 == (0.0, 0.25, 0.0)
    est = NavEstimator(Home(63.0, 10.0), accel_offsets_mps2=configs.autopilot.accel_offsets_mps2)
    m = mavlink2.MAVLink(None, srcSystem=1, srcComponent=220)
    imu = m.highres_imu_encode(1000, 0.1, 0.75, -9.81, 0, 0, 0.05, 0, 0, 0, 0, 0, 0, 20.0, 0xFFFF)
    imu = mavlink2.MAVLink(None).parse_buffer(imu.pack(m))[0]
    est.feed(imu, 0.0)
    assert est._imu.ay_mps2 == pytest.approx(0.5)


def test_vehicle_settings_cover_every_parameter_the_vehicle_acts_on():
    settings = vehicle_settings(ParamConfigs())
    assert settings["gcs_enable"] == "off" and settings["gcs_action"] == "HOLD"
    assert settings["battery_critical_action"] == "none" and settings["arming_checks"] == {"nav", "escs", "mission"}
    assert settings["rc_input"] == RcInput() and len(settings["rc_calibration"]) == 8
    w = VehicleWire()
    for key, value in settings.items():
        setattr(w.vm, key, value)                 # every key is an attribute the vehicle has
    assert isinstance(OK, VehicleContext)
