"""The trajectory-optimisation bound (tools/bound.py, issue 18 item 2) on a short window:
its model is the project's plant (one-interval gap to sitl.dynamics.Hull) and it honours
the admissibility constraints. The 200 s cells of docs/admissible.md are the slow run."""

from __future__ import annotations

import pytest

pytest.importorskip("casadi")

from tools.bound import solve  # noqa: E402
from tools.campaign.cases import read_scenario_data, scenario_from_data  # noqa: E402
from tools.compose import compose  # noqa: E402


def _cell(radius_m: float, speed_mps: float):
    data, src, base = read_scenario_data("paper_envelope")
    data["trajectory"].update(radius_m=radius_m, speed_mps=speed_mps)
    return compose(scenario_from_data(data, src, base))


def test_a_short_window_is_the_plants_and_admissible():
    res = solve(_cell(300.0, 1.0), window_s=20.0, intervals=40, substeps=5)
    assert res.status == "Solve_Succeeded"
    assert 0.0 <= res.error_m < 0.5 and res.replay_max_error_m < 0.05
    assert res.model_defect_m < 1e-3                      # the optimiser's plant is sitl's Hull
    assert res.max_abs_r_radps <= 0.5 + 1e-6 and res.min_u_mps >= -1e-6


@pytest.mark.slow
def test_the_paper_cell_r300_u1_is_not_infeasible():
    """40 s from 300 s, 80 intervals: measured 0.039 m (replayed through the Hull 0.043 m)
    with |r| <= 0.5 rad/s and u >= 0, sideslip to 90 deg: the law's 0.48 m there spins."""
    res = solve(_cell(300.0, 1.0), window_s=40.0, intervals=80)
    assert res.status == "Solve_Succeeded" and res.model_defect_m < 1e-3
    assert 0.02 < res.error_m < 0.06 and res.replay_max_error_m < 0.08
