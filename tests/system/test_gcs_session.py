"""A ground-station session against the running autopilot and SITL (pymavlink as the GCS):
parameters, a mission upload, arming, AUTO, "Mission Complete" and HOLD."""

from __future__ import annotations

import pytest

import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as m2

from core.geodesy import Home, geodetic_from_ned
from drivers.mavlink_link import MavlinkLink, free_udp_port
from tools.cli import main as usv

pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs]

class GroundStation(threading.Thread):
    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.log: list[str] = []
        self.result: dict = {}
        self.error: BaseException | None = None

    def wait_for(self, gs, kind, cond=lambda m: True, timeout_s=20.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            self.beat(gs)
            m = gs.recv(0.02)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                self.log.append(m.text)
            if m.get_type() == kind and cond(m):
                return m
        raise AssertionError(f"no {kind} within {timeout_s} s (texts: {self.log})")

    def beat(self, gs) -> None:
        """A GCS heartbeat every 20 ms of wall time (the vehicle sees a ground station; its
        loss failsafe is set longer than the run, so the pace of this thread does not matter)."""
        now = time.monotonic()
        if now - getattr(self, "_last_beat", 0.0) > 0.02:
            gs.send(gs.mav.heartbeat_encode(6, 8, 0, 0, 4))
            self._last_beat = now

    def run(self) -> None:
        try:
            self.session()
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc

    def session(self) -> None:
        with MavlinkLink(f"udpin:127.0.0.1:{self.port}", source_system=255, source_component=190) as gs:
            mav = gs.mav
            self.wait_for(gs, "HEARTBEAT")
            # parameters: the whole list, then set one and read it back
            gs.send(mav.param_request_list_encode(1, 1))
            first = self.wait_for(gs, "PARAM_VALUE")
            names = {first.param_id}
            while len(names) < first.param_count:
                names.add(self.wait_for(gs, "PARAM_VALUE").param_id)
            self.result["param_count"] = first.param_count
            gs.send(mav.param_set_encode(1, 1, b"LOS_K_ALONG", 0.3, 9))
            self.result["set"] = self.wait_for(gs, "PARAM_VALUE", lambda m: m.param_id == "LOS_K_ALONG").param_value
            # a two-waypoint mission, 25 m north then 25 m east of it, after home in item 0 (the
            # vehicle is ArduPilot: every ground station sends home first, and it is never flown)
            home = Home(63.4305, 10.3951, 0.0)
            pts = [geodetic_from_ned(0.0, 0.0, 0.0, home), geodetic_from_ned(25.0, 0.0, 0.0, home),
                   geodetic_from_ned(25.0, 25.0, 0.0, home)]
            gs.send(mav.mission_count_encode(1, 1, len(pts), 0))
            for _ in pts:
                req = self.wait_for(gs, "MISSION_REQUEST_INT")
                lat, lon, _h = pts[req.seq]
                gs.send(mav.mission_item_int_encode(1, 1, req.seq, 6, 16, 0, 1, 0, 3.0, 0, 0,
                                                    int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0))
            self.result["ack"] = self.wait_for(gs, "MISSION_ACK").type
            # arm, AUTO, and wait for the end
            gs.send(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            self.result["arm"] = self.wait_for(gs, "COMMAND_ACK", lambda m: m.command == 400).result
            gs.send(mav.command_long_encode(1, 1, 176, 0, 1, 10, 0, 0, 0, 0, 0))
            self.result["auto"] = self.wait_for(gs, "COMMAND_ACK", lambda m: m.command == 176).result
            t0 = time.monotonic()
            while "Mission Complete" not in self.log and time.monotonic() - t0 < 60:
                self.beat(gs)
                m = gs.recv(0.02)
                if m is not None and m.get_type() == "STATUSTEXT":
                    self.log.append(m.text)
            self.result["hold"] = self.wait_for(gs, "HEARTBEAT", lambda m: m.custom_mode == 4).custom_mode


def test_parameters_mission_arm_auto_complete_hold(tmp_path):
    port = free_udp_port()
    gcs = GroundStation(port)
    gcs.start()
    # the GCS-loss failsafe (off by default, FS_GCS_ENABLE 0) counts simulated seconds and this
    # ground station beats on the wall clock: with the loss timeout at its longest (600 s, longer
    # than the run) no host stall of the test's thread could trip it, whatever the lockstep's speed
    params = tmp_path / "gcs.parm"
    params.write_text("FS_GCS_TIMEOUT 600\n")
    rc = usv(["run", "otter_gcs", "--tf", "400", "--no-rerun", "--gcs", f"udpout:127.0.0.1:{port}",
              "--params", str(params), "--out", str(tmp_path / "o")])
    gcs.join(10)
    if gcs.error is not None:
        raise gcs.error
    assert rc == 0
    r = gcs.result
    assert r["param_count"] >= 80 and abs(r["set"] - 0.3) < 1e-6
    assert r["ack"] == m2.MAV_MISSION_ACCEPTED and r["arm"] == 0 and r["auto"] == 0
    assert "Mission Complete" in gcs.log and r["hold"] == 4
    assert (tmp_path / "o" / "gcs.tlog").stat().st_size > 10_000
    log = (tmp_path / "o" / "autopilot.log").read_text()
    assert "parameter LOS_K_ALONG = 0.3" in log          # applied at a step boundary
    assert "Armed by GCS 255" in log and "Mission Complete" in log


def test_paper_circle_as_a_loiter_mission(tmp_path):
    """`usv run --mission`: the paper's circle as NAV_LOITER_UNLIM (radius 300 m,
    anticlockwise) at home; the paper-faithful controller tracks it."""
    wpl = tmp_path / "loiter.txt"
    wpl.write_text("QGC WPL 110\n"
                   "0\t1\t0\t16\t0\t0\t0\t0\t63.43050000\t10.39510000\t0.000000\t1\n"
                   "1\t0\t3\t17\t0\t0\t-300\t0\t63.43050000\t10.39510000\t0.000000\t1\n")
    out = tmp_path / "o"
    assert usv(["run", "paper_circle", "--mission", str(wpl), "--tf", "400", "--no-rerun", "--gcs", "none",
                "--out", str(out)]) == 0
    s = __import__("json").loads((out / "summary.json").read_text())
    assert s["steady_max_error_m"] < 2.0        # after 200 s, on the 300 m circle at 9 m/s
    log = (out / "autopilot.log").read_text()
    assert "mission of 1 item from" in log      # the WPL's first line is home, as MAVProxy writes it


def test_bad_mission_file_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95.0\t10.0\t0\t1\n")
    assert usv(["run", "--mission", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "bad.txt" in capsys.readouterr().err
