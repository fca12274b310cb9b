"""``[autopilot.model_error]``: the autopilot's nominal model scaled, the hull unchanged;
honoured by the in-process runner and ``usv sweep``; bad values refused naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from core import metrics
from core.scenario import ScenarioError, load_scenario
from tools.cli import main as usv
from tools.compose import compose
from tools.inprocess import run_inprocess

OTTER = (Path(__file__).resolve().parents[2] / "core" / "scenarios" / "otter_circle.toml").read_text()


def scenario(tmp_path: Path, table: str, name: str = "err.toml"):
    f = tmp_path / name
    f.write_text(OTTER + "\n[autopilot.model_error]\n" + table)
    return f


def test_the_autopilot_model_is_scaled_and_the_hull_is_not(tmp_path):
    plain = load_scenario("otter_circle")
    sc = load_scenario(scenario(tmp_path, "mass_scale = 0.8\ndamping_scale = 1.2\n"))
    m0, m = plain.autopilot_view().model, sc.autopilot_view().model
    for k in ("m11", "m22", "m33", "m23", "m32"):
        assert getattr(m, k) == pytest.approx(0.8 * getattr(m0, k))
    for k in ("d11", "d22", "d33", "d23", "d32", "d11_quad", "d22_quad", "d33_quad"):
        assert getattr(m, k) == pytest.approx(1.2 * getattr(m0, k))
    assert m.m23 != 0.0 and m.d33_quad != 0.0
    assert sc.sitl_view().vessel == plain.sitl_view().vessel
    # the controllers are built with it: asmc_extended's pivot model, los_pid's design rule
    both = compose(sc)
    assert both.autopilot.make_controller("asmc_extended").model.m11 == pytest.approx(0.8 * m0.m11)
    assert both.autopilot.make_controller("los_pid").params != compose(plain).autopilot.make_controller("los_pid").params
    assert plain.autopilot_view().model == plain.vessel.nominal_model()   # no table: unchanged


@pytest.mark.parametrize("table, field", [("mass_scale = 0.0\n", "mass_scale"), ("damping_scale = 20.0\n", "damping_scale"),
                                          ("mass = 1.0\n", "mass"), ("mass_scale = \"x\"\n", "mass_scale")])
def test_bad_values_are_refused_naming_the_field(tmp_path, table, field):
    with pytest.raises(ScenarioError, match=rf"autopilot.model_error.*{field}|{field}.*autopilot.model_error"):
        load_scenario(scenario(tmp_path, table))


def test_in_process_run_and_sweep_honour_it(tmp_path):
    f = scenario(tmp_path, "mass_scale = 1.2\n")
    tf = 8.0
    plain = run_inprocess(load_scenario("otter_circle"), "asmc_extended", t_final_s=tf)
    scaled = run_inprocess(load_scenario(f), "asmc_extended", t_final_s=tf)
    assert not (plain.signals["tau_u_N"] == scaled.signals["tau_u_N"]).all()
    out = tmp_path / "sweep"
    assert usv(["sweep", "otter_circle", "--set", "autopilot.model_error.mass_scale=0.8,1.2",
                "--controller", "asmc_extended", "--tf", str(tf), "--workers", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["counts"]["done"] == 2
    import pyarrow.parquet as pq

    cells = {r["autopilot.model_error.mass_scale"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    want = scaled.summary(metrics.steady_start(load_scenario(f).steady_after_s, tf))
    assert cells[1.2]["steady_max_error_m"] == want["steady_max_error_m"]
    assert cells[0.8]["steady_max_error_m"] != cells[1.2]["steady_max_error_m"]
    assert usv(["sweep", "otter_circle", "--set", "autopilot.model_error.mass_scale=0.8,-1",
                "--tf", "2", "--out", str(tmp_path / "bad")]) == 2
