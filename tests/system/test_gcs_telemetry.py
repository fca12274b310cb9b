"""The ground-station link's telemetry and its .tlog (a real pymavlink ground-station socket)."""

from __future__ import annotations

import pytest

import math
import threading

from pymavlink import mavutil

from drivers.mavlink_link import MavlinkLink, free_udp_port
from tools.cli import main as usv

pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs]


def test_run_streams_boat_telemetry_and_writes_a_tlog(tmp_path):
    port = free_udp_port()
    got: dict[str, list] = {}
    stop = threading.Event()

    def ground_station():
        with MavlinkLink(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190) as gs:
            while not stop.is_set():
                msg = gs.recv(0.1)
                if msg is not None:
                    got.setdefault(msg.get_type(), []).append(msg)

    th = threading.Thread(target=ground_station, daemon=True)
    th.start()
    try:
        assert usv(["run", "--tf", "20", "--no-rerun", "--gcs", f"udpout:127.0.0.1:{port}",
                    "--out", str(tmp_path)]) == 0
    finally:
        stop.set()
        th.join(5)
    hb = got["HEARTBEAT"][-1]
    assert hb.type == mavutil.mavlink.MAV_TYPE_SURFACE_BOAT and hb.custom_mode == 10  # AUTO, Rover numbering
    assert hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert 15 <= len(got["HEARTBEAT"]) <= 25                     # 1 Hz over 20 simulated seconds
    gpi = got["GLOBAL_POSITION_INT"][-1]
    assert abs(gpi.lat / 1e7 - 63.4305) < 0.01 and abs(gpi.lon / 1e7 - 10.3951) < 0.02
    for name in ("ATTITUDE", "SYS_STATUS", "VFR_HUD", "NAV_CONTROLLER_OUTPUT", "SERVO_OUTPUT_RAW", "LOCAL_POSITION_NED"):
        assert name in got
    lp = got["LOCAL_POSITION_NED"][-1]
    assert math.hypot(lp.x, lp.y) < 400.0
    # power and GPS: the SITL's 13S pack (54.6 V full) through DroneCAN BatteryInfo, its GNSS fix
    sys_status, bat, gps = got["SYS_STATUS"][-1], got["BATTERY_STATUS"][-1], got["GPS_RAW_INT"][-1]
    assert 50_000 < sys_status.voltage_battery == bat.voltages[0] < 54_700 and list(bat.voltages[1:]) == [65535] * 9
    assert sys_status.current_battery == bat.current_battery > 0 and 95 <= bat.battery_remaining <= 100
    assert bat.current_consumed > 0 and bat.energy_consumed > 0
    healthy = sys_status.onboard_control_sensors_health
    for bit in ("SENSOR_GPS", "SENSOR_3D_GYRO", "SENSOR_BATTERY", "SENSOR_MOTOR_OUTPUTS", "PREARM_CHECK"):
        assert healthy & getattr(mavutil.mavlink, f"MAV_SYS_STATUS_{bit}"), bit     # armed: the pre-arm bit too
    assert (gps.fix_type, gps.satellites_visible, gps.eph, gps.epv) == (3, 12, 80, 120)
    assert abs(gps.lat / 1e7 - gpi.lat / 1e7) < 1e-3 and 30 <= len(got["GPS_RAW_INT"]) <= 50   # 2 Hz
    # the .tlog reads back with pymavlink's log reader: the same packets, in order
    log = mavutil.mavlink_connection(str(tmp_path / "gcs.tlog"))
    kinds = {}
    while (m := log.recv_match()) is not None:
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
    assert kinds["HEARTBEAT"] == len(got["HEARTBEAT"])
    assert kinds["GLOBAL_POSITION_INT"] == len(got["GLOBAL_POSITION_INT"])
