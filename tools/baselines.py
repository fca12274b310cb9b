"""``usv baselines [--write] [--only NAME ...] [--quick]``: the published figures, checked in.

Each baseline is one JSON file of ``tests/baselines/`` holding the figures one command gives
today, to the last digit (Python's shortest round-trip repr; a figure without a value is
``null``):

- ``reproduce.json``: ``usv reproduce`` (the paper scenario, 600 s, in process, every
  registered controller): each controller's MIAC, steady maximum error, saturated fraction,
  divergence time, and the asmc / smc_baseline ratios;
- ``scenarios.json``: every shipped scenario x every controller in process for
  :data:`SHORT_TF_S` simulated seconds (the four figures and the divergence time);
- ``run_paper_circle.json``: ``usv run`` (the paper scenario through both processes,
  lockstep, 600 s): the four figures, the same from the SITL's truth, steps, failsafes and
  events (slow: about a minute);
- ``runs.json``: ``usv run SCENARIO --tf`` :data:`RUN_TF_S` of every shipped scenario with
  its own controller, lockstep (slow: a few seconds each).

``tests/tools/test_baselines.py`` compares the figures of today's code with these files,
exactly. When a change is meant to move them, regenerate them with

    usv baselines --write            # or: python -m tools.baselines --write

and the diff of ``tests/baselines/`` shows in review what moved, one figure per line.
Without ``--write`` it compares and prints every difference (exit 1 when one differs).
``--quick`` leaves out the two slow ones.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from drivers import json_files

#: where the files live: the repository's ``tests/baselines`` (``--dir`` for another)
BASELINE_DIR = Path(__file__).resolve().parent.parent / "tests" / "baselines"
#: the in-process runs of every scenario x controller [simulated s]
SHORT_TF_S = 30.0
#: the two-process runs of every shipped scenario [simulated s]
RUN_TF_S = 20.0
#: how to regenerate them (printed with every difference)
COMMAND = "usv baselines --write"


def reproduce_figures() -> dict:
    """``usv reproduce``'s table (``table3.json`` without descriptions and published values)."""
    from tools.compose import load_composed
    from tools.reproduce import SCENARIO, table

    doc, _ = table(load_composed(SCENARIO), 600.0, progress=False)     # the paper's setting (paper_ideal)
    keep = ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction", "diverged_at_s")
    return {
        "command": "usv reproduce",
        "t_final_s": doc["t_final_s"],
        "steady_after_s": doc["steady_after_s"],
        "controllers": {n: {k: r[k] for k in keep} for n, r in doc["controllers"].items()},
        "ratios_asmc_to_smc_baseline": doc["ratios_asmc_to_smc_baseline"],
    }


def scenario_figures() -> dict:
    """Every shipped scenario x every registered controller, in process, ``SHORT_TF_S`` s."""
    from autopilot.control.registry import CONTROLLERS
    from core import metrics
    from core.scenario import shipped_scenarios
    from tools.compose import load_composed
    from tools.inprocess import FIGURES, run_inprocess

    out: dict[str, Any] = {
        "command": "tools.inprocess.run_inprocess",
        "t_final_s": SHORT_TF_S,
        "scenarios": {},
    }
    for name in shipped_scenarios():
        both = load_composed(name)
        tf = min(SHORT_TF_S, both.scenario.t_final_s)
        steady = metrics.steady_start(both.scenario.steady_after_s, tf)
        rows = {}
        for controller in CONTROLLERS:
            log = run_inprocess(both, controller, t_final_s=tf)
            # the case's summary.json figures (the one pipeline: a sweep case is the usv run)
            rows[controller] = dict({k: log.figures[k] for k in FIGURES}, diverged_at_s=log.diverged_at_s)
        out["scenarios"][name] = {
            "scenario_controller": both.scenario.controller,
            "t_final_s": tf,
            "steady_after_s": steady,
            "controllers": rows,
        }
    return out


def _usv_run(argv: list[str]) -> dict:
    """``usv run ARGV --out TMP``: its summary.json (the run must complete)."""
    from tools.cli import main as usv

    with tempfile.TemporaryDirectory(prefix="usv-baseline-") as tmp:
        with contextlib.redirect_stdout(sys.stderr):
            code = usv(["run", *argv, "--out", tmp])
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    if code != 0:
        raise RuntimeError(f"usv run {' '.join(argv)} exited with {code}: {summary.get('failure')}")
    return summary


def run_figures(summary: dict) -> dict:
    """The figures of a ``usv run`` that do not depend on the machine's speed."""
    truth = summary.get("truth") or {}
    ap = summary.get("autopilot") or {}
    return {
        "scenario": summary["scenario"],
        "controller": summary["controller"],
        "t_final_s": summary["t_final_s"],
        **{
            k: summary.get(k)
            for k in ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction")
        },
        "truth": {
            k: truth.get(k) for k in ("miac_x_m", "miac_y_m", "steady_max_error_m", "samples")
        },
        "steps": summary["loop"]["steps"],
        "failsafe_steps": summary["failsafe_steps"],
        "failsafe_entries": {k: v["entries"] for k, v in (summary.get("failsafes") or {}).items()},
        "sitl_commands": summary["sitl"]["counters"]["commands"],
        "events": [f"{t!r} s: {text}" for t, text in ap.get("events") or ()],
    }


def run_paper_figures() -> dict:
    """``usv run`` of the paper scenario (lockstep, 600 s; no recording: it changes no figure)."""
    return dict(run_figures(_usv_run(["paper_circle", "--no-rerun"])), command="usv run")


def runs_figures() -> dict:
    """``usv run SCENARIO --tf RUN_TF_S`` of every shipped scenario, lockstep."""
    from core.scenario import shipped_scenarios

    runs = {
        name: run_figures(_usv_run([name, "--tf", repr(RUN_TF_S), "--no-rerun"]))
        for name in shipped_scenarios()
    }
    return {"command": f"usv run SCENARIO --tf {RUN_TF_S:g}", "runs": runs}


@dataclass(frozen=True)
class Baseline:
    name: str
    make: Callable[[], dict]
    slow: bool

    @property
    def file(self) -> str:
        return f"{self.name}.json"


BASELINES = (
    Baseline("reproduce", reproduce_figures, slow=False),
    Baseline("scenarios", scenario_figures, slow=False),
    Baseline("run_paper_circle", run_paper_figures, slow=True),
    Baseline("runs", runs_figures, slow=True),
)


def baseline(name: str) -> Baseline:
    for b in BASELINES:
        if b.name == name:
            return b
    raise ValueError(f"unknown baseline {name!r} (known: {', '.join(b.name for b in BASELINES)})")


def differences(expected: Any, actual: Any, where: str = "") -> list[str]:
    """Every leaf where ``actual`` differs from ``expected`` (both as strict JSON would hold
    them), as ``key.path: expected -> actual``; compared exactly."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = []
        for key in sorted(set(expected) | set(actual), key=str):
            path = f"{where}.{key}" if where else str(key)
            if key not in actual:
                out.append(f"{path}: {_show(expected[key])} -> (missing)")
            elif key not in expected:
                out.append(f"{path}: (new) -> {_show(actual[key])}")
            else:
                out += differences(expected[key], actual[key], path)
        return out
    if isinstance(expected, list) and isinstance(actual, list) and len(expected) == len(actual):
        out = []
        for i, (e, a) in enumerate(zip(expected, actual)):
            out += differences(e, a, f"{where}[{i}]")
        return out
    if expected == actual and type(expected) is type(actual):
        return []
    return [f"{where or '(document)'}: {_show(expected)} -> {_show(actual)}"]


def _show(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, (dict, list)) else f"{type(v).__name__} of {len(v)}"


def compute(b: Baseline) -> dict:
    """The baseline's figures now, as the file holds them (strict JSON: NaN is null)."""
    return json_files.loads_strict(json_files.dumps(b.make(), sort_keys=True))


def check(b: Baseline, directory: Path = BASELINE_DIR) -> list[str]:
    """The differences between the file and today's figures (empty: the same to the last digit)."""
    path = directory / b.file
    if not path.exists():
        return [f"{path} is missing: {COMMAND}"]
    return differences(json_files.loads_strict(path.read_text()), compute(b))


def write(b: Baseline, directory: Path = BASELINE_DIR) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    return json_files.write(directory / b.file, compute(b), sort_keys=True)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--write",
        action="store_true",
        help="regenerate the files (a change meant to move the figures)",
    )
    p.add_argument(
        "--only",
        nargs="+",
        default=None,
        metavar="NAME",
        help=f"only these baselines ({', '.join(b.name for b in BASELINES)})",
    )
    p.add_argument(
        "--quick", action="store_true", help="leave out the slow ones (the two-process runs)"
    )
    p.add_argument(
        "--dir",
        type=Path,
        default=BASELINE_DIR,
        help=f"the baseline folder (default {BASELINE_DIR})",
    )


def main(args: argparse.Namespace) -> int:
    if args.dir.exists() and not args.dir.is_dir():
        raise ValueError(f"--dir {args.dir} is a file, not a folder")
    chosen = (
        [baseline(n) for n in args.only]
        if args.only
        else [b for b in BASELINES if not (args.quick and b.slow)]
    )
    differ = 0
    for b in chosen:
        if args.write:
            print(f"usv baselines: wrote {write(b, args.dir)}", file=sys.stderr)
            continue
        diffs = check(b, args.dir)
        differ += bool(diffs)
        print(
            f"usv baselines: {b.name}: "
            + ("the same to the last digit" if not diffs else f"{len(diffs)} figure(s) differ"),
            file=sys.stderr,
        )
        for line in diffs:
            print(f"  {line}")
    if differ:
        print(
            f"usv baselines: {differ} baseline(s) differ; if the change is meant to move them: {COMMAND}",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(
        prog="python -m tools.baselines", description=__doc__.split("\n")[0]
    )
    add_arguments(parser)
    try:
        sys.exit(main(parser.parse_args()))
    except ValueError as exc:
        print(f"python -m tools.baselines: error: {exc}", file=sys.stderr)
        sys.exit(2)
