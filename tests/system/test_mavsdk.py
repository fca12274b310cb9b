"""MAVSDK (the Dronecode SDK, C++ core: no pymavlink inside), a second independent ground-station
library, against the running autopilot and SITL: the identity it sees, modes named and set,
integer and float parameters, the version, battery and GPS shown (from BATTERY_STATUS, GPS_RAW_INT), the
vehicle shown armable when it is (SYS_STATUS pre-arm bit), a mission uploaded, started and seen to finish."""

from __future__ import annotations

import contextlib
import subprocess
import sys
import time
from pathlib import Path

import pytest

from subprocesses import terminate

from core.geodesy import Home, geodetic_from_ned
from drivers.mavlink_link import free_udp_port

mavsdk = pytest.importorskip("mavsdk", reason="MAVSDK is not installed: pip install -e '.[gcs-clients]'")
from mavsdk import Autopilot, ComponentType, Configuration, Mavsdk  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs]
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.info import Info  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import FixType, FlightMode, Telemetry  # noqa: E402

HOME = Home(63.4305, 10.3951, 0.0)


@contextlib.contextmanager
def vehicle(tmp_path: Path, speedup: float, tf: float):
    """``usv run otter_gcs`` in a paced lockstep and a MAVSDK ground station on its port."""
    port = free_udp_port()
    run = subprocess.Popen([sys.executable, "-m", "tools.cli", "run", "otter_gcs", "--lockstep", "--speedup",
                            str(speedup), "--tf", str(tf), "--no-rerun", "--gcs", f"udpout:127.0.0.1:{port}",
                            "--out", str(tmp_path / "out")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = sdk.first_autopilot(60.0)
        assert system is not None, "MAVSDK saw no autopilot"
        yield system
    finally:
        sdk.destroy()
        terminate(run)


def wait_for(what, timeout_s: float, poll_s: float = 0.1):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = what()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s")


def item(seq: int, n: float, e: float) -> MissionItem:
    lat, lon, _ = geodetic_from_ned(n, e, 0.0, HOME)
    return MissionItem(seq=seq, frame=6, command=16, current=int(seq == 0), autocontinue=1, param1=0.0,
                       param2=3.0, param3=0.0, param4=float("nan"), x=int(round(lat * 1e7)), y=int(round(lon * 1e7)),
                       z=0.0, mission_type=0)


def test_mavsdk_session(tmp_path):
    with vehicle(tmp_path, speedup=5, tf=300) as system:
        # identity: ArduPilot, a boat; the HOLD it waits in is named
        assert system.autopilot_type() == Autopilot.ARDUPILOT
        tel, params, info, action, mission = Telemetry(system), Param(system), Info(system), Action(system), \
            MissionRaw(system)
        assert wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 10)
        # the version, from AUTOPILOT_VERSION
        v = info.get_version()
        assert (v.flight_sw_major, v.flight_sw_minor, v.flight_sw_patch) == (0, 1, 0)
        # integer (C-cast) and float parameters, read and set
        assert params.get_param_int("FS_ACTION") == 2 and params.get_param_int("FS_GCS_ENABLE") == 0
        params.set_param_int("FS_ACTION", 1)
        assert params.get_param_int("FS_ACTION") == 1
        assert params.get_param_float("LOS_K_ALONG") == pytest.approx(0.25)
        params.set_param_float("LOS_K_ALONG", 0.3)
        assert params.get_param_float("LOS_K_ALONG") == pytest.approx(0.3)
        # (the GCS failsafe is off by default, FS_GCS_ENABLE 0: MAVSDK's 1 Hz heartbeat, 5 simulated
        # seconds apart at x5, cannot trip it)
        # a mode set by the client and named back: RTL, then HOLD
        action.return_to_launch()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 10)
        action.hold()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 10)
        # a mission with home in item 0, as MAVSDK's mission_raw sends it to ArduPilot; the vehicle
        # writes its own home there on download (the scenario's, where item 0 was put here too)
        items = [item(0, 0.0, 0.0), item(1, 25.0, 0.0), item(2, 25.0, 25.0)]
        mission.upload_mission(items)
        back = mission.download_mission()
        assert [(i.seq, i.command, i.x, i.y) for i in back[1:]] == [(i.seq, i.command, i.x, i.y) for i in items[1:]]
        assert (back[0].seq, back[0].command, back[0].frame) == (0, 16, 0)
        assert abs(back[0].x - items[0].x) <= 1 and abs(back[0].y - items[0].y) <= 1
        # battery and GPS as the client shows them: the SITL's Otter pack (7S, 29.4 V full) and GNSS fix
        bat = wait_for(lambda: _if(tel.battery(), lambda b: 20.0 < b.voltage_v < 30.0), 20)
        assert 90.0 <= bat.remaining_percent <= 100.0 and bat.id == 0
        gps = wait_for(lambda: _if(tel.gps_info(), lambda g: g.num_satellites > 0), 20)
        assert gps.num_satellites == 12 and gps.fix_type == FixType.FIX_3D
        raw = tel.raw_gps()
        assert abs(raw.latitude_deg - HOME.lat0_deg) < 0.01 and raw.hdop == pytest.approx(0.8)
        # armable once the pre-arm checks pass (the ESCs report), as arming then is
        assert wait_for(lambda: tel.health().is_armable, 20)
        assert tel.health().is_global_position_ok
        wait_for(lambda: _arm(action), 20, poll_s=0.5)
        assert wait_for(lambda: tel.armed(), 10)
        seen = []
        mission.subscribe_mission_progress(lambda p, *_: seen.append((p.current, p.total)))
        mission.start_mission()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.MISSION, 10)
        # finished: every item reached (item 2 the last: MISSION_ITEM_REACHED 2, so mission_raw's
        # current 3 of its 3 uploaded items), flown from item 1, and the boat holds
        assert wait_for(lambda: seen and seen[-1] == (3, 3), 120, poll_s=0.5), seen
        assert min(c for c, _ in seen if c >= 0) >= 1
        assert wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 20)
        print(f"\nMAVSDK {mavsdk.__version__}: mission progress {seen}; battery {bat.voltage_v:.2f} V "
              f"{bat.remaining_percent:.0f} %, GPS {gps.fix_type} {gps.num_satellites} satellites")


def _if(value, ok):
    """``value`` if ``ok(value)``, else None (for ``wait_for``)."""
    return value if ok(value) else None


def _arm(action) -> bool:
    try:
        action.arm()
        return True
    except Exception:  # noqa: BLE001 - pre-arm checks pass once the ESCs report: retried
        return False
