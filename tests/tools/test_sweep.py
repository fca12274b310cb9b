"""``usv sweep``: grid and Monte Carlo campaigns on the local and Dask engines.

Short runs (``--tf`` a few seconds) and small grids: the engines, the results files,
resume after a kill, failures recorded, bad input refused with exit 2."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tools.campaign.cases import Case, build_cases, case_id, read_scenario_data, run_case, set_key
from tools.campaign.engines import LocalEngine, run_cases
from tools.campaign.grid import Axis, Distribution, SweepError, Threshold
from tools.cli import main as usv
from tools.inprocess import run_inprocess
from core.scenario import load_scenario

pytestmark = [pytest.mark.slow]

GRID = ["--set", "environment.disturbance_gain=0.5,2.0", "--controller", "asmc,los_pid", "--tf", "6"]
METRICS = ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction")


def rows(out: Path) -> dict[str, dict]:
    """The CSV's rows by case_id (asserting each case appears once), wall_s dropped."""
    recs = list(csv.DictReader((out / "results.csv").open()))
    ids = [r["case_id"] for r in recs]
    assert len(ids) == len(set(ids)), "duplicate rows"
    return {r["case_id"]: {k: v for k, v in r.items() if k != "wall_s"} for r in recs}


def sweep(tmp_path: Path, name: str, *argv: str) -> Path:
    out = tmp_path / name
    assert usv(["sweep", *argv, "--out", str(out)]) == 0
    return out


def test_local_and_dask_engines_give_identical_rows(tmp_path):
    local = sweep(tmp_path, "local", *GRID, "--workers", "2")
    dask = sweep(tmp_path, "dask", *GRID, "--workers", "2", "--engine", "dask")  # a real LocalCluster
    a, b = rows(local), rows(dask)
    assert len(a) == 4 and a == b
    assert {r["status"] for r in a.values()} == {"ok"}
    doc = json.loads((dask / "sweep.json").read_text())
    assert doc["engine"] == "dask" and doc["counts"]["done"] == 4 and doc["state"] == "done"
    table = pq.read_table(local / "results.parquet").to_pylist()
    assert sorted(r["case_id"] for r in table) == sorted(a)
    assert all(isinstance(r["environment.disturbance_gain"], float) for r in table)


def test_one_cell_equals_run_inprocess_of_that_scenario(tmp_path):
    out = sweep(tmp_path, "grid", *GRID, "--workers", "1")
    # the same case written as a scenario file of its own
    text = (Path(__file__).parents[2] / "core" / "scenarios" / "paper_circle.toml").read_text()
    f = tmp_path / "gain2.toml"
    f.write_text(text.replace('disturbance = "paper"', 'disturbance = "paper"\ndisturbance_gain = 2.0'))
    sc = load_scenario(f)
    log = run_inprocess(sc, "los_pid", t_final_s=6.0)
    want = {m: log.figures[m] for m in METRICS}   # the figures of its usv run --lockstep
    cell = [r for r in pq.read_table(out / "results.parquet").to_pylist()
            if r["controller"] == "los_pid" and r["environment.disturbance_gain"] == 2.0]
    assert len(cell) == 1
    assert {m: cell[0][m] for m in METRICS} == want  # exactly, bit for bit
    csv_cell = [r for r in rows(out).values() if r["controller"] == "los_pid" and r["environment.disturbance_gain"] == "2.0"]
    assert {m: float(csv_cell[0][m]) for m in METRICS} == want


def test_resume_after_a_kill_completes_the_grid_without_duplicates(tmp_path):
    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "tools.cli", "sweep", "--set", "environment.disturbance_gain=0.5,1.0,1.5,2.0,2.5,3.0",
            "--controller", "asmc,los_pid", "--tf", "8", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if (out / "results.csv").exists() and len((out / "results.csv").read_text().splitlines()) >= 4:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-way
    finally:
        proc.wait(timeout=30)
    before = rows(out)
    assert 3 <= len(before) < 12, "killed mid-way"
    assert json.loads((out / "sweep.json").read_text())["state"] == "running"
    assert usv(["sweep", *argv[4:], "--resume"]) == 0
    after = rows(out)
    assert len(after) == 12 and all(after[k] == v for k, v in before.items())
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["counts"] == {"cases": 12, "done": 12, "ok": 12, "failed": 0, "diverged": 0, "missing": 0}
    assert len(pq.read_table(out / "results.parquet")) == 12
    # a second resume runs nothing; without --resume the folder is refused
    assert usv(["sweep", *argv[4:], "--resume"]) == 0 and rows(out) == after
    assert usv(["sweep", *argv[4:]]) == 2


def test_a_failing_or_diverging_case_is_recorded_and_the_others_complete(tmp_path):
    # radius ~ N(5, 10) m: the first draw (13 m) is a circle, the third (-3.7 m) is not
    # the robust design's bound declared: from a 1e15 disturbance the baseline's gains would be
    # outside their parameters' ranges, and the autopilot would refuse to start (failed, not diverged)
    out = sweep(tmp_path, "mc", "--set", "trajectory.type=circle", "--set", "trajectory.speed_mps=1.0",
                "--set", "autopilot.design.disturbance_u_N=10", "--set", "autopilot.design.disturbance_r_Nm=10",
                "--set", "environment.disturbance_gain=1.0,1e15", "--samples", "4", "--seed", "0",
                "--vary", "trajectory.radius_m=normal:5:10", "--tf", "2", "--workers", "2")
    got = list(rows(out).values())
    assert len(got) == 8
    failed = [r for r in got if r["status"] == "failed"]
    assert failed and all("radius_m" in r["message"] and float(r["trajectory.radius_m"]) <= 0 for r in failed)
    diverged = [r for r in got if r["status"] == "diverged"]
    assert diverged and all(float(r["environment.disturbance_gain"]) == 1e15 and "diverged at t=" in r["message"]
                            for r in diverged)
    ok = [r for r in got if r["status"] == "ok"]
    assert ok and all(r["environment.disturbance_gain"] == "1.0" and math.isfinite(float(r["miac_x_m"])) for r in ok)
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["counts"]["failed"] == len(failed) and doc["counts"]["diverged"] == len(diverged)
    assert {r["sample"] for r in got} == {"0", "1", "2", "3"} and len({r["seed"] for r in got}) == 4
    assert (out / "histogram_asmc_steady_max_error_m.png").exists()


@pytest.mark.parametrize("argv, names", [
    (["--set", "trajectory.radius=1,2"], "trajectory"),                      # no such key for this trajectory
    (["--set", "nosuchtable.x_m=1"], "nosuchtable"),
    (["--set", "vessel.mass=1"], "[vessel].mass"),
    (["--set", "environment.disturbance_gain=abc"], "disturbance_gain"),   # wrong type
    (["--set", "seed=1.5"], "seed"),
    (["--set", "environment.disturbance_gain="], "empty grid"),
    (["--samples", "3", "--vary", "initial_state.x_m=gauss:0:1"], "bad distribution"),
    (["--samples", "3", "--vary", "initial_state.x_m=normal:0:-1"], "SD > 0"),
    (["--vary", "initial_state.x_m=uniform:0:1"], "--samples"),
    (["--controller", "asmc,nope"], "nope"),
    (["--threshold", "speed<1"], "speed"),
    (["--set", "trajectory.type.x=1"], "trajectory.type"),
])
def test_bad_input_is_refused_before_any_case_runs(tmp_path, capsys, argv, names):
    out = tmp_path / "bad"
    assert usv(["sweep", *argv, "--tf", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("usv sweep: error:") and names in err[0]
    assert not out.exists()


def test_two_key_grid_writes_a_heatmap_per_controller_and_metric(tmp_path):
    out = sweep(tmp_path, "env", "--set", "trajectory.type=circle", "--set", "trajectory.radius_m=50,100",
                "--set", "trajectory.speed_mps=1,2", "--controller", "los_pid", "--tf", "4", "--workers", "2",
                "--threshold", "steady_max_error_m<100")
    for m in METRICS:
        assert (out / f"heatmap_los_pid_{m}.png").stat().st_size > 1000
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["grid"]["axes"] == {"trajectory.type": ["circle"], "trajectory.radius_m": [50, 100],
                                   "trajectory.speed_mps": [1, 2]}
    c = doc["controllers"]["los_pid"]
    assert c["done"] == 4 and set(c["steady_max_error_m"]) == {"mean", "p50", "p95", "max"}
    assert c["threshold_fraction"] == 1.0 and doc["threshold"] == "steady_max_error_m<100"


def _dies_on_gain_two(case: Case) -> dict:
    if case.params["environment.disturbance_gain"] == 2.0:
        os._exit(3)  # the worker process dies with the case
    return run_case(case)


def test_a_case_whose_worker_dies_is_resubmitted_once_then_failed():
    base = read_scenario_data("paper_circle")
    cases = build_cases(base, [Axis.parse("environment.disturbance_gain=1.0,2.0,3.0")], ["los_pid"], tf_s=1.0)
    got = {}
    with LocalEngine(2, task=_dies_on_gain_two) as engine:
        run_cases(engine, cases, lambda case, row: got.setdefault(case.params["environment.disturbance_gain"], row))
    assert len(got) == 3 and got[2.0]["status"] == "failed" and "died twice" in got[2.0]["message"]
    assert got[1.0]["status"] == got[3.0]["status"] == "ok"


def test_cases_keys_and_draws():
    data = {"trajectory": {"type": "circle"}}
    set_key(data, "environment.current.mean_speed_mps", 0.3)  # a missing table is created
    assert data["environment"] == {"current": {"mean_speed_mps": 0.3}}
    with pytest.raises(SweepError, match="not a table"):
        set_key(data, "trajectory.type.x", 1)
    assert case_id({"a": 1, "b": {"c": 2.5}}) == case_id({"b": {"c": 2.5}, "a": 1}) != case_id({"a": 1, "b": {"c": 2.6}})
    d = Distribution.parse("initial_state.psi_rad=uniform:-3.14:3.14")
    assert d.draw(7, 5) == d.draw(7, 5) != d.draw(8, 5) and all(-3.14 <= v <= 3.14 for v in d.draw(7, 100))
    assert Distribution.parse("seed=choice:1|2|3").draw(0, 50) and set(Distribution.parse("x=choice:1|2").draw(0, 50)) == {1, 2}
    t = Threshold.parse("miac_x_m<=0.5")
    assert t.met({"status": "ok", "miac_x_m": 0.5}) and not t.met({"status": "failed", "miac_x_m": 0.1})
    assert Axis.parse("a.b=1,2.5,true,x").values == (1, 2.5, True, "x")


def test_dask_resubmits_a_case_whose_worker_died_once_then_fails_it():
    import cloudpickle

    from tools.campaign.engines import DaskEngine

    base = read_scenario_data("paper_circle")
    cases = build_cases(base, [Axis.parse("environment.disturbance_gain=1.0,2.0")], ["los_pid"], tf_s=1.0)
    got = {}
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    try:
        with DaskEngine(2, task=_dies_on_gain_two) as engine:
            run_cases(engine, cases, lambda case, row: got.setdefault(case.params["environment.disturbance_gain"], row))
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert got[2.0]["status"] == "failed" and "died twice" in got[2.0]["message"] and got[1.0]["status"] == "ok"
