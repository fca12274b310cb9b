"""``usv trials VESSEL_OR_SCENARIO [--out DIR] [--speed MPS] [--differential D] [--dt S]``:
the standard manoeuvring trials of a hull with the IMO criteria (docs/trials.md).

Writes ``DIR/trials.json``, one PNG per manoeuvre and ``DIR/trials.rrd``, prints the figures
and the IMO lines. Bad input (an unknown name, a differential outside [-1, 1], a speed that
is not > 0) is one line on stderr and exit 2 (``tools.cli``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .plant import TrialError
from .report import summary_lines, write_figures, write_json, write_recording
from .suite import approach_command, resolve, trials_of


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "target",
        metavar="VESSEL_OR_SCENARIO",
        help="a shipped vessel (calm water) or scenario (its vessel and environment), or a .toml path",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default: out/trials/NAME)",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        metavar="MPS",
        help="approach speed [m/s] (default: the IMO test condition, 85 %% of the maximum propeller power)",
    )
    p.add_argument(
        "--differential",
        type=float,
        default=1.0,
        metavar="D",
        help="differential of the full turning circles, in [-1, 1] (default 1: the IMO 35 deg); "
        "the half circles use D/2",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=None,
        metavar="S",
        help="plant time step [s] (default: the scenario's, or 0.02 for a vessel)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-rerun", action="store_true", help="skip the Rerun recording")


def check(args: argparse.Namespace) -> None:
    """The requests that cannot run, before anything does (one ``TrialError`` each)."""
    d = args.differential
    if not (math.isfinite(d) and -1.0 <= d <= 1.0) or d == 0.0:
        raise TrialError(f"--differential must be in [-1, 1] and not 0, got {d:g}")
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0.0):
        raise TrialError(f"--speed must be a speed > 0 m/s, got {args.speed:g}")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0.0):
        raise TrialError(f"--dt must be > 0 s, got {args.dt:g}")


def main(args: argparse.Namespace) -> int:
    check(args)
    water = resolve(args.target, args.dt)
    approach_command(
        water, args.speed
    )  # a speed the boat cannot make fails here, before any output
    out: Path = args.out if args.out is not None else Path("out/trials") / Path(args.target).stem
    out.mkdir(parents=True, exist_ok=True)
    print(f"usv trials: {water.source} in {water.environment} -> {out}", file=sys.stderr)
    trials = trials_of(
        water,
        args.speed,
        args.differential,
        progress=lambda what: print(f"usv trials: {what}", file=sys.stderr),
    )
    write_json(trials, out / "trials.json")
    if not args.no_figures:
        write_figures(trials, out)
    if not args.no_rerun:
        write_recording(trials, out / "trials.rrd")
    print("\n".join(summary_lines(trials)))
    return 0
