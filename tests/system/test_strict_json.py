"""Every JSON the project writes is strict JSON (RFC 8259: jq, JavaScript's JSON.parse): a figure
without a value is ``null``, never ``NaN`` (issue 19, item 2). Each writer's file is parsed
with a strict parser; a static check keeps new writers on ``drivers.json_files``."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from drivers import json_files
from tools.cli import main as usv

ROOT = Path(__file__).resolve().parents[2]
#: json.dump(s) calls that are not files of the project's, each with why
NOT_WRITTEN = {
    ("tools/campaign/cases.py", "a case's hash (never written)"),
    ("tools/campaign/cli.py", "a grid compared in memory"),
    ("tools/browser.py", "a DevTools message to Chromium"),
    ("tools/baselines.py", "one value shown in a difference line"),
    ("drivers/json_files.py", "the strict writer itself"),
}


def strict_load(path: Path):
    return json_files.loads_strict(path.read_text())


def test_every_json_writer_is_strict():
    """A ``json.dump``/``json.dumps`` in the packages passes ``allow_nan=False`` or is listed in
    NOT_WRITTEN; everything else writes through ``drivers.json_files``."""
    allowed = {f for f, _ in NOT_WRITTEN}
    offenders = []
    for package in ("autopilot", "sitl", "core", "tools", "drivers"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = str(path.relative_to(ROOT))
            for node in ast.walk(ast.parse(path.read_text())):
                if (
                    isinstance(node, ast.Call)
                    and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("dump", "dumps")
                    and getattr(node.func.value, "id", "") == "json"
                ):
                    strict_kw = any(
                        k.arg == "allow_nan" and getattr(k.value, "value", True) is False
                        for k in node.keywords
                    )
                    if not strict_kw and rel not in allowed:
                        offenders.append(f"{rel}:{node.lineno}")
    assert offenders == [], f"write JSON with drivers.json_files (NaN -> null): {offenders}"


def test_the_strict_writer_writes_null_for_what_has_no_value():
    doc = {
        "miac_x_m": math.nan,
        "inf": -math.inf,
        "n": np.int64(3),
        "x": np.float64(1.5),
        "a": np.array([1.0, np.nan]),
        "t": (1, 2),
        "p": Path("/tmp/x"),
        4: "int key",
    }
    text = json_files.dumps(doc)
    assert json_files.loads_strict(text) == {
        "miac_x_m": None,
        "inf": None,
        "n": 3,
        "x": 1.5,
        "a": [1.0, None],
        "t": [1, 2],
        "p": "/tmp/x",
        "4": "int key",
    }
    with pytest.raises(ValueError, match="not strict JSON: NaN"):
        json_files.loads_strict('{"a": NaN}')
    with pytest.raises(TypeError):
        json_files.dumps({"a": object()})


def test_a_summary_of_a_run_that_never_armed_has_null_figures(tmp_path):
    """The autopilot's figures of a run without one control step are NaN in memory; the file
    says null."""
    from core.metrics import TrackingMetrics
    from core.scenario import load_scenario
    from tools.run import Ending, summarize

    tracking = TrackingMetrics(100.0).summary()
    assert math.isnan(tracking["miac_x_m"])
    ap = {
        "controller": "los_pid",
        "mode": "lockstep",
        "tracking": tracking,
        "steady_after_s": 100.0,
        "loop": {},
        "latency_tick_to_can_s": {},
        "counters": {"failsafe_steps": 0},
        "failsafes": {},
        "mavlink": {},
        "can_decoder": {},
        "events": [],
        "t_last_s": 5.0,
    }
    json_files.write(tmp_path / "autopilot.json", ap)
    doc = summarize(tmp_path, load_scenario("otter_gcs"), {"autopilot": 0}, 5.0, Ending())
    json_files.write(tmp_path / "summary.json", doc)
    s = strict_load(tmp_path / "summary.json")
    assert (
        s["miac_x_m"] is None and s["steady_max_error_m"] is None and s["saturated_fraction"] == 0.0
    )


def test_reproduce_sweep_and_baselines_write_strict_json(tmp_path, capsys):
    assert usv(["reproduce", "--tf", "5", "--no-figures", "--out", str(tmp_path / "rep")]) == 0
    table = strict_load(tmp_path / "rep" / "table3.json")
    assert table["controllers"]["asmc"]["diverged_at_s"] is None
    # a steady window the 2 s cases never reach: no steady figure, null
    assert (
        usv(
            [
                "sweep",
                "paper_circle",
                "--set",
                "trajectory.type=circle",
                "--set",
                "trajectory.radius_m=50,100",
                "--set",
                "trajectory.speed_mps=1",
                "--tf",
                "2",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "sw"),
            ]
        )
        == 0
    )
    strict_load(tmp_path / "sw" / "sweep.json")
    out = capsys.readouterr().out
    json_files.loads_strict(out[out.index("{") : out.rindex("}") + 1])  # its printed summary too
    from tools import baselines

    for b in baselines.BASELINES:
        strict_load(baselines.BASELINE_DIR / b.file)


def test_a_mission_plan_is_strict_json(tmp_path):
    from autopilot.gcs.mission_files import save_plan
    from autopilot.mavlink.mission_items import MissionItem, NAV_WAYPOINT

    path = tmp_path / "m.plan"
    save_plan(path, [MissionItem(0, 3, NAV_WAYPOINT, x=63.43, y=10.39)])
    assert strict_load(path)["fileType"] == "Plan"


@pytest.mark.slow
@pytest.mark.processes
def test_a_run_where_the_boat_never_armed_writes_strict_json_everywhere(tmp_path, capsys):
    """``otter_gcs`` waits disarmed for a ground station: no control step, no figure. Every
    file of the run (summary.json, autopilot.json, sitl.json) and ``usv review --json`` of its
    recording parse strictly, with null where a figure has no value."""
    out = tmp_path / "run"
    assert usv(["run", "otter_gcs", "--tf", "5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert json_files.loads_strict(printed[printed.index("{") :])["miac_x_m"] is None
    s = strict_load(out / "summary.json")
    assert s["miac_x_m"] is None and s["miac_y_m"] is None and s["steady_max_error_m"] is None
    assert s["truth"] is None or all(
        v is None or isinstance(v, (int, float)) for v in s["truth"].values()
    )
    for name in ("autopilot.json", "sitl.json"):
        strict_load(out / name)
    assert usv(["review", str(out / "run.rrd"), "--json", str(tmp_path / "review.json")]) in (0, 2)
    if (tmp_path / "review.json").exists():
        strict_load(tmp_path / "review.json")
    # the file still reads with Python's own parser, as before
    assert json.loads((out / "summary.json").read_text())["scenario"] == "otter_gcs"
