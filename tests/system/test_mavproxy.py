"""MAVProxy, a real ground station, driven through its prompt (as ArduPilot's own test
suite does) against the running autopilot and SITL."""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from subprocesses import terminate

from core.geodesy import Home, geodetic_from_ned
from drivers.mavlink_link import free_udp_port

pexpect = pytest.importorskip("pexpect", reason="pexpect drives MAVProxy: pip install -e '.[gcs-clients]'")
MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent))
pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs,
              pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed: pip install -e '.[gcs-clients]'")]

HOME = Home(63.4305, 10.3951, 0.0)


def write_wpl(path: Path) -> list[tuple[float, float]]:
    """QGC WPL 110 as MAVProxy writes it: home first, then two waypoints (NED 25 m N, then 25 m E)."""
    pts = [geodetic_from_ned(n, e, 0.0, HOME)[:2] for n, e in ((25.0, 0.0), (25.0, 25.0))]
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat0_deg:.8f}\t{HOME.lon0_deg:.8f}\t0.000000\t1"]
    for i, (lat, lon) in enumerate(pts, start=1):
        lines.append(f"{i}\t0\t3\t16\t0\t3\t0\t0\t{lat:.8f}\t{lon:.8f}\t0.000000\t1")
    path.write_text("\n".join(lines) + "\n")
    return pts


def _rows(path: Path) -> list[tuple]:
    rows = []
    for line in path.read_text().splitlines()[1:]:
        f = line.split()
        rows.append((int(f[3]), *(round(float(x), 6) for x in f[4:8]), round(float(f[8]), 7), round(float(f[9]), 7)))
    return rows


@contextlib.contextmanager
def mavproxy_session(tmp_path: Path, scenario: str, speedup: float, tf: float, wait_for_run_s: float = 0.0,
                     clock: str = "--lockstep"):
    """``usv run`` at ``speedup`` (a paced lockstep: a busy machine slows the run down and takes
    no control step away; ``clock="--realtime"`` for real time)
    and MAVProxy connected to its ground-station port (its own HOME, so no ~/.mavinit.scr);
    both stopped afterwards, whatever happens."""
    port = free_udp_port()
    out = tmp_path / "out"
    # MAVProxy beats at 1 Hz of wall time, the GCS-loss failsafe counts simulated seconds: it is
    # off by default (FS_GCS_ENABLE 0); its timeout at 60 s all the same, so that no stall of
    # MAVProxy on a busy machine could trip it where a file enables it
    params = tmp_path / "mavproxy.parm"
    params.write_text("FS_GCS_TIMEOUT 60\n")
    run = subprocess.Popen([sys.executable, "-m", "tools.cli", "run", scenario, clock, "--speedup", str(speedup),
                            "--tf", str(tf), "--no-rerun", "--gcs", f"udpout:127.0.0.1:{port}", "--params", str(params),
                            "--out", str(out)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    child = None
    try:
        child = pexpect.spawn(MAVPROXY, [f"--master=udpin:127.0.0.1:{port}", "--no-state",
                                         "--default-modules=misc,wp,param,arm,mode,cmdlong"],
                              encoding="utf-8", timeout=60, env={"HOME": str(tmp_path), "PATH": str(Path(MAVPROXY).parent)})
        child.logfile_read = open(tmp_path / "mavproxy.log", "w")
        yield child, out
        if wait_for_run_s:
            run.wait(wait_for_run_s)
    finally:
        if child is not None:
            child.sendeof()
            child.close(force=True)
        terminate(run)


def test_mavproxy_session(tmp_path):
    wpl = tmp_path / "mission.txt"
    write_wpl(wpl)
    with mavproxy_session(tmp_path, "otter_gcs", 2, 400) as (child, _out):   # paced lockstep, at most x2
        child.expect("Detected vehicle")
        child.expect(r"Received (\d+) parameters")
        assert int(child.match.group(1)) >= 80
        child.sendline("version")                 # MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION)
        time.sleep(0.5)
        child.sendline("status AUTOPILOT_VERSION")
        child.expect(r"AUTOPILOT_VERSION \{capabilities : (\d+), flight_sw_version : (\d+)")
        caps, version = int(child.match.group(1)), int(child.match.group(2))
        assert caps & 131072 and not caps & 16 and version >> 8 == 0x000100      # C-cast; 0.1.0
        child.sendline("param set LOS_K_ALONG 0.3")
        time.sleep(0.5)
        child.sendline("param show LOS_K_ALONG")
        child.expect(r"LOS_K_ALONG\s+([0-9.]+)")
        assert float(child.match.group(1)) == pytest.approx(0.3)
        child.sendline(f"wp load {wpl}")
        child.expect(r"Sent all (\d+) waypoints|Loaded (\d+) waypoints")
        child.expect(r"Sent all (\d+) waypoints", timeout=30)
        child.sendline("wp list")
        child.expect(r"Requesting (\d+) waypoints")
        assert int(child.match.group(1)) == 3
        back = tmp_path / "back.txt"
        child.sendline(f"wp save {back}")
        child.expect(r"Saved (\d+) waypoints", timeout=30)
        # the mission lists back identical, to the precision of MAVProxy's own file (1e-6 deg)
        for a, b in zip(_rows(back), _rows(wpl), strict=True):
            assert a[:5] == b[:5] and a[5:] == pytest.approx(b[5:], abs=1.5e-6)
        child.sendline("arm throttle")
        child.expect(r"Armed by GCS|ARMED", timeout=30)
        child.sendline("mode AUTO")
        child.expect("AUTO>", timeout=30)
        child.expect("Mission Complete", timeout=120)
        child.expect("HOLD>", timeout=30)
        child.sendline("status MISSION_CURRENT")
        # COMPLETE at item 2 of 2: the file's line 0 is home, not flown (ArduPilot's numbering)
        child.expect(r"MISSION_CURRENT \{seq : 2, total : 2, mission_state : 5")


PAPER_LOITER = """
name = "mavproxy_paper_loiter"
t_final_s = 260.0
control_rate_hz = 50.0
steady_after_s = 200.0
[vessel]
model = "cybership2_paper_twin"
[environment]
disturbance = "paper"
[trajectory]
type = "paper_circle"
[sensors]
nav_rate_hz = 50.0
imu_rate_hz = 50.0
[autopilot]
start_mode = "HOLD"
start_armed = false
[controller]
type = "asmc"
"""


def test_mavproxy_flies_the_paper_circle_as_a_loiter_mission(tmp_path):
    """The paper's circle planned in MAVProxy as NAV_LOITER_UNLIM (300 m, anticlockwise) at
    home, flown by the paper-faithful controller; the tracking error is checked."""
    scen = tmp_path / "paper.toml"
    scen.write_text(PAPER_LOITER)
    wpl = tmp_path / "loiter.txt"
    wpl.write_text("QGC WPL 110\n"
                   f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat0_deg:.8f}\t{HOME.lon0_deg:.8f}\t0.000000\t1\n"
                   f"1\t0\t3\t17\t0\t0\t-300\t0\t{HOME.lat0_deg:.8f}\t{HOME.lon0_deg:.8f}\t0.000000\t1\n")
    # a lockstep paced at x5: the ground station has wall time to act, and no host stall can
    # take a control step away
    with mavproxy_session(tmp_path, str(scen), 5, 260, wait_for_run_s=120) as (child, out):
        child.expect("Detected vehicle")
        child.expect(r"Received (\d+) parameters")
        child.sendline(f"wp load {wpl}")
        child.expect(r"Sent all (\d+) waypoints", timeout=30)
        child.sendline("arm throttle")
        child.expect(r"ARMED", timeout=30)
        child.sendline("mode AUTO")
        child.expect("AUTO>", timeout=30)
    s = json.loads((out / "summary.json").read_text())
    print(f"\npaper loiter via MAVProxy: MIAC {s['miac_x_m']:.2f} / {s['miac_y_m']:.2f} m, "
          f"max error after 200 s {s['steady_max_error_m']:.2f} m, loop {s['loop']}")
    # on the 300 m circle at 9 m/s; the unpaced lockstep run of the same mission from a
    # pymavlink ground station tracks within 0.93 m (tests/system/test_gcs_session.py). When AUTO
    # starts depends on MAVProxy's wall-clock pace, so the bound has a margin
    assert s["mode"] == "lockstep" and s["speedup"] == 5.0 and s["loop"]["overruns"] == 0, s
    assert s["steady_max_error_m"] < 1.5, s
