"""SensorSuite -> MAVLink 2 bytes -> fresh parser -> NavEstimator: the true state comes back
within the wire resolution; rates, latency, dropouts, seeded noise, garbage."""

from __future__ import annotations

import dataclasses
import math
import random
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.navigation import NavEstimator
from drivers.geodesy import Home
from sitl.sensors import G0_MPS2, SensorConfig, SensorSuite, wrap_pi

HOME = Home(63.4305, 10.3951, 0.0)
POS_TOL_M = 0.012          # 1e-7 deg on lat and lon (GLOBAL_POSITION_INT)
VEL_TOL_MPS = 0.01         # 1 cm/s on vx, vy, rotated by a float32 heading
HEADING_TOL_RAD = 1e-6     # float32 near pi: ulp 2.4e-7


class _Sink:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, buf: bytes) -> None:
        self.data += buf


def wire(msgs: list, src: tuple[int, int] = (1, 1)) -> list:
    """Pack with a MAVLink 2 encoder (ids ``src``) and parse the bytes with a fresh parser."""
    sink = _Sink()
    enc = mavlink2.MAVLink(sink, srcSystem=src[0], srcComponent=src[1])
    for m in msgs:
        enc.send(m)
    if not sink.data:
        return []
    assert sink.data[0] == mavlink2.PROTOCOL_MARKER_V2
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    out = parser.parse_buffer(bytes(sink.data)) or []
    assert [m.get_type() for m in out] == [m.get_type() for m in msgs]
    return out


def truth(t: float) -> tuple[list[float], tuple[float, float]]:
    """A smooth manoeuvre reaching ~1 km from home, heading through +-pi, 9 m/s."""
    x = 700.0 * math.sin(0.05 * t) + 40.0 * t
    y = -650.0 * math.cos(0.04 * t) + 25.0 * t
    psi = 2.9 + 0.35 * t                   # crosses pi at t ~ 0.7 s and keeps turning
    u = 9.0 * math.sin(0.3 * t) + 0.5
    v = 1.2 * math.cos(0.7 * t)
    r = 0.35 + 0.1 * math.sin(t)
    u_dot = 2.7 * math.cos(0.3 * t)
    v_dot = -0.84 * math.sin(0.7 * t)
    return [x, y, psi, u, v, r], (u_dot, v_dot)


def ang_err(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


# --- the wire round trip gives the truth back ---------------------------------------------

def test_round_trip_recovers_true_state_within_wire_resolution():
    suite = SensorSuite(SensorConfig(home=HOME))
    est = NavEstimator(HOME)
    worst = dict(pos=0.0, vel=0.0, psi=0.0, r=0.0, vdot=0.0)
    checked = 0
    for k in range(0, 2001):  # 20 s at 100 Hz
        t = k * 0.01
        state, acc = truth(t)
        msgs = wire(suite.sample(t, state, acc))
        for m in msgs:
            assert est.feed(m, t)
        if any(m.get_type() == "GLOBAL_POSITION_INT" for m in msgs):
            meas = est.measurement(t)
            assert meas is not None
            x, y, psi, u, v, r = state
            worst["pos"] = max(worst["pos"], math.hypot(meas.x_m - x, meas.y_m - y))
            worst["vel"] = max(worst["vel"], abs(meas.u_mps - u), abs(meas.v_mps - v))
            worst["psi"] = max(worst["psi"], ang_err(meas.psi_rad, psi))
            worst["r"] = max(worst["r"], abs(meas.r_radps - r))
            worst["vdot"] = max(worst["vdot"], abs(meas.v_dot_mps2 - acc[1]))
            assert -math.pi < meas.psi_rad <= math.pi
            checked += 1
    assert checked == 201
    assert worst["pos"] < POS_TOL_M
    assert worst["vel"] < VEL_TOL_MPS
    assert worst["psi"] < HEADING_TOL_RAD
    assert worst["r"] < 1e-6
    assert worst["vdot"] < VEL_TOL_MPS * 0.5 + 1e-5  # u error (<= 1 cm/s) times |r| <= 0.45
    assert est.stats["position"] == 201 and est.stats["imu"] == 1001


def test_message_contents_and_conventions():
    suite = SensorSuite(SensorConfig(home=HOME))
    state = [0.0, 0.0, 1.5 * math.pi, 2.0, -0.5, 0.2]
    gpi, att, imu = wire(suite.sample(12.3456, state, (0.3, -0.1)))
    assert (gpi.get_srcSystem(), gpi.get_srcComponent()) == (1, 1)
    assert gpi.time_boot_ms == 12346 and att.time_boot_ms == 12346 and imu.time_usec == 12345600
    assert (gpi.lat, gpi.lon) == (634305000, 103951000)
    assert gpi.alt == 0 and gpi.relative_alt == 0 and gpi.vz == 0
    assert gpi.hdg == 27000
    # psi = 270 deg: forward is west, starboard is north
    assert (gpi.vx, gpi.vy) == (-50, -200)
    assert att.yaw == pytest.approx(-0.5 * math.pi, abs=1e-6)
    assert att.roll == 0.0 and att.pitch == 0.0 and att.yawspeed == pytest.approx(0.2, abs=1e-7)
    # 3-DOF accelerometer at the body origin, specific force, FRD axes
    assert imu.xacc == pytest.approx(0.3 - (-0.5) * 0.2, abs=1e-6)
    assert imu.yacc == pytest.approx(-0.1 + 2.0 * 0.2, abs=1e-6)
    assert imu.zacc == pytest.approx(-G0_MPS2, abs=1e-6)
    assert imu.zgyro == pytest.approx(0.2, abs=1e-7) and imu.xgyro == 0.0
    assert imu.fields_updated == 0b111111


def test_yaw_wrap_and_extreme_speeds_clamp():
    assert wrap_pi(math.pi) == math.pi and wrap_pi(-math.pi) == math.pi
    assert wrap_pi(3 * math.pi) == math.pi and wrap_pi(-0.1) == -0.1
    suite = SensorSuite(SensorConfig(home=HOME))
    gpi, att, _ = wire(suite.sample(0.0, [0.0, 0.0, 0.0, 400.0, 0.0, 0.0], (0.0, 0.0)))
    assert gpi.vx == 32767  # int16 saturates rather than failing to pack
    assert gpi.hdg == 0 and att.yaw == 0.0


# --- rates -----------------------------------------------------------------------------------

def _count(suite: SensorSuite, times: list[float]) -> dict[str, list[int]]:
    stamps: dict[str, list[int]] = {"GLOBAL_POSITION_INT": [], "ATTITUDE": [], "HIGHRES_IMU": []}
    for t in times:
        for m in suite.sample(t, [0.0] * 6, (0.0, 0.0)):
            stamps[m.get_type()].append(m.time_usec // 1000 if m.get_type() == "HIGHRES_IMU" else m.time_boot_ms)
    return stamps


def test_rates_respected_over_10_s():
    suite = SensorSuite(SensorConfig(home=HOME, nav_rate_hz=10.0, imu_rate_hz=50.0))
    stamps = _count(suite, [k * 0.01 for k in range(1000)])  # [0, 10) s at 100 Hz
    assert len(stamps["GLOBAL_POSITION_INT"]) == 100
    assert len(stamps["ATTITUDE"]) == 100
    assert len(stamps["HIGHRES_IMU"]) == 500
    gaps = {b - a for a, b in zip(stamps["GLOBAL_POSITION_INT"], stamps["GLOBAL_POSITION_INT"][1:])}
    assert gaps == {100}
    assert {b - a for a, b in zip(stamps["HIGHRES_IMU"], stamps["HIGHRES_IMU"][1:])} == {20}


def test_rates_with_jittered_steps_and_coarse_steps():
    rng = random.Random(5)
    times, t = [], 0.0
    while t < 10.0:
        times.append(t)
        t += rng.uniform(0.001, 0.009)
    stamps = _count(SensorSuite(SensorConfig(home=HOME, nav_rate_hz=5.0, imu_rate_hz=100.0)), times)
    assert abs(len(stamps["GLOBAL_POSITION_INT"]) - 50) <= 1
    assert abs(len(stamps["HIGHRES_IMU"]) - 1000) <= 1
    # steps coarser than the period: at most one message per call
    stamps = _count(SensorSuite(SensorConfig(home=HOME, imu_rate_hz=50.0)), [k * 0.05 for k in range(200)])
    assert len(stamps["HIGHRES_IMU"]) == 200


# --- latency and dropouts ----------------------------------------------------------------------

def test_latency_delays_messages_in_order():
    latency, dt = 0.25, 0.01
    suite = SensorSuite(SensorConfig(home=HOME, latency_s=latency))
    first_release = None
    last_stamp = -1
    for k in range(0, 1000):
        t = k * dt
        for m in suite.sample(t, [0.0] * 6, (0.0, 0.0)):
            stamp_us = m.time_usec if m.get_type() == "HIGHRES_IMU" else m.time_boot_ms * 1000
            assert t - dt - 1e-6 < stamp_us * 1e-6 + latency <= t + 1e-6
            assert stamp_us >= last_stamp
            last_stamp = stamp_us
            if first_release is None:
                first_release = t
    assert first_release == pytest.approx(latency)
    assert suite.pending > 0
    assert suite.stats["released"] + suite.pending == suite.stats["sampled"]
    assert suite.stats["dropped"] == 0


def test_latency_makes_the_estimate_lag_by_the_latency():
    latency = 0.3
    suite = SensorSuite(SensorConfig(home=HOME, latency_s=latency))
    est = NavEstimator(HOME)
    for k in range(0, 501):
        t = k * 0.01
        state, acc = truth(t)
        for m in wire(suite.sample(t, state, acc)):
            est.feed(m, t)
        if k == 500:
            meas = est.measurement(t)
            lagged, _ = truth(t - latency)
            assert math.hypot(meas.x_m - lagged[0], meas.y_m - lagged[1]) < POS_TOL_M


def test_dropouts_are_seeded_and_counted():
    cfg = SensorConfig(home=HOME, dropout_probability=0.3, seed=42)
    a, b = SensorSuite(cfg), SensorSuite(cfg)
    kept_a, kept_b = [], []
    for k in range(10000):
        t = k * 0.01
        kept_a += [m.get_type() + str(getattr(m, "time_boot_ms", getattr(m, "time_usec", 0)))
                   for m in a.sample(t, [0.0] * 6, (0.0, 0.0))]
        kept_b += [m.get_type() + str(getattr(m, "time_boot_ms", getattr(m, "time_usec", 0)))
                   for m in b.sample(t, [0.0] * 6, (0.0, 0.0))]
    assert kept_a == kept_b
    s = a.stats
    assert s["sampled"] == 7000 and s["released"] + s["dropped"] == s["sampled"]
    assert abs(s["dropped"] / s["sampled"] - 0.3) < 0.03
    none = SensorSuite(SensorConfig(home=HOME, dropout_probability=1.0))
    assert none.sample(0.0, [0.0] * 6, (0.0, 0.0)) == [] and none.stats["dropped"] == 3


def test_estimator_keeps_working_through_dropouts_and_goes_stale_without_data():
    suite = SensorSuite(SensorConfig(home=HOME, dropout_probability=0.5, seed=3))
    est = NavEstimator(HOME, max_age_s=0.5)
    max_age = 0.0
    for k in range(0, 1001):
        t = k * 0.01
        state, acc = truth(t)
        for m in wire(suite.sample(t, state, acc)):
            est.feed(m, t)
        if t > 1.0:
            max_age = max(max_age, est.age_s(t))
    assert 0.1 < max_age < 1.0
    assert est.measurement(10.0) is not None or est.age_s(10.0) > 0.5
    # the link goes silent: the data ages, then the measurement is withheld
    assert est.age_s(10.2) == pytest.approx(est.age_s(10.0) + 0.2)
    assert est.measurement(12.0) is None and est.age_s(12.0) > 1.9


# --- seeded noise ---------------------------------------------------------------------------

NOISY = SensorConfig(home=HOME, position_noise_std_m=0.5, velocity_noise_std_mps=0.1,
                     heading_noise_std_rad=0.01, gyro_noise_std_radps=0.005,
                     accel_noise_std_mps2=0.05, accel_bias_mps2=(0.02, -0.03, 0.1), seed=7)


def _bytes(cfg: SensorConfig, n: int = 300) -> bytes:
    suite, sink = SensorSuite(cfg), _Sink()
    enc = mavlink2.MAVLink(sink, srcSystem=1, srcComponent=1)
    for k in range(n):
        state, acc = truth(k * 0.01)
        for m in suite.sample(k * 0.01, state, acc):
            enc.send(m)
    return bytes(sink.data)


def test_seeded_noise_is_reproducible():
    assert _bytes(NOISY) == _bytes(NOISY)
    assert _bytes(NOISY) != _bytes(dataclasses.replace(NOISY, seed=8))
    assert _bytes(SensorConfig(home=HOME)) != _bytes(NOISY)


def test_noise_streams_are_independent_of_each_other_and_of_dropouts():
    def attitude_yaws(cfg):
        s = SensorSuite(cfg)
        return {m.time_boot_ms: m.yaw for k in range(500)
                for m in s.sample(k * 0.01, [0.0] * 6, (0.0, 0.0)) if m.get_type() == "ATTITUDE"}
    base = attitude_yaws(NOISY)
    other = attitude_yaws(dataclasses.replace(NOISY, position_noise_std_m=0.0, accel_noise_std_mps2=1.0,
                                              dropout_probability=0.4))
    assert 0 < len(other) < len(base)
    assert all(base[k] == y for k, y in other.items())


def test_noise_statistics():
    suite = SensorSuite(NOISY)
    est = NavEstimator(HOME)
    dx, dpsi, ay = [], [], []
    for k in range(0, 10000):
        t = k * 0.01
        state = [100.0, -50.0, 0.7, 3.0, 0.0, 0.0]
        msgs = wire(suite.sample(t, state, (0.0, 0.0)))
        for m in msgs:
            est.feed(m, t)
        for m in msgs:
            if m.get_type() == "GLOBAL_POSITION_INT":
                dx.append(est.measurement(t).x_m - 100.0)
            elif m.get_type() == "ATTITUDE":
                dpsi.append(m.yaw - 0.7)
            elif m.get_type() == "HIGHRES_IMU":
                ay.append(m.yacc)

    def std(xs):
        mu = sum(xs) / len(xs)
        return math.sqrt(sum((x - mu) ** 2 for x in xs) / (len(xs) - 1)), mu

    s_x, m_x = std(dx)
    s_psi, _ = std(dpsi)
    s_ay, m_ay = std(ay)
    assert s_x == pytest.approx(0.5, rel=0.1) and abs(m_x) < 0.05
    assert s_psi == pytest.approx(0.01, rel=0.1)
    assert s_ay == pytest.approx(0.05, rel=0.1) and m_ay == pytest.approx(-0.03, abs=0.005)


# --- validation -------------------------------------------------------------------------------

@pytest.mark.parametrize("change", [dict(nav_rate_hz=0.0), dict(imu_rate_hz=math.inf), dict(latency_s=-0.1),
                                    dict(position_noise_std_m=math.nan), dict(dropout_probability=1.5), dict(nav_rate_hz="10"),
                                    dict(accel_bias_mps2=(0.0, 0.0)), dict(seed=1.5), dict(home=(0.0, 0.0))])
def test_sensor_config_rejects_invalid(change):
    with pytest.raises(ValueError):
        SensorConfig(**change)


def test_sample_rejects_bad_inputs():
    suite = SensorSuite(SensorConfig(home=HOME))
    suite.sample(1.0, [0.0] * 6, (0.0, 0.0))
    with pytest.raises(ValueError):
        suite.sample(0.5, [0.0] * 6, (0.0, 0.0))  # time went backwards
    for state, acc in (([math.nan] + [0.0] * 5, (0.0, 0.0)), ([0.0] * 6, (math.inf, 0.0)), ([0.0] * 5, (0.0, 0.0))):
        with pytest.raises(ValueError):
            suite.sample(2.0, state, acc)
    with pytest.raises(ValueError):
        suite.sample(math.nan, [0.0] * 6, (0.0, 0.0))


# --- the estimator ignores garbage ------------------------------------------------------------

def _primed() -> tuple[NavEstimator, object]:
    suite = SensorSuite(SensorConfig(home=HOME))
    est = NavEstimator(HOME)
    state, acc = truth(1.0)
    for m in wire(suite.sample(1.0, state, acc)):
        assert est.feed(m, 1.0)
    meas = est.measurement(1.0)
    assert meas is not None
    return est, meas


class _Fake:
    def __init__(self, kind, **fields):
        self._kind = kind
        self.__dict__.update(fields)

    def get_type(self):
        return self._kind


class _Exploding:
    def get_type(self):
        raise RuntimeError("boom")


def test_garbage_is_ignored_and_counted():
    est, before = _primed()
    enc = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    garbage = [
        None, "GLOBAL_POSITION_INT", 42, object(), _Exploding(),
        mavlink2.MAVLink_bad_data(b"\x01\x02", "Bad prefix"),
        enc.heartbeat_encode(11, 0, 0, 0, 0),
        enc.global_position_int_encode(2000, 910000000, 0, 0, 0, 0, 0, 0, 0),     # lat > 90
        enc.global_position_int_encode(2000, 0, 0, 0, 0, 0, 0, 0, 0),             # (0, 0): no fix
        enc.global_position_int_encode(2000, 634305000, 103951000, 0, 0, 30000, 30000, 0, 0),  # 424 m/s
        enc.attitude_encode(2000, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0),
        enc.attitude_encode(2000, 0.0, 0.0, 7.0, 0.0, 0.0, 0.0),                    # |yaw| > 2 pi
        enc.attitude_encode(2000, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf),
        enc.highres_imu_encode(2000000, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0),
        enc.highres_imu_encode(2000000, 0.0, 1e6, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0),
        _Fake("ATTITUDE"),                                                           # no fields
        _Fake("ATTITUDE", time_boot_ms=2000, yaw="north", yawspeed=0.0),
        _Fake("ATTITUDE", time_boot_ms=2000, yaw=[1.0], yawspeed=0.0),
        _Fake("HIGHRES_IMU", time_usec=True, yacc=0.0, zgyro=0.0),
        _Fake(None), _Fake(b"ATTITUDE"),
    ]
    for g in garbage:
        assert est.feed(g, 1.5) is False
    assert est.feed(enc.attitude_encode(2000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), math.nan) is False
    assert est.measurement(1.5) == before
    s = est.stats
    assert s["ignored"] == 9 and s["out_of_range"] == 5 and s["nonfinite"] == 4
    assert s["malformed"] == 3 and s["bad_time"] == 1


def test_wire_garbage_never_raises():
    est, before = _primed()
    rng = random.Random(2024)
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    enc = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    for i in range(500):
        data = bytearray(rng.getrandbits(8) for _ in range(rng.randint(1, 120)))
        if i % 3 == 0:  # a valid frame with a flipped payload byte (bad CRC)
            frame = bytearray(enc.attitude_encode(i, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0).pack(enc))
            frame[12] ^= 0xFF
            data = frame + data
        for m in parser.parse_buffer(bytes(data)) or []:
            est.feed(m, 1.5)
    assert est.measurement(1.5) == before


def test_out_of_order_reboot_source_filter_and_optional_imu():
    enc = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    est = NavEstimator(HOME, require_imu=False, source=(1, 1))
    gpi = lambda ms: wire([enc.global_position_int_encode(ms, 634305000, 103951000, 0, 0, 100, 0, 0, 0)])[0]  # noqa: E731
    att = lambda ms, yaw: wire([enc.attitude_encode(ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.1)])[0]  # noqa: E731
    assert est.measurement(0.0) is None and est.age_s(0.0) == math.inf
    assert est.feed(gpi(10000), 0.0) and est.feed(att(10000, 0.0), 0.0)
    meas = est.measurement(0.0)
    assert meas is not None and meas.v_dot_mps2 == 0.0 and meas.u_mps == pytest.approx(1.0)
    assert not est.feed(att(9900, 1.0), 0.1) and est.stats["out_of_order"] == 1
    assert est.feed(att(100, 1.0), 0.2) and est.stats["time_reset"] == 1  # sender rebooted
    assert est.measurement(0.2).psi_rad == pytest.approx(1.0)
    # heading rotates the NED velocity into the body frame
    assert est.measurement(0.2).u_mps == pytest.approx(math.cos(1.0), abs=1e-6)
    assert est.measurement(0.2).v_mps == pytest.approx(-math.sin(1.0), abs=1e-6)
    m = wire([enc.attitude_encode(20000, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0)], src=(2, 1))[0]
    assert not est.feed(m, 0.3) and est.stats["foreign"] == 1
    # age is that of the stalest part
    assert est.age_s(0.5) == pytest.approx(0.5)


def test_estimator_rejects_bad_construction():
    with pytest.raises(ValueError):
        NavEstimator((63.0, 10.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        NavEstimator(HOME, max_age_s=0.0)


def test_packing_a_nan_float_field_is_possible_but_ints_are_not():
    """pymavlink packs NaN floats (the estimator must reject them) but refuses to pack
    out-of-range or non-finite ints (the sensor suite clamps them)."""
    enc = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    nan_att = wire([enc.attitude_encode(0, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0)])[0]
    assert math.isnan(nan_att.yaw)
    with pytest.raises(struct.error):
        enc.global_position_int_encode(0, 0, 0, 0, 0, 40000, 0, 0, 0).pack(enc)
