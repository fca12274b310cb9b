"""A case: the scenario's raw data with the sweep's dotted-key overrides applied, hashed
into ``case_id``; :func:`run_case` runs one in process and returns its row.

The scenario module's two halves are imported here only (``read_scenario_data``,
``scenario_from_data``): the rest of the package takes them from this module. A case's
scenario is composed for both processes (``tools.compose``), which checks every table.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from tools.inprocess import run_inprocess
from core.scenario import DEFAULT_SCENARIO, ScenarioError, read_scenario_data, scenario_from_data  # noqa: F401 (the one import point)
from tools.compose import Composed, compose

from .grid import FLIGHT_METRICS, METRICS, TRUTH_METRICS, Axis, Distribution, SweepError, environment_seeds

STATUSES = ("ok", "diverged", "failed")


@dataclass(frozen=True)
class Case:
    """One run of a sweep: ``params`` are its row's key columns (swept and varied keys,
    ``seed`` and ``sample`` for Monte Carlo), ``data`` its complete scenario."""

    case_id: str
    params: dict[str, Any]
    controller: str
    data: dict[str, Any] = field(repr=False)
    src: str = ""
    base_dir: str | None = None


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """``data[a][b][c] = value`` for ``key = "a.b.c"``; missing tables are created."""
    *tables, last = key.split(".")
    node = data
    for i, name in enumerate(tables):
        node = node.setdefault(name, {})
        if not isinstance(node, dict):
            raise SweepError(f"{key}: {'.'.join(tables[: i + 1])} is a value, not a table")
    node[last] = value


def case_id(data: dict[str, Any]) -> str:
    """A hash of the complete scenario data (canonical JSON: sorted keys, exact floats)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def build_cases(base: tuple[dict, str, Path | None], axes: Iterable[Axis], controllers: list[str],
                vary: Iterable[Distribution] = (), samples: int = 0, seed: int = 0,
                tf_s: float | None = None) -> list[Case]:
    """Every case of the grid (axes outer to inner, then controller, then sample), each
    distinct scenario once. Monte Carlo samples are shared by every grid point and
    controller; each draws its own environment ``seed`` unless ``seed`` is swept or varied."""
    data0, src, base_dir = base
    axes, vary = list(axes), list(vary)
    draws: list[dict[str, Any]] = [{}]
    if samples:
        cols = {d.key: d.draw(seed, samples) for d in vary}
        if "seed" not in cols and "seed" not in {a.key for a in axes}:
            cols["seed"] = environment_seeds(seed, samples)
        draws = [{"sample": i, **{k: v[i] for k, v in cols.items()}} for i in range(samples)]
    cases: dict[str, Case] = {}
    for point in itertools.product(*(a.values for a in axes)):
        for ctrl in controllers:
            for draw in draws:
                data = copy.deepcopy(data0)
                params = dict(zip((a.key for a in axes), point))
                params.update(draw)
                for key, value in params.items():
                    if key != "sample":
                        set_key(data, key, value)
                set_key(data, "controller.type", ctrl)
                if tf_s is not None:
                    data["t_final_s"] = tf_s
                cid = case_id(data)
                cases.setdefault(cid, Case(cid, params, ctrl, data, src, None if base_dir is None else str(base_dir)))
    return list(cases.values())


def check_cases(cases: list[Case], axis_keys: Iterable[str], vary: Iterable[Distribution] = ()) -> None:
    """Build the scenario of each grid point and controller (its first sample) and of each
    ``choice`` value: a field the loader refuses is a ``SweepError`` before any case runs
    (a later random draw the loader refuses fails that case only)."""
    axis_keys = list(axis_keys)
    choice_keys = [d.key for d in vary if d.kind == "choice"]
    todo = {(d.key, repr(v)) for d in vary if d.kind == "choice" for v in d.params}
    seen: set = set()
    for case in cases:
        point = (case.controller, *(repr(case.params[k]) for k in axis_keys))
        new = {(k, repr(case.params[k])) for k in choice_keys} & todo
        if point in seen and not new:
            continue
        seen.add(point)
        todo -= new
        try:
            scenario_of(case)
        except (ScenarioError, ValueError) as exc:
            raise SweepError(f"case {describe(case)}: {exc}") from None


def describe(case: Case) -> str:
    items = [f"{k}={v!r}" if isinstance(v, str) else f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
             for k, v in case.params.items()]
    return " ".join(items + [f"controller={case.controller}"])


def scenario_of(case: Case) -> Composed:
    """The case's scenario, composed for both processes (every table checked); a
    ``[hull_family]`` table is expanded into its generated hull first (``tools.hull_family``)."""
    return compose(build_scenario(case.data, case.src, None if case.base_dir is None else Path(case.base_dir)))


def build_scenario(data: dict[str, Any], src: str, base_dir: Path | None):
    """``scenario_from_data`` of a copy of ``data``, its ``[hull_family]`` expanded first."""
    data, vessel = copy.deepcopy(data), None
    if "hull_family" in data:
        from tools.hull_family import scenario_data

        try:
            data, vessel = scenario_data(data)
        except ValueError as exc:
            raise ScenarioError(f"{src}: {exc}") from None
    return scenario_from_data(data, src, base_dir, vessel=vessel)


_NO_FIGURES = {m: math.nan for m in (*METRICS, *TRUTH_METRICS, *FLIGHT_METRICS)}


def run_case(case: Case) -> dict[str, Any]:
    """Run one case in process (``tools/inprocess.py``, the one pipeline): the figures its
    ``usv run --lockstep`` writes to ``summary.json`` (the autopilot's, the truth's and how it
    was flown: ``flight``),
    status (``ok``, ``diverged``, ``failed``), a one-line message and ``wall_s``."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"case_id": case.case_id, **_NO_FIGURES, "status": "ok", "message": ""}
    try:
        log = run_inprocess(scenario_of(case))
        if log.diverged_at_s is not None:
            row.update(status="diverged", message=f"diverged at t={log.diverged_at_s:g} s")
        else:
            row.update({m: log.figures.get(m, math.nan) for m in METRICS})
            truth = log.figures.get("truth") or {}
            row.update({m: truth.get(m[len("truth_"):], math.nan) for m in TRUTH_METRICS})
            fl = log.figures.get("flight") or {}
            row.update({m: math.nan if fl.get(m) is None else float(fl[m]) for m in FLIGHT_METRICS})
    except Exception as exc:  # a case that raises is recorded; the sweep goes on
        row.update(_NO_FIGURES, status="failed", message=one_line(f"{type(exc).__name__}: {exc}"))
    row["wall_s"] = time.perf_counter() - t0
    return row


def failed_row(case: Case, message: str) -> dict[str, Any]:
    """The row of a case that never returned (its worker died)."""
    return {"case_id": case.case_id, **_NO_FIGURES, "status": "failed", "message": one_line(message),
            "wall_s": math.nan}


def one_line(text: str, limit: int = 300) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
