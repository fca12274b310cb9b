"""True figures in simulation (issue 12, item 5): tracking error from the SITL's truth, next to
the autopilot's estimate-based figures, for reporting only."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from core.recording import PATHS
from core.recording_sink import RecordingSink
from tools.recordings import merge_recordings
from tools import truth
from tools.cli import main as usv
from tools.review import review
from tools.review_data import load_recording

ROOT = Path(__file__).resolve().parents[2]
DT = 0.02


def test_truth_figures_are_eq_53_of_the_true_error():
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    xd, yd = np.cos(t), np.sin(t)
    x, y = xd + 1.5, yd - 0.25 * (t >= 5.0)       # 1.5 m north of the reference; 0.25 m west after 5 s
    f = truth.truth_figures(t, x, y, xd, yd, steady_after_s=5.0)
    assert f["miac_x_m"] == pytest.approx(1.5, abs=1e-12)
    assert f["miac_y_m"] == pytest.approx(0.25 * 5.0 / 10.0, abs=1e-3)
    assert f["steady_max_error_m"] == pytest.approx(math.hypot(1.5, 0.25), abs=1e-12)
    assert f["samples"] == t.size
    assert math.isnan(truth.truth_figures(t, x, y, xd, yd, steady_after_s=11.0)["steady_max_error_m"])
    assert truth.truth_figures(t[:1], x[:1], y[:1], xd[:1], yd[:1], 0.0) is None


def test_steps_pair_on_equal_times_only():
    a = np.array([0.0, 0.02, 0.04, 0.06 + 1e-12, 0.5])
    b = np.arange(0, 11) * 0.02                     # k * dt, ulps apart from the sums of dt
    ia, ib = truth.pair_times(a, b)
    assert ia.tolist() == [0, 1, 2, 3] and ib.tolist() == [0, 1, 2, 3]
    assert [x.tolist() for x in truth.pair_times(a, np.zeros(0))] == [[], []]


def _logs(tmp_path: Path, estimate_offset_m: float) -> tuple[Path, Path]:
    """An autopilot.npz whose estimate is off by ``estimate_offset_m`` north (a spoofed
    navigation source) while the true boat (sitl.npz) stays 0.5 m east of the reference."""
    t = np.arange(0, 501) * DT
    xd, yd = 10.0 * np.cos(0.1 * t), 10.0 * np.sin(0.1 * t)
    cols = ["t_s", "x_m", "y_m", "xd_m", "yd_m", "sig_x_e_m", "sig_y_e_m"]
    ap = np.column_stack([t, xd + estimate_offset_m, yd + 0.5, xd, yd, np.full_like(t, estimate_offset_m),
                          np.full_like(t, 0.5)])
    state = np.zeros((t.size + 1, 6))
    tk = np.arange(0, t.size + 1) * DT
    state[:, 0], state[:, 1] = 10.0 * np.cos(0.1 * tk), 10.0 * np.sin(0.1 * tk) + 0.5
    np.savez(tmp_path / "autopilot.npz", columns=np.array(cols), data=ap)
    np.savez(tmp_path / "sitl.npz", t_s=tk, state=state)
    return tmp_path / "autopilot.npz", tmp_path / "sitl.npz"


def test_a_spoofed_estimate_does_not_move_the_true_figures(tmp_path):
    ap, sitl = _logs(tmp_path, estimate_offset_m=10_000.0)
    f = truth.from_logs(ap, sitl, t_start_s=0.0, steady_after_s=5.0)
    assert f["samples"] == 501
    assert f["miac_x_m"] == pytest.approx(0.0, abs=1e-9) and f["miac_y_m"] == pytest.approx(0.5, abs=1e-9)
    assert f["steady_max_error_m"] == pytest.approx(0.5, abs=1e-9)


def _write_part(path: Path, rid: str, process: str, mode: str, paths, rows, t0_s: float, wall0: float) -> None:
    with RecordingSink(path=path, recording_id=rid, process=process, wall_time=True, blueprint=False,
                   meta_extra={"mode": mode}) as sink:
        tb = sink.series(list(paths))
        for k, row in enumerate(rows):
            sink.set_time(t0_s + k * DT, wall_s=wall0 + k * DT)
            tb.append(row)


def test_real_time_runs_pair_the_truth_on_wall_time(tmp_path):
    """Real time: the two processes' clocks start apart (here 1.3 s); the truth is taken at
    the wall-clock instant of each autopilot step."""
    n = 400
    t = np.arange(n) * DT
    xd, yd = 2.0 * t, np.zeros(n)
    _write_part(tmp_path / "ap.rrd", "rid-1", "autopilot", "realtime", (PATHS.reference_x, PATHS.reference_y),
                list(zip(xd, yd)), t0_s=5.0, wall0=1.8e9)
    _write_part(tmp_path / "sitl.rrd", "rid-1", "sitl", "realtime", (PATHS.true_x, PATHS.true_y),
                list(zip(2.0 * t - 0.3, np.full(n, 0.4))), t0_s=3.7, wall0=1.8e9)
    rec = load_recording(merge_recordings([tmp_path / "ap.rrd", tmp_path / "sitl.rrd"], tmp_path / "run.rrd"))
    f = truth.from_recording(rec, steady_after_s=6.0, t_origin_s=0.0)
    assert f["samples"] == n
    assert f["miac_x_m"] == pytest.approx(0.3, abs=1e-6) and f["miac_y_m"] == pytest.approx(0.4, abs=1e-6)
    assert f["steady_max_error_m"] == pytest.approx(0.5, abs=1e-6)


def test_real_time_logs_give_the_truth_without_a_recording(tmp_path):
    """``--realtime --no-rerun``: the autopilot's wall-stamped reference (``reference_wall``)
    against the SITL's state at the monotonic instant it was sent (``sitl.npz`` ``wall_s``);
    the two processes' clocks start 1.3 s apart, the SITL's last row never sent (NaN)."""
    n = 400
    t = 5.0 + np.arange(n) * DT
    wall = 1000.0 + np.arange(n) * DT
    ref = np.column_stack([t, wall, 2.0 * (t - 5.0), np.zeros(n)])
    np.savez(tmp_path / "autopilot.npz", columns=np.array(["t_s"]), data=np.zeros((0, 1)), reference_wall=ref)
    tk = np.arange(n + 1) * DT
    state = np.zeros((n + 1, 6))
    state[:, 0], state[:, 1] = 2.0 * tk - 0.3, 0.4
    sent = 1000.0 + tk
    sent[-1] = np.nan
    np.savez(tmp_path / "sitl.npz", t_s=tk, state=state, wall_s=sent)
    f = truth.from_wall_logs(tmp_path / "autopilot.npz", tmp_path / "sitl.npz", t_start_s=5.0, steady_after_s=1.0)
    assert f["samples"] == n
    assert f["miac_x_m"] == pytest.approx(0.3, abs=1e-9) and f["miac_y_m"] == pytest.approx(0.4, abs=1e-9)
    assert f["steady_max_error_m"] == pytest.approx(0.5, abs=1e-9)
    # an older SITL log without the wall stamps: no figures from the logs (the recording decides)
    np.savez(tmp_path / "sitl.npz", t_s=tk, state=state)
    assert truth.from_wall_logs(tmp_path / "autopilot.npz", tmp_path / "sitl.npz", 5.0, 1.0) is None


@pytest.mark.slow
@pytest.mark.processes
def test_a_real_time_run_without_rerun_reports_the_truth(tmp_path):
    out = tmp_path / "rt"
    assert usv(["run", "--realtime", "--tf", "6", "--no-rerun", "--gcs", "none", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "realtime" and s.get("recording") is None and not (out / "run.rrd").exists()
    tr = s["truth"]
    assert set(tr) == {"miac_x_m", "miac_y_m", "steady_max_error_m", "samples"}
    # the steps inside the SITL's 6 s (301 states at 50 Hz; a loaded host misses some)
    assert 100 <= tr["samples"] <= 301
    # the estimate tracks the truth to the sensors' noise
    assert abs(tr["miac_x_m"] - s["miac_x_m"]) < 1.0 and abs(tr["miac_y_m"] - s["miac_y_m"]) < 1.0


def test_the_autopilot_never_sees_the_truth():
    """Reporting only: no autopilot module reads the SITL's truth."""
    for path in (ROOT / "autopilot").rglob("*.py"):
        text = path.read_text()
        for word in ("true_x", "true_y", "tools.truth", "sitl.npz", "import sitl", "from sitl"):
            assert word not in text, (path, word)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("truth")
    assert usv(["run", "--tf", "12", "--gcs", "none", "--out", str(out)]) == 0
    return out


@pytest.mark.slow
@pytest.mark.processes
def test_summary_and_review_report_the_truth_next_to_the_estimate(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    tr = s["truth"]
    assert set(tr) == {"miac_x_m", "miac_y_m", "steady_max_error_m", "samples"}
    assert tr["samples"] == s["loop"]["steps"] == 601
    # independently: the SITL's state minus the autopilot's reference, step by step
    ap, sitl = np.load(run_dir / "autopilot.npz"), np.load(run_dir / "sitl.npz")
    cols = [str(c) for c in ap["columns"]]
    d = ap["data"]
    k = np.rint(d[:, 0] / DT).astype(int)
    true_xe = sitl["state"][k, 0] - d[:, cols.index("xd_m")]
    assert tr["miac_x_m"] == pytest.approx(np.trapezoid(np.abs(true_xe), d[:, 0]) / (d[-1, 0] - d[0, 0]), rel=1e-12)
    # the estimate is near the truth but not it (sensor noise): the two sets of figures differ
    est_xe = d[:, cols.index("sig_x_e_m")]
    assert 0 < np.max(np.abs(est_xe - true_xe)) < 5.0
    assert tr["miac_x_m"] != s["miac_x_m"] and abs(tr["miac_x_m"] - s["miac_x_m"]) < 1.0
    r = review(load_recording(run_dir / "run.rrd"))
    assert r["status"] == "completed"
    for key in ("miac_x_m", "miac_y_m", "steady_max_error_m"):
        assert r["truth"][key] == pytest.approx(tr[key], abs=1e-9, rel=1e-12)


@pytest.mark.slow
@pytest.mark.processes
def test_usv_review_prints_the_truth(run_dir, capsys):
    assert usv(["review", str(run_dir / "run.rrd")]) == 0
    out = capsys.readouterr().out
    assert "truth (SITL): MIAC x_e" in out
