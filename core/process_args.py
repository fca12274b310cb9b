"""The command-line face of the wires every process has: which scenario, which clock,
where MAVLink and the CAN bus go. Shared by ``python -m sitl`` and ``python -m autopilot``.

The links' defaults are those of ``--instance N`` (``core.instance``: every port + 10 N), so
an autopilot and a SITL started with the same instance find each other and nothing else;
an explicit ``--mavlink`` / ``--can-channel`` / ``--gcs`` is taken as given.
"""

from __future__ import annotations

import argparse
import os
import math
import sys
import time
from pathlib import Path
from typing import Callable

from drivers.can_bus import CanConfig, open_bus
from drivers.mavlink_link import check_url

from .instance import MAX_INSTANCE, Instance, check_instance
from .scenario import DEFAULT_SCENARIO

DEFAULT_CAN_INTERFACE = "udp_multicast"   # one host, no relay; "remote" for a bus on another host


def add_process_arguments(p: argparse.ArgumentParser, listening: bool, mavlink_help: str,
                          lockstep_help: str, realtime_help: str) -> None:
    """The arguments of both processes; ``listening``: this end of the navigation link
    binds (``udpin``, the autopilot) rather than sends (``udpout``, the SITL)."""
    p.set_defaults(navigation_listening=listening)
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True, help=lockstep_help)
    mode.add_argument("--realtime", dest="lockstep", action="store_false", help=realtime_help)
    p.add_argument("--speedup", type=float, default=None,
                   help="real time: speed-up factor (default 1); lockstep: run at most N times real time (default: unpaced)")
    p.add_argument("--instance", type=int, default=0, metavar="N",
                   help=f"the run's ports, each + 10 N as ArduPilot's SITL (0 to {MAX_INSTANCE}, default 0): the "
                        f"defaults of --mavlink, --can-channel and --gcs")
    p.add_argument("--mavlink", default=None,
                   help=f"{mavlink_help} (default: {Instance().navigation_url(listening)}, + 10 N with --instance N)")
    p.add_argument("--can-interface", default=DEFAULT_CAN_INTERFACE,
                   help="python-can interface: udp_multicast (one host, no relay, loopback only; default), remote "
                        "(the python-can-remote relay, for a bus on another host), socketcan (a boat, or vcan), "
                        "virtual, ...")
    p.add_argument("--can-channel", default=None,
                   help=f"python-can channel: {Instance().can_multicast_channel} (udp_multicast), "
                        f"{Instance().can_relay_url} (remote; both the instance's by default), "
                        f"can0 or vcan0 (socketcan)")
    p.add_argument("--out", type=Path, default=None, help="folder for this process's logs")


def instance_of(args: argparse.Namespace) -> Instance:
    """The ``--instance`` of a process's arguments (a ``ValueError`` naming the flag if bad)."""
    return Instance(check_instance(args.instance))


def mavlink_url(args: argparse.Namespace) -> str:
    """``--mavlink`` as given (checked), else the instance's navigation link."""
    if args.mavlink is None:
        return instance_of(args).navigation_url(args.navigation_listening)
    return check_url(args.mavlink, "--mavlink")


def check_out_folder(path: Path | None, flag: str = "--out") -> Path | None:
    """``path`` if it can be an output folder (absent, or a folder); a ``ValueError`` naming
    ``flag`` for a file in the way."""
    if path is not None and path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {path} is a file, not a folder")
    return path


def check_common(args: argparse.Namespace) -> None:
    """What both processes check before they open anything: each bad value one line naming
    its flag (exit 2): ``--speedup``, ``--tf``, ``--out``, ``--rerun``, ``--rerun-connect``,
    the CAN bus's configuration and the navigation link's URL."""
    check_speedup(args.speedup)
    if args.tf is not None and not (math.isfinite(args.tf) and args.tf > 0):
        raise ValueError(f"--tf must be a positive number of seconds, got {args.tf:g}")
    check_out_folder(args.out)
    rr = getattr(args, "rerun_path", None)
    if rr is not None and rr.is_dir():
        raise ValueError(f"--rerun {rr} is a folder, not a .rrd file")
    url = getattr(args, "rerun_connect", None)
    if url is not None and not (url.split("://", 1)[0] in ("rerun+http", "rerun+https", "http", "https")
                                and "://" in url and url.split("://", 1)[1].strip("/")):
        raise ValueError(f"--rerun-connect {url!r} is not a viewer's URL (e.g. rerun+http://127.0.0.1:9876/proxy)")
    can_config(args)
    mavlink_url(args)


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


def stage_clock():
    """The clock the loops time their stages with (``core.stage_times``): the monotonic
    ``time.perf_counter_ns`` (wall time, what a deadline sees), or with
    ``USV_STAGE_CLOCK=cpu`` this thread's CPU time (``time.thread_time_ns``: what a stage
    costs whatever else the machine runs; waits and preemption left out). Returns
    ``(clock_ns, is_cpu)``."""
    if os.environ.get("USV_STAGE_CLOCK", "").strip().lower() == "cpu":
        return time.thread_time_ns, True
    return time.perf_counter_ns, False


def can_config(args: argparse.Namespace) -> CanConfig:
    """The bus of ``--can-interface`` / ``--can-channel`` (the instance's channel by default)."""
    import can

    if args.can_interface not in can.VALID_INTERFACES:
        raise ValueError(f"--can-interface {args.can_interface!r} is not a python-can interface (known: "
                         f"{', '.join(sorted(can.VALID_INTERFACES))})")
    channel = args.can_channel if args.can_channel is not None else instance_of(args).can_channel(args.can_interface)
    if channel is None:
        raise ValueError(f"--can-interface {args.can_interface} needs --can-channel (e.g. can0 or vcan0 for socketcan)")
    return CanConfig(args.can_interface, channel)


def open_can(args: argparse.Namespace):
    """The process's CAN bus; a bus that cannot be opened is a ``CanOpenError`` (an
    ``OSError``: one line, exit 2) saying how to get one."""
    return open_bus(can_config(args))


def unrecognized(parser: argparse.ArgumentParser, extra: list[str]) -> str:
    """argparse's "unrecognized arguments" message, with the option meant when one is close
    (``--controler``: did you mean ``--controller``?)."""
    import difflib

    options = [o for a in parser._actions for o in a.option_strings if o.startswith("--")]
    close = [m for arg in extra if arg.startswith("--")
             for m in difflib.get_close_matches(arg.split("=", 1)[0], options, n=1, cutoff=0.75)]
    return f"unrecognized arguments: {' '.join(extra)}" + (f" (did you mean {', '.join(close)}?)" if close else "")


def run_process(prog: str, description: str, add_arguments: Callable, main: Callable, argv=None) -> int:
    """``python -m PROG``: parse, run ``main(args)``; a user error is one line, exit 2."""
    parser = argparse.ArgumentParser(prog=f"python -m {prog}", description=description)
    add_arguments(parser)
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.error(unrecognized(parser, extra))
    try:
        return main(args)
    except (ValueError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
