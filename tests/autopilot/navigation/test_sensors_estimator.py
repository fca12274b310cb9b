"""SensorSuite -> MAVLink 2 bytes -> fresh parser -> NavEstimator: the true state comes back
within the wire resolution; rates, latency, dropouts, seeded noise, garbage."""

from __future__ import annotations

import dataclasses
import math
import numbers
import random
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.navigation import NavEstimator
from core.geodesy import Home
from core.angles import wrap_pi
from sitl.sensors import G0_MPS2, SensorConfig, SensorSuite
from mavlink_wire import VEHICLE, Sink, encoder, wire

HOME = Home(63.4305, 10.3951, 0.0)
POS_TOL_M = 0.012          # 1e-7 deg on lat and lon (GLOBAL_POSITION_INT)
VEL_TOL_MPS = 0.01         # 1 cm/s on vx, vy, rotated by a float32 heading
HEADING_TOL_RAD = 1e-6     # float32 near pi: ulp 2.4e-7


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
    assert est.age_s(10.0) <= 0.5 and est.measurement(10.0) is not None
    # the link goes silent: the data ages, then the measurement is withheld
    assert est.age_s(10.2) == pytest.approx(est.age_s(10.0) + 0.2)
    assert est.measurement(12.0) is None and est.age_s(12.0) > 1.9


# --- seeded noise ---------------------------------------------------------------------------

NOISY = SensorConfig(home=HOME, position_noise_std_m=0.5, velocity_noise_std_mps=0.1,
                     heading_noise_std_rad=0.01, gyro_noise_std_radps=0.005,
                     accel_noise_std_mps2=0.05, accel_bias_mps2=(0.02, -0.03, 0.1), seed=7)


def _bytes(cfg: SensorConfig, n: int = 300) -> bytes:
    suite, sink = SensorSuite(cfg), Sink()
    enc = encoder(VEHICLE, sink)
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
    enc = encoder(VEHICLE)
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
    enc = encoder(VEHICLE)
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
    enc = encoder(VEHICLE)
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
    enc = encoder(VEHICLE)
    nan_att = wire([enc.attitude_encode(0, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0)])[0]
    assert math.isnan(nan_att.yaw)
    with pytest.raises(struct.error):
        enc.global_position_int_encode(0, 0, 0, 0, 0, 40000, 0, 0, 0).pack(enc)


# --- the optimised hot paths equal the straightforward code -------------------------------
# SensorSuite.sample and NavEstimator.feed/measurement/age_s were written for speed; the
# reference classes below keep the plain code they replaced (the previous implementation),
# and every output, counter and random draw must match it exactly.

from fractions import Fraction  # noqa: E402

import numpy as np  # noqa: E402

from core.interface import Measurement  # noqa: E402
from autopilot.navigation import estimator as est_mod  # noqa: E402
from core.geodesy import geodetic_from_ned, ned_from_geodetic  # noqa: E402
from sitl import sensors as sens_mod  # noqa: E402


class _ReferenceSuite(SensorSuite):
    def sample(self, t_s, state, accel_body):
        t_s = float(t_s)
        if not math.isfinite(t_s) or t_s < 0.0:
            raise ValueError(f"sensors: t_s must be finite and >= 0, got {t_s!r}")
        if t_s < self._last_t_s:
            raise ValueError(f"sensors: time went backwards ({t_s} < {self._last_t_s})")
        if len(state) != 6 or len(accel_body) != 2:
            raise ValueError("sensors: state needs 6 values and accel_body 2")
        x_m, y_m, psi_rad, u_mps, v_mps, r_radps = (float(s) for s in state)
        u_dot, v_dot = float(accel_body[0]), float(accel_body[1])
        if not all(math.isfinite(s) for s in (x_m, y_m, psi_rad, u_mps, v_mps, r_radps, u_dot, v_dot)):
            raise ValueError("sensors: non-finite state")
        self._last_t_s = t_s
        fresh = []
        if self._nav.due(t_s):
            psi_meas = psi_rad + self._noise(self._rng_hdg, self.config.heading_noise_std_rad)
            fresh.append(self._global_position_int(t_s, x_m, y_m, psi_rad, psi_meas, u_mps, v_mps))
            fresh.append(self._attitude(t_s, psi_meas, r_radps))
        if self._imu.due(t_s):
            fresh.append(self._highres_imu(t_s, u_mps, v_mps, r_radps, u_dot, v_dot))
        p_drop = self.config.dropout_probability
        for msg in fresh:
            self.stats["sampled"] += 1
            if p_drop > 0.0 and self._rng_drop.random() < p_drop:
                self.stats["dropped"] += 1
                continue
            self._queue.append((t_s + self.config.latency_s, msg))
        out = []
        while self._queue and self._queue[0][0] <= t_s + sens_mod._EPS_S:
            out.append(self._queue.popleft()[1])
        self.stats["released"] += len(out)
        return out

    def _global_position_int(self, t_s, x_m, y_m, psi_rad, psi_meas_rad, u_mps, v_mps):
        cfg, clamp, i16, i32 = self.config, sens_mod._clamp_int, sens_mod._INT16, sens_mod._INT32
        n_m = x_m + self._noise(self._rng_pos, cfg.position_noise_std_m)
        e_m = y_m + self._noise(self._rng_pos, cfg.position_noise_std_m)
        lat_deg, lon_deg, h_m = geodetic_from_ned(n_m, e_m, 0.0, cfg.home)
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        vn = u_mps * c - v_mps * s + self._noise(self._rng_vel, cfg.velocity_noise_std_mps)
        ve = u_mps * s + v_mps * c + self._noise(self._rng_vel, cfg.velocity_noise_std_mps)
        hdg_cdeg = int(round(math.degrees(psi_meas_rad) % 360.0 * 100.0)) % 36000
        return self.mav.global_position_int_encode(
            self._time_boot_ms(t_s), clamp(lat_deg * 1e7, -900_000_000, 900_000_000),
            clamp(lon_deg * 1e7, -1_800_000_000, 1_800_000_000), clamp(h_m * 1000.0, -i32 - 1, i32),
            clamp((h_m - cfg.home.h0_m) * 1000.0, -i32 - 1, i32), clamp(vn * 100.0, -i16 - 1, i16),
            clamp(ve * 100.0, -i16 - 1, i16), 0, hdg_cdeg)

    def _attitude(self, t_s, psi_meas_rad, r_radps):
        yaw = wrap_pi(psi_meas_rad)
        yawspeed = r_radps + self._noise(self._rng_rate, self.config.gyro_noise_std_radps)
        return self.mav.attitude_encode(self._time_boot_ms(t_s), 0.0, 0.0, yaw, 0.0, 0.0, yawspeed)

    def _highres_imu(self, t_s, u_mps, v_mps, r_radps, u_dot, v_dot):
        cfg = self.config
        bx, by, bz = cfg.accel_bias_mps2
        std_a = cfg.accel_noise_std_mps2
        xacc = u_dot - v_mps * r_radps + bx + self._noise(self._rng_acc, std_a)
        yacc = v_dot + u_mps * r_radps + by + self._noise(self._rng_acc, std_a)
        zacc = -G0_MPS2 + bz + self._noise(self._rng_acc, std_a)
        zgyro = r_radps + self._noise(self._rng_gyro, cfg.gyro_noise_std_radps)
        return self.mav.highres_imu_encode(int(round(t_s * 1e6)), xacc, yacc, zacc, 0.0, 0.0, zgyro,
                                           0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sens_mod._IMU_FIELDS, 0)


def _fields(m):
    """A message's type and field values as a receiver decodes them (floats through float32,
    what the wire does to the reference's; the records carry them so), by their bits (NaN,
    -0.0 exact)."""
    names = m.get_fieldnames() if hasattr(m, "get_fieldnames") else m._fields[:-1]
    vals = [struct.pack("<f", v) if isinstance(v, float) else (type(v), v) for v in
            (getattr(m, name) for name in names)]
    return m.get_type(), vals


@pytest.mark.parametrize("cfg", [
    SensorConfig(home=HOME),
    NOISY,
    dataclasses.replace(NOISY, latency_s=0.13, dropout_probability=0.2),
    SensorConfig(home=Home(-33.9, 151.2, 42.5), latency_s=0.02, nav_rate_hz=7.0, imu_rate_hz=33.0),
    SensorConfig(home=HOME, dropout_probability=0.5, seed=9),
    dataclasses.replace(NOISY, accel_noise_std_mps2=0.0, heading_noise_std_rad=0.0, latency_s=1e-12),
], ids=["ideal", "noisy", "noisy-latency-dropout", "other-home-rates", "dropout", "partial-noise"])
def test_sample_equals_the_reference_code(cfg):
    rng = random.Random(42)
    fast, ref = SensorSuite(cfg), _ReferenceSuite(cfg)
    t = 0.0
    for k in range(3000):
        t += rng.choice([0.02, 0.02, 0.01, 0.0, rng.uniform(0.0, 0.07)])
        state, acc = truth(t)
        if k % 97 == 0:
            state = [-0.0, -0.0, -0.0, -0.0, 0.0, -0.0]
            acc = (-0.0, 0.0)
        elif k % 101 == 0:
            state = [3e6, -2e6, 40.0, 500.0, -300.0, 7.0]
        elif k % 7 == 0:  # other sequence types
            state, acc = tuple(np.array(state)), np.array(acc)
        got, want = fast.sample(t, state, acc), ref.sample(t, state, acc)
        assert [_fields(m) for m in got] == [_fields(m) for m in want], (k, t)
        assert [m.pack(fast.mav) for m in got] == [m.pack(ref.mav) for m in want]
        assert fast.stats == ref.stats and fast.pending == ref.pending
    assert ref.stats["released"] > 0


def test_sample_rejects_exactly_what_the_reference_rejects():
    bad = [(math.nan, [0.0] * 6, (0.0, 0.0)), (-1.0, [0.0] * 6, (0.0, 0.0)), (1.0, [0.0] * 5, (0.0, 0.0)),
           (1.0, [0.0] * 6, (0.0,)), (1.0, [0.0] * 5 + [math.inf], (0.0, 0.0)), (1.0, [0.0] * 6, (0.0, -math.inf)),
           (1.0, [0.0] * 6, ("x", 0.0)), (1.0, ["1"] * 6, ("2", "3")), (1.0, [None] * 6, (0.0, 0.0))]
    for t, state, acc in bad:
        outcome = []
        for cls in (SensorSuite, _ReferenceSuite):
            suite = cls(SensorConfig(home=HOME))
            try:
                outcome.append(("ok", [_fields(m) for m in suite.sample(t, state, acc)], dict(suite.stats)))
            except (TypeError, ValueError):   # refused (the compiled build may say ValueError for both)
                outcome.append(("refused", None, dict(suite.stats)))
        assert outcome[0] == outcome[1], (t, state, acc)


class _ReferenceEstimator(NavEstimator):
    """The previous NavEstimator code (frozen dataclasses, the generic numeric checks)."""

    @staticmethod
    def _num(msg, name):
        try:
            val = getattr(msg, name)
        except Exception as exc:  # noqa: BLE001
            raise est_mod._Reject("malformed") from exc
        if isinstance(val, bool) or not isinstance(val, numbers.Real):
            raise est_mod._Reject("nonfinite" if val is None or isinstance(val, (str, bytes)) else "malformed")
        x = float(val)
        if not math.isfinite(x):
            raise est_mod._Reject("nonfinite")
        return x

    def feed(self, msg, now_s):
        try:
            if isinstance(now_s, bool) or not isinstance(now_s, numbers.Real) or not math.isfinite(now_s):
                raise est_mod._Reject("bad_time")
            try:
                kind = msg.get_type()
            except Exception:  # noqa: BLE001
                raise est_mod._Reject("ignored") from None
            handler = {"GLOBAL_POSITION_INT": self._ref_position, "ATTITUDE": self._ref_attitude,
                       "HIGHRES_IMU": self._ref_imu}.get(kind) if isinstance(kind, str) else None
            if handler is None:
                raise est_mod._Reject("ignored")
            if self.source is not None:
                try:
                    src = (msg.get_srcSystem(), msg.get_srcComponent())
                except Exception:  # noqa: BLE001
                    raise est_mod._Reject("malformed") from None
                if src != tuple(self.source):
                    raise est_mod._Reject("foreign")
            handler(msg, float(now_s))
            return True
        except est_mod._Reject as rej:
            self.stats[rej.args[0]] += 1
        except Exception:  # noqa: BLE001
            self.stats["malformed"] += 1
        return False

    def _ref_position(self, msg, now_s):
        num = self._num
        stamp_s = num(msg, "time_boot_ms") * 1e-3
        lat_e7, lon_e7, alt_mm = num(msg, "lat"), num(msg, "lon"), num(msg, "alt")
        vn_mps, ve_mps = num(msg, "vx") * 0.01, num(msg, "vy") * 0.01
        if abs(lat_e7) > 900_000_000 or abs(lon_e7) > 1_800_000_000 or abs(alt_mm) > 1.0e8:
            raise est_mod._Reject("out_of_range")
        if math.hypot(vn_mps, ve_mps) > self.max_speed_mps:
            raise est_mod._Reject("out_of_range")
        n_m, e_m, d_m = ned_from_geodetic(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3, self.home)
        if math.hypot(n_m, e_m) > self.max_range_m:
            raise est_mod._Reject("out_of_range")
        self._check_order("position", stamp_s)
        self._stamp_s["position"] = stamp_s
        self._pos = est_mod._Position(n_m, e_m, d_m, vn_mps, ve_mps, now_s)
        self.stats["position"] += 1

    def _ref_attitude(self, msg, now_s):
        stamp_s = self._num(msg, "time_boot_ms") * 1e-3
        yaw, yawspeed = self._num(msg, "yaw"), self._num(msg, "yawspeed")
        if abs(yaw) > est_mod._TAU or abs(yawspeed) > self.max_yaw_rate_radps:
            raise est_mod._Reject("out_of_range")
        self._check_order("attitude", stamp_s)
        self._stamp_s["attitude"] = stamp_s
        self._att = est_mod._Attitude(wrap_pi(yaw), yawspeed, now_s)
        self.stats["attitude"] += 1

    def _ref_imu(self, msg, now_s):
        stamp_s = self._num(msg, "time_usec") * 1e-6
        yacc, zgyro = self._num(msg, "yacc"), self._num(msg, "zgyro")
        if abs(yacc) > self.max_accel_mps2 or abs(zgyro) > self.max_yaw_rate_radps:
            raise est_mod._Reject("out_of_range")
        self._check_order("imu", stamp_s)
        self._stamp_s["imu"] = stamp_s
        self._imu = est_mod._Imu(yacc, zgyro, now_s)
        self.stats["imu"] += 1

    def age_s(self, now_s):
        if not self._complete():
            return math.inf
        t_rx = min(self._pos.t_rx_s, self._att.t_rx_s)
        if self.require_imu and self._imu is not None:
            t_rx = min(t_rx, self._imu.t_rx_s)
        return max(0.0, float(now_s) - t_rx)

    def measurement(self, now_s):
        if not self._complete() or not self.age_s(now_s) <= self.max_age_s:
            return None
        pos, att, imu = self._pos, self._att, self._imu
        c, s = math.cos(att.psi_rad), math.sin(att.psi_rad)
        u_mps = pos.vn_mps * c + pos.ve_mps * s
        v_mps = -pos.vn_mps * s + pos.ve_mps * c
        v_dot_mps2 = imu.ay_mps2 - u_mps * imu.r_radps if imu is not None else 0.0
        return Measurement(x_m=pos.n_m, y_m=pos.e_m, psi_rad=att.psi_rad, u_mps=u_mps,
                           v_mps=v_mps, r_radps=att.r_radps, v_dot_mps2=v_dot_mps2)


def _bits(x):
    if x is None:
        return None
    if isinstance(x, float):
        return struct.pack("<d", x)
    return tuple(_bits(getattr(x, f)) for f in x._fields) if isinstance(x, Measurement) else x


def _odd_messages(rng, enc):
    """Messages whose fields are of every type the estimator may meet."""
    odd_values = [True, None, "3", b"3", [1.0], math.nan, -math.inf, 10**400, np.float64(0.25), np.int32(7),
                  np.float32(1.5), Fraction(1, 3), 0, -0.0, 1e300]
    kind = rng.choice(["GLOBAL_POSITION_INT", "ATTITUDE", "HIGHRES_IMU"])
    base = {"GLOBAL_POSITION_INT": dict(time_boot_ms=1000, lat=634305000, lon=103951000, alt=0, vx=10, vy=-5),
            "ATTITUDE": dict(time_boot_ms=1000, yaw=0.5, yawspeed=0.01),
            "HIGHRES_IMU": dict(time_usec=10**6, yacc=0.1, zgyro=0.01)}[kind]
    fields = dict(base)
    fields[rng.choice(list(fields))] = rng.choice(odd_values)
    if rng.random() < 0.2:
        del fields[rng.choice(list(fields))]
    return _Fake(kind, **fields)


@pytest.mark.parametrize("kwargs", [dict(), dict(require_imu=False), dict(source=(1, 1), max_age_s=0.3),
                                    dict(max_age_s=math.inf), dict(max_range_m=500.0, reorder_window_s=0.5)],
                         ids=["default", "no-imu", "source", "inf-age", "tight"])
def test_estimator_equals_the_reference_code(kwargs):
    rng = random.Random(len(repr(kwargs)))
    fast, ref = NavEstimator(HOME, **kwargs), _ReferenceEstimator(HOME, **kwargs)
    suite = SensorSuite(dataclasses.replace(NOISY, dropout_probability=0.2, latency_s=0.04))
    enc = encoder(VEHICLE)
    other = mavlink2.MAVLink(None, srcSystem=2, srcComponent=1)
    t_boot = 0.0
    for k in range(4000):
        t = k * 0.01
        if k % 600 == 300:  # the sender reboots: its time stamps start again
            suite = SensorSuite(dataclasses.replace(NOISY, seed=k))
            t_boot = t
        state, acc = truth(t)
        msgs = wire(suite.sample(t - t_boot, state, acc)) if k % 300 != 299 else []
        extra = rng.random()
        if extra < 0.05:
            msgs.append(_odd_messages(rng, enc))
        elif extra < 0.07:
            msgs.append(wire([other.attitude_encode(k, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0)], src=(2, 1))[0])
        elif extra < 0.08:
            msgs.append(rng.choice([None, 42, _Exploding(), enc.heartbeat_encode(1, 0, 0, 0, 0)]))
        elif extra < 0.1 and msgs:
            msgs.append(rng.choice(msgs))  # a duplicate: out of order or equal time stamp
        now = t + rng.uniform(0.0, 0.005)
        for m in msgs:
            now_arg = rng.choice([now, now, now, np.float64(now), int(now), True, math.nan, "1.0", Fraction(1, 2)]) \
                if rng.random() < 0.05 else now
            assert fast.feed(m, now_arg) == ref.feed(m, now_arg)
        for q in (now, now + 0.2, now + 2.0, math.nan, -1.0):
            assert _bits(fast.measurement(q)) == _bits(ref.measurement(q))
            a, b = fast.age_s(q), ref.age_s(q)
            assert a == b or (math.isnan(a) and math.isnan(b))
        assert fast.stats == ref.stats
    assert ref.stats["position"] > 5 and ref.stats["imu"] > 1000 and ref.stats["out_of_order"] > 0


def test_extrapolation_carries_the_fix_to_now_and_prefers_the_fresher_gyro():
    home = Home(63.4305, 10.3951, 0.0)
    suite = SensorSuite(SensorConfig(home=home, nav_rate_hz=10.0, imu_rate_hz=50.0))
    plain = NavEstimator(home)
    dr = NavEstimator(home, extrapolate=True)
    state = [10.0, -5.0, 0.3, 2.0, 0.1, 0.05]
    for k in range(6):  # 0.00 .. 0.10 s: nav at 0.0 and 0.1, IMU every 0.02 s
        t = 0.02 * k
        for msg in suite.sample(t, state, (0.0, 0.0)):
            plain.feed(msg, t)
            dr.feed(msg, t)
    for msg in suite.sample(0.12, [10.0, -5.0, 0.3, 2.0, 0.1, 0.08], (0.0, 0.0)):  # IMU only, new rate
        plain.feed(msg, 0.12)
        dr.feed(msg, 0.12)
    now = 0.15
    a, b = plain.measurement(now), dr.measurement(now)
    vn = 2.0 * math.cos(0.3) - 0.1 * math.sin(0.3)
    assert b.x_m - a.x_m == pytest.approx(vn * 0.05, abs=2e-3)          # 50 ms past the 0.10 s fix
    assert a.r_radps == pytest.approx(0.05, abs=1e-6) and b.r_radps == pytest.approx(0.08, abs=1e-6)
    assert b.psi_rad - a.psi_rad == pytest.approx(0.08 * 0.05, abs=1e-5)
