"""One pipeline: an in-process run (``tools/inprocess.py``, what ``usv sweep`` runs per case)
gives the ``summary.json`` figures (the autopilot's, the truth's, ``flight``) of the same
scenario's lockstep run through the wires,
to the last digit, for every shipped scenario and every registered controller.

The quick check runs the two real runners (``SitlRunner``, ``AutopilotRunner``) in two
threads of this process, joined by what ``usv run`` joins them with but the process
boundary: MAVLink 2 over a loopback UDP socket (packed and parsed by pymavlink) and CAN
frames on a python-can bus (DroneCAN framing and ``Decoder``); the figures are written
and read by ``tools/run.py`` (``summarize``, the truth from the logs). The slow checks run
``usv run`` itself (three processes): the full paper run, and a short run of every scenario.
"""

from __future__ import annotations

import gc
import json
import math
import threading
import uuid
from pathlib import Path

import pytest

from autopilot.clock import LockstepClock
from autopilot.control.registry import CONTROLLERS
from autopilot.runner import AutopilotRunner

from core.scenario import load_scenario, shipped_scenarios
from drivers.can_bus import CanConfig, open_bus
from drivers.mavlink_link import MavlinkLink, free_udp_port
from drivers.signals import StopFlag
from pymavlink import mavutil
from sitl.runner import SitlRunner
from tools import flight
from tools import run as usv_run
from tools.compose import compose
from tools.inprocess import FIGURES, TRUTH_FIGURES, run_inprocess

QUICK_TF_S = 4.0


def _quiet(line: str) -> None:
    pass


def through_the_wires(scenario: str, controller: str, tf: float, out: Path) -> dict:
    """The ``summary.json`` figures of a lockstep run of the two runners over UDP and CAN."""
    both = compose(load_scenario(scenario))
    can_cfg = CanConfig("virtual", f"pipeline-{uuid.uuid4().hex}")
    port = free_udp_port()
    stop = StopFlag()
    with MavlinkLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1) as ap_mav, \
            MavlinkLink(f"udpout:127.0.0.1:{port}", source_system=1,
                        source_component=mavutil.mavlink.MAV_COMP_ID_GPS) as sitl_mav, \
            open_bus(can_cfg) as ap_bus, open_bus(can_cfg) as sitl_bus:
        ap = AutopilotRunner(both.autopilot, ap_mav, ap_bus, LockstepClock(), controller, out, stop, log=_quiet,
                             t_final_s=tf)
        sitl = SitlRunner(both.sitl, sitl_mav, sitl_bus, lockstep=True, out_dir=out, t_final_s=tf, log=_quiet)
        thread = threading.Thread(target=ap.run, daemon=True)
        thread.start()
        try:
            code = sitl.run()
        finally:
            while thread.is_alive() and ap.pipeline.t_last_s is not None and ap.pipeline.t_last_s < tf - 1e-9 \
                    and code == 0:
                thread.join(0.01)          # the last tick is in flight: let the step take it
            stop.request("the SITL ended")
            thread.join(30.0)
            gc.unfreeze()                  # the runners froze this process's objects
    assert code == 0 and not thread.is_alive()
    assert usv_run._lockstep_check(out) is None
    doc = usv_run.summarize(out, both.scenario, {"autopilot": 0, "sitl": 0}, tf)
    doc["truth"] = usv_run._truth(out, None)
    return doc


def _no_value(x) -> bool:
    """A figure without a value: NaN in process, null in summary.json (strict JSON)."""
    return x is None or (isinstance(x, float) and math.isnan(x))


def _same(a, b) -> bool:
    return a == b or (_no_value(a) and _no_value(b))


def assert_same_figures(doc: dict, figures: dict) -> None:
    for key in FIGURES:
        assert _same(doc.get(key), figures.get(key)), (key, doc.get(key), figures.get(key))
    truth, mine = doc["truth"], figures["truth"]
    assert (truth is None) == (mine is None), (truth, mine)
    if truth is not None:
        for key in (*TRUTH_FIGURES, "samples"):
            assert _same(truth[key], mine[key]), ("truth", key, truth[key], mine[key])
    flown, mine = doc.get("flight"), figures["flight"]
    assert (flown is None) == (mine is None), (flown, mine)
    if flown is not None:
        for key in flight.KEYS:
            assert _same(flown[key], mine[key]), ("flight", key, flown[key], mine[key])


SCENARIOS = shipped_scenarios()


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_in_process_is_the_lockstep_run_to_the_last_digit(scenario, controller, tmp_path):
    doc = through_the_wires(scenario, controller, QUICK_TF_S, tmp_path)
    log = run_inprocess(load_scenario(scenario), controller, t_final_s=QUICK_TF_S)
    assert_same_figures(doc, log.figures)
    assert doc["failsafe_steps"] == log.figures["failsafe_steps"]


def _usv_run(args: list[str]) -> dict:
    from tools.cli import main as usv

    out = Path(args[args.index("--out") + 1])
    assert usv(["run", *args, "--gcs", "none", "--no-rerun"]) == 0
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
@pytest.mark.processes
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_usv_run_of_every_scenario_is_its_in_process_run(scenario, tmp_path):
    doc = _usv_run([scenario, "--tf", "10", "--out", str(tmp_path)])
    assert_same_figures(doc, run_inprocess(load_scenario(scenario), t_final_s=10.0).figures)


@pytest.mark.slow
@pytest.mark.processes
def test_the_full_paper_run_is_its_in_process_run(tmp_path):
    """600 s of paper_circle: ``usv run``'s figures (the published ones, README) are the sweep's."""
    doc = _usv_run(["paper_circle", "--out", str(tmp_path)])
    log = run_inprocess(load_scenario("paper_circle"))
    assert_same_figures(doc, log.figures)
    assert (doc["miac_x_m"], doc["miac_y_m"], doc["steady_max_error_m"], doc["saturated_fraction"]) == (
        1.25698191818978, 14.967836383141451, 0.929382929320319, 0.001166627779074031)
