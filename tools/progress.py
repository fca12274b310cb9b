"""Progress of a simulated run on stderr: sim time of ``t_f``, real-time factor, tracking error.

:class:`RunProgress` draws a tqdm bar on a terminal (the library ``usv sweep`` uses) and,
when stderr is not a terminal (a log, CI, a pipe), prints a plain line at every tenth of
``t_f`` and nothing else. ``usv reproduce`` feeds it from the in-process run
(:class:`WatchedController`: the controller's last output, no change to the run);
``usv run`` from :class:`TlogProgress`, a tap on the autopilot's ground-station log
``DIR/gcs.tlog`` (written anyway, off the control path): the latest
``GLOBAL_POSITION_INT.time_boot_ms`` is the autopilot's time and ``NAV_CONTROLLER_OUTPUT``
the distance to the reference point (``wp_dist`` in whole metres, ``aspd_error`` the float;
README "Ground station"). Without a ground-station link (``--gcs none``) there is no tlog and
``usv run`` shows no progress.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

_GPI = mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
_NAV = mavlink2.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT


class RunProgress:
    """One run's progress line (module doc); ``update`` as often as you like."""

    def __init__(self, total_s: float, desc: str, stream: TextIO | None = None, tty: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.total_s, self.desc = float(total_s), desc
        self._first: tuple[float, float] | None = None   # (t_s, wall) of the first update
        self._next_line = 0.1
        self._bar = None
        if self.stream.isatty() if tty is None else tty:
            from tqdm import tqdm

            self._bar = tqdm(total=round(self.total_s, 3), desc=desc, unit="s", file=self.stream, dynamic_ncols=True,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.1f}/{total:g} s {postfix}",
                             leave=True)

    def update(self, t_s: float, error_m: float | None = None, wall_s: float | None = None) -> None:
        """Sim time ``t_s`` reached, tracking error ``error_m`` [m], at wall time ``wall_s``
        (default ``time.monotonic()``). The real-time factor is sim over wall time since
        the first update (start-up excluded)."""
        t_s = min(max(0.0, float(t_s)), self.total_s)
        wall = time.monotonic() if wall_s is None else wall_s
        if self._first is None:
            self._first = (t_s, wall)
        dt_sim, dt_wall = t_s - self._first[0], wall - self._first[1]
        rtf = dt_sim / dt_wall if dt_wall > 0 else math.nan
        err = f"{error_m:.2f} m" if error_m is not None and math.isfinite(error_m) else "-"
        speed = f"{rtf:.1f}x real time" if math.isfinite(rtf) else "-x real time"
        if self._bar is not None:
            self._bar.set_postfix_str(f"{speed}, error {err}", refresh=False)
            self._bar.update(round(t_s, 3) - self._bar.n)
            return
        frac = t_s / self.total_s if self.total_s > 0 else 1.0
        if frac + 1e-9 >= self._next_line:
            while frac + 1e-9 >= self._next_line:
                self._next_line += 0.1
            print(f"{self.desc}: t = {t_s:.1f}/{self.total_s:g} s ({100 * frac:.0f} %), {speed}, error {err}",
                  file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class WatchedController:
    """A controller whose last output is kept (``error_m``); everything else is the
    controller's own (the same calls in the same order: the run's numbers do not change)."""

    def __init__(self, controller: Any) -> None:
        self._ctrl = controller
        self.last = None

    def step(self, *args: Any, **kwargs: Any) -> Any:
        out = self._ctrl.step(*args, **kwargs)
        self.last = out
        return out

    @property
    def error_m(self) -> float | None:
        out = self.last
        return None if out is None else math.hypot(out.x_e_m, out.y_e_m)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctrl, name)


class TlogProgress:
    """Tails a ``.tlog`` being written: ``poll()`` -> (autopilot time [s], error [m]), each
    None until seen. Only the newest message of each kind read is decoded."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._f = None
        self._buf = b""
        self._mav = mavlink2.MAVLink(None)
        self.t_s: float | None = None
        self.error_m: float | None = None

    def poll(self) -> tuple[float | None, float | None]:
        if self._f is None:
            try:
                self._f = open(self.path, "rb")  # noqa: SIM115 - kept open while tailing
            except OSError:
                return self.t_s, self.error_m
        self._buf += self._f.read()
        last: dict[int, bytes] = {}
        buf, i, n = self._buf, 0, len(self._buf)
        while n - i >= 8 + 8:                       # timestamp + the shortest packet
            j = i + 8
            magic = buf[j]
            if magic == 0xFD:                        # MAVLink 2
                size = 12 + buf[j + 1] + (13 if buf[j + 2] & 1 else 0)
                msgid = buf[j + 7] | buf[j + 8] << 8 | buf[j + 9] << 16 if n - j >= 10 else -1
            elif magic == 0xFE:                      # MAVLink 1
                size, msgid = 8 + buf[j + 1], buf[j + 5]
            else:                                    # not a tlog record start: resynchronise
                i += 1
                continue
            if n - j < size:
                break
            if msgid in (_GPI, _NAV):
                last[msgid] = buf[j:j + size]
            i = j + size
        self._buf = buf[i:]
        for msgid, packet in last.items():
            try:
                msg = self._mav.decode(bytearray(packet))
            except Exception:  # noqa: BLE001 - a torn or foreign packet: the next poll has another
                continue
            if msgid == _GPI:
                self.t_s = msg.time_boot_ms / 1000.0
            else:
                self.error_m = max(float(msg.wp_dist), float(msg.aspd_error) if math.isfinite(msg.aspd_error) else 0.0)
        return self.t_s, self.error_m

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


class TlogRunProgress:
    """``usv run``'s display: :class:`TlogProgress` read at most every ``every_s`` of wall time
    into a :class:`RunProgress` (the wall clock from the SITL's start)."""

    def __init__(self, tlog: Path, total_s: float, desc: str = "usv run", every_s: float = 0.5,
                 stream: TextIO | None = None, tty: bool | None = None) -> None:
        self.tap = TlogProgress(tlog)
        self.display = RunProgress(total_s, desc, stream=stream, tty=tty)
        self.every_s = every_s
        self._next = 0.0

    def poll(self) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.every_s
        t_s, err = self.tap.poll()
        if t_s is not None:
            self.display.update(t_s, err)

    def close(self) -> None:
        self._next = 0.0
        self.poll()
        self.tap.close()
        self.display.close()
