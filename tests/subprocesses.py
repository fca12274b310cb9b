"""Test helper: end a child process politely, then firmly."""

from __future__ import annotations

import subprocess


def terminate(proc: subprocess.Popen, grace_s: float = 20.0) -> None:
    """SIGTERM ``proc`` if it still runs, wait ``grace_s``, then SIGKILL."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
