"""What ``usv trials`` writes: ``trials.json``, one PNG per manoeuvre (track, heading, yaw
rate and the manoeuvre's own fourth panel), a Rerun recording (``trials.rrd``) and the
printed summary. Keys and layout: docs/trials.md."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless, as tools/figures.py

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from core.recording import PATHS, ned_to_map  # noqa: E402
from core.recording_sink import RecordingConfig, RecordingSink  # noqa: E402
from drivers import json_files  # noqa: E402

from .suite import Trials  # noqa: E402

MAX_POINTS = 3000  # per line of a figure (smooth signals: a stride keeps their shape)
GAP_S = 5.0  # recording: simulated seconds between two manoeuvres on the sim_time timeline


def write_json(trials: Trials, path: Path) -> dict:
    data = trials.as_dict()
    path.write_text(json_files.dumps(data, indent=1) + "\n")
    return data


def figure(title: str, key: str, trace: dict, trials: Trials) -> Figure:
    """Track (along the original course up, to starboard across), heading change and yaw
    rate against time, and a fourth panel: the spiral's curve, the stopping speed or the
    differential."""
    stride = max(1, len(trace["t_s"]) // MAX_POINTS)
    trace = {k: v[::stride] for k, v in trace.items()}
    fig = Figure(figsize=(10.0, 7.5), dpi=100)
    fig.suptitle(f"{trials.header['vessel']}: {title}")
    ax = fig.subplots(2, 2)
    t = trace["t_s"]
    a = ax[0, 0]
    a.plot(trace["lateral_m"], trace["along_m"], color="tab:blue")
    a.plot([0.0], [0.0], "ko", ms=4)
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("transfer, to starboard [m]")
    a.set_ylabel("advance, along the original course [m]")
    a.set_title("track")
    a.grid(True, alpha=0.3)
    b = ax[0, 1]
    b.plot(t, trace["heading_change_deg"], color="tab:green")
    b.set_xlabel("t [s]")
    b.set_ylabel("heading change [deg]")
    b.grid(True, alpha=0.3)
    c = ax[1, 0]
    c.plot(t, trace["r_degps"], color="tab:red")
    c.set_xlabel("t [s]")
    c.set_ylabel("yaw rate [deg/s]")
    c.grid(True, alpha=0.3)
    d = ax[1, 1]
    if key == "reverse_spiral":
        for sweep, style in (("down", "o-"), ("up", "s--")):
            pts = [p for p in trials.spiral.points if p.sweep == sweep]
            d.plot(
                [p.differential for p in pts],
                [p.yaw_rate_degps for p in pts],
                style,
                ms=4,
                label=f"sweep {sweep}",
            )
        d.set_xlabel("differential delta")
        d.set_ylabel("steady yaw rate [deg/s]")
        d.set_title(f"hysteresis width {trials.spiral.hysteresis_width:.3f}")
        d.legend()
    elif key == "stopping":
        d.plot(t, trace["u_mps"], color="tab:purple")
        d.set_xlabel("t [s]")
        d.set_ylabel("surge speed [m/s]")
    else:
        d.plot(t, trace["delta"], color="tab:orange")
        d.set_xlabel("t [s]")
        d.set_ylabel("differential delta")
    d.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def write_figures(trials: Trials, out_dir: Path) -> list[Path]:
    paths = []
    for key, title, trace in trials.manoeuvres():
        p = out_dir / f"{key}.png"
        figure(title, key, trace.arrays(), trials).savefig(p)
        paths.append(p)
    return paths


def write_recording(trials: Trials, path: Path) -> None:
    """The manoeuvres one after another on ``sim_time`` (``GAP_S`` apart): each one's track
    (static, in the map frame, from the order's position), heading change, yaw rate and
    differential under ``PATHS.trial(key, ...)``, an event at each order, the IMO lines as
    events and ``trials.json`` as a document."""
    vessel = trials.header["vessel"]
    cfg = RecordingConfig(
        path=path,
        process="trials",
        blueprint=False,
        write_footer=True,
        meta_extra={"vessel": vessel, "source": trials.header.get("source")},
    )
    with RecordingSink(cfg) as sink:
        t0 = 0.0
        for key, title, trace in trials.manoeuvres():
            a = trace.arrays()
            sink.set_time(t0)
            sink.event(f"{title}: order")
            sink.line_strips(
                PATHS.trial(key, "track"),
                [ned_to_map(np.column_stack([a["along_m"], a["lateral_m"]]))],
                static=True,
            )
            table = sink.series(
                [
                    PATHS.trial(key, "heading_change_deg"),
                    PATHS.trial(key, "yaw_rate_degps"),
                    PATHS.trial(key, "differential"),
                ]
            )
            stride = max(1, len(a["t_s"]) // 4000)
            for i in range(0, len(a["t_s"]), stride):
                sink.set_time(t0 + a["t_s"][i])
                table.append((a["heading_change_deg"][i], a["r_degps"][i], a["delta"][i]))
            t0 += float(a["t_s"][-1]) + GAP_S
        sink.set_time(t0)
        for c in trials.criteria:
            sink.event(f"IMO {c.line()}", level="INFO" if c.passed else "WARN")
        sink.document(PATHS.trial("summary", "trials_json"), json_files.dumps(trials.as_dict(), indent=1))


def summary_lines(trials: Trials) -> list[str]:
    """The printed summary: the figures of each manoeuvre and the IMO lines."""
    h = trials.header
    ap = h["approach"]
    out = [
        f"{h['vessel']} ({h.get('source', '')}, {h.get('environment', '')}, dt {h.get('dt_s', 0):g} s): "
        f"approach {ap['speed_mps']:.3f} m/s at n = {ap['propeller_speed_radps']:.2f} rad/s",
        "turning circles (delta, advance, transfer, tactical diameter, steady diameter [m], speed loss):",
    ]
    for t in trials.turning:
        out.append(
            f"  {t.side:9s} {t.differential:+.2f}  {_f(t.advance_m)} {_f(t.transfer_m)} "
            f"{_f(t.tactical_diameter_m)} {_f(t.steady_diameter_m)}  {_f(t.speed_loss, 3)}"
        )
    out.append("pull-out (yaw rate at release -> after 60 s [deg/s]):")
    for p in trials.pull_outs:
        out.append(
            f"  {p.side:9s} {p.differential:+.2f}  {p.yaw_rate_at_release_degps:+.2f} -> "
            f"{p.residual_yaw_rate_degps:+.2f}"
        )
    out.append("zig-zag (first, second overshoot [deg], initial turning time [s], period [s]):")
    for z in trials.zigzags:
        out.append(
            f"  {z.angle_deg:g}/{z.angle_deg:g}  {_f(z.first_overshoot_deg)} {_f(z.second_overshoot_deg)} "
            f"{_f(z.initial_turning_time_s)} {_f(z.period_s)}"
        )
    out.append(
        f"reverse spiral: {len(trials.spiral.points)} points, hysteresis width "
        f"{trials.spiral.hysteresis_width:.3f} in delta"
    )
    s = trials.stop
    out.append(
        f"stopping: head reach {_f(s.head_reach_m)} m, track reach {_f(s.track_reach_m)} m, "
        f"time {_f(s.time_to_stop_s)} s"
    )
    if trials.criteria:
        out.append("IMO MSC.137(76):")
        out += [f"  {c.line()}" for c in trials.criteria]
    else:
        out.append("IMO MSC.137(76): not judged (the vessel file gives no [hull] length_m)")
    return out


def _f(v, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"
