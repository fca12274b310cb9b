"""Process signals as a flag: SIGTERM/SIGINT/SIGHUP ask a loop to stop at its next check."""

from __future__ import annotations

import signal
import threading

#: the signals a process stops cleanly on (log and recording written, links closed)
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


class StopFlag:
    """Set by SIGTERM, SIGINT or SIGHUP once ``install()``-ed; loops poll ``stop`` between
    short waits and then shut down cleanly (logs written, links closed). ``signum`` is the
    first signal received (None if stopped by ``request``); ``uninstall()`` (or leaving
    ``with StopFlag().install() as flag:``) puts the previous handlers back."""

    def __init__(self) -> None:
        self.stop = False
        self.reason = ""
        self.signum: int | None = None
        self._previous: dict[int, object] = {}

    def request(self, reason: str) -> None:
        self.stop = True
        self.reason = reason

    def install(self) -> "StopFlag":
        def handler(signum, frame):  # noqa: ARG001
            if not self.stop:
                self.signum = signum
                self.request(signal.Signals(signum).name)

        if threading.current_thread() is not threading.main_thread():
            return self   # Python takes signals in the main thread only: set by request() alone
        for s in STOP_SIGNALS:
            self._previous.setdefault(s, signal.signal(s, handler))
        return self

    def uninstall(self) -> None:
        for s, previous in self._previous.items():
            signal.signal(s, previous)
        self._previous.clear()

    def __enter__(self) -> "StopFlag":
        return self

    def __exit__(self, *exc: object) -> None:
        self.uninstall()


def exit_on_stop_signals() -> None:
    """Until a :class:`StopFlag` is installed (a process still importing or starting, with
    nothing to save yet): a stop signal ends the process at once, quietly, with 128 + N."""
    def handler(signum, frame):  # noqa: ARG001
        raise SystemExit(128 + signum)

    for s in STOP_SIGNALS:
        signal.signal(s, handler)
