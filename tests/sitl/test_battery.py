"""The simulated battery (sitl/battery.py), its vessel-file table (core/battery.py), the
DroneCAN BatteryInfo it goes out as, and the SITL's GPS_RAW_INT."""

from __future__ import annotations

import math

import pytest

from core.battery import BatterySpec, battery_from_table
from core.fields import ConfigError
from core.vessel import VesselFileError, load_vessel, vessel_from_dict
from drivers.dronecan_codec import BATTERY_INFO_DTID, BatteryInfo, Decoder, encode_battery_info
from sitl.battery import Battery, propulsion_power_W
from sitl.sensors import SensorConfig, SensorSuite

from fakes import RecordingBus, RecordingLink

SPEC = BatterySpec(cells_series=13, capacity_Ah=20.0, internal_resistance_ohm=0.05, hotel_power_W=10.0)


def test_open_circuit_voltage_follows_the_cell_curve():
    assert SPEC.open_circuit_V(1.0) == pytest.approx(13 * 4.2)
    assert SPEC.open_circuit_V(0.0) == pytest.approx(13 * 3.0)
    assert SPEC.open_circuit_V(0.55) == pytest.approx(13 * (3.74 + 3.82) / 2)
    assert SPEC.open_circuit_V(2.0) == SPEC.open_circuit_V(1.0)   # clamped
    # the full pack's energy is the integral of the curve: 13 x 20 Ah x mean cell voltage
    assert 13 * 20 * 3.0 < SPEC.energy_Wh < 13 * 20 * 4.2
    assert SPEC.energy_Wh_at(0.5) < SPEC.energy_Wh / 2   # the lower half is at lower voltage


def test_voltage_sags_by_the_current_through_the_internal_resistance():
    bat = Battery(SPEC)
    e = bat.open_circuit_V
    bat.step(1000.0, 0.02)
    v, i = bat.voltage_V, bat.current_A
    assert v * i == pytest.approx(1000.0)
    assert v == pytest.approx(e - i * SPEC.internal_resistance_ohm)
    assert e - v == pytest.approx((e - math.sqrt(e * e - 4 * 1000.0 * 0.05)) / 2)   # 0.93 V at 1 kW from 54.6 V
    bat.step(0.0, 0.02)                                            # no load: back to the OCV
    assert bat.current_A == 0.0 and bat.voltage_V == pytest.approx(bat.open_circuit_V)


def test_energy_and_charge_balance_over_a_discharge():
    bat = Battery(SPEC)
    soc0, wh0 = bat.soc, bat.remaining_Wh
    loads = [300.0 + 200.0 * math.sin(k / 50.0) for k in range(3600)]
    for p in loads:
        bat.step(p, 1.0)
    st = bat.stats
    # drawn from the cells = delivered at the terminals + lost in R (exactly, per step)
    assert st["drawn_Wh"] == pytest.approx(st["delivered_Wh"] + st["lost_Wh"], rel=1e-12)
    assert st["delivered_Wh"] == pytest.approx(sum(loads) / 3600.0, rel=1e-12)   # what was asked, 1 s each
    # the charge that left is the state of charge lost, and the energy the curve says
    assert (soc0 - bat.soc) * SPEC.capacity_Ah == pytest.approx(st["charge_Ah"], rel=1e-12)
    assert wh0 - bat.remaining_Wh == pytest.approx(st["drawn_Wh"], rel=1e-3)
    assert st["min_voltage_V"] < bat.open_circuit_V


def test_an_empty_pack_stays_empty_and_overload_is_flagged():
    bat = Battery(BatterySpec(cells_series=1, capacity_Ah=0.001, internal_resistance_ohm=0.1, hotel_power_W=0.0))
    for _ in range(100):
        bat.step(5.0, 1.0)
    assert bat.soc == 0.0 and bat.current_A == 0.0
    big = Battery(SPEC)
    big.step(1e6, 0.01)                           # more than E^2 / 4R: the maximum power point
    assert big.limited_steps == 1 and big.voltage_V == pytest.approx(big.spec.open_circuit_V(1.0) / 2, rel=1e-3)
    with pytest.raises(ValueError):
        big.step(float("nan"), 0.01)


def test_propulsion_power_is_the_thrusters_electrical_power():
    specs = load_vessel("otter").thrusters
    p = propulsion_power_W((50.0, -20.0), specs)
    assert p == pytest.approx(sum(s.electrical_power_W(t) + s.idle_current_A * s.voltage_nominal_V
                                  for s, t in zip(specs, (50.0, -20.0))))


def test_vessel_files_carry_a_battery_and_bad_fields_are_named():
    for name in ("otter", "cybership2_paper"):
        spec = load_vessel(name).battery
        assert spec is not None and spec.capacity_Ah > 0 and spec.internal_resistance_ohm > 0
    assert load_vessel("otter").battery.cells_series == 7
    with pytest.raises(ConfigError, match=r"\[battery\]\.capacity_Ah must be > 0"):
        battery_from_table({"capacity_Ah": 0}, "v")
    with pytest.raises(ConfigError, match="unknown field"):
        battery_from_table({"capacity_mAh": 1}, "v")
    base = {"mass": {"m11": 1, "m22": 1, "m33": 1}, "damping": {"d11": 1, "d22": 1, "d33": 1}}
    with pytest.raises(VesselFileError, match=r"x.toml: \[battery\]\.initial_soc"):
        vessel_from_dict({**base, "battery": {"initial_soc": 1.5}}, "x.toml")
    assert vessel_from_dict(base, "x.toml").battery is None


def test_battery_info_round_trips_through_the_decoder():
    frames = encode_battery_info(50.1, 12.3, 298.15, 800.0, 962.0, 83.4, 1, 0, 0, 21, 3,
                                 average_power_10sec_W=600.0, model_name="SITL 13S Li-ion")
    assert len(frames) > 1 and all((f.arbitration_id >> 8) & 0xFFFF == BATTERY_INFO_DTID for f in frames)
    dec = Decoder()
    out = [dec.feed(f) for f in frames][-1]
    assert isinstance(out, BatteryInfo)
    assert out.voltage_V == pytest.approx(50.1, rel=1e-3) and out.current_A == pytest.approx(12.3, rel=1e-3)
    assert out.state_of_charge_pct == 83 and out.model_name == "SITL 13S Li-ion" and out.source_node_id == 21
    assert out.full_charge_capacity_Wh == pytest.approx(962.0, rel=1e-3)


# -- the SITL publishes them ----------------------------------------------------------------


def test_sitl_sends_battery_info_and_gps_raw_int():
    from core.scenario import load_scenario
    from sitl.runner import SitlRunner
    from sitl.setup import sitl_setup

    setup = sitl_setup(load_scenario("paper_circle").sitl_view())
    bus, link = RecordingBus(), RecordingLink()
    runner = SitlRunner(setup, link, bus, lockstep=False, speedup=1000.0, t_final_s=2.0, log=lambda line: None)
    assert runner.run() == 0
    dec = Decoder()
    infos = [m for m in (dec.feed(f) for f in bus.sent) if isinstance(m, BatteryInfo)]
    assert len(infos) == 5                     # 2 Hz over [0, 2] s
    spec = setup.view.vessel.battery
    assert infos[0].voltage_V == pytest.approx(spec.open_circuit_V(1.0), rel=1e-3)   # idle: hotel load only
    assert infos[-1].state_of_charge_pct == 100 and infos[-1].status_flags & 1
    gps = [m for m in link.sent if m.get_type() == "GPS_RAW_INT"]
    gpi = [m for m in link.sent if m.get_type() == "GLOBAL_POSITION_INT"]
    assert len(gps) == len(gpi) > 0
    assert gps[0].fix_type == 3 and gps[0].satellites_visible == 12 and gps[0].eph == 80
    assert (gps[-1].lat, gps[-1].lon) == (gpi[-1].lat, gpi[-1].lon)


def test_gps_raw_int_shares_the_fix_and_its_fate():
    cfg = SensorConfig(position_noise_std_m=0.5, velocity_noise_std_mps=0.1, dropout_probability=0.3, latency_s=0.05,
                       seed=4)
    with_gps, alone = SensorSuite(cfg), SensorSuite(cfg)
    state = [10.0, -5.0, 0.4, 1.2, 0.1, 0.02]
    n_raw = 0
    for k in range(200):
        t = k * 0.02
        msgs = with_gps.with_gps_raw(with_gps.sample(t, state, (0.0, 0.0)))
        types = [m.get_type() for m in msgs]
        # the other messages are exactly those of a suite without it
        assert [m.pack(with_gps.mav) for m in msgs if m.get_type() != "GPS_RAW_INT"] == \
            [m.pack(alone.mav) for m in alone.sample(t, state, (0.0, 0.0))]
        for i, kind in enumerate(types):
            if kind == "GLOBAL_POSITION_INT":    # right behind its fix, the same fix
                gpi, raw = msgs[i], msgs[i + 1]
                assert types[i + 1] == "GPS_RAW_INT"
                assert (raw.lat, raw.lon, raw.alt, raw.time_usec) == (gpi.lat, gpi.lon, gpi.alt, 1000 * gpi.time_boot_ms)
                assert raw.vel == round(math.hypot(gpi.vx, gpi.vy))
                assert raw.h_acc == 500 and raw.vel_acc == 100 and raw.epv == 120
        n_raw += types.count("GPS_RAW_INT")
        assert types.count("GPS_RAW_INT") == types.count("GLOBAL_POSITION_INT")
    assert 0 < n_raw < 100   # some dropped with their fix (10 Hz over 4 s: 40 fixes)
    with pytest.raises(ValueError, match="gnss_fix_type"):
        SensorConfig(gnss_fix_type=9)
