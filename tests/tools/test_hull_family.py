"""The hull family (tools/hull_family.py, issue 18 item 3): seeded, Froude-scaled hulls in
range, their scenario, the sweep's expansion and range axis, the files for usv run."""

from __future__ import annotations

import math

import pytest

from core.scenario import load_scenario
from core.vessel import load_vessel
from tools import hull_family as hf
from tools.campaign.grid import Axis


def test_hulls_are_seeded_in_range_and_plausible():
    a, b = hf.generate(1, 3), hf.generate(1, 3)
    assert a == b and hf.generate(2, 3) != a
    for i in range(8):
        h = hf.generate(1, i)
        v = h.vessel
        assert 1.0 <= h.length_m <= 20.0 and h.base in dict(hf.BASES)
        assert v.m22 * v.m33 > v.m23 * v.m32 and v.m11 > 0 and v.d11 > 0
        assert h.cruise_mps == pytest.approx(0.6 * h.top_speed_mps)
        assert v.tau_u_N[0] < 0 < v.tau_u_N[1] and v.tau_r_Nm[1] > 0
        assert 0.0 < v.r_max_radps < 5.0
        base = load_vessel(h.base)
        s = h.length_m / dict(hf.BASES)[h.base]
        assert 0.69 <= v.m11 / (base.m11 * s ** 3) <= 1.31          # Froude-scaled, varied +-30 %
        assert 0.69 <= v.m33 / (base.m33 * s ** 5) <= 1.31
        ports = [sp for sp in v.thrusters if sp.y_m < 0]
        assert ports and all(0.4 <= -sp.thrust_min_N / sp.thrust_max_N <= 0.9 for sp in v.thrusters)


def test_the_family_scenario_scales_the_circle_and_the_environment(tmp_path):
    data = {"hull_family": {"seed": 1, "index": 1, "radius_lengths": 12.0},
            "environment": {"current": {"mean_speed_mps": 0.2}, "wind": {"speed_mps": 6.0}},
            "trajectory": {"type": "circle"}, "controller": {"type": "asmc_extended"}}
    out, vessel = hf.scenario_data(data)
    h = hf.generate(1, 1)
    assert out["trajectory"]["radius_m"] == pytest.approx(12.0 * h.length_m)
    assert out["trajectory"]["speed_mps"] == pytest.approx(h.cruise_mps)
    assert out["environment"]["wind"]["speed_mps"] == pytest.approx(6.0 * math.sqrt(h.length_m / 2.0))
    assert out["controller"]["los_pid"]["lookahead_min_m"] == pytest.approx(4.0 * h.length_m)
    assert "hull_family" not in out and vessel == h.vessel
    with pytest.raises(ValueError, match="radius_lengths"):
        hf.scenario_data({**data, "hull_family": {"seed": 1, "index": 1, "radius_lengths": 30.0}})
    with pytest.raises(ValueError, match="index"):
        hf.scenario_data({**data, "hull_family": {"seed": 1, "index": -1}})
    # the files for usv run load back as the same hull
    assert hf.main(["1", "1", str(tmp_path)]) == 0
    sc = load_scenario(tmp_path / f"{vessel.name}_circle.toml")
    assert sc.vessel.m11 == pytest.approx(vessel.m11) and sc.vessel.thrusters == vessel.thrusters
    assert sc.vessel.r_max_radps == pytest.approx(vessel.r_max_radps)


def test_a_sweep_axis_may_be_a_range():
    assert Axis.parse("hull_family.index=0..3").values == (0, 1, 2, 3)
    assert Axis.parse("hull_family.index=2,5").values == (2, 5)


def test_the_largest_hulls_gains_fit_the_parameter_table():
    """los_pid's gain rule on a family hull (up to 20 m: m33 ~ s^5) gives gains inside the
    LOS_* parameter ranges, so the autopilot takes them (hulls 7, 12 and 13 of seed 1, 14-18 m
    long, gave 3e6-1.2e7 N m s/rad against a range that ended at 1e6)."""
    import dataclasses

    from autopilot.control.los_pid import LosPidParams

    worst = hf.generate(1, 13).vessel
    s = 20.0 / hf.generate(1, 13).length_m                      # the family's longest hull, at +30 %
    big = dataclasses.replace(worst, m11=worst.m11 * s ** 3 * 1.3, m33=worst.m33 * s ** 5 * 1.3)
    for vessel in (hf.generate(1, 7).vessel, hf.generate(1, 12).vessel, worst, big):
        gains = LosPidParams.from_model(vessel.nominal_model())
        for f in dataclasses.fields(gains):
            param = f.metadata["spec"].param if "spec" in f.metadata else None
            value = getattr(gains, f.name)
            if param is not None and isinstance(value, float):
                assert param.min <= value <= param.max, (vessel.name, f.name, value, param)
