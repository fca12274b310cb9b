"""``usv bench`` smoke runs: a few steps of every figure, its keys checked, so that the README's
benchmark table cannot silently stop printing. Speeds are not judged here (a test must pass on
a busy machine): they are what the bench prints."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from autopilot.control.registry import CONTROLLERS
from drivers import json_files
from tools.cli import main as usv

PERFORMANCE = Path(__file__).resolve().parents[2] / "docs" / "performance.md"
SMALL = ["--steps", "100", "--tf", "2"]


def _bench(capsys, argv: list[str]) -> dict:
    assert usv(["bench", *argv]) == 0
    return json_files.loads_strict(capsys.readouterr().out)  # strict JSON on stdout, nothing else


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def test_the_in_process_figures(capsys):
    doc = _bench(capsys, [*SMALL, "--inprocess-only", "--sweep-cases", "0"])
    assert set(doc["controller_step_us"]) == set(CONTROLLERS) and all(
        v > 0 for v in doc["controller_step_us"].values()
    )
    assert doc["inprocess_realtime_factor"] > 0 and doc["inprocess_realtime_factor_cpu"] > 0
    assert set(doc["compiled_cores"]) == {"in_use", "compiled", "of", "stale", "why_not"}
    assert (
        doc["scenario"] == "paper_circle"
        and doc["control_rate_hz"] == 50.0
        and doc["machine"]["cpus"] >= 1
    )
    assert "sweep" not in doc and "lockstep_realtime_factor" not in doc


@pytest.mark.slow
@pytest.mark.processes
def test_every_figure_in_a_few_steps(capsys):
    doc = _bench(
        capsys,
        [
            *SMALL,
            "--sweep-cases",
            "2",
            "--sweep-tf",
            "1",
            "--lockstep-tf",
            "2",
            "--realtime-tf",
            "2",
            "--memory-tf",
            "2",
            "--flood-frames",
            "300",
            "--floor-s",
            "0.2",
        ],
    )
    sw = doc["sweep"]
    for key in (
        "case_overhead_fraction",
        "speedup_2_workers",
        "monte_carlo_1000_projected_s",
        "monte_carlo_1000_projected_idle_s",
        "wall_s_1_worker",
        "wall_s_2_workers",
        "case_run_s_mean",
    ):
        assert _number(sw[key]), key
    assert _number(doc["lockstep_realtime_factor"]) and _number(
        doc["lockstep_realtime_factor_no_rerun"]
    )
    assert _number(doc["rerun_logging_slowdown"])
    assert set(doc["latency_tick_to_can_s"]) == {"p50", "p99"}
    rt = doc["realtime_loop"]
    assert set(rt) == {
        "rate_hz",
        "steps",
        "overruns",
        "missed",
        "period_p50_s",
        "period_p99_s",
        "jitter_p99_s",
        "step_p50_s",
        "step_p99_s",
        "recording_drops",
        "pace_error",
        "stages_us",
    }
    assert rt["steps"] > 0 and _number(rt["pace_error"])
    mem = doc["realtime_memory_mb"]
    assert len(mem["t_s"]) == len(mem["rss_mb"]) >= 1
    assert {"steps", "missed", "steady_max_error_m", "recording_drops"} <= set(mem) and mem["steps"] > 0
    flood = doc["gcs_flood"]
    assert (
        flood["frames_sent"] == 300 and flood["bad_data"] > 0 and 0 < flood["steps_fraction"] <= 1.0
    )
    assert set(doc["machine_timer_floor"]) == {
        "period_p50_s",
        "period_p99_s",
        "jitter_p99_s",
        "spin_gaps_over_2ms_per_s",
        "spin_worst_gap_s",
    }
    # every key the benchmark table (docs/performance.md) names is printed
    table = PERFORMANCE.read_text().split("## Headline figures", 1)[1].split("\n## ", 1)[0]
    keys = [k for k in re.findall(r"\(`([a-z_0-9.]+)`", table) if not k.endswith((".json", ".md", ".toml", ".csv"))]
    assert len(keys) >= 8, keys
    for key in keys:
        node = doc
        for part in key.split("."):
            assert part in node, f"docs/performance.md's bench key {key} is not printed"
            node = node[part]
    for key in doc["targets"]:
        node = doc
        for part in key.split("."):
            node = node[part] if isinstance(node, dict) else node
        assert node is not None, key
