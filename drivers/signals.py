"""Process signals as a flag: SIGTERM/SIGINT ask a loop to stop at its next check."""

from __future__ import annotations

import signal


class StopFlag:
    """Set by SIGTERM or SIGINT once ``install()``-ed; loops poll ``stop`` between short
    waits and then shut down cleanly (logs written, links closed)."""

    def __init__(self) -> None:
        self.stop = False
        self.reason = ""

    def request(self, reason: str) -> None:
        self.stop = True
        self.reason = reason

    def install(self) -> "StopFlag":
        def handler(signum, frame):  # noqa: ARG001
            self.request(signal.Signals(signum).name)

        signal.signal(signal.SIGTERM, handler)
        signal.signal(signal.SIGINT, handler)
        return self
