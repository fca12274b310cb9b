"""``usv reproduce [--tf SECONDS] [--out DIR]``: the paper's Table 3 and Figures 3-10.

Runs the paper's setting (``core/scenarios/paper_ideal.toml``: the paper circle with
full-state feedback and the paper's ideal actuator) in process, through the one pipeline
(``tools/inprocess.py``: the same stages as ``usv run``), for every registered controller
(``autopilot.control.registry``: ``asmc``, ``asmc_corrected``, ``smc_baseline``,
``los_pid``, ``asmc_extended``, in ``CTRL_TYPE`` order); prints the table and writes
``DIR/table3.json``, ``DIR/table3.md`` and ``DIR/figNN_*.png``. A controller that allocates
its own saturation to the vessel's thrusters (``VESSEL_OF``: ``asmc_extended``, whose
realisable box is its thrusters') runs the same hull on its twin-thruster layout
(instantaneous propellers without deadband: the steady-state allocation). The figures are
``core.metrics.summary`` of the logged steps (eq 53, trapezoidal). Progress on stderr
(``tools.progress``: a bar on a terminal, a line per tenth of ``t_f`` otherwise).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from autopilot.control import registry
from autopilot.control.registry import CONTROLLERS
from core import metrics
from drivers import json_files
from core.process_args import check_out_folder
from tools.inprocess import RunLog, run_inprocess
from tools.progress import RunProgress, WatchedController
from core.scenario import load_scenario
from core.vessel import load_vessel
from tools.compose import compose

NAMES = CONTROLLERS
#: the paper's setting: full-state feedback, the ideal actuator (docs/campaigns.md)
SCENARIO = "paper_ideal"
#: controllers that need the vessel's thrusters: the vessel they run on (the same hull)
VESSEL_OF = {"asmc_extended": "cybership2_paper_twin"}
#: Table 3 of the paper; the baseline there is "(Zhu et al., 2012)", ref. [28].
PUBLISHED = {
    "asmc": {"miac_x_m": 0.318, "miac_y_m": 17.11},
    "smc_baseline": {"miac_x_m": 2.259, "miac_y_m": 29.45},
    "ratio_asmc_to_baseline": {"x": 0.1408, "y": 0.5809},
    "source": "Qiu et al. 2019, Table 3 (t_f not stated; errata row 11)",
}
DESCRIPTIONS = {name: registry.entry(name).description for name in CONTROLLERS}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tf", type=float, default=None, metavar="SECONDS",
                   help="simulation length t_f of eq (53) (default: the scenario's, 600 s)")
    p.add_argument("--out", type=Path, default=Path("out/reproduce"), metavar="DIR",
                   help="output folder (default: out/reproduce)")
    p.add_argument("--scenario", default=SCENARIO, help=argparse.SUPPRESS)
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def ratios(results: dict[str, dict[str, float]]) -> dict[str, float]:
    a, b = results.get("asmc"), results.get("smc_baseline")
    if not a or not b:
        return {}
    return {"x": a["miac_x_m"] / b["miac_x_m"] if b["miac_x_m"] > 0 else math.nan,
            "y": a["miac_y_m"] / b["miac_y_m"] if b["miac_y_m"] > 0 else math.nan}


def table_markdown(tf: float, results: dict[str, dict[str, float]], diverged: dict[str, float | None]) -> str:
    pub = PUBLISHED
    lines = [
        f"# Table 3 reproduced (paper scenario, t_f = {tf:g} s)",
        "",
        "| controller | MIAC x_e [m] | MIAC y_e [m] | max error after steady time [m] | saturated fraction | published MIAC x_e / y_e |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        p = pub.get(name)
        ptxt = f"{p['miac_x_m']} / {p['miac_y_m']}" if isinstance(p, dict) and "miac_x_m" in p else "-"
        note = f" (diverged at {diverged[name]:.1f} s)" if diverged.get(name) else ""
        lines.append(f"| `{name}`{note} | {r['miac_x_m']:.3f} | {r['miac_y_m']:.3f} | {r['steady_max_error_m']:.3f} | "
                     f"{r['saturated_fraction']:.4f} | {ptxt} |")
    rt = ratios(results)
    if rt:
        lines += ["", f"Ratio asmc / smc_baseline: x {100 * rt['x']:.1f} %, y {100 * rt['y']:.1f} % "
                      f"(published: {100 * PUBLISHED['ratio_asmc_to_baseline']['x']:.2f} %, "
                      f"{100 * PUBLISHED['ratio_asmc_to_baseline']['y']:.2f} %)."]
    lines += ["", "Controllers:"] + [f"- `{n}`: {DESCRIPTIONS[n]}" + (f" (on `{VESSEL_OF[n]}`: its thrusters)"
                                                                     if n in VESSEL_OF else "") for n in results]
    lines += ["", "The published baseline is (Zhu et al., 2012), whose law is not available; `smc_baseline` is a "
                  "reconstruction (docs/controller.md). MIAC is eq (53) over [0, t_f]. The paper's setting: "
                  f"`{SCENARIO}` (full-state feedback, the ideal actuator)."]
    return "\n".join(lines) + "\n"


def table(both, tf: float, progress: bool = True) -> tuple[dict, dict[str, RunLog]]:
    """``table3.json``'s document and each controller's log: the scenario ``both`` (composed)
    run in process for ``t_f = tf`` by every registered controller (``VESSEL_OF``'s on their
    vessel; a progress line each on stderr unless ``progress`` is False)."""
    sc = both.scenario
    scenarios = {name: compose(sc.with_overrides(vessel=load_vessel(VESSEL_OF[name]))) if name in VESSEL_OF else both
                 for name in NAMES}
    steady = metrics.steady_start(sc.steady_after_s, tf)
    logs: dict[str, RunLog] = {}
    results: dict[str, dict[str, float]] = {}
    diverged: dict[str, float | None] = {}
    for name in NAMES:
        run = scenarios[name]
        ctrl = WatchedController(run.autopilot.make_controller(name))
        bar = RunProgress(tf, f"  {name:<15}") if progress else None
        try:
            log = run_inprocess(run, ctrl, t_final_s=tf,
                                progress=(lambda t: bar.update(t, ctrl.error_m)) if bar is not None else None)
        finally:
            if bar is not None:
                bar.close()
        logs[name] = log
        results[name] = log.summary(steady)
        diverged[name] = log.diverged_at_s
    doc = {
        "t_final_s": tf,
        "scenario": sc.name,
        "control_rate_hz": sc.control_rate_hz,
        "steady_after_s": steady,
        "controllers": {n: dict(r, description=DESCRIPTIONS[n], diverged_at_s=diverged[n]) for n, r in results.items()},
        "ratios_asmc_to_smc_baseline": ratios(results),
        "published": PUBLISHED,
    }
    return doc, logs


def main(args: argparse.Namespace) -> int:
    both = compose(load_scenario(args.scenario))
    sc = both.scenario
    tf = sc.run_length_s(args.tf)
    out: Path = check_out_folder(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"usv reproduce: {sc.description} (t_f = {tf:g} s, {sc.control_rate_hz:g} Hz) -> {out}", file=sys.stderr)
    doc, logs = table(both, tf)
    json_files.write(out / "table3.json", doc)
    md = table_markdown(tf, {n: r for n, r in doc["controllers"].items()},
                        {n: r["diverged_at_s"] for n, r in doc["controllers"].items()})
    (out / "table3.md").write_text(md)
    print(md)
    if not args.no_figures:
        from tools.figures import write_figures

        paths = write_figures(logs, out, both.autopilot.view.force_box)
        print(f"figures: {', '.join(p.name for p in paths)}", file=sys.stderr)
    return 0
