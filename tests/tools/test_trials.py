"""``usv trials``: the command's outputs, its bad-input lines, the IMO limits, and the Otter's
trials against the same trials run on the reference's 3-DOF reduction (tests/tools/data/
reference_otter_trials.json, measured with the reference's own code at its commit): every
figure within 10 %. The command's run (about 15 s of CPU with its figures) is shared by the
``slow`` tests; the bad-input lines and the limits are quick."""

import json
import math
import subprocess
from pathlib import Path

import pytest

from drivers.rerun_sink import rerun_cli
from tools.cli import main
from tools.trials import imo
from tools.trials.manoeuvres import DELTA_PER_RUDDER_DEG, command_for_speed
from tools.trials.suite import resolve, surge_drag

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_otter_trials.json").read_text())
#: keys that describe the run rather than the hull
RUN_KEYS = {
    "dt_s",
    "substeps",
    "source",
    "environment",
    "definition",
    "rudder_equivalent",
    "criterion",
    "unit",
    "sweep",
    "side",
    "passed",
}


@pytest.fixture(scope="module")
def otter_trials(tmp_path_factory):
    out = tmp_path_factory.mktemp("trials")
    code = main(["trials", "otter", "--out", str(out)])
    assert code == 0
    return out, json.loads((out / "trials.json").read_text())


@pytest.mark.slow
def test_writes_json_figures_and_recording(otter_trials, capsys):
    out, data = otter_trials
    names = {p.name for p in out.iterdir()}
    for key in (
        "turning_starboard_full",
        "turning_port_full",
        "turning_starboard_half",
        "turning_port_half",
        "pull_out_starboard_full",
        "zigzag_10",
        "zigzag_20",
        "reverse_spiral",
        "stopping",
    ):
        assert f"{key}.png" in names
        assert (out / f"{key}.png").stat().st_size > 10_000
    assert (out / "trials.rrd").stat().st_size > 10_000
    cli = rerun_cli()
    if cli is not None:  # a complete recording, with its footer
        done = subprocess.run(
            [str(cli), "rrd", "verify", str(out / "trials.rrd")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0, done.stderr
    assert (
        data["vessel"] == "otter"
        and data["length_m"] == 2.0
        and data["environment"] == "calm water"
    )
    assert data["delta_per_rudder_deg"] == pytest.approx(1 / 35)
    assert [t["differential"] for t in data["turning_circles"]] == [1.0, -1.0, 0.5, -0.5]
    assert [z["angle_deg"] for z in data["zigzags"]] == [10.0, 20.0]
    assert [z["differential"] for z in data["zigzags"]] == pytest.approx([10 / 35, 20 / 35])
    assert len(data["imo"]) == 9 and data["imo_passed"] is True
    assert data["approach"]["propeller_speed_radps"] == pytest.approx(0.85 ** (1 / 3) * 104.0)


@pytest.mark.slow
def test_otter_figures(otter_trials):
    """The corrected Otter, as measured (and the reference reduction's within 2.3 %): a
    9.7 m tactical diameter at full differential, 5.9 / 6.4 deg 10/10 overshoots, a residual
    turn of 12.9 deg/s after the pull-out (directionally unstable at 2.77 m/s, the Munk
    moment; docs/hull_model.md) and the matching hysteresis of the reverse spiral."""
    _, d = otter_trials
    full = d["turning_circles"][0]
    assert full["tactical_diameter_m"] == pytest.approx(9.68, abs=0.05)
    assert full["advance_m"] == pytest.approx(6.91, abs=0.05)
    assert full["speed_loss"] == pytest.approx(0.522, abs=0.005)
    assert d["turning_circles"][1]["tactical_diameter_m"] == pytest.approx(
        full["tactical_diameter_m"]
    )  # symmetric
    zz10 = d["zigzags"][0]
    assert zz10["first_overshoot_deg"] == pytest.approx(5.94, abs=0.1)
    assert zz10["second_overshoot_deg"] == pytest.approx(6.35, abs=0.1)
    for p in d["pull_outs"]:
        assert abs(p["residual_yaw_rate_degps"]) == pytest.approx(12.92, abs=0.05)
        assert math.copysign(1.0, p["residual_yaw_rate_degps"]) == math.copysign(
            1.0, p["differential"]
        )
    assert d["reverse_spiral"]["hysteresis_width"] == pytest.approx(0.206, abs=0.005)
    assert d["stopping"]["track_reach_m"] == pytest.approx(1.46, abs=0.03)


def _leaves(ours, ref, path=""):
    if isinstance(ref, dict):
        for k, v in ref.items():
            if k not in RUN_KEYS:
                yield from _leaves(ours[k], v, f"{path}.{k}")
    elif isinstance(ref, list):
        assert len(ours) == len(ref), path
        for i, (a, b) in enumerate(zip(ours, ref)):
            yield from _leaves(a, b, f"{path}[{i}]")
    elif isinstance(ref, (int, float)) and not isinstance(ref, bool):
        yield path, ours, ref


@pytest.mark.slow
def test_agrees_with_the_trials_on_the_reference_reduction(otter_trials):
    """Every figure within 10 % (measured: 2.3 % at most, the 10/10 first overshoot). Spiral
    points near the origin are compared absolutely: 0.01 in delta, 0.05 deg/s."""
    _, ours = otter_trials
    ref = REFERENCE["trials"]["reduction_3dof"]
    assert REFERENCE["reference"]["commit"] == "c717e073d7a839dcb5956cf20c595132f1fa249a"
    worst = 0.0
    n = 0
    for path, a, b in _leaves(ours, ref):
        n += 1
        floor = 0.01 if path.endswith("differential") else (0.05 if "yaw_rate" in path else 0.01)
        assert a == pytest.approx(b, rel=0.10, abs=floor), path
        if abs(b) > 10 * floor:
            worst = max(worst, abs(a - b) / abs(b))
    assert n > 150 and worst < 0.03


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv, words in (
        (["trials", "no_such_boat"], "unknown vessel or scenario 'no_such_boat'"),
        (["trials", "otter", "--differential", "1.5"], "--differential must be in [-1, 1]"),
        (["trials", "otter", "--differential", "0"], "--differential must be in [-1, 1]"),
        (["trials", "otter", "--speed", "-1"], "--speed must be a speed > 0"),
        (["trials", "otter", "--speed", "9"], "above the top speed"),
        (["trials", str(tmp_path / "missing.toml")], "no such file"),
    ):
        assert main(argv + ["--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("usv trials: error: ") and words in err[0], (
            argv,
            err,
        )


def test_a_scenario_brings_its_environment_and_time_step():
    water = resolve("otter_circle")
    assert water.vessel.name == "otter" and water.environment == "the scenario's environment"
    assert water.dt_s == 0.02 and water.make_environment().__class__.__name__ != "Calm"
    assert resolve("otter").environment == "calm water"


def test_imo_limits():
    assert imo.zigzag10_limits(5.0) == (10.0, 25.0)
    assert imo.zigzag10_limits(20.0) == (15.0, 32.5)
    assert imo.zigzag10_limits(30.0) == (20.0, 40.0)
    c = imo.criteria(2.0, 2.0, {"starboard": 9.1}, {"starboard": 9.0}, 4.0, (9.0, 26.0), None, 31.0)
    assert [x.passed for x in c] == [False, True, True, True, False, None, False]
    assert DELTA_PER_RUDDER_DEG * 35 == 1.0


def test_approach_command_balances_the_drag():
    water = resolve("otter")
    port, stbd = water.vessel.thrusters
    n = command_for_speed(port, stbd, surge_drag(water.vessel), 2.0)
    assert 2 * port.thrust_from_n(n) == pytest.approx(water.vessel.d11 * 2.0)
