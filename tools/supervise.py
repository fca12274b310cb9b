"""Child processes of ``usv run``: started, watched, and always stopped.

``Supervisor`` is a context manager. Each child gets its own stderr log file in the run
folder, its own process group (a Ctrl-C at the terminal reaches ``usv run`` alone, which
then stops the children in order) and, on Linux, ``PR_SET_PDEATHSIG`` (SIGTERM) so the
kernel ends it if ``usv run`` itself is killed. ``close()`` (idempotent; also on exceptions) asks every child still running to stop
with SIGINT, then SIGTERM, then SIGKILL, each after a grace period: no orphans. The
mechanics are ``drivers/child_process.py``'s.
"""

from __future__ import annotations

import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from drivers.child_process import NotReady, spawn, stop, wait_ready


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
        proc = spawn(argv, stdout=log_file, die_with_parent=True)
        child = Child(name, proc, log_path, _log_file=log_file)
        self.children[name] = child
        return child

    def stop(self, name: str, sig: int = signal.SIGINT) -> int | None:
        """Ask one child to stop (``sig``, then SIGTERM, then SIGKILL); its exit code."""
        child = self.children[name]
        if child.poll() is None:
            stop(child.proc, (sig, signal.SIGTERM, signal.SIGKILL), self.grace_s)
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
    try:
        return wait_ready(child.proc, path.exists, timeout_s, cancelled=cancelled, while_running=False)
    except NotReady as exc:
        child.poll()
        raise ChildError(child, exc.what) from None
