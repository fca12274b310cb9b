"""Shared fixtures. The MAVLink wire and the ids live in ``mavlink_wire.py`` (imported by the
tests that use them); markers are declared in pyproject.toml (``-m "not slow"``: quick loop)."""

from __future__ import annotations

import pytest


class PaperRuns:
    """The paper's setting (``paper_ideal``: the paper circle, full-state feedback, the ideal
    actuator; what ``usv reproduce`` runs; 600 s) run in process, once per controller per test
    session, on first use: ``runs.scenario``, ``runs["asmc"]``. Logs are shared: read only."""

    def __init__(self) -> None:
        from core.scenario import load_scenario

        self.scenario = load_scenario("paper_ideal")
        self._logs: dict = {}

    def __getitem__(self, controller: str):
        if controller not in self._logs:
            from tools.inprocess import run_inprocess

            self._logs[controller] = run_inprocess(self.scenario, controller)
        return self._logs[controller]


@pytest.fixture(scope="session")
def paper_runs() -> PaperRuns:
    """One paper run per controller for the whole test run (tests/conftest.py ``PaperRuns``)."""
    return PaperRuns()
