"""drivers.child_process: real children started, waited for and stopped (no mocks)."""

from __future__ import annotations

import os
import signal
import socket
import sys
import time

import pytest

from drivers.child_process import NotReady, port_accepts, spawn, stop, wait_ready

PY = sys.executable


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ready_file_then_stop_with_the_first_signal(tmp_path):
    ready = tmp_path / "ready"
    proc = spawn(
        [
            PY,
            "-c",
            f"import pathlib, time; time.sleep(0.2); pathlib.Path({str(ready)!r}).touch(); "
            "time.sleep(60)",
        ]
    )
    try:
        assert os.getpgid(proc.pid) == proc.pid  # its own process group
        assert wait_ready(proc, ready.exists, 30.0) is True
        assert stop(proc, (signal.SIGTERM, signal.SIGKILL), 10.0) == -signal.SIGTERM
    finally:
        proc.kill()
        proc.wait()
    assert stop(proc) == -signal.SIGTERM  # idempotent on an ended child


def test_a_child_that_ignores_a_signal_gets_the_next():
    proc = spawn(
        [
            PY,
            "-c",
            "import signal, sys, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
            "print('up', flush=True); time.sleep(60)",
        ],
        stdout=-1,
    )
    assert proc.stdout is not None and proc.stdout.readline() == b"up\n"
    t0 = time.monotonic()
    assert stop(proc, (signal.SIGTERM, signal.SIGKILL), 0.5) == -signal.SIGKILL
    assert time.monotonic() - t0 >= 0.5  # the grace period was given
    proc.stdout.close()


def test_not_ready_says_why():
    proc = spawn([PY, "-c", "raise SystemExit(3)"])
    with pytest.raises(NotReady, match="exited with code 3 before it was ready") as info:
        wait_ready(proc, lambda: False, 30.0)
    assert info.value.returncode == 3
    proc = spawn([PY, "-c", "import time; time.sleep(60)"])
    try:
        with pytest.raises(NotReady, match="was not ready within 0.1 s") as info:
            wait_ready(proc, lambda: False, 0.1)
        assert info.value.returncode is None
        assert wait_ready(proc, lambda: False, 30.0, cancelled=lambda: True) is False
    finally:
        stop(proc)


def test_readiness_after_exit_counts_only_without_while_running():
    proc = spawn([PY, "-c", "pass"])
    proc.wait()
    with pytest.raises(NotReady):
        wait_ready(proc, lambda: True, 5.0)  # a port someone else serves
    assert wait_ready(proc, lambda: True, 5.0, while_running=False) is True  # a file it left


def test_group_stop_reaches_the_grandchildren():
    code = (
        "import subprocess, sys, time; "
        "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']); "
        "print(c.pid, flush=True); time.sleep(60)"
    )
    proc = spawn([PY, "-c", code], stdout=-1, new_session=True)
    assert proc.stdout is not None
    grandchild = int(proc.stdout.readline())
    assert os.getsid(proc.pid) == proc.pid  # its own session
    stop(proc, (signal.SIGTERM, signal.SIGKILL), 5.0, group=True)
    deadline = time.monotonic() + 10.0
    while _alive(grandchild) and time.monotonic() < deadline:
        time.sleep(0.05)  # reaped by init once orphaned
    assert not _alive(grandchild)
    proc.stdout.close()


def test_port_accepts_on_loopback():
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen()
        port = srv.getsockname()[1]
        assert port_accepts("127.0.0.1", port)
    assert not port_accepts("127.0.0.1", port)
