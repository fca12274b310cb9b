"""Recordings of usv run and the review command (issue: Rerun recordings and review)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from core.recording import PATHS
from tools.cli import main as usv
from tools.review import review
from tools.review_data import load_recording

pytestmark = [pytest.mark.slow, pytest.mark.processes]

EXPECTED = [
    PATHS.boat, PATHS.hull, PATHS.trail, PATHS.reference, PATHS.target,
    PATHS.x_e, PATHS.y_e, PATHS.u_e, PATHS.v_e, PATHS.s1, PATHS.s2,
    PATHS.tau_u_commanded, PATHS.tau_u_applied, PATHS.tau_u_limit_max, PATHS.tau_u_limit_min,
    PATHS.tau_r_commanded, PATHS.tau_r_applied, PATHS.tau_r_limit_max, PATHS.tau_r_limit_min,
    PATHS.thruster(0, "command"), PATHS.thruster(1, "command"), PATHS.thruster(0, "rpm"), PATHS.thruster(1, "rpm"),
    PATHS.thruster(0, "thrust"), PATHS.zeta_u, PATHS.zeta_r, PATHS.du_hat, PATHS.dr_hat, PATHS.theta1, PATHS.theta2,
    PATHS.true_d_u, PATHS.true_d_v, PATHS.true_d_r, PATHS.alpha_u, PATHS.loop_period, PATHS.loop_overruns,
    PATHS.events,
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rec")
    assert usv(["run", "--tf", "40", "--out", str(out)]) == 0
    return out


def test_one_merged_recording_with_every_entity(run_dir):
    assert (run_dir / "run.rrd").exists()
    assert not (run_dir / "autopilot.rrd").exists() and not (run_dir / "sitl.rrd").exists()
    rec = load_recording(run_dir / "run.rrd")
    assert rec.processes == ["autopilot", "run", "sitl"] and rec.complete
    assert rec.meta["run"]["status"] == "completed" and rec.meta["run"]["exit_code"] == 0
    missing = [p for p in EXPECTED if p not in rec.entity_paths]
    assert not missing
    assert rec.meta["autopilot"]["scenario"] == "paper_circle"
    assert {e.text for e in rec.events} >= {"first navigation fix: reference starts"}


def test_miac_from_the_recording_equals_summary_json(run_dir):
    """Errors are logged at every control step (float64, 1 ns stamps): equal to rounding."""
    s = json.loads((run_dir / "summary.json").read_text())
    r = review(load_recording(run_dir / "run.rrd"))
    assert r["samples"] == s["loop"]["steps"] == 2001
    for key in ("miac_x_m", "miac_y_m", "steady_max_error_m", "saturated_fraction"):
        assert r[key] == pytest.approx(s[key], abs=1e-9, rel=1e-12)


def test_usv_review_prints_writes_plots_and_json(run_dir, tmp_path, capsys):
    assert usv(["review", str(run_dir / "run.rrd"), "--plots", str(tmp_path / "p"), "--json", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "MIAC x_e" in out and "paper_circle / asmc (lockstep)" in out and "loop overruns 0" in out
    for name in ("map", "errors", "forces", "adaptive", "thrusters", "loop"):
        data = (tmp_path / "p" / f"{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["t_final_s"] == pytest.approx(40.0) and doc["failsafes"] == []


def test_truncated_and_foreign_files_get_a_clear_error(run_dir, tmp_path, capsys):
    data = (run_dir / "run.rrd").read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    assert usv(["review", str(cut)]) == 2
    err = capsys.readouterr().err
    assert "usv review: error:" in err and "cut.rrd" in err
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not a recording at all" * 10)
    assert usv(["review", str(junk)]) == 2
    assert "junk.rrd" in capsys.readouterr().err


def test_no_rerun_writes_no_recording(tmp_path):
    out = tmp_path / "norr"
    assert usv(["run", "--tf", "5", "--no-rerun", "--out", str(out)]) == 0
    assert not list(out.glob("*.rrd"))
    s = json.loads((out / "summary.json").read_text())
    assert s["loop"]["steps"] == 251 and s["processes"] == {"autopilot": 0, "sitl": 0}
    assert "recording" not in s and s["miac_x_m"] > 0
