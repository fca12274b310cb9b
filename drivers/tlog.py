"""MAVLink telemetry logs (``.tlog``), the format MAVProxy, Mission Planner and pymavlink's
``mavlogdump.py`` read: each packet as received or sent, preceded by its time as an 8-byte
big-endian count of microseconds since the Unix epoch."""

from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import Any


class TlogWriter:
    """Appends packets to a ``.tlog``; a context manager with an idempotent ``close()``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self.count = 0

    def write(self, msg: Any, t_unix_s: float | None = None) -> None:
        """Log one packed or parsed pymavlink message (its wire bytes)."""
        if self._f is None:
            return
        buf = msg.get_msgbuf()
        if not buf:
            return
        t = time.time() if t_unix_s is None else t_unix_s
        self._f.write(struct.pack(">Q", int(t * 1e6)) + bytes(buf))
        self.count += 1

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
