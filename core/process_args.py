"""The command-line face of the wires every process has: which scenario, which clock,
where MAVLink and the CAN bus go. Shared by ``python -m sitl`` and ``python -m autopilot``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Callable

from drivers.can_bus import CanConfig

from .scenario import DEFAULT_SCENARIO

DEFAULT_CAN_INTERFACE = "remote"
DEFAULT_CAN_CHANNEL = "ws://127.0.0.1:54701/"


def add_process_arguments(p: argparse.ArgumentParser, mavlink_default: str, mavlink_help: str,
                          lockstep_help: str, realtime_help: str) -> None:
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True, help=lockstep_help)
    mode.add_argument("--realtime", dest="lockstep", action="store_false", help=realtime_help)
    p.add_argument("--speedup", type=float, default=None,
                   help="real time: speed-up factor (default 1); lockstep: run at most N times real time (default: unpaced)")
    p.add_argument("--mavlink", default=mavlink_default, help=mavlink_help)
    p.add_argument("--can-interface", default=DEFAULT_CAN_INTERFACE,
                   help="python-can interface: remote (SITL), socketcan (a boat), virtual, ...")
    p.add_argument("--can-channel", default=DEFAULT_CAN_CHANNEL,
                   help="python-can channel: ws://127.0.0.1:PORT/ (SITL), can0 (a boat)")
    p.add_argument("--out", type=Path, default=None, help="folder for this process's logs")


def check_speedup(speedup: float | None) -> float | None:
    """``--speedup`` as given (``None``: not given); anything but a positive finite number is
    a ``ValueError`` naming the flag."""
    if speedup is not None and not (speedup > 0 and math.isfinite(speedup)):
        raise ValueError(f"--speedup must be a positive number, got {speedup}")
    return speedup


def clock_name(lockstep: bool, speedup: float | None) -> str:
    """How a run's clock is named in logs: ``lockstep``, ``lockstep, paced at xN``, ``real time xN``."""
    if lockstep:
        return "lockstep" if speedup is None else f"lockstep, paced at x{speedup:g}"
    return f"real time x{1.0 if speedup is None else speedup:g}"


def loop_cpu_s(since: dict | None = None) -> dict:
    """CPU seconds of this process and of the calling (control) thread; with ``since`` (an
    earlier result), what was spent after it: a process's loop's cost, repeatable on a
    busy machine where wall time is not (``process`` includes the recording writer thread)."""
    now = {"process": time.process_time(), "control_thread": time.thread_time()}
    if since is None:
        return now
    return {k: now[k] - since[k] for k in now}


def can_config(args: argparse.Namespace) -> CanConfig:
    return CanConfig(args.can_interface, args.can_channel)


def run_process(prog: str, description: str, add_arguments: Callable, main: Callable, argv=None) -> int:
    """``python -m PROG``: parse, run ``main(args)``; a user error is one line, exit 2."""
    parser = argparse.ArgumentParser(prog=f"python -m {prog}", description=description)
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return main(args)
    except (ValueError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
