"""Boundary tests: every parameter range, mission limit and failsafe threshold at, just under
and just over its bound, and the live failsafe parameters at the code that uses them.

The parameter cases are generated from the table itself, and the ranges are pinned to a
frozen copy of the documented ``(name, min, max)`` triples (docs/parameters.md), so a
widened or narrowed range fails here, as does a new parameter without a documented range.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import drivers.mavlink_link  # noqa: F401  (sets MAVLINK20 before pymavlink is imported)
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from autopilot.mavlink import mission_items as mi  # noqa: E402
from autopilot.mavlink.mission_items import MavMissionResult as R  # noqa: E402
from autopilot.mavlink.mission_items import MissionItem, execution_order, validate_item, validate_mission  # noqa: E402
from autopilot.gcs.mission_protocol import MissionService  # noqa: E402
from autopilot.params.apply import build_param_table  # noqa: E402
from autopilot.params.encoding import to_float32  # noqa: E402
from autopilot.params.table import ParamTable  # noqa: E402
from autopilot.navigation import NavEstimator  # noqa: E402
from core.geodesy import Home  # noqa: E402

DOCS = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"

FROZEN_RANGES = (
    ('CTRL_TYPE', 0, 4),
    ('CTRL_RATE_HZ', 1.0, 200.0),
    ('FRC_U_MIN', -1000000.0, 0.0),
    ('FRC_U_MAX', 0.0, 1000000.0),
    ('FRC_R_MIN', -1000000.0, 0.0),
    ('FRC_R_MAX', 0.0, 1000000.0),
    ('FS_NAV_TIMEOUT', 0.02, 60.0),
    ('FS_SRC_TIMEOUT', 0.1, 600.0),
    ('FS_GCS_TIMEOUT', 1.0, 600.0),
    ('NAV_SPEED', 0.05, 20.0),
    ('NAV_ACCEPT_R', 0.0, 1000.0),
    ('NAV_TURN_R', 0.1, 1000.0),
    ('NAV_ACCEL', 0.01, 10.0),
    ('NAV_LOITER_R', 0.1, 10000.0),
    ('NAV_HOLD_HDG', -1.0, 360.0),
    ('MAN_THR_MAX', 0.0, 1000000.0),
    ('MAN_YAW_MAX', 0.0, 1000000.0),
    ('BATT_LOW_VOLT', 0.0, 1000.0),
    ('BATT_LOW_TIMER', 0.0, 120.0),
    ('BATT_LOW_MAH', 0.0, 10000000.0),
    ('BATT_CAPACITY', 0.0, 10000000.0),
    ('BATT_FS_LOW_ACT', 0, 2),
    ('ASMC_LAMBDA', 0.01, 50.0),
    ('ASMC_M', 0.01, 10000.0),
    ('ASMC_GAMMA1', 0.001, 10.0),
    ('ASMC_GAMMA2', 0.001, 10.0),
    ('ASMC_EPS1', 0.0001, 100.0),
    ('ASMC_EPS2', 1e-05, 100.0),
    ('ASMC_RHO1', 0.0, 100000.0),
    ('ASMC_RHO2', 0.0, 100000.0),
    ('ASMC_A_U', 0.0, 1000.0),
    ('ASMC_B_U', 0.0, 1000.0),
    ('ASMC_D_U', 0.0, 1000.0),
    ('ASMC_A_R', 0.0, 1000.0),
    ('ASMC_B_R', 0.0, 1000.0),
    ('ASMC_D_R', 0.0, 1000.0),
    ('ASMC_G_MIN', 0.001, 100.0),
    ('ASMC_BGAMMA1', 0.0, 100000.0),
    ('ASMC_KAPPA1', 0.0, 100.0),
    ('ASMC_DU0', 0.0, 100000.0),
    ('ASMC_BGAMMA2', 0.0, 100000.0),
    ('ASMC_KAPPA2', 0.0, 100.0),
    ('ASMC_DR0', 0.0, 100000.0),
    ('ASMC_VARSIGMA1', 0.0, 1000000.0),
    ('ASMC_PHI1', 0.0, 1000.0),
    ('ASMC_VARSIGMA2', 0.0, 1000000.0),
    ('ASMC_PHI2', 0.0, 1000.0),
    ('ASMC_KZETA_U', 0.0, 1000.0),
    ('ASMC_SIGMA_U', 0.0, 100000.0),
    ('ASMC_KS1', 0.0, 1000.0),
    ('ASMC_KZETA_R', 0.0, 1000.0),
    ('ASMC_SIGMA_R', 0.0, 100000.0),
    ('ASMC_KS2', 0.0, 1000.0),
    ('ASMC_RBF_W_U', 0.01, 100.0),
    ('ASMC_RBF_W_V', 0.01, 100.0),
    ('ASMC_RBF_W_R', 0.001, 10.0),
    ('ASMC_DZ_RULE', 0, 1),
    ('ASMC_VDOT_SRC', 0, 1),
    ('ASMC_EST_MAX', 1.0, 1000000000.0),
    ('SMC_LAMBDA', 0.01, 50.0),
    ('SMC_M', 0.01, 10000.0),
    ('SMC_GAMMA1', 0.001, 10.0),
    ('SMC_GAMMA2', 0.001, 10.0),
    ('SMC_EPS1', 0.0001, 100.0),
    ('SMC_EPS2', 1e-05, 100.0),
    ('SMC_RHO1', 0.0, 100000.0),
    ('SMC_RHO2', 0.0, 100000.0),
    ('SMC_A_U', 0.0, 1000.0),
    ('SMC_B_U', 0.0, 1000.0),
    ('SMC_D_U', 0.0, 1000.0),
    ('SMC_A_R', 0.0, 1000.0),
    ('SMC_B_R', 0.0, 1000.0),
    ('SMC_D_R', 0.0, 1000.0),
    ('SMC_G_MIN', 0.001, 100.0),
    ('SMC_K_U', 0.0, 1000000.0),
    ('SMC_K_R', 0.0, 1000000.0),
    ('LOS_LA_TIME', 0.0, 60.0),
    ('LOS_LA_MIN', 0.1, 1000.0),
    ('LOS_K_ALONG', 0.0, 10.0),
    ('LOS_SPEED_MAX', 0.05, 30.0),
    ('LOS_REF_SPD_MIN', 1e-06, 10.0),
    ('LOS_BETA_SPD_MIN', 0.01, 10.0),
    ('LOS_K_PSI', 0.001, 100.0),
    ('LOS_RATE_MAX', 0.001, 10.0),
    ('LOS_RATE_P', 0.0, 1000000000.0),
    ('LOS_RATE_I', 0.0, 1000000000.0),
    ('LOS_RATE_D', 0.0, 1000000000.0),
    ('LOS_RATE_FLTD', 0.01, 500.0),
    ('LOS_RATE_FF_CPL', 0, 1),
    ('LOS_SPD_P', 0.0, 1000000000.0),
    ('LOS_SPD_I', 0.0, 1000000000.0),
    ('ASMCX_PIVOT', 0, 1),
    ('ASMCX_REALISE', 0, 1),
    ('ASMCX_RULE', 0, 1),
    ('ASMCX_LOW_SPD', 0, 1),
    ('ASMCX_OBSERVER', 0, 1),
    ('ASMCX_REST', 0, 1),
    ('ASMCX_RATE_ENV', 0, 1),
    ('ASMCX_EST_MAX', 1.0, 1000000000.0),
    ('FENCE_ENABLE', 0, 1), ('FENCE_ACTION', 0, 2), ('FENCE_MARGIN', 0.0, 100.0),
    # issue 22: ArduPilot's parameters that QGroundControl's pages read (FS_GCS_ACTION became
    # FS_GCS_ENABLE + FS_ACTION)
    ('INS_ACCOFFS_X', -3.5, 3.5),
    ('INS_ACCOFFS_Y', -3.5, 3.5),
    ('INS_ACCOFFS_Z', -3.5, 3.5),
    ('FS_GCS_ENABLE', 0, 2),
    ('FS_ACTION', 0, 2),
    ('BATT_MONITOR', 0, 8),
    ('BATT_CRT_VOLT', 0.0, 1000.0),
    ('BATT_CRT_MAH', 0.0, 10000000.0),
    ('BATT_FS_CRT_ACT', 0, 2),
    ('ARMING_CHECK', 0, 2097151),
    ('RCMAP_ROLL', 1, 8),
    ('RCMAP_PITCH', 1, 8),
    ('RCMAP_THROTTLE', 1, 8),
    ('RCMAP_YAW', 1, 8),
    ('MODE_CH', 0, 8),
    ('MODE1', 0, 255),
    ('MODE2', 0, 255),
    ('MODE3', 0, 255),
    ('MODE4', 0, 255),
    ('MODE5', 0, 255),
    ('MODE6', 0, 255),
    ('FS_THR_ENABLE', 0, 0),
    ('RC1_MIN', 800, 2200),
    ('RC1_TRIM', 800, 2200),
    ('RC1_MAX', 800, 2200),
    ('RC2_MIN', 800, 2200),
    ('RC2_TRIM', 800, 2200),
    ('RC2_MAX', 800, 2200),
    ('RC3_MIN', 800, 2200),
    ('RC3_TRIM', 800, 2200),
    ('RC3_MAX', 800, 2200),
    ('RC4_MIN', 800, 2200),
    ('RC4_TRIM', 800, 2200),
    ('RC4_MAX', 800, 2200),
    ('RC5_MIN', 800, 2200),
    ('RC5_TRIM', 800, 2200),
    ('RC5_MAX', 800, 2200),
    ('RC6_MIN', 800, 2200),
    ('RC6_TRIM', 800, 2200),
    ('RC6_MAX', 800, 2200),
    ('RC7_MIN', 800, 2200),
    ('RC7_TRIM', 800, 2200),
    ('RC7_MAX', 800, 2200),
    ('RC8_MIN', 800, 2200),
    ('RC8_TRIM', 800, 2200),
    ('RC8_MAX', 800, 2200),
    ('COMPASS_DEV_ID', 0, 0),
    ('COMPASS_DEV_ID2', 0, 0),
    ('COMPASS_DEV_ID3', 0, 0),
    ('COMPASS_USE', 0, 0),
    ('COMPASS_USE2', 0, 0),
    ('COMPASS_USE3', 0, 0),
    # issue 19: home as a rally point (ArduPilot Rover's default 1)
    ('RALLY_INCL_HOME', 0, 1),
)

TABLE = build_param_table()
SPECS = {s.name: s for s in TABLE.specs}


# -- parameter ranges ---------------------------------------------------------------------

def test_155_parameters_with_the_frozen_ranges():
    assert len(FROZEN_RANGES) == 155
    # the ranges by name (param_index order is the table's, not pinned here)
    assert {s.name: (s.min, s.max) for s in TABLE.specs} == {n: (lo, hi) for n, lo, hi in FROZEN_RANGES}
    assert len(TABLE.specs) == len(FROZEN_RANGES)


def test_documented_ranges_are_the_frozen_ones():
    doc = {}
    for line in DOCS.read_text().splitlines():
        m = re.match(r"\| `([A-Z][A-Z0-9_]*)` \| [^|]* \| (\S+) \.\. (\S+) \|", line)
        if m and m.group(1) in SPECS:
            doc.setdefault(m.group(1), (float(m.group(2)), float(m.group(3))))
    assert doc == {n: (float(lo), float(hi)) for n, lo, hi in FROZEN_RANGES}


def _just_outside(spec, bound, direction):
    """The nearest value the wire can carry beyond ``bound`` (float32 next value, or +-1)."""
    if spec.is_integer:
        return int(bound) + direction
    return float(np.nextafter(np.float32(bound), np.float32(direction * np.inf)))


def _just_inside(spec, bound, direction):
    return _just_outside(spec, bound, -direction)


BOUND_CASES = [(name, which) for name in SPECS for which in ("min", "max")]


@pytest.mark.parametrize("name,which", BOUND_CASES, ids=[f"{n}-{w}" for n, w in BOUND_CASES])
def test_parameter_range_at_under_and_over_its_bound(name, which):
    spec = SPECS[name]
    plain = ParamTable([spec])            # the range alone (no configuration rules)
    bound = getattr(spec, which)
    out = -1 if which == "min" else 1
    held, reason = plain.check(name, bound)
    assert held == (bound if spec.is_integer else to_float32(bound)) and reason == ""
    inside = _just_inside(spec, bound, out)
    if spec.min < spec.max:
        assert plain.check(name, inside)[0] is not None, (name, inside)
    beyond = _just_outside(spec, bound, out)
    held, reason = plain.check(name, beyond)
    assert held is None and name in reason and "not in" in reason, (name, beyond, reason)
    # the autopilot's table refuses the same value, and keeps the value in force
    table = build_param_table()
    before = table.get(name)
    result = table.set(name, beyond)
    assert not result.ok and result.value_in_force == before and table.get(name) == before
    # ten times the bound (the widened-range mutant) is refused too, unless it is inside
    tenfold = bound * 10 if bound else out * 10
    if not spec.min <= tenfold <= spec.max:
        assert not table.set(name, tenfold).ok


@pytest.mark.parametrize("name", list(SPECS))
def test_parameter_bounds_the_autopilot_accepts(name):
    """Each bound is accepted by the autopilot's table unless a configuration rule refuses it
    with a reason; a refusal leaves the value in force."""
    for which in ("min", "max"):
        table = build_param_table()
        before = table.get(name)
        bound = getattr(SPECS[name], which)
        result = table.set(name, bound)
        if result.ok:
            assert table.get(name) == (bound if SPECS[name].is_integer else to_float32(bound))
        else:
            assert result.reason.strip() and table.get(name) == before


# -- mission limits -----------------------------------------------------------------------

VEHICLE, GCS = (1, 1), (255, 190)
WP = [MissionItem(i, 6, mi.NAV_WAYPOINT, x=59.91 + 1e-3 * i, y=10.75) for i in range(3)]


def _service(mission=WP, **kw):
    return MissionService(mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1]), mission=mission, **kw)


def _gcs():
    return mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])


def _wire(msg, packer):
    return mavlink2.MAVLink(None).parse_buffer(msg.pack(packer))[0]


@pytest.mark.parametrize("seq,ok", [(0, True), (len(WP) - 1, True), (len(WP), False), (len(WP) + 1, False)])
def test_mission_set_current_at_and_beyond_the_last_item(seq, ok):
    svc, gcs = _service(), _gcs()
    changed = svc.changed
    out = svc.handle(_wire(gcs.mission_set_current_encode(*VEHICLE, seq), gcs), 0.0)
    (reply,) = out
    if ok:
        assert reply.get_type() == "MISSION_CURRENT" and svc.current_seq == seq and svc.changed == changed + 1
    else:
        assert reply.get_type() == "STATUSTEXT" and svc.current_seq == 0 and svc.changed == changed


@pytest.mark.parametrize("seq,ok", [(-1, False), (0, True), (len(WP) - 1, True), (len(WP), False)])
def test_mission_set_current_api_and_progress_at_the_bounds(seq, ok):
    svc = _service()
    (reply,) = svc.set_current(seq)
    assert (reply.get_type() == "MISSION_CURRENT") is ok and (svc.current_seq == seq) is ok or (not ok and svc.current_seq == 0)
    svc = _service()
    svc.note_progress(seq)
    assert svc.current_seq == (seq if ok else 0)


@pytest.mark.parametrize("seq,ok", [(0, True), (len(WP) - 1, True), (len(WP), False)])
def test_mission_request_at_and_beyond_the_last_item(seq, ok):
    svc, gcs = _service(), _gcs()
    (reply,) = svc.handle(_wire(gcs.mission_request_int_encode(*VEHICLE, seq, 0), gcs), 0.0)
    if ok:
        assert reply.get_type() == "MISSION_ITEM_INT" and reply.seq == seq
    else:
        assert reply.get_type() == "MISSION_ACK" and reply.type == R.MAV_MISSION_INVALID_SEQUENCE


@pytest.mark.parametrize("count,no_space", [(4, False), (5, False), (6, True)])
def test_mission_count_at_under_and_over_max_items(count, no_space):
    svc, gcs = _service(max_items=5), _gcs()
    out = svc.handle(_wire(gcs.mission_count_encode(*VEHICLE, count, 0), gcs), 0.0)
    if no_space:
        assert [m.type for m in out] == [R.MAV_MISSION_NO_SPACE] and not svc.uploading
    else:
        assert [(m.get_type(), m.seq) for m in out] == [("MISSION_REQUEST_INT", 0)] and svc.uploading


@pytest.mark.parametrize("n,ok", [(4, True), (5, True), (6, False)])
def test_validate_mission_at_under_and_over_max_items(n, ok):
    items = [MissionItem(i, 6, mi.NAV_WAYPOINT, x=59.91, y=10.75 + 1e-3 * i) for i in range(n)]
    verdict = validate_mission(items, max_items=5)
    assert verdict[0] is ok and (ok or verdict[1] == R.MAV_MISSION_NO_SPACE)


def _jump(repeat, target=0, seq=1, count=3):
    return validate_item(MissionItem(seq, 2, mi.DO_JUMP, param1=float(target), param2=float(repeat)), count,
                         max_jump_repeat=10)


@pytest.mark.parametrize("repeat,ok", [(-1, False), (0, True), (9, True), (10, True), (11, False)])
def test_do_jump_repeat_at_under_and_over_its_limit(repeat, ok):
    assert _jump(repeat)[0] is ok


@pytest.mark.parametrize("target,ok", [(-1, False), (0, True), (2, True), (3, False)])
def test_do_jump_target_at_the_mission_bounds(target, ok):
    assert _jump(1, target=target, seq=1, count=3)[0] is ok


def _speed(v, limit=20.0):
    return validate_item(MissionItem(0, 2, mi.DO_CHANGE_SPEED, param1=1.0, param2=v), 1, max_speed_mps=limit)[0]


def test_change_speed_at_under_and_over_its_limit():
    above = float(np.nextafter(20.0, np.inf))
    assert _speed(20.0) and _speed(float(np.nextafter(20.0, 0.0))) and not _speed(above)
    assert not _speed(0.0) and _speed(float(np.nextafter(0.0, 1.0))) and _speed(-1.0) and _speed(-2.0)
    assert not _speed(-0.5) and not _speed(math.nan) and not _speed(math.inf)


@pytest.mark.parametrize("steps,ok", [(5, True), (6, True), (7, True)])
def test_execution_order_at_max_steps(steps, ok):
    # wp0, jump->0 once, wp2: executed 0 1 0 1 2 = 5 entries
    items = [MissionItem(0, 6, mi.NAV_WAYPOINT, x=59.91, y=10.75), MissionItem(1, 2, mi.DO_JUMP, param1=0.0, param2=1.0),
             MissionItem(2, 6, mi.NAV_WAYPOINT, x=59.92, y=10.75)]
    assert execution_order(items, max_steps=steps) == [0, 1, 0, 1, 2]


def test_execution_order_one_under_max_steps_is_refused():
    items = [MissionItem(0, 6, mi.NAV_WAYPOINT, x=59.91, y=10.75), MissionItem(1, 2, mi.DO_JUMP, param1=0.0, param2=1.0),
             MissionItem(2, 6, mi.NAV_WAYPOINT, x=59.92, y=10.75)]
    with pytest.raises(mi.JumpExpansionError):
        execution_order(items, max_steps=4)
    assert validate_mission(items, max_steps=5)[0] and not validate_mission(items, max_steps=4)[0]


# -- navigation age: the estimator ---------------------------------------------------------

HOME = Home(63.4305, 10.3951, 0.0)
ENC = mavlink2.MAVLink(None, srcSystem=1, srcComponent=220)


def _fix_messages(t_s):
    ms = int(round(t_s * 1000))
    msgs = [ENC.global_position_int_encode(ms, int(HOME.lat0_deg * 1e7), int(HOME.lon0_deg * 1e7), 0, 0, 100, 0, 0, 0),
            ENC.attitude_encode(ms, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
            ENC.highres_imu_encode(ms * 1000, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)]
    return [_wire(m, ENC) for m in msgs]


def _estimator(max_age_s):
    est = NavEstimator(HOME, max_age_s=max_age_s)
    for m in _fix_messages(0.0):
        assert est.feed(m, 10.0)
    return est


@pytest.mark.parametrize("max_age_s", [0.02, 0.5, 60.0])
def test_estimator_measurement_at_under_and_over_max_age(max_age_s):
    est = _estimator(max_age_s)
    at = 10.0 + max_age_s
    assert est.age_s(at) <= max_age_s or est.age_s(at) == pytest.approx(max_age_s)
    assert est.measurement(float(np.nextafter(at, 0.0))) is not None
    assert est.measurement(10.0 + est.max_age_s * 0.999) is not None
    assert est.measurement(10.0 + max_age_s * 1.001 + 1e-9) is None


# -- the failsafe checks (autopilot/failsafe.py) at their thresholds ----------------------

from autopilot import failsafe as fs  # noqa: E402

LIMITS = fs.FailsafeLimits(nav_timeout_s=0.5, source_timeout_s=2.0, gcs_timeout_s=5.0)


def _under(x):
    return float(np.nextafter(x, -np.inf))


def _over(x):
    return float(np.nextafter(x, np.inf))


@pytest.mark.parametrize("field,limit,check", [("nav_age_s", "nav_timeout_s", fs.nav_stale),
                                               ("source_silence_s", "source_timeout_s", fs.source_silent),
                                               ("gcs_silence_s", "gcs_timeout_s", fs.gcs_lost)])
def test_failsafe_at_under_and_over_its_threshold(field, limit, check):
    bound = getattr(LIMITS, limit)
    for value, trips in ((0.0, False), (_under(bound), False), (bound, False), (_over(bound), True), (1e9, True)):
        reason = check(fs.FailsafeInputs(**{field: value}), LIMITS)
        assert (reason is not None) is trips, (field, value, reason)
        if trips:
            assert reason.strip()
    # the same through the registry: active() and, for STOP ones, stop_reason()
    tripped = fs.FailsafeInputs(**{field: _over(bound)})
    assert [f.name for f, _ in fs.active(tripped, LIMITS)] == [check.name]
    assert [f.name for f, _ in fs.active(fs.FailsafeInputs(**{field: bound}), LIMITS)] == []
    if check.response is fs.Response.STOP:
        assert fs.stop_reason(tripped, LIMITS) == check(tripped, LIMITS)
    else:
        assert fs.stop_reason(tripped, LIMITS) is None


def test_failsafe_reasons_and_priorities():
    lim = LIMITS
    assert fs.nav_stale(fs.FailsafeInputs(nav_age_s=math.inf, nav_started=False), lim) == "waiting for navigation"
    assert fs.nav_stale(fs.FailsafeInputs(nav_age_s=0.75), lim) == "navigation stale (age 0.75 s > 0.5 s)"
    assert fs.nav_stale(fs.FailsafeInputs(nav_age_s=math.nan), lim) is not None     # NaN age is stale
    assert fs.source_silent(fs.FailsafeInputs(source_silence_s=3.0), lim) == "no MAVLink input for 2 s"
    assert fs.gcs_lost(fs.FailsafeInputs(gcs_silence_s=None), lim) is None            # no GCS ever heard
    assert fs.gcs_lost(fs.FailsafeInputs(gcs_silence_s=6.0), lim) == "GCS link lost"
    everything = fs.FailsafeInputs(nav_age_s=1.0, source_silence_s=3.0, gcs_silence_s=6.0, nav_untrusted="jump",
                                   can_conflict="node-id conflict", battery_low="battery 20 V",
                                   battery_critical="battery 19 V", fence_breach="fence breach")
    assert [f.name for f, _ in fs.active(everything, lim)] == ["nav_untrusted", "nav_stale", "source_silent",
                                                              "can_conflict", "gcs_lost", "battery_critical",
                                                              "battery_low", "fence_breach"]
    assert fs.stop_reason(everything, lim) == "jump"
    assert [f.priority for f in fs.failsafes()] == sorted(f.priority for f in fs.failsafes())
    assert [f.name for f in fs.failsafes(fs.Response.MODE)] == ["can_conflict", "gcs_lost", "battery_critical",
                                                              "battery_low", "fence_breach"]
    assert fs.stop_reason(fs.FailsafeInputs(), lim) is None and fs.active(fs.FailsafeInputs(), lim) == []
    with pytest.raises(ValueError, match="clashes"):
        fs.failsafe("nav_stale", 99, fs.Response.STOP)(lambda i, l: None)
    with pytest.raises(ValueError, match="clashes"):
        fs.failsafe("new_one", 10, fs.Response.STOP)(lambda i, l: None)
