"""Failsafe thresholds at the runner, and live parameters at the code that uses them.

The autopilot runner is driven in-process (virtual CAN bus, lockstep clock, no MAVLink
link); navigation is fed straight to its estimator, so the age at each step is exact.
"""

from __future__ import annotations

import time
import uuid

import numpy as np
import pytest

import drivers.mavlink_link  # noqa: F401  (sets MAVLINK20 before pymavlink is imported)
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from autopilot.clock import LockstepClock  # noqa: E402
from autopilot.runner import AutopilotRunner  # noqa: E402
from autopilot.setup import autopilot_setup  # noqa: E402
from core.scenario import load_scenario  # noqa: E402
from drivers.can_bus import CanConfig, open_bus  # noqa: E402
from fakes import RecordingLink  # noqa: E402

ENC = mavlink2.MAVLink(None, srcSystem=1, srcComponent=220)
T_FIX = 10.0


def _wire(msg):
    return mavlink2.MAVLink(None).parse_buffer(msg.pack(ENC))[0]


@pytest.fixture(scope="module")
def setup():
    return autopilot_setup(load_scenario("paper_circle").autopilot_view())


@pytest.fixture
def runner(setup):
    bus = open_bus(CanConfig("virtual", f"props-{uuid.uuid4().hex}"))
    events: list[str] = []
    r = AutopilotRunner(setup, RecordingLink(), bus, LockstepClock(), log=events.append)
    r.test_events = events
    yield r
    bus.shutdown()


def _feed_fix(r, t_s):
    home = r.scenario.home
    ms = int(round(t_s * 1000))
    for m in (ENC.global_position_int_encode(ms, int(home.lat0_deg * 1e7), int(home.lon0_deg * 1e7), 0, 0, 100, 0, 0, 0),
              ENC.attitude_encode(ms, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
              ENC.highres_imu_encode(ms * 1000, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)):
        assert r.estimator.feed(_wire(m), t_s)
    r.last_input_wall = time.monotonic()


def _stale(r):
    return r.failsafe is not None and "navigation" in r.failsafe


def _step_at(r, now_s):
    _feed_fix(r, T_FIX)
    r.step(now_s)
    return _stale(r)


def _step_at_age(r, age_s):
    return _step_at(r, T_FIX + age_s)


def test_nav_failsafe_at_under_and_over_the_timeout(runner):
    timeout = runner.cfg.nav_timeout_s
    at = T_FIX + timeout
    assert at - T_FIX == timeout
    assert not _step_at(runner, float(np.nextafter(at, 0.0)))     # just under
    assert not _step_at(runner, at)                               # at: age <= timeout is fresh
    assert _step_at(runner, float(np.nextafter(at, 1e9)))         # just over
    assert "stale" in runner.failsafe
    assert not _step_at_age(runner, 0.0)                                   # recovers


@pytest.mark.parametrize("new_timeout", [0.02, 2.0, 60.0])
def test_live_fs_nav_timeout_reaches_the_estimator_and_the_failsafe(runner, new_timeout):
    _feed_fix(runner, T_FIX)
    runner.step(T_FIX)
    assert runner.param_table.set("FS_NAV_TIMEOUT", new_timeout).ok
    held = runner.param_table.get("FS_NAV_TIMEOUT")
    runner.step(T_FIX)                               # applied at this step boundary
    timeout = runner.cfg.nav_timeout_s
    assert timeout == pytest.approx(held, rel=1e-6)
    assert runner.estimator.max_age_s == timeout     # the estimator withholds data past the new age
    assert runner.estimator.measurement(T_FIX + timeout) is not None
    assert runner.estimator.measurement(float(np.nextafter(T_FIX + timeout, 1e9))) is None
    assert not _step_at(runner, T_FIX + timeout)
    assert _step_at(runner, float(np.nextafter(T_FIX + timeout, 1e9)))


def test_source_failsafe_under_and_over_its_timeout(runner):
    timeout = runner.cfg.source_timeout_s
    _feed_fix(runner, T_FIX)
    runner.last_input_wall = time.monotonic() - (timeout - 0.2)      # just under (wall time)
    runner.step(T_FIX)
    assert runner.failsafe is None
    runner.last_input_wall = time.monotonic() - (timeout + 0.05)     # just over
    runner.step(T_FIX)
    assert runner.failsafe is not None and "no MAVLink input" in runner.failsafe


def test_live_fs_src_timeout_reaches_the_failsafe(runner):
    _feed_fix(runner, T_FIX)
    assert runner.param_table.set("FS_SRC_TIMEOUT", 10.0).ok
    runner.step(T_FIX)
    assert runner.cfg.source_timeout_s == 10.0
    runner.last_input_wall = time.monotonic() - 5.0       # over the old 2 s, under the new 10 s
    runner.step(T_FIX)
    assert runner.failsafe is None
    runner.last_input_wall = time.monotonic() - 10.5
    runner.step(T_FIX)
    assert runner.failsafe is not None and "no MAVLink input for 10 s" in runner.failsafe


@pytest.mark.parametrize("name,value,attr", [("FS_GCS_TIMEOUT", 42.0, "gcs_timeout_s")])
def test_live_gcs_failsafe_parameters_reach_the_vehicle(runner, name, value, attr):
    _feed_fix(runner, T_FIX)
    assert runner.param_table.set(name, value).ok
    runner.step(T_FIX)
    assert getattr(runner.station.vehicle, attr) == value


@pytest.mark.parametrize("action,expected", [(0, "continue"), (1, "RTL"), (2, "HOLD")])
def test_live_fs_action_reaches_the_vehicle(runner, action, expected):
    _feed_fix(runner, T_FIX)
    runner.param_table.set("FS_ACTION", action)
    runner.step(T_FIX)
    assert str(runner.station.vehicle.gcs_action).lower().endswith(expected.lower())


@pytest.mark.parametrize("enable,expected", [(0, "off"), (1, "on"), (2, "on_except_auto")])
def test_live_fs_gcs_enable_reaches_the_vehicle(runner, enable, expected):
    assert runner.station.vehicle.gcs_enable == "off"             # the default: a GCS never changes a run
    _feed_fix(runner, T_FIX)
    runner.param_table.set("FS_GCS_ENABLE", enable)
    runner.step(T_FIX)
    assert runner.station.vehicle.gcs_enable == expected


PILOT = [("NAV_SPEED", 3.0, "speed_mps"), ("NAV_ACCEPT_R", 7.0, "acceptance_radius_m"),
         ("NAV_TURN_R", 12.0, "turn_radius_m"), ("NAV_ACCEL", 0.25, "accel_mps2"),
         ("NAV_LOITER_R", 30.0, "loiter_radius_m"), ("MAN_THR_MAX", 100.0, "manual_thrust_N"),
         ("MAN_YAW_MAX", 200.0, "manual_yaw_Nm")]


@pytest.mark.parametrize("name,value,attr", PILOT, ids=[p[0] for p in PILOT])
def test_live_guidance_and_manual_parameters_reach_the_pilot(runner, name, value, attr):
    _feed_fix(runner, T_FIX)
    assert runner.param_table.set(name, value).ok
    runner.step(T_FIX)
    assert getattr(runner.pilot, attr) == pytest.approx(value, rel=1e-6)


def test_every_parameter_change_reaches_the_configuration_in_force(runner):
    """Each parameter set to another accepted value is in ``param_configs`` after one step."""
    from autopilot.params.bindings import param_values
    _feed_fix(runner, T_FIX)
    runner.step(T_FIX)
    for spec in runner.param_table.specs:
        if spec.name in ("CTRL_TYPE", "CTRL_RATE_HZ"):
            continue
        old = runner.param_table.get(spec.name)
        for cand in (old * 0.9, old * 1.1, old + 1, old - 1, (spec.min + spec.max) / 2):
            cand = int(round(cand)) if spec.is_integer else cand
            if cand != old and runner.param_table.set(spec.name, cand).ok:
                break
        else:
            continue
        held = runner.param_table.get(spec.name)
        runner.step(T_FIX)
        in_force = param_values(runner.param_configs)[spec.name]
        if in_force != pytest.approx(held, rel=1e-6):   # refused by a configuration rule: reverted
            assert runner.param_table.get(spec.name) == pytest.approx(in_force, rel=1e-6), spec.name
