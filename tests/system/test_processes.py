"""The real SITL and autopilot processes on loopback (UDP MAVLink, python-can-remote CAN)."""

from __future__ import annotations

import json
import random
import socket
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivers.can_bus import CanRemoteServer, find_free_port, open_bus
from drivers.mavlink_link import free_udp_port
from tools.cli import main as usv
from core.scenario import load_scenario
from sitl.config import sitl_config
from tools.supervise import Supervisor, wait_for_file

pytestmark = [pytest.mark.slow, pytest.mark.processes]

PY = sys.executable


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def paper_lockstep(tmp_path_factory):
    """Two full 600 s lockstep runs of the paper scenario through both processes."""
    runs = []
    for i in range(2):
        out = tmp_path_factory.mktemp(f"paper{i}")
        assert usv(["run", "--out", str(out)]) == 0
        runs.append(out)
    return runs


def test_lockstep_matches_inprocess_runner(paper_lockstep):
    """Acceptance: the in-process runner gives the lockstep run's figures to the last digit
    (the one pipeline; tests/system/test_one_pipeline.py checks every scenario)."""
    from tools.inprocess import run_inprocess

    s = _summary(paper_lockstep[0])
    ref = run_inprocess(load_scenario("paper_circle")).figures
    for key in ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction"):
        assert s[key] == ref[key], (key, s[key], ref[key])
    assert s["truth"] == ref["truth"]
    assert s["steady_max_error_m"] < 1.0
    assert s["controller"] == "asmc" and s["scenario"] == "paper_circle" and s["t_final_s"] == 600.0
    assert s["processes"] == {"autopilot": 0, "sitl": 0}   # multicast CAN: no relay process
    assert s["loop"]["rate_hz"] == 50.0 and s["loop"]["overruns"] == 0 and s["loop"]["steps"] == 30001
    assert s["failsafe_steps"] == 0


def test_two_lockstep_runs_are_identical(paper_lockstep):
    a, b = (_summary(p) for p in paper_lockstep)
    for key in ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction"):
        assert a[key] == b[key]
    za, zb = (np.load(p / "autopilot.npz") for p in paper_lockstep)
    # every column but the ESC rpm feedback, which arrives asynchronously (not part of the
    # sensor -> command lockstep) and may land one step earlier or later
    keep = [i for i, c in enumerate(za["columns"]) if not str(c).startswith("esc_rpm_")]
    assert za["data"].shape == zb["data"].shape and len(keep) == za["data"].shape[1] - 2
    assert np.array_equal(za["data"][:, keep], zb["data"][:, keep])


def test_paced_lockstep_keeps_the_pace_and_computes_the_same_run(paper_lockstep, tmp_path):
    """``--lockstep --speedup 4``: at most 4x real time (for a ground station or a person
    watching), and step for step the same numbers as the unpaced lockstep run."""
    out = tmp_path / "paced"
    assert usv(["run", "--lockstep", "--speedup", "4", "--tf", "10", "--out", str(out)]) == 0
    s = _summary(out)
    assert s["mode"] == "lockstep" and s["speedup"] == 4.0 and s["loop"]["overruns"] == 0
    sitl = json.loads((out / "sitl.json").read_text())
    # the pace is an upper bound on speed: a busy machine only makes the run slower
    assert sitl["wall_s"] >= 10.0 / 4.0 * 0.98 and sitl["counters"]["free_running_steps"] == 0
    assert sitl["realtime_factor"] <= 4.0 * 1.02
    za, zb = (np.load(p / "autopilot.npz") for p in (paper_lockstep[0], out))
    keep = [i for i, c in enumerate(za["columns"]) if not str(c).startswith("esc_rpm_")]
    n = 500  # the 10 s of the paced run, inside the 600 s unpaced one
    assert zb["data"].shape[0] >= n
    assert np.array_equal(za["data"][:n, keep], zb["data"][:n, keep])


def test_can_log_holds_the_thruster_bus(paper_lockstep):
    import can

    out = paper_lockstep[0]
    ids = {}
    for msg in can.LogReader(str(out / "can.asc")):
        dtid = (msg.arbitration_id >> 8) & 0xFFFF
        ids[dtid] = ids.get(dtid, 0) + 1
    assert ids[1030] >= 30000          # one RawCommand per control step
    assert ids[1034] >= 3 * 2 * 6000   # esc.Status, 3 frames, 2 ESCs, 10 Hz
    assert ids[341] >= 600             # NodeStatus from both nodes at 1 Hz


# -- fault injection on hand-started processes ------------------------------------------------

class Rig:
    """CAN server + autopilot + SITL started by hand, to be interfered with."""

    def __init__(self, out: Path, scenario: str, tf: float) -> None:
        self.out = out
        self.scenario = scenario
        self.tf = tf
        self.mav_port = free_udp_port()
        self.server = CanRemoteServer(port=find_free_port()).start()
        self.sup = Supervisor(out, grace_s=5.0)

    def start(self) -> None:
        wires = ["--can-interface", "remote", "--can-channel", self.server.url]
        self.ap = self.sup.start("autopilot", [PY, "-m", "autopilot", self.scenario, "--mavlink",
                                                f"udpin:127.0.0.1:{self.mav_port}", *wires, "--out", str(self.out),
                                                "--ready-file", str(self.out / "ready")])
        wait_for_file(self.out / "ready", self.ap, 60.0)
        self.sitl = self.sup.start("sitl", [PY, "-m", "sitl", self.scenario, "--mavlink",
                                            f"udpout:127.0.0.1:{self.mav_port}", *wires, "--out", str(self.out),
                                            "--tf", str(self.tf)])

    def close(self) -> None:
        self.sup.close()
        self.server.close()


@pytest.fixture
def rig(tmp_path):
    made = []

    def make(scenario="paper_circle", tf=60.0):
        r = Rig(tmp_path, scenario, tf)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()


def _wait(cond, timeout_s: float, what: str) -> None:
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_killing_the_autopilot_stops_the_thrusters_within_the_esc_timeout(rig):
    r = rig(tf=200.0)
    r.start()
    # kill mid-run: once the first fix has arrived (the SITL runs), plus a second of lockstep
    # (~20x: tens of simulated seconds); a sleep from the start fails on a loaded host
    log = r.out / "autopilot.log"
    _wait(lambda: log.is_file() and "first navigation fix" in log.read_text(), 60.0, "the first fix")
    time.sleep(1.0)
    r.ap.proc.kill()
    _wait(lambda: r.sitl.poll() is not None, 60.0, "the SITL to finish")
    assert r.sitl.returncode == 0
    z = np.load(r.out / "sitl.npz")
    t, thrust, last = z["t_s"], z["thrust_N"], z["last_command_s"]
    t_last = np.nanmax(last)
    assert 1.0 < t_last < 199.0           # it was killed mid-run
    esc_timeout = sitl_config(load_scenario().sitl_table).esc_timeout_s
    after = t > t_last + esc_timeout + 0.02 + 1e-9
    assert np.any(after) and np.all(thrust[after] == 0.0)
    assert np.all(z["esc_timed_out"][after])
    assert "running free" in r.sitl.stderr_tail(20)


def test_stopping_the_sitl_puts_the_autopilot_in_failsafe(rig, tmp_path):
    r = rig(tf=600.0)
    r.start()
    log = r.out / "autopilot.log"
    _wait(lambda: log.is_file() and "first navigation fix" in log.read_text(), 60.0, "the first fix")
    r.sitl.proc.terminate()
    _wait(lambda: "FAILSAFE" in r.ap.stderr_tail(5), 10.0, "the autopilot's failsafe line")
    assert r.ap.poll() is None            # still running, commanding zero thrust
    log = r.ap.stderr_tail(5)
    assert "no MAVLink input" in log and "zero thrust" in log
    assert r.sup.stop("autopilot") == 0
    ap = json.loads((r.out / "autopilot.json").read_text())
    assert ap["failsafe_at_end"].startswith("no MAVLink input")


def test_garbage_udp_and_malformed_can_frames_are_counted_and_survived(rig):
    import can

    r = rig(tf=30.0)
    r.start()
    rng = random.Random(5)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    bus = open_bus(r.server.client_config())
    sent_udp = sent_can = 0
    try:
        while r.sitl.poll() is None and sent_udp < 3000:
            n = rng.randint(1, 280)
            data = bytes(rng.getrandbits(8) for _ in range(n))
            if rng.random() < 0.3:
                data = b"\xfd" + data  # looks like a MAVLink 2 start
            sock.sendto(data, ("127.0.0.1", r.mav_port))
            sent_udp += 1
            ext = rng.random() < 0.8
            arb = rng.getrandbits(29 if ext else 11)
            if rng.random() < 0.3:
                arb = (arb & ~(0xFFFF << 8)) | (1030 << 8)  # a RawCommand id with a bad body
                ext = True
            bus.send(can.Message(arbitration_id=arb, is_extended_id=ext,
                                 data=bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 8)))))
            sent_can += 1
            time.sleep(0.002)
    finally:
        sock.close()
        bus.shutdown()
    _wait(lambda: r.sitl.poll() is not None, 120.0, "the SITL to finish")
    assert r.sitl.returncode == 0 and r.ap.poll() is None
    assert r.sup.stop("autopilot") == 0
    ap = json.loads((r.out / "autopilot.json").read_text())
    st = json.loads((r.out / "sitl.json").read_text())
    print(f"\ngarbage: {sent_udp} UDP datagrams, {sent_can} CAN frames; autopilot mavlink {ap['mavlink']}; "
          f"autopilot CAN decoder {ap['can_decoder']}; sitl CAN decoder {st['can_decoder']}")
    assert ap["mavlink"]["bad_data"] + ap["mavlink"]["unknown"] > 0.5 * sent_udp
    ignored = sum(v for k, v in st["can_decoder"].items() if k not in ("decoded", "buffered"))
    assert ignored > 0.5 * sent_can
    assert st["counters"]["commands"] >= 1500   # the run went on in lockstep
    assert ap["counters"]["failsafe_steps"] <= 1
    # the few frames that decode as RawCommands from random nodes are counted, never confirmed
    # as a second publisher (the boat stays armed and tracking)
    assert ap["trust"]["can_conflicts"] == [] and ap["counters"].get("idle_steps", 0) <= 1


def test_bad_scenario_field_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[vessel]\nmodel = "otter"\n[sitl]\nesc_timeout = 0.2\n')
    assert usv(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "usv run: error:" in err and "[sitl].esc_timeout" in err


@pytest.mark.parametrize("clock", ["--lockstep", "--realtime"])
@pytest.mark.parametrize("speedup", ["0", "-2", "nan", "inf"])
def test_bad_speedup_is_refused_before_anything_starts(tmp_path, capsys, clock, speedup):
    assert usv(["run", clock, "--speedup", speedup, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--speedup must be a positive number" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, says", [
    (["--gcs", "bogus://x"], "--gcs 'bogus://x' is not a MAVLink connection"),
    (["--gcs", "udpout:127.0.0.1:99999"], "--gcs 'udpout:127.0.0.1:99999' is not a MAVLink connection"),
    (["--wall-timeout", "-3"], "--wall-timeout must be a positive number"),
    (["--wall-timeout", "nan"], "--wall-timeout must be a positive number"),
])
def test_bad_gcs_url_or_wall_timeout_is_refused_before_anything_starts(tmp_path, capsys, argv, says):
    assert usv(["run", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_realtime_with_speedup_runs_on_the_wall_clock(tmp_path):
    """What holds on a busy machine too: never faster than the wall clock allows, every step
    that ran was counted, the loop's rate is the scenario's. How closely the pace and the
    period are kept (within a few % on an idle machine) is a speed figure: ``usv bench``
    ``realtime_loop`` (``pace_error``, ``period_p50_s``, ``missed``)."""
    out = tmp_path / "rt"
    t0 = time.monotonic()
    assert usv(["run", "--realtime", "--speedup", "2", "--tf", "10", "--out", str(out)]) == 0
    wall = time.monotonic() - t0
    s = _summary(out)
    assert s["mode"] == "realtime" and s["processes"]["sitl"] == 0 and s["processes"]["autopilot"] == 0
    sitl = json.loads((out / "sitl.json").read_text())
    assert sitl["wall_s"] >= 10.0 / 2.0 * 0.99 and wall > 5.0   # paced by the wall clock: never faster
    loop = s["loop"]
    assert loop["rate_hz"] == 50.0 and loop["steps"] > 0 and loop["overruns"] <= loop["steps"]
    # the only failsafe is the wait for the first fix while the SITL starts
    texts = [e[1] for e in s["autopilot"]["events"]]
    assert not any("stale" in t or "no MAVLink" in t for t in texts)
    assert sum("navigation OK" in t for t in texts) == 1 and s["miac_y_m"] > 0
