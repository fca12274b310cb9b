"""Progress of long work (tools/progress.py): a bar on a terminal, a plain line per tenth of
t_f otherwise; usv run's tap on the ground-station log; usv reproduce's watched controller."""

from __future__ import annotations

import io
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from drivers.tlog import TlogWriter
from tools.progress import RunProgress, TlogProgress, WatchedController


def test_plain_lines_at_every_tenth_and_nothing_in_between():
    out = io.StringIO()
    p = RunProgress(100.0, "usv run", stream=out)
    for k in range(1001):
        p.update(k * 0.1, error_m=0.5, wall_s=k * 0.01)
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in out.getvalue()
    assert lines[0] == "usv run: t = 10.0/100 s (10 %), 10.0x real time, error 0.50 m"
    assert lines[-1].startswith("usv run: t = 100.0/100 s (100 %)")


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_bar_with_time_speed_and_error():
    out = _Tty()
    p = RunProgress(50.0, "asmc", stream=out)
    p.update(0.0, None, wall_s=0.0)
    p.update(25.0, 1.234, wall_s=5.0)
    p.close()
    text = out.getvalue()
    assert "\r" in text and "t = 25.0/50 s" in text and "5.0x real time" in text and "error 1.23 m" in text


def test_the_tlog_tap_reads_the_newest_time_and_distance(tmp_path):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    path = tmp_path / "gcs.tlog"
    tap = TlogProgress(path)
    assert tap.poll() == (None, None)                  # no file yet
    with TlogWriter(path) as w:
        for k in range(5):
            w.write(_packed(mav, mav.global_position_int_encode(1000 * k, 0, 0, 0, 0, 0, 0, 0, 0)))
            w.write(_packed(mav, mav.heartbeat_encode(11, 0, 0, 0, 4)))
            w.write(_packed(mav, mav.nav_controller_output_encode(0, 0, 0, 0, k, 0.0, k + 0.25, 0.0)))
        w._f.flush()
        full = path.read_bytes()
        assert tap.poll() == (4.0, 4.25)
        w.write(_packed(mav, mav.global_position_int_encode(9000, 0, 0, 0, 0, 0, 0, 0, 0)))
        w._f.flush()
        assert tap.poll() == (9.0, 4.25)
    torn = TlogProgress(path)
    path.write_bytes(full[:-7])                         # a record cut short: read up to it, then the rest
    assert torn.poll()[0] == 4.0
    tap.close()
    torn.close()


def _packed(mav, msg):
    msg.pack(mav)
    return msg


def test_the_watched_controller_passes_everything_through():
    class Out:
        x_e_m, y_e_m = 3.0, 4.0

    class Ctrl:
        name = "fake"

        def step(self, m, ref):
            return Out()

    w = WatchedController(Ctrl())
    assert w.error_m is None and w.name == "fake"
    assert isinstance(w.step(None, None), Out) and w.error_m == pytest.approx(5.0)
    assert math.isfinite(w.error_m)
