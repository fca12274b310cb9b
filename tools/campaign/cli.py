"""``usv sweep``: a grid (``--set``, ``--controller``) and/or Monte Carlo (``--samples``,
``--vary``) of a scenario, every case in process, on ``--workers`` local processes or
a Dask cluster; results in ``--out`` (``results.csv``, ``results.parquet``,
``sweep.json``, figures). Bad keys, values, distributions and empty grids are refused
before any case runs (one line, exit 2)."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path

from drivers import json_files

from .cases import DEFAULT_SCENARIO, build_cases, build_scenario, check_cases, read_scenario_data
from .engines import default_workers, make_engine, run_cases
from .grid import Axis, Distribution, SweepError, Threshold
from .progress import Progress
from .report import counts, figures, per_controller
from .store import ResultStore

DEFAULT_THRESHOLD = "steady_max_error_m<1"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a dotted scenario key and its values: one grid axis (repeatable)")
    p.add_argument("--controller", default=None, metavar="A,B,...", help="controllers: one more axis")
    p.add_argument("--tf", type=float, default=None, metavar="SECONDS", help="override every case's t_final_s")
    p.add_argument("--samples", type=int, default=0, metavar="N", help="Monte Carlo cases per grid point")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the Monte Carlo draws")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                   help="uniform:LO:HI | normal:MU:SD | choice:A|B (repeatable; needs --samples)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes (default: the cores)")
    p.add_argument("--engine", default="local", choices=("local", "dask"), help="where cases run")
    p.add_argument("--address", default=None, metavar="URL", help="an existing Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--out", type=Path, default=Path("out/sweep"), metavar="DIR", help="output folder")
    p.add_argument("--resume", action="store_true", help="run only the cases missing from DIR")
    p.add_argument("--threshold", default=DEFAULT_THRESHOLD, metavar="METRIC<VALUE",
                   help=f"what a case must meet (default {DEFAULT_THRESHOLD})")


def command_line(args: argparse.Namespace) -> str:
    """The sweep's command, canonical (as given, from the parsed arguments)."""
    argv = ["usv", "sweep", str(args.scenario)]
    for s in args.set:
        argv += ["--set", s]
    for flag, value in (("--controller", args.controller), ("--tf", args.tf), ("--workers", args.workers),
                        ("--address", args.address)):
        if value is not None:
            argv += [flag, str(value)]
    if args.samples:
        argv += ["--samples", str(args.samples), "--seed", str(args.seed)]
    for v in args.vary:
        argv += ["--vary", v]
    argv += ["--engine", args.engine, "--out", str(args.out), "--threshold", args.threshold]
    return shlex.join(argv + (["--resume"] if args.resume else []))


def _plan(args: argparse.Namespace):
    """Everything checked before a case runs: the grid, the cases, the threshold."""
    axes = [Axis.parse(s) for s in args.set]
    vary = [Distribution.parse(v) for v in args.vary]
    keys = [a.key for a in axes] + [d.key for d in vary]
    for k in keys:
        if keys.count(k) > 1:
            raise SweepError(f"key {k} is given twice (--set/--vary)")
    if args.samples < 0:
        raise SweepError("--samples must be >= 0")
    if vary and not args.samples:
        raise SweepError("--vary needs --samples N")
    if args.tf is not None and not (math.isfinite(args.tf) and args.tf > 0):
        raise SweepError(f"--tf must be a positive number of seconds, got {args.tf:g}")
    if args.tf is not None and "t_final_s" in keys:
        raise SweepError("t_final_s is swept: drop --tf")
    if args.address and args.engine != "dask":
        raise SweepError("--address needs --engine dask")
    if args.workers is not None and args.workers < 1:
        raise SweepError("--workers must be >= 1")
    threshold = Threshold.parse(args.threshold)
    base = read_scenario_data(args.scenario)
    base_sc = build_scenario(base[0], base[1], base[2])
    controllers = [c.strip() for c in args.controller.split(",")] if args.controller is not None else [base_sc.controller]
    if not all(controllers) or len(set(controllers)) != len(controllers):
        raise SweepError(f"--controller: an empty or repeated name in {args.controller!r}")
    cases = build_cases(base, axes, controllers, vary, args.samples, args.seed, args.tf)
    if not cases:
        raise SweepError("empty grid: no case to run")
    check_cases(cases, [a.key for a in axes], vary)
    key_columns = list(cases[0].params)
    grid = {"scenario": base[1], "axes": {a.key: list(a.values) for a in axes}, "controllers": controllers,
            "tf_s": args.tf, "samples": args.samples, "seed": args.seed if args.samples else None,
            "vary": {d.key: d.spec() for d in vary}, "cases": len(cases)}
    return grid, cases, key_columns, controllers, threshold


def _previous_grid(out: Path) -> dict | None:
    try:
        return json.loads((out / "sweep.json").read_text())["grid"]
    except (OSError, ValueError, KeyError):
        return None


def main(args: argparse.Namespace) -> int:
    t0 = time.monotonic()
    grid, cases, key_columns, controllers, threshold = _plan(args)
    out: Path = args.out
    store = ResultStore(out, key_columns)
    by_id = {c.case_id: c for c in cases}
    if args.resume:
        prev = _previous_grid(out)
        if prev is not None and prev != json.loads(json.dumps(grid)):
            raise SweepError(f"--resume: {out} holds another sweep (its grid differs; see {out / 'sweep.json'})")
        existing = store.load(by_id)
    elif store.csv_path.exists():
        raise SweepError(f"{out} already holds a sweep: --resume to complete it, or another --out")
    else:
        existing = []
    done_ids = {r["case_id"] for r in existing}
    todo = [c for c in cases if c.case_id not in done_ids]
    workers = args.workers or default_workers()
    doc = {"command": command_line(args), "grid": grid, "engine": args.engine,
           "workers": None if args.address else workers, "address": args.address, "threshold": str(threshold)}

    def write_doc(state: str) -> None:
        d = dict(doc, state=state, counts=counts(store.rows, len(cases)), wall_s=round(time.monotonic() - t0, 3),
                 controllers=per_controller(store.rows, controllers, threshold))
        json_files.write(out / "sweep.json", d)

    store.open(existing)
    write_doc("running")
    print(f"usv sweep: {len(cases)} cases ({len(existing)} done before, {len(todo)} to run) on {args.engine}"
          f"{'' if args.address else f', {workers} workers'} -> {out}", file=sys.stderr)
    progress = Progress(len(cases), len(existing))
    state = "interrupted"
    try:
        if todo:
            with make_engine(args.engine, workers, args.address) as engine:
                def on_row(case, result):
                    progress.update(store.add(case, result)["status"])

                run_cases(engine, todo, on_row)
        state = "done"
    finally:
        progress.close()
        store.close()
        write_doc(state)
    paths = figures(out, store.rows, grid["axes"], controllers, bool(args.samples), threshold)
    summary = json.loads((out / "sweep.json").read_text())
    print(json_files.dumps({"counts": summary["counts"], "threshold": str(threshold),
                            "threshold_fraction": {c: v["threshold_fraction"] for c, v in summary["controllers"].items()}}))
    print(f"usv sweep: results.csv, results.parquet, sweep.json{', ' if paths else ''}"
          f"{', '.join(p.name for p in paths[:4])}{' ...' if len(paths) > 4 else ''} in {out}", file=sys.stderr)
    return 0
