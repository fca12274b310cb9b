"""``usv review RECORDING [--plots DIR] [--json FILE] [--view | --web [WEB_PORT [GRPC_PORT]]]``: a verdict on a run.

Reads a recording written by ``usv run`` (``run.rrd``) back in Python without a viewer
(``tools.review_data``), prints a summary (MIAC, maximum and steady-state errors,
saturation time, events, failsafes, loop overruns), writes PNG plots with ``--plots``, a
JSON summary with ``--json``, opens the Rerun viewer with ``--view``, or serves the web viewer
with ``--web`` (until Ctrl-C; ``tools.web_viewer``) for a browser on this or another computer. A recording
from another application or schema version, or a truncated file, is refused with a clear
error (exit 2).

MIAC is eq (53) over the logged position errors ``/errors/x_e, /errors/y_e``. They are
logged at every control step with float64 values and 1 ns time stamps, so the figure
equals the ``summary.json`` of the same run to rounding (|difference| < 1e-9 m): the
logging rate is the control rate, there is nothing to interpolate. A SITL run's recording
also gives the same figures from the simulator's truth (``truth``: the boat's real position
minus the autopilot's reference, ``tools.truth``), and ``/meta/run`` how the run ended
(``status``: completed, failed or interrupted; the process that failed; exit codes).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

from core.recording import PATHS
from drivers import json_files
from core import metrics
from tools import truth
from tools.review_data import Recording, RecordingError, load_recording


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", type=Path, help="a .rrd written by usv run (run.rrd)")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write PNG plots here")
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the summary as JSON")
    p.add_argument("--view", action="store_true", help="open the Rerun viewer on the recording")
    p.add_argument("--web", nargs="*", default=None, metavar="PORT",
                   help="serve the recording in the Rerun web viewer (ports: WEB_PORT [GRPC_PORT], default 9090 9876) "
                        "and print its URL; until Ctrl-C")
    p.add_argument("--steady-after", type=float, default=None, metavar="SECONDS",
                   help="start of the steady state (default: the scenario's steady_after_s)")


def _series(rec: Recording, path: str) -> tuple[np.ndarray, np.ndarray]:
    s = rec.series.get(path)
    if s is None or len(s) == 0:
        raise RecordingError(f"{rec.path}: no samples of {path} (is this a usv run recording?)")
    return np.asarray(s.t, dtype=float), np.asarray(s.values, dtype=float)


def review(rec: Recording, steady_after_s: float | None = None) -> dict:
    """The summary of a run from its recording."""
    meta = rec.meta.get("autopilot", {})
    t, xe = _series(rec, PATHS.x_e)
    t_y, ye = _series(rec, PATHS.y_e)
    if t_y.shape != t.shape:
        raise RecordingError(f"{rec.path}: x_e and y_e have different samples")
    tf = float(t[-1])
    steady = metrics.steady_start(steady_after_s if steady_after_s is not None
                                  else float(meta.get("steady_after_s", tf)), tf)
    _, tcu = _series(rec, PATHS.tau_u_commanded)
    _, tu = _series(rec, PATHS.tau_u_applied)
    _, tcr = _series(rec, PATHS.tau_r_commanded)
    _, tr = _series(rec, PATHS.tau_r_applied)
    m = metrics.summary(t, xe, ye, tcu, tu, tcr, tr, steady)
    err = np.hypot(xe, ye)
    dt = float(np.median(np.diff(t))) if t.size > 1 else math.nan
    late = t >= steady
    events = [{"t_s": e.t_s, "level": e.level, "text": e.text} for e in rec.events]
    overruns = rec.series.get(PATHS.loop_overruns)
    run = rec.meta.get("run", {})
    return {
        "recording": str(rec.path),
        "recording_id": rec.recording_id,
        "complete": rec.complete,
        "status": run.get("status"),           # how usv run ended (None: a recording without /meta/run)
        "failed_process": run.get("failed_process"),
        "failure": run.get("failure"),
        "signal": run.get("signal"),
        "exit_codes": run.get("processes"),
        "scenario": meta.get("scenario"),
        "controller": meta.get("controller"),
        "mode": meta.get("mode"),
        "t_final_s": tf,
        "samples": int(t.size),
        "miac_x_m": m["miac_x_m"],
        "miac_y_m": m["miac_y_m"],
        "max_error_m": float(np.max(err)),
        "steady_after_s": steady,
        "steady_max_error_m": m["steady_max_error_m"],
        "steady_mean_error_m": float(np.mean(err[late])),
        "saturated_fraction": m["saturated_fraction"],
        "saturated_time_s": m["saturated_fraction"] * t.size * dt,
        "truth": truth.from_recording(rec, steady),   # the same figures from the SITL's truth
        "loop_overruns": int(overruns.values[-1]) if overruns is not None and len(overruns) else None,
        # the loop of usv run's autopilot: steps run and missed, each stage's cost [us]
        "loop": {k: (run.get("loop") or {}).get(k) for k in ("steps", "missed", "overruns", "stages_us")}
        if run.get("loop") else None,
        "flight": run.get("flight"),           # how it was flown (tools.flight), from usv run
        "failsafes": [e for e in events if "FAILSAFE" in e["text"]],
        "events": events,
    }


def print_summary(s: dict) -> None:
    print(f"{s['recording']}: {s['scenario']} / {s['controller']} ({s['mode']}), {s['t_final_s']:.1f} s, "
          f"{s['samples']} samples{'' if s['complete'] else ' (INCOMPLETE: a process did not close its recording)'}")
    print(f"  MIAC x_e {s['miac_x_m']:.3f} m, y_e {s['miac_y_m']:.3f} m (eq 53)")
    print(f"  max error {s['max_error_m']:.3f} m; after {s['steady_after_s']:g} s: max {s['steady_max_error_m']:.3f} m, "
          f"mean {s['steady_mean_error_m']:.3f} m")
    if s["status"] not in (None, "completed"):
        why = f": {s['failed_process'] or 'run'}: {s['failure']}" if s["failure"] else f" by {s['signal']}"
        print(f"  run {s['status'].upper()}{why}; exit codes {s['exit_codes']}")
    if (tr := s["truth"]) is not None:
        print(f"  truth (SITL): MIAC x_e {tr['miac_x_m']:.3f} m, y_e {tr['miac_y_m']:.3f} m; after "
              f"{s['steady_after_s']:g} s: max {tr['steady_max_error_m']:.3f} m")
    print(f"  saturated {100 * s['saturated_fraction']:.2f} % of steps ({s['saturated_time_s']:.2f} s)")
    if (fl := s.get("flight")) and "error" not in fl:
        wh = "-" if fl["energy_Wh"] is None else f"{fl['energy_Wh']:.2f} Wh"
        per_km = "" if fl["energy_Wh_per_km"] is None else f" ({fl['energy_Wh_per_km']:.1f} Wh/km)"
        r_max = fl.get("r_max_radps")
        print(f"  flown: max |r| {fl['max_abs_r_radps']:.3f} rad/s (r_max {r_max if r_max is not None else '-'}), "
              f"yaw-rate demand p99 {fl['yaw_rate_demand_p99_radps']:.3f} rad/s, yaw moment at its limit "
              f"{100 * fl['yaw_at_limit_fraction']:.1f} %, {fl['reversals_per_s']:.2f} reversals/s; energy {wh}{per_km}; "
              f"{'admissible' if fl['admissible'] else 'NOT admissible'}")
    print(f"  loop overruns {s['loop_overruns']}; failsafes {len(s['failsafes'])}")
    if (lp := s.get("loop")) is not None and lp.get("steps") is not None:
        missed = lp.get("missed") or 0
        due = lp["steps"] + missed
        print(f"  loop: {lp['steps']} control steps run, {missed} missed"
              + (f" ({100.0 * missed / due:.2f} %: the boat ran on held commands meanwhile)" if missed else ""))
        for proc, stages in (lp.get("stages_us") or {}).items():
            if stages:
                print(f"  {proc} stages p50/p99 [us]: " + ", ".join(
                    f"{n} {v['p50']:g}/{v['p99']:g}" for n, v in stages.items() if v.get("p50") is not None))
    for e in s["events"]:
        print(f"  t={e['t_s']:8.2f} s  {e['level']:<5} {e['text']}")


def write_plots(rec: Recording, out: Path) -> list[Path]:
    """Map, errors, forces, adaptive estimates vs true disturbances, thrusters, loop."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from tools.figures import plot_series

    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def panels(name: str, title: str, rows: list[tuple[str, list[tuple[str, str]]]]) -> None:
        fig = Figure(figsize=(9, 2.4 * len(rows) + 0.6), dpi=110)
        axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
        for ax, (ylabel, items) in zip(axes, rows):
            for path, label in items:
                s = rec.series.get(path)
                if s is not None and len(s):
                    plot_series(ax, np.asarray(s.t), np.asarray(s.values), label=label, lw=1.0)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("simulated time t [s]")
        fig.suptitle(title)
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path)
        written.append(path)

    # map
    fig = Figure(figsize=(7, 7), dpi=110)
    ax = fig.subplots()
    if PATHS.reference in rec.static:
        ref = rec.static[PATHS.reference].get("LineStrips2D:strips")
        if ref:
            xy = np.asarray(ref[0], dtype=float).reshape(-1, 2)
            ax.plot(xy[:, 0], -xy[:, 1], "k--", lw=1, label="reference")
    try:
        _, ne = rec.map_track()
        ax.plot(ne[:, 1], ne[:, 0], color="tab:blue", lw=1.2, label="boat (autopilot's estimate)")
        ax.plot(ne[0, 1], ne[0, 0], "k^", label="start")
    except KeyError:
        pass
    if PATHS.true_x in rec.series and PATHS.true_y in rec.series:
        ax.plot(rec.series[PATHS.true_y].values, rec.series[PATHS.true_x].values, color="tab:green", lw=0.8,
                label="boat (truth, SITL)")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("track (NED)")
    fig.tight_layout()
    fig.savefig(out / "map.png")
    written.append(out / "map.png")

    panels("errors", "tracking errors", [("x_e [m]", [(PATHS.x_e, "x_e")]), ("y_e [m]", [(PATHS.y_e, "y_e")]),
                                         ("velocity errors [m/s]", [(PATHS.u_e, "u_e"), (PATHS.v_e, "v_e")])])
    panels("forces", "commanded and applied forces", [
        ("tau_u [N]", [(PATHS.tau_u_commanded, "commanded"), (PATHS.tau_u_applied, "applied"),
                       (PATHS.tau_u_limit_max, "limit"), (PATHS.tau_u_limit_min, "")]),
        ("tau_r [N m]", [(PATHS.tau_r_commanded, "commanded"), (PATHS.tau_r_applied, "applied"),
                         (PATHS.tau_r_limit_max, "limit"), (PATHS.tau_r_limit_min, "")])])
    panels("adaptive", "adaptive estimates and the true disturbances (SITL)", [
        ("surge [N]", [(PATHS.du_hat, "d_u* estimate"), (PATHS.true_d_u, "true d_u")]),
        ("yaw [N m]", [(PATHS.dr_hat, "d_r* estimate"), (PATHS.true_d_r, "true d_r")]),
        ("MLP [-]", [(PATHS.theta1, "theta_1"), (PATHS.theta2, "theta_2")])])
    n = sum(1 for p in rec.series if p.startswith("/thrusters/") and p.endswith("/command"))
    panels("thrusters", "thrusters", [
        ("command [int14]", [(PATHS.thruster(i, "command"), f"ESC {i}") for i in range(n)]),
        ("ESC rpm", [(PATHS.thruster(i, "rpm"), f"ESC {i}") for i in range(n)]),
        ("thrust [N] (SITL)", [(PATHS.thruster(i, "thrust"), f"ESC {i}") for i in range(n)])])
    panels("loop", "control loop", [("period [s]", [(PATHS.loop_period, "period")]),
                                    ("navigation age [s]", [(PATHS.nav_age, "age")]),
                                    ("overruns", [(PATHS.loop_overruns, "overruns")])])
    return written


def main(args: argparse.Namespace) -> int:
    if args.web is not None:
        from tools.web_viewer import ports

        ports(args.web, "--web")   # a bad port: a one-line error before anything is read
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        rec = load_recording(args.recording)
    for w in caught:   # e.g. an incomplete recording: one line, not a warning's source excerpt
        print(f"usv review: warning: {w.message}", file=sys.stderr)
    try:
        s = review(rec, args.steady_after)
    except RecordingError:
        run = rec.meta.get("run", {})
        if run.get("status") in (None, "completed"):
            raise
        # a run that ended before its first control step reached the file: say how it ended
        print(f"{rec.path}: run {run['status'].upper()}: {run.get('failure') or run.get('signal')}; no control step "
              f"recorded (exit codes {run.get('processes')})")
        return 0
    print_summary(s)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        json_files.write(args.json, s)
    if args.plots is not None:
        paths = write_plots(rec, args.plots)
        print(f"plots: {', '.join(str(p) for p in paths)}", file=sys.stderr)
    if args.view:
        from drivers.rerun_sink import rerun_cli

        exe = rerun_cli()
        if exe is None:
            raise ValueError("--view needs the 'rerun' viewer next to this Python (pip install rerun-sdk)")
        subprocess.Popen([str(exe), str(args.recording)], start_new_session=True)
    if args.web is not None:
        from tools.web_viewer import serve

        import signal

        # SIGTERM/SIGHUP as Ctrl-C: the server stops with usv review, never left behind
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.default_int_handler)
        with serve([args.recording], args.web, "usv review") as server:
            try:
                server.wait()
            except KeyboardInterrupt:
                print("usv review: web viewer stopped", file=sys.stderr)
    return 0
