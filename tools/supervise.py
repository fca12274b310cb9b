"""Child processes of ``usv run``: started, watched, and always stopped.

``Supervisor`` is a context manager. Each child gets its own stderr log file in the run
folder, its own process group (a Ctrl-C at the terminal reaches ``usv run`` alone, which
then stops the children in order) and, on Linux, ``PR_SET_PDEATHSIG`` (SIGTERM) so the
kernel ends it if ``usv run`` itself is killed. ``close()`` (idempotent; also on exceptions) asks every child still running to stop
with SIGINT, then SIGTERM, then SIGKILL, each after a grace period: no orphans.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log_path: Path
    returncode: int | None = None
    _log_file: object = field(default=None, repr=False)

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self.proc.poll()
        return self.returncode

    def stderr_tail(self, lines: int = 8) -> str:
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.strip().splitlines()[-lines:])


class Supervisor:
    def __init__(self, log_dir: Path, grace_s: float = 5.0) -> None:
        self.log_dir = Path(log_dir)
        self.grace_s = float(grace_s)
        self.children: dict[str, Child] = {}
        self._closed = False

    def start(self, name: str, argv: list[str]) -> Child:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        log_file = open(log_path, "wb")
        full_env = dict(os.environ)
        full_env["PYTHONUNBUFFERED"] = "1"
        full_env.setdefault("PYTHONWARNINGS", "ignore::DeprecationWarning")
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log_file, stderr=subprocess.STDOUT,
                                env=full_env, close_fds=True, process_group=0,
                                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        child = Child(name, proc, log_path, _log_file=log_file)
        self.children[name] = child
        return child

    def stop(self, name: str, sig: int = signal.SIGINT) -> int | None:
        """Ask one child to stop (``sig``, then SIGTERM, then SIGKILL); its exit code."""
        child = self.children[name]
        if child.poll() is not None:
            return child.returncode
        for s in (sig, signal.SIGTERM, signal.SIGKILL):
            try:
                child.proc.send_signal(s)
            except ProcessLookupError:
                break
            try:
                child.returncode = child.proc.wait(timeout=self.grace_s)
                break
            except subprocess.TimeoutExpired:
                continue
        return child.poll()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for name in reversed(list(self.children)):
            self.stop(name)
        for child in self.children.values():
            try:
                child._log_file.close()  # type: ignore[union-attr]
            except Exception:  # noqa: BLE001
                pass

    def exit_codes(self) -> dict[str, int | None]:
        return {name: c.poll() for name, c in self.children.items()}

    def __enter__(self) -> "Supervisor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ChildError(RuntimeError):
    """A child that exited or hung before it was ready; ``child`` names it."""

    def __init__(self, child: Child, what: str) -> None:
        super().__init__(f"{child.name} {what}:\n{child.stderr_tail()}")
        self.child = child
        self.what = what


def wait_for_file(path: Path, child: Child, timeout_s: float, cancelled=lambda: False) -> bool:
    """Wait until ``path`` exists (True) or ``cancelled()`` (False); raise :class:`ChildError`
    naming ``child`` if it exits or times out first."""
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        if cancelled():
            return False
        if child.poll() is not None:
            raise ChildError(child, f"exited with code {child.returncode} before it was ready")
        if time.monotonic() > deadline:
            raise ChildError(child, f"was not ready within {timeout_s:g} s")
        time.sleep(0.02)
    return True
