"""How a run was flown (tools/flight.py, issue 18 item 2): the yaw-rate demand, the
vessel files' admissible yaw rate against the open-loop turn, admissibility, and the
figures of an in-process run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.scenario import load_scenario
from core.vessel import load_vessel
from tools import flight
from tools.inprocess import run_inprocess


def test_the_yaw_rate_demand_inverts_the_yaw_damping():
    v = load_vessel("cybership2_paper")
    r = np.array([-13.0, -0.5, 0.0, 0.3, 12.0])
    assert flight.yaw_rate_demand(v, flight.yaw_resistance_Nm(v, r)) == pytest.approx(r, abs=1e-9)
    # the paper vessel at its box: eq (51)'s cubic term against 450 N m
    assert flight.yaw_rate_demand(v, 450.0) == pytest.approx(12.458, abs=0.01)


@pytest.mark.parametrize("name", ["otter", "cybership2"])
def test_the_vessel_files_state_their_open_loop_turn(name):
    v = load_vessel(name)
    assert v.r_max_radps == pytest.approx(flight.steady_turn_radps(v), rel=0.01)


def test_the_paper_vessel_states_a_boats_turn_not_its_models():
    v = load_vessel("cybership2_paper")
    assert v.r_max_radps == 0.5 < flight.steady_turn_radps(v)


def test_admissible_needs_all_three():
    ok = {"max_abs_r_radps": 0.1, "yaw_at_limit_fraction": 0.05, "reversals_per_s": 0.5, "r_max_radps": 0.35}
    assert flight.admissible(ok)
    assert not flight.admissible({**ok, "max_abs_r_radps": 0.35})
    assert not flight.admissible({**ok, "yaw_at_limit_fraction": 0.10})
    assert not flight.admissible({**ok, "reversals_per_s": 1.0})
    assert flight.admissible({**ok, "r_max_radps": None, "max_abs_r_radps": 99.0})


def test_an_otter_circle_in_process_is_flown_admissibly():
    """asmc_extended on otter_circle, 90 s, the one pipeline (``figures["flight"]``: what
    ``usv run`` writes to summary.json): measured max |r| 0.078 rad/s, demand p99 0.154,
    never at the yaw limit, no reversal, 52.5 Wh/km; bounds with a margin."""
    sc = load_scenario("otter_circle")
    log = run_inprocess(sc, "asmc_extended", t_final_s=90.0)
    f = log.figures["flight"]
    assert set(flight.KEYS) <= set(f)
    assert 0.05 < f["max_abs_r_radps"] < 0.15 and f["yaw_rate_demand_p99_radps"] < 0.2
    assert f["yaw_at_limit_fraction"] == 0.0 and f["reversals_per_s"] == 0.0
    assert 30.0 < f["energy_Wh_per_km"] < 80.0 and f["admissible"]
    assert math.isclose(f["r_max_radps"], 0.349)
