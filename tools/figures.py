"""PNG figures matching Figures 3-10 of Qiu et al. 2019 (Section 5), for ``usv reproduce``.

One function per paper figure, each taking the run logs keyed by controller name and
returning a matplotlib figure; :func:`write_figures` saves them all as
``figNN_<what>.png``. Headless: the Agg backend is selected on import and figures are
created with :class:`matplotlib.figure.Figure` directly (no pyplot, no window, nothing
kept alive after saving).

Conventions: NED frame, so the plane is drawn with east (``y``) across and north (``x``)
up; the reference is black and dashed; every controller keeps its colour in every
figure. A controller whose signal is all-NaN in a figure (e.g. the sliding-mode
baseline has no disturbance estimate) is left out of that panel.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")  # headless: must precede any pyplot import anywhere in the process

import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from core.interface import ForceBox  # noqa: E402
from tools.inprocess import RunLog  # noqa: E402

FIGSIZE_IN = (9.0, 6.0)
DPI = 110
MAX_POINTS = 6000  # per line; longer series are decimated keeping each bucket's min and max

_KNOWN = {  # name -> (colour, legend label)
    "asmc": ("tab:blue", "ASMC (paper)"),
    "asmc_corrected": ("tab:green", "ASMC (corrected)"),
    "smc_baseline": ("tab:red", "SMC baseline"),
    "los_pid": ("tab:orange", "LOS + PID"),
}
_SPARE = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")
REF_STYLE = dict(color="black", ls="--", lw=1.2)


def colour(name: str, names: list[str]) -> str:
    """A controller's colour: fixed for the known names, else a spare one by position."""
    if name in _KNOWN:
        return _KNOWN[name][0]
    others = [n for n in names if n not in _KNOWN]
    return _SPARE[others.index(name) % len(_SPARE)] if name in others else _SPARE[0]


def label(name: str, log: RunLog) -> str:
    text = _KNOWN.get(name, (None, name))[1]
    return text if log.diverged_at_s is None else f"{text} (diverged at {log.diverged_at_s:.1f} s)"


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ~``max_points`` samples; each bucket keeps its min and max, so chattering
    and spikes stay visible (a plain stride would alias them away)."""
    n = t.size
    if n <= max_points:
        return t, y
    k = int(np.ceil(2 * n / max_points))
    m = (n // k) * k
    tb, yb = t[:m].reshape(-1, k), y[:m].reshape(-1, k)
    finite = np.isfinite(yb)
    i_lo = np.argmin(np.where(finite, yb, np.inf), axis=1)
    i_hi = np.argmax(np.where(finite, yb, -np.inf), axis=1)
    first, second = np.minimum(i_lo, i_hi), np.maximum(i_lo, i_hi)
    idx = np.stack([first, second], axis=1)
    td = np.take_along_axis(tb, idx, axis=1).ravel()
    yd = np.take_along_axis(yb, idx, axis=1).ravel()
    return np.concatenate([td, t[m:]]), np.concatenate([yd, y[m:]])


def plot_series(ax: Axes, t: np.ndarray, y: np.ndarray, **kw) -> None:
    """``ax.plot`` of a (decimated) time series."""
    td, yd = decimate(np.asarray(t, float), np.asarray(y, float))
    ax.plot(td, yd, **kw)


def _legend(ax: Axes) -> None:
    """Legend outside the panel, to the right: it never hides a curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)


def _has(y: np.ndarray) -> bool:
    return bool(np.any(np.isfinite(y)))


def _new(rows: int = 1, title: str = "") -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
    axes = list(np.atleast_1d(fig.subplots(rows, 1, sharex=True)))
    if title:
        fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    return fig, axes


def _ref_log(logs: dict[str, RunLog]) -> RunLog:
    """The longest log: its reference covers every other run's time span."""
    return max(logs.values(), key=lambda lg: lg.t_s.size)


def _error(log: RunLog, name: str, col: int) -> np.ndarray:
    """Tracking error ``x - x_d`` (col 0) or ``y - y_d`` (col 1): the logged signal, or
    from state and reference for a controller that does not report it."""
    sig = log.signals.get(name)
    return sig if sig is not None and _has(sig) else log.state[:, col] - log.ref[:, col]


def _signal_panels(logs: dict[str, RunLog], keys: list[tuple[str, str]], title: str,
                   zero_line: bool = False) -> Figure:
    """One panel per ``(signal, y label)``; controllers lacking a signal are skipped."""
    fig, axes = _new(len(keys), title)
    names = list(logs)
    for ax, (key, ylabel) in zip(axes, keys):
        drawn = False
        for name, lg in logs.items():
            y = lg.signals.get(key)
            if y is None or not _has(y):
                continue
            plot_series(ax, lg.t_s, y, color=colour(name, names), lw=1.1, label=label(name, lg))
            drawn = True
        if zero_line:
            ax.axhline(0.0, color="black", lw=0.6, alpha=0.5)
        ax.set_ylabel(ylabel)
        if drawn:
            _legend(ax)
        else:
            ax.text(0.5, 0.5, "no controller reports this signal", transform=ax.transAxes,
                    ha="center", va="center", color="gray")
    return fig


def fig_trajectory(logs: dict[str, RunLog]) -> Figure:
    """Fig 3: the paths in the plane, east across, north up, reference dashed."""
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
    ax = fig.subplots()
    names = list(logs)
    ref = _ref_log(logs).ref
    ax.plot(ref[:, 1], ref[:, 0], label="reference", zorder=3, **REF_STYLE)
    ax.plot(ref[0, 1], ref[0, 0], "o", mfc="none", color="black", ms=8, label="reference start", zorder=3)
    i = ref.shape[0] // 12  # an arrowhead on the reference: its direction of travel
    k = min(ref.shape[0] - 1, i + max(1, ref.shape[0] // 500))
    ax.annotate("", xy=(ref[k, 1], ref[k, 0]), xytext=(ref[i, 1], ref[i, 0]), zorder=3,
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.2))
    for name, lg in logs.items():
        c = colour(name, names)
        # a path: the same samples for north and east (decimate() picks per signal)
        idx = np.unique(np.r_[np.arange(0, len(lg.t_s), max(1, len(lg.t_s) // MAX_POINTS)), len(lg.t_s) - 1])
        ax.plot(lg.state[idx, 1], lg.state[idx, 0], color=c, lw=1.2, label=label(name, lg))
    starts = {tuple(lg.state[0, :2]) for lg in logs.values()}
    for i, (x0, y0) in enumerate(starts):
        ax.plot(y0, x0, "k^", ms=8, label="vessel start" if i == 0 else None)
    # keep the view on the reference even if a run diverged far away
    lo, hi = np.nanmin(ref[:, :2], axis=0), np.nanmax(ref[:, :2], axis=0)
    pad = 0.15 * max(float(np.max(hi - lo)), 1.0)
    allx = np.concatenate([lg.state[:, 0] for lg in logs.values()])
    ally = np.concatenate([lg.state[:, 1] for lg in logs.values()])
    span = 2.0 * max(float(np.max(hi - lo)), 1.0)
    ax.set_xlim(max(np.nanmin(ally), lo[1] - span) - pad, min(np.nanmax(ally), hi[1] + span) + pad)
    ax.set_ylim(max(np.nanmin(allx), lo[0] - span) - pad, min(np.nanmax(allx), hi[0] + span) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_title("Fig 3: trajectory tracking in the plane (NED)")
    ax.grid(True, alpha=0.3)
    _legend(ax)
    return fig


def fig_position(logs: dict[str, RunLog]) -> Figure:
    """Fig 4: x and y against time, with the reference."""
    fig, axes = _new(2, "Fig 4: position tracking")
    names = list(logs)
    ref = _ref_log(logs)
    for ax, col, what in zip(axes, (0, 1), ("north x [m]", "east y [m]")):
        plot_series(ax, ref.t_s, ref.ref[:, col], label="reference", **REF_STYLE)
        for name, lg in logs.items():
            plot_series(ax, lg.t_s, lg.state[:, col], color=colour(name, names), lw=1.1, label=label(name, lg))
        ax.set_ylabel(what)
        _legend(ax)
    return fig


def fig_tracking_errors(logs: dict[str, RunLog]) -> Figure:
    """Fig 5: x_e = x - x_d and y_e = y - y_d (from state and reference where a
    controller does not log them)."""
    fig, axes = _new(2, "Fig 5: tracking errors")
    names = list(logs)
    for ax, col, key, what in zip(axes, (0, 1), ("x_e_m", "y_e_m"), ("$x_e = x - x_d$ [m]", "$y_e = y - y_d$ [m]")):
        for name, lg in logs.items():
            plot_series(ax, lg.t_s, _error(lg, key, col), color=colour(name, names), lw=1.1, label=label(name, lg))
        ax.axhline(0.0, color="black", lw=0.6, alpha=0.5)
        ax.set_ylabel(what)
        _legend(ax)
    return fig


def fig_velocity_errors(logs: dict[str, RunLog]) -> Figure:
    """Fig 6: u_e = u - alpha_u and v_e = v - alpha_v."""
    return _signal_panels(logs, [("u_e_mps", r"$u_e = u - \alpha_u$ [m/s]"),
                                 ("v_e_mps", r"$v_e = v - \alpha_v$ [m/s]")],
                          "Fig 6: velocity errors", zero_line=True)


def fig_control_inputs(logs: dict[str, RunLog], box: ForceBox) -> Figure:
    """Fig 7: tau_u and tau_r, saturated solid, commanded thin, limits dashed; the y-axis
    is clipped around the limits (the commanded force can be huge at the first step)."""
    fig, axes = _new(2, "Fig 7: control inputs (solid: applied, thin: commanded)")
    names = list(logs)
    panels = (("tau_u_N", "tau_cu_N", box.tau_u_min_N, box.tau_u_max_N, r"surge force $\tau_u$ [N]"),
              ("tau_r_Nm", "tau_cr_Nm", box.tau_r_min_Nm, box.tau_r_max_Nm, r"yaw moment $\tau_r$ [N m]"))
    for ax, (sat, cmd, lo, hi, what) in zip(axes, panels):
        for name, lg in logs.items():
            c = colour(name, names)
            if cmd in lg.signals and _has(lg.signals[cmd]):
                plot_series(ax, lg.t_s, lg.signals[cmd], color=c, lw=0.6, alpha=0.35)
            if sat in lg.signals and _has(lg.signals[sat]):
                plot_series(ax, lg.t_s, lg.signals[sat], color=c, lw=1.1, label=label(name, lg))
        ax.axhline(hi, color="black", ls="--", lw=1.0, label="limits")
        ax.axhline(lo, color="black", ls="--", lw=1.0)
        margin = 0.25 * (hi - lo)
        ax.set_ylim(lo - margin, hi + margin)
        ax.set_ylabel(what)
        _legend(ax)
    return fig


def fig_disturbances(logs: dict[str, RunLog]) -> Figure:
    """Fig 8: the adaptive bound estimates du_hat, dr_hat against the true disturbance
    d_u, d_r (body frame) and its bound ``max |d|`` over the run (dotted)."""
    fig, axes = _new(2, "Fig 8: disturbances and their bound estimates")
    names = list(logs)
    ref = _ref_log(logs)
    # the true disturbance is drawn once if every run saw the same one, else per run
    same = all(lg.disturbance.shape == ref.disturbance.shape
               and np.allclose(lg.disturbance, ref.disturbance, equal_nan=True) for lg in logs.values())
    panels = ((0, "du_hat_N", "d_u", "surge [N]"), (2, "dr_hat_Nm", "d_r", "yaw [N m]"))
    for ax, (col, key, sym, what) in zip(axes, panels):
        for name, lg in (([("", ref)]) if same else logs.items()):
            c = "black" if same else colour(name, names)
            sfx = "" if same else f" ({label(name, lg)})"
            plot_series(ax, lg.t_s, lg.disturbance[:, col], color=c, lw=0.8, alpha=0.7,
                        label=f"true ${sym}$" + sfx)
            ax.axhline(float(np.nanmax(np.abs(lg.disturbance[:, col]))), color=c, lw=1.0, ls=":",
                       label=f"true bound max$|{sym}|$" + sfx)
        for name, lg in logs.items():
            y = lg.signals.get(key)
            if y is not None and _has(y):
                plot_series(ax, lg.t_s, y, color=colour(name, names), lw=1.3,
                            label=rf"$\hat{{{sym}}}$ {label(name, lg)}")
        ax.axhline(0.0, color="black", lw=0.6, alpha=0.5)
        ax.set_ylabel(what)
        _legend(ax)
    return fig


def fig_nn_terms(logs: dict[str, RunLog]) -> Figure:
    """Fig 9: the neural-network terms of the surge law (21) and the yaw law (33)."""
    return _signal_panels(logs, [("nn_u_N", r"surge NN term $s_1\hat\theta_1\Theta^T\Theta/2$ [N]"),
                                 ("nn_r", "yaw NN term $s_2\\hat\\theta_2\\Theta^T\\Theta/2$\n"
                                          r"[N m$\cdot$m/s], enters $\tau_r$ / $\alpha_u$")],
                          "Fig 9: neural-network approximation terms", zero_line=True)


def fig_alpha_u(logs: dict[str, RunLog]) -> Figure:
    """Fig 10: the virtual surge-velocity law alpha_u (9)."""
    return _signal_panels(logs, [("alpha_u_mps", r"virtual control $\alpha_u$ [m/s]")],
                          r"Fig 10: virtual control law $\alpha_u$", zero_line=True)


FIGURES: tuple[tuple[str, Callable[..., Figure]], ...] = (
    ("fig03_trajectory.png", fig_trajectory),
    ("fig04_position.png", fig_position),
    ("fig05_tracking_errors.png", fig_tracking_errors),
    ("fig06_velocity_errors.png", fig_velocity_errors),
    ("fig07_control_inputs.png", fig_control_inputs),
    ("fig08_disturbances.png", fig_disturbances),
    ("fig09_nn_terms.png", fig_nn_terms),
    ("fig10_alpha_u.png", fig_alpha_u),
)


def write_figures(logs: dict[str, RunLog], out_dir: Path, box: ForceBox,
                  published_note: str | None = None) -> list[Path]:
    """Write the eight figures into ``out_dir`` (created if missing) and return their
    paths, in paper order. ``published_note`` (e.g. the published Table 3 values) is
    printed small at the foot of every figure."""
    if not logs:
        raise ValueError("write_figures needs at least one run log")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fname, make in FIGURES:
        fig = make(logs, box) if make is fig_control_inputs else make(logs)
        if published_note:
            fig.text(0.01, 0.005, published_note, fontsize=7, color="dimgray", ha="left", va="bottom")
            fig.tight_layout(rect=(0, 0.03, 1, 1))
        else:
            fig.tight_layout()
        path = out_dir / fname
        fig.savefig(path, dpi=DPI)
        fig.clear()
        paths.append(path)
    return paths
