"""What a sweep reports: per-controller statistics of each metric and the fraction of
cases meeting the threshold (``sweep.json``), a heatmap per controller and metric for a
two-key grid, a histogram per controller and metric for Monte Carlo. Figures are drawn
headless (Agg, :class:`matplotlib.figure.Figure`, nothing kept after saving)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .grid import METRICS, Threshold

#: unit of a key by its name's suffix (the project's naming rule)
_UNITS = (("_mps2", "m/s²"), ("_mps", "m/s"), ("_radps", "rad/s"), ("_rad", "rad"), ("_deg", "deg"),
          ("_hz", "Hz"), ("_Nm", "N m"), ("_N", "N"), ("_m", "m"), ("_s", "s"), ("_fraction", "-"))
DPI = 110


def label(key: str) -> str:
    """``trajectory.radius_m`` -> ``trajectory.radius_m [m]`` (no unit, no bracket)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return f"{key} [{unit}]"
    return key


def stats(values: Iterable[float]) -> dict[str, float] | None:
    """Mean, p50, p95 and max of the finite values (``None`` if there are none)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not v.size:
        return None
    return {"mean": float(v.mean()), "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)),
            "max": float(v.max())}


def counts(rows: list[dict], total: int) -> dict[str, int]:
    by = {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "diverged")}
    return {"cases": total, "done": len(rows), **by, "missing": total - len(rows)}


def per_controller(rows: list[dict], controllers: list[str], threshold: Threshold) -> dict[str, Any]:
    """Per controller: counts, each metric's statistics over its ``ok`` cases, and the
    fraction of its recorded cases meeting ``threshold`` (a failed or diverged one does not)."""
    out: dict[str, Any] = {}
    for ctrl in controllers:
        mine = [r for r in rows if r["controller"] == ctrl]
        ok = [r for r in mine if r["status"] == "ok"]
        out[ctrl] = {"done": len(mine), "ok": len(ok),
                     **{m: stats(r[m] for r in ok) for m in METRICS},
                     "threshold_fraction": (sum(threshold.met(r) for r in mine) / len(mine)) if mine else None}
    return out


def _figure(size=(7.0, 5.2)):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(figsize=size, dpi=DPI)


def heatmap(path: Path, rows: list[dict], x_key: str, x_values: list, y_key: str, y_values: list,
            controller: str, metric: str) -> None:
    """Each cell the mean of ``metric`` over the cell's ok cases, annotated (or its status)."""
    from matplotlib.colors import LogNorm

    grid = np.full((len(y_values), len(x_values)), np.nan)
    notes = [["" for _ in x_values] for _ in y_values]
    for j, yv in enumerate(y_values):
        for i, xv in enumerate(x_values):
            cell = [r for r in rows if r["controller"] == controller and r[x_key] == xv and r[y_key] == yv]
            vals = [r[metric] for r in cell if r["status"] == "ok" and math.isfinite(r[metric])]
            if vals:
                grid[j, i] = float(np.mean(vals))
                notes[j][i] = f"{grid[j, i]:.3g}"
            else:
                notes[j][i] = "/".join(sorted({r["status"] for r in cell})) or "none"
    fig = _figure()
    ax = fig.add_subplot()
    finite = grid[np.isfinite(grid)]
    norm = None
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 100:
        norm = LogNorm(finite.min(), finite.max())
    im = ax.imshow(grid, origin="lower", cmap="viridis", norm=norm, aspect="auto")
    fig.colorbar(im, ax=ax, label=label(metric))
    ax.set_xticks(range(len(x_values)), [str(v) for v in x_values])
    ax.set_yticks(range(len(y_values)), [str(v) for v in y_values])
    ax.set_xlabel(label(x_key))
    ax.set_ylabel(label(y_key))
    ax.set_title(f"{controller}: {metric}" + (" (mean over samples)" if any("sample" in r for r in rows) else ""))
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    for j in range(len(y_values)):
        for i in range(len(x_values)):
            v = grid[j, i]
            frac = 0.5 if not math.isfinite(v) or hi == lo else (
                (math.log(v / lo) / math.log(hi / lo)) if norm is not None else (v - lo) / (hi - lo))
            ax.text(i, j, notes[j][i], ha="center", va="center", fontsize=9,
                    color="black" if frac > 0.6 else "white")
    fig.tight_layout()
    fig.savefig(path)


def histogram(path: Path, rows: list[dict], controller: str, metric: str, threshold: Threshold) -> bool:
    """The distribution of ``metric`` over the controller's ok cases (False if none)."""
    vals = [r[metric] for r in rows if r["controller"] == controller and r["status"] == "ok" and math.isfinite(r[metric])]
    if not vals:
        return False
    s = stats(vals)
    fig = _figure((7.0, 4.5))
    ax = fig.add_subplot()
    ax.hist(vals, bins=min(50, max(5, int(math.sqrt(len(vals))) * 2)), color="tab:blue", alpha=0.8)
    if threshold.metric == metric:
        ax.axvline(threshold.value, color="tab:red", ls="--", label=f"threshold {threshold}")
        ax.legend()
    ax.set_xlabel(label(metric))
    ax.set_ylabel("cases")
    ax.set_title(f"{controller}: {metric}, {len(vals)} cases, mean {s['mean']:.3g}, p95 {s['p95']:.3g}, max {s['max']:.3g}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    return True


def figures(out: Path, rows: list[dict], axes: dict[str, list], controllers: list[str], monte_carlo: bool,
            threshold: Threshold) -> list[Path]:
    """The heatmaps (exactly two ``--set`` keys with several values) and the histograms
    (Monte Carlo) of a sweep; the paths written."""
    paths: list[Path] = []
    two = [k for k, v in axes.items() if len(v) > 1]
    for ctrl in controllers:
        for metric in METRICS:
            if len(two) == 2:
                p = out / f"heatmap_{ctrl}_{metric}.png"
                heatmap(p, rows, two[0], axes[two[0]], two[1], axes[two[1]], ctrl, metric)
                paths.append(p)
            if monte_carlo:
                p = out / f"histogram_{ctrl}_{metric}.png"
                if histogram(p, rows, ctrl, metric, threshold):
                    paths.append(p)
    return paths
