"""Child processes: start one in its own process group, wait until it is ready, stop it.

The one helper behind every child the project starts: the SITL and autopilot processes of
``usv run`` (``tools/supervise.py``), the CAN server (``drivers/can_bus.py``
``CanRemoteServer``) and the Rerun web viewer (``drivers/rerun_sink.py``
``WebViewerServer``). Each owner keeps its own policy (log files, which signals, how
long); the mechanics are here once:

- :func:`spawn`: no stdin, unbuffered Python output, its own process group (a Ctrl-C at
  the terminal reaches the owner alone) or its own session, optionally ended by the kernel
  when the owner dies (Linux ``PR_SET_PDEATHSIG``);
- :func:`wait_ready`: poll a readiness check (a file, a port) until it holds, the child
  exits, the time runs out or the owner cancels;
- :func:`stop`: signals in turn, each followed by a grace period, to the child or its
  whole group, reaped in any case; a no-op for a child that has ended;
- :func:`port_accepts`: the readiness check of a server.
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from typing import IO, Any, Callable, Mapping, Sequence

_PR_SET_PDEATHSIG = 1


class NotReady(RuntimeError):
    """The child exited or timed out before it was ready; the message says which
    (``"exited with code N before it was ready"``, ``"was not ready within T s"``)."""

    def __init__(self, what: str, returncode: int | None = None) -> None:
        super().__init__(what)
        self.what = what
        self.returncode = returncode


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def spawn(
    argv: Sequence[str],
    *,
    stdout: IO[Any] | int | None = subprocess.DEVNULL,
    stderr: IO[Any] | int | None = subprocess.STDOUT,
    env: Mapping[str, str] | None = None,
    new_session: bool = False,
    die_with_parent: bool = False,
) -> subprocess.Popen:
    """Start ``argv`` with no stdin, in its own process group (``new_session``: its own
    session, whose group then holds the children it starts), ``PYTHONUNBUFFERED=1`` and
    DeprecationWarnings off unless ``env`` says otherwise. ``die_with_parent``: the kernel
    sends it SIGTERM when this process dies (Linux; elsewhere ignored)."""
    full_env = dict(os.environ if env is None else env)
    full_env["PYTHONUNBUFFERED"] = "1"
    full_env.setdefault("PYTHONWARNINGS", "ignore::DeprecationWarning")
    group: dict[str, Any] = {"start_new_session": True} if new_session else {"process_group": 0}
    preexec = _die_with_parent if die_with_parent and sys.platform.startswith("linux") else None
    return subprocess.Popen(
        list(argv),
        stdin=subprocess.DEVNULL,
        stdout=stdout,
        stderr=stderr,
        env=full_env,
        close_fds=True,
        preexec_fn=preexec,
        **group,
    )


def wait_ready(
    proc: subprocess.Popen,
    ready: Callable[[], bool],
    timeout_s: float,
    *,
    cancelled: Callable[[], bool] = lambda: False,
    while_running: bool = True,
    poll_s: float = 0.02,
) -> bool:
    """Poll ``ready()`` every ``poll_s`` until it is true (True) or ``cancelled()`` (False);
    raise :class:`NotReady` if ``proc`` exits or ``timeout_s`` passes first. With
    ``while_running`` a check that holds once the child has exited is not its readiness
    (a port may be served by another process); without it, a ready file the child left
    before it exited still counts."""
    deadline = time.monotonic() + timeout_s
    while True:
        if ready() and (not while_running or proc.poll() is None):
            return True
        if cancelled():
            return False
        if proc.poll() is not None:
            raise NotReady(
                f"exited with code {proc.returncode} before it was ready", proc.returncode
            )
        if time.monotonic() > deadline:
            raise NotReady(f"was not ready within {timeout_s:g} s")
        time.sleep(poll_s)


def stop(
    proc: subprocess.Popen,
    signals: Sequence[int] = (signal.SIGTERM, signal.SIGKILL),
    grace_s: float = 3.0,
    *,
    group: bool = False,
) -> int | None:
    """Send each of ``signals`` in turn (to the child's process group with ``group``: a
    child started with ``new_session``), waiting ``grace_s`` after each, until it exits;
    reap it. Its exit code (``None`` only if even the last signal did not end it in
    ``grace_s``)."""
    for i, sig in enumerate(signals):
        if proc.poll() is not None and not (group and i == 0):
            break  # a group outlives its leader: the first signal still goes
        try:
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
        except (ProcessLookupError, PermissionError):
            break
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            continue
    return proc.poll()


def port_accepts(host: str, port: int, timeout_s: float = 0.2) -> bool:
    """Whether a TCP connection to ``host:port`` is accepted now."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False
