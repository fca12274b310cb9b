"""Every ending of ``usv run`` keeps the record (issue 12, item 1): real processes, real signals.

Each test starts ``usv run`` (paced lockstep x2, ``--tf 10``: 5 s of wall time) in its own
session, lets the SITL run ~2.5 s of wall time (~5 s simulated: the recordings have flushed),
then ends it one way. Every ending gives: one line on stderr after the start line and no
traceback, a documented exit code, ``summary.json`` with the status, the process that
failed, every exit code and the simulated time reached, ``can.asc`` closed, a ``run.rrd``
that ``usv review`` reads (marked incomplete where a process was killed), no process left.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tools.cli import main as usv
from tools.review import review
from tools.review_data import load_recording

pytestmark = [pytest.mark.slow, pytest.mark.processes]

TF_S = 10.0


class Run:
    def __init__(self, out: Path) -> None:
        self.out = out
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tools.cli", "run", "--lockstep", "--speedup", "2", "--tf", str(TF_S),
             "--gcs", "none", "--can", "relay", "--out", str(out)],   # the relay: a third child to stop in order
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)

    def wait_running(self, wall_s: float = 2.5) -> None:
        """Until the SITL's loop has run ``wall_s`` of wall time."""
        deadline = time.monotonic() + 60.0
        while "steps of" not in _read(self.out / "sitl.log"):
            assert self.proc.poll() is None, self.proc.communicate()
            assert time.monotonic() < deadline, "the SITL did not start"
            time.sleep(0.05)
        time.sleep(wall_s)

    def child_pid(self, name: str) -> int:
        for pid in _pids_of(self.out):
            if f"-m {name} " in _cmdline(pid):
                return pid
        raise AssertionError(f"no {name} process")

    def finish(self, timeout_s: float = 60.0) -> tuple[int, list[str], dict]:
        _, err = self.proc.communicate(timeout=timeout_s)
        lines = [line for line in err.splitlines() if line.strip()]
        return self.proc.returncode, lines, json.loads((self.out / "summary.json").read_text())


def _read(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _pids_of(out: Path) -> list[int]:
    """Processes whose command line names the run folder (the children of one run)."""
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit() and str(out) in _cmdline(int(p.name))]


@pytest.fixture
def run(tmp_path):
    runs = []

    def start() -> Run:
        r = Run(tmp_path / f"run{len(runs)}")
        runs.append(r)
        return r

    yield start
    for r in runs:   # a failed assertion must not leave a run behind
        if r.proc.poll() is None:
            os.killpg(r.proc.pid, signal.SIGKILL)
            r.proc.wait()


def _check_record(r: Run, code: int, lines: list[str], s: dict, *, status: str, exit_code: int,
                  complete: bool) -> dict:
    assert code == exit_code == s["exit_code"], (code, lines)
    # the run's line, the instance it took with its ground station, and how it ended
    assert len(lines) == 3 and lines[0].startswith("usv run: Paper circle"), lines
    assert lines[1].startswith("usv run: instance ") and ": ground station " in lines[1], lines
    assert "Traceback" not in "\n".join(lines)
    assert s["status"] == status
    assert set(s["processes"]) == {"autopilot", "sitl", "can_server"}
    assert 0.0 < s["t_reached_s"] < TF_S
    asc = (r.out / "can.asc").read_text().splitlines()
    assert asc[-1] == "End TriggerBlock" and len(asc) > 100
    rec = load_recording(r.out / "run.rrd")
    assert rec.complete is complete
    assert rec.meta["run"]["status"] == status and rec.meta["run"]["processes"] == s["processes"]
    assert review(rec)["samples"] > 50
    assert usv(["review", str(r.out / "run.rrd")]) == 0
    assert not (r.out / "autopilot.rrd").exists() and not (r.out / "sitl.rrd").exists()
    _wait_gone(r.out)
    return s


def _wait_gone(out: Path) -> None:
    deadline = time.monotonic() + 5.0
    while (left := _pids_of(out)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not left, [_cmdline(p) for p in left]


@pytest.mark.parametrize("victim", ["autopilot", "sitl"])
def test_a_killed_child_fails_the_run_and_keeps_its_record(run, victim):
    r = run()
    r.wait_running()
    os.kill(r.child_pid(victim), signal.SIGKILL)
    code, lines, s = r.finish()
    _check_record(r, code, lines, s, status="failed", exit_code=1, complete=False)
    assert s["failed_process"] == victim and s["processes"][victim] == -signal.SIGKILL
    assert lines[-1].startswith("usv run: FAILED at t = ") and f"{victim} exited with code -9" in lines[-1]
    other = "sitl" if victim == "autopilot" else "autopilot"
    assert s["processes"][other] == 0 and s["processes"]["can_server"] == 0   # stopped cleanly, in order
    if victim == "sitl":
        # the autopilot closed its part: its figures over the steps it ran are in the summary
        assert s["loop"]["steps"] > 100 and "miac_x_m" in s


@pytest.mark.parametrize("sig, exit_code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_to_usv_run_interrupts_it_and_keeps_the_record(run, sig, exit_code):
    r = run()
    r.wait_running()
    r.proc.send_signal(sig)
    code, lines, s = r.finish()
    _check_record(r, code, lines, s, status="interrupted", exit_code=exit_code, complete=True)
    assert s["signal"] == sig.name and s["failed_process"] is None
    assert s["processes"] == {"autopilot": 0, "sitl": 0, "can_server": 0}
    assert lines[-1].startswith(f"usv run: interrupted by {sig.name} at t = ")
    sitl = json.loads((r.out / "sitl.json").read_text())
    assert sitl["completed"] is False and sitl["stopped_by"] == "SIGINT"   # usv run stopped it


def test_ctrl_c_to_the_process_group_is_one_clean_interrupt(run):
    """A terminal's Ctrl-C: SIGINT to every process of the foreground group (here, the session)."""
    r = run()
    r.wait_running()
    os.killpg(r.proc.pid, signal.SIGINT)
    code, lines, s = r.finish()
    _check_record(r, code, lines, s, status="interrupted", exit_code=130, complete=True)
    assert s["processes"] == {"autopilot": 0, "sitl": 0, "can_server": 0}
    assert "Errno" not in lines[-1]


@pytest.mark.parametrize("process", ["autopilot", "sitl"])
def test_each_process_flushes_its_log_and_recording_on_sigterm(run, process):
    """SIGTERM to one child (not through usv run): it writes its log, JSON and recording
    part, and the run that lost it fails naming it."""
    r = run()
    r.wait_running()
    os.kill(r.child_pid(process), signal.SIGTERM)
    code, lines, s = r.finish()
    _check_record(r, code, lines, s, status="failed", exit_code=1, complete=True)
    assert s["failed_process"] == process
    assert "stopped by SIGTERM" in (r.out / f"{process}.log").read_text()
    assert json.loads((r.out / f"{process}.json").read_text())["stopped_by"] == "SIGTERM"


def test_review_of_a_run_that_ended_before_its_first_step(tmp_path, capsys):
    """Killed before any control step reached the file: the review says how the run ended."""
    from core.recording_sink import RecordingSink
    from tools.run import _merge, _record_ending

    with RecordingSink(path=tmp_path / "autopilot.rrd", recording_id="rid-0", process="autopilot"):
        pass
    doc = {"status": "failed", "failed_process": "autopilot", "failure": "autopilot exited with code -9 during the run",
           "exit_code": 1, "processes": {"autopilot": -9, "sitl": 0, "can_server": 0}, "t_reached_s": None}
    path = _merge(tmp_path, (_record_ending(tmp_path, "rid-0", doc),), salvage=True)
    assert usv(["review", str(path)]) == 0
    out = capsys.readouterr().out
    assert "run FAILED: autopilot exited with code -9 during the run; no control step recorded" in out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_stop_flag_takes_every_stop_signal_and_puts_the_handlers_back(sig):
    from drivers.signals import StopFlag

    before = signal.getsignal(sig)
    with StopFlag().install() as flag:
        os.kill(os.getpid(), sig)
        os.kill(os.getpid(), signal.SIGINT)          # a second signal does not overwrite the first
        assert flag.stop and flag.signum == sig and flag.reason == sig.name
    assert signal.getsignal(sig) is before


def test_usv_run_killed_leaves_no_process_and_each_child_flushes(run):
    """``kill -9`` of usv run itself (nothing can run in it): the kernel's SIGTERM to each child
    (PR_SET_PDEATHSIG) makes it write its log, JSON and recording part; the CAN server's
    watchdog ends it; nothing is left running."""
    r = run()
    r.wait_running()
    server_tag = f" {r.proc.pid} --interface=virtual"   # the CAN server's command line names its parent
    assert any(server_tag in _cmdline(int(p.name)) for p in Path("/proc").iterdir() if p.name.isdigit())
    os.kill(r.proc.pid, signal.SIGKILL)
    r.proc.wait()
    deadline = time.monotonic() + 20.0
    while _pids_of(r.out) and time.monotonic() < deadline:
        time.sleep(0.1)
    _wait_gone(r.out)
    time.sleep(0.5)   # the server's watchdog looks every 0.2 s
    assert not any(server_tag in _cmdline(int(p.name)) for p in Path("/proc").iterdir() if p.name.isdigit())
    for name in ("autopilot", "sitl"):
        assert json.loads((r.out / f"{name}.json").read_text())["stopped_by"] == "SIGTERM"
        assert "stopped by SIGTERM" in (r.out / f"{name}.log").read_text()
    rec = load_recording(r.out / "autopilot.rrd")   # each part closed: readable and complete
    assert rec.complete and review(rec)["samples"] > 50
