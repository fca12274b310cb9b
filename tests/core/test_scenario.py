"""Scenario files: the shipped default, and clear errors naming a bad field."""


import pytest

from tools.cli import main as usv
from core.geodesy import DEFAULT_HOME, Home
from core.scenario import (SCENARIO_DIR, ScenarioError, load_scenario, read_scenario_data, scenario_from_data,
                           shipped_scenarios)
from tools.compose import compose, load_composed


def test_paper_scenario_is_the_default():
    both = load_composed()
    sc = both.scenario
    assert sc.name == "paper_circle" and "paper_circle" in shipped_scenarios()
    assert sc.t_final_s == 600.0 and sc.control_rate_hz == 50.0 and both.sitl.initial_state == (0.0,) * 6
    ref = both.autopilot.make_trajectory().sample(0.0)
    assert (ref.x_m, ref.y_m, ref.vx_mps, ref.vy_mps) == pytest.approx((0.0, 300.0, 9.0, 0.0), abs=1e-9)


BASE = """
name = "t"
t_final_s = 10.0
[vessel]
model = "cybership2_paper"
[trajectory]
type = "circle"
radius_m = 50.0
speed_mps = 2.0
"""


@pytest.mark.parametrize("extra, field", [
    ("control_rate_hz = -5\n", "control_rate_hz"),
    ("substeps = 0\n", "substeps"),
    ("t_final = 3\n", "t_final"),
    ("[environment]\ndisturbance = 'storm'\n", r"\[environment\]\.disturbance"),
    ("[initial_state]\nz_m = 1.0\n", r"\[initial_state\]\.z_m"),
    ("[controller]\ntype = 'pid'\n", r"\[controller\]\.type"),
    ("[controller.asmc]\nlam = 'x'\n", r"\[controller\.asmc\]\.lam"),
    ("[controller.smc_baseline]\nk_u_N = -1.0\n", r"k_u_N"),
])
def test_bad_field_is_named(tmp_path, extra, field):
    # the extra lines go before any table header when they are top-level keys
    text = (extra + BASE) if not extra.startswith("[") else (BASE + extra)
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=field):
        load_composed(path)


def test_run_length_is_bounded(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("t_final_s = 10.0", "t_final_s = 1e300"))  # was: compose scanned 1e300 s
    with pytest.raises(ScenarioError, match="t_final_s"):
        load_composed(path)


def test_run_length_flag_is_bounded():
    sc = load_scenario("paper_circle")
    assert sc.run_length_s(1.0e6) == 1.0e6
    for bad in (0.0, -1.0, 1.0e6 + 1.0, 1e300, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="--tf"):
            sc.run_length_s(bad)


def test_bad_trajectory_field(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("radius_m = 50.0", "radius_m = -1.0"))
    with pytest.raises(ScenarioError, match="radius_m"):
        load_composed(path)
    path.write_text(BASE.replace("speed_mps", "sped_mps"))
    with pytest.raises(ScenarioError, match=r"\[trajectory\]\.sped_mps"):
        load_composed(path)


def test_unknown_scenario_and_cli_error(tmp_path, capsys):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("atlantis")
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE + "[environment]\ndisturbance = 'storm'\n")
    rc = usv(["reproduce", "--scenario", str(bad), "--tf", "1", "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "usv reproduce: error:" in err and "[environment].disturbance" in err


# -- one view per process -------------------------------------------------------------------

def test_the_file_level_checks_the_shared_parts_and_each_process_its_own(tmp_path):
    """``load_scenario`` checks the top level and the shared parts; a bad SITL table stops the
    SITL's setup (and ``compose``), not the autopilot's, and the other way round."""
    from autopilot.setup import autopilot_setup
    from sitl.setup import sitl_setup

    path = tmp_path / "s.toml"
    path.write_text(BASE + "[environment]\ndisturbance = 'storm'\n")
    sc = load_scenario(path)
    autopilot_setup(sc.autopilot_view())
    with pytest.raises(ScenarioError, match=r"s\.toml: .*\[environment\]\.disturbance"):
        sitl_setup(sc.sitl_view())
    path.write_text(BASE + "[controller]\ntype = 'pid'\n")
    sc = load_scenario(path)
    sitl_setup(sc.sitl_view())
    with pytest.raises(ScenarioError, match=r"\[controller\]\.type"):
        autopilot_setup(sc.autopilot_view())


def test_read_and_build_are_two_steps(tmp_path):
    data, src, base = read_scenario_data("otter_circle")
    assert src == "scenario otter_circle" and base == SCENARIO_DIR and data["vessel"]["model"] == "otter"
    data["t_final_s"] = 12.0
    sc = scenario_from_data(data, src, base)
    assert sc.t_final_s == 12.0 and sc.vessel == load_scenario("otter_circle").vessel
    with pytest.raises(ScenarioError, match="scenario otter_circle: field t_final_s"):
        scenario_from_data(dict(data, t_final_s=-1.0), src, base)


def test_home_is_one_table_both_views_read_and_the_old_place_still_works(tmp_path):
    default = load_scenario()
    assert default.home == DEFAULT_HOME == load_composed().sitl.sensors.home
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace('name = "t"', 'name = "t"\nhome = { lat0_deg = 59.9, lon0_deg = 10.7, h0_m = 2.0 }'))
    both = load_composed(path)
    assert both.autopilot.view.home == both.sitl.sensors.home == Home(59.9, 10.7, 2.0)
    # a file of before: home in [sensors]; the autopilot now reads it from its own view
    path.write_text(BASE + "[sensors]\nnav_rate_hz = 5.0\nhome = { lat0_deg = -35.36, lon0_deg = 149.16 }\n")
    both = load_composed(path)
    assert both.autopilot.view.home == both.sitl.sensors.home == Home(-35.36, 149.16, 0.0)
    assert both.sitl.sensors.nav_rate_hz == 5.0 and "home" not in both.sitl.view.sensors_table
    path.write_text(BASE.replace('name = "t"', 'name = "t"\nhome = { lat0_deg = 59.9, lon0_deg = 10.7 }')
                    + "[sensors]\nhome = { lat0_deg = 60.0, lon0_deg = 10.7 }\n")
    with pytest.raises(ScenarioError, match=r"\[sensors\]\.home differs from \[home\]"):
        load_scenario(path)
    path.write_text(BASE.replace('name = "t"', 'name = "t"\nhome = { lat0_deg = 95.0, lon0_deg = 10.7 }'))
    with pytest.raises(ScenarioError, match=r"s\.toml: .*lat0_deg"):
        load_scenario(path)


def test_the_autopilot_view_holds_the_nominal_model_not_the_truth():
    sc = load_scenario("paper_circle")
    view = sc.autopilot_view()
    assert view.model == sc.vessel.nominal_model() and view.force_box == sc.vessel.force_box()
    assert view.thrusters == sc.vessel.thrusters and not hasattr(view, "vessel")
    assert not hasattr(view, "environment_table") and not hasattr(view, "sensors_table")
    assert sc.sitl_view().vessel is sc.vessel


def test_the_robust_design_bound_is_declared_or_composed(tmp_path):
    """The SMC baseline's gains: from the disturbance bound the file declares
    (``[autopilot.design]``) or, if none, the one ``tools.compose`` takes from the simulated
    environment; the numbers are those of before the split (the environment's ``bound()``)."""
    both = load_composed("paper_circle")
    assert both.design_disturbance == (3.0, 2.5)                 # eq (52): 1 + |a| + |b| per axis
    assert both.autopilot.smc_gains() == (247.66920000000007, 42.423750000000005)
    alone = load_scenario("paper_circle").autopilot_view()       # the autopilot alone, no declaration
    assert (alone.design.disturbance_u_N, alone.design.disturbance_r_Nm) == (0.0, 0.0)
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace('model = "cybership2_paper"', 'model = "cybership2_paper"\n[environment]\n'
                                 'disturbance = "paper"\n[autopilot.design]\ndisturbance_u_N = 3.0\n'
                                 'disturbance_r_Nm = 2.5'))
    sc = load_scenario(path)
    assert sc.design_disturbance == (3.0, 2.5) and sc.autopilot_table == {}
    assert sc.autopilot_view().design == compose(sc).autopilot.view.design
    path.write_text(BASE + "[autopilot.design]\ndisturbance_u_N = -1.0\n")
    with pytest.raises(ScenarioError, match=r"\[autopilot\.design\]\.disturbance_u_N must be >= 0"):
        load_scenario(path)
