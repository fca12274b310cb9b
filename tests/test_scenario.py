"""Scenario files: the shipped default, and clear errors naming a bad field."""


import pytest

from tools.cli import main as usv
from tools.scenario import ScenarioError, load_scenario, shipped_scenarios


def test_paper_scenario_is_the_default():
    sc = load_scenario()
    assert sc.name == "paper_circle" and "paper_circle" in shipped_scenarios()
    assert sc.t_final_s == 600.0 and sc.control_rate_hz == 50.0 and sc.initial_state == (0.0,) * 6
    ref = sc.make_trajectory().sample(0.0)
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
        load_scenario(path)


def test_bad_trajectory_field(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("radius_m = 50.0", "radius_m = -1.0"))
    with pytest.raises(ScenarioError, match="radius_m"):
        load_scenario(path)
    path.write_text(BASE.replace("speed_mps", "sped_mps"))
    with pytest.raises(ScenarioError, match=r"\[trajectory\]\.sped_mps"):
        load_scenario(path)


def test_unknown_scenario_and_cli_error(tmp_path, capsys):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("atlantis")
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE + "[environment]\ndisturbance = 'storm'\n")
    rc = usv(["reproduce", "--scenario", str(bad), "--tf", "1", "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "usv reproduce: error:" in err and "[environment].disturbance" in err
