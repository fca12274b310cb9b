"""QGroundControl's expectations of an ArduPilot boat (../shared/reference/qgc.md, read from QGC's
source), checked in QGC's order by a client that does what QGC does (tests/qgc_client.py),
against ``usv run otter_gcs --realtime``: the connect, the parameters over MAVLink FTP with no
missing parameter and every setup check passing, the plans, home streamed, modes, arming,
Go-to, and a QGC plan flown from item 1. The connect time (first heartbeat to all parameters
held) is printed; its target (under 1 s) is a figure, not an assertion."""

from __future__ import annotations

import subprocess
import sys

import pytest

from subprocesses import terminate

from core.geodesy import Home
from drivers.mavlink_link import free_udp_port
from qgc_client import QgcClient

pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs]

HOME = Home(63.4305, 10.3951, 0.0)           # otter_gcs's [home]


def test_qgroundcontrol_connects_and_flies_a_plan(tmp_path):
    port = free_udp_port()
    qgc = QgcClient(port, HOME)
    run = subprocess.Popen([sys.executable, "-m", "tools.cli", "run", "otter_gcs", "--realtime", "--tf", "400",
                            "--no-rerun", "--gcs", f"udpout:127.0.0.1:{port}", "--out", str(tmp_path / "out")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        qgc.connect()
        params = qgc.load_parameters()
        qgc.setup_checks(params)
        qgc.parameter_protocol(params)
        qgc.plans()
        t_streams = qgc.request_streams()
        qgc.telemetry(t_streams)
        qgc.refused_mode()
        for mode in ("HOLD", "RTL", "HOLD"):
            qgc.expect(f"mode {mode} shown in the heartbeat within QGC's 1.3 s x 3", qgc.set_mode(mode))
        if qgc.arm():
            n, e = qgc.boat_ned()
            qgc.goto(n + 8.0, e + 6.0)
            n, e = qgc.boat_ned()
            qgc.fly_plan([(n + 8.0, e), (n + 8.0, e - 8.0)])
        qgc.mavlink2_only()
    finally:
        qgc.close()
        terminate(run)
    print("\nQGroundControl's expectations, in its order:\n" + qgc.report())
    failed = [e for e in qgc.expectations if not e.ok]
    assert not failed, "\n".join(f"{e.name}: {e.detail}" for e in failed)
    assert len(qgc.expectations) == 58                 # every one of them was reached and checked
    assert "connect_s (first HEARTBEAT to all parameters held, FTP)" in qgc.figures
