"""The failsafes' registry and checks (autopilot/failsafe.py): pure, fed time and state."""

import math

import pytest

from autopilot import failsafe as fs
from autopilot.failsafe import FailsafeInputs as In, FailsafeLimits, Response

LIM = FailsafeLimits(nav_timeout_s=0.5, source_timeout_s=2.0, gcs_timeout_s=5.0)


def test_priority_order_and_responses():
    assert [(f.name, f.response) for f in fs.failsafes()] == [
        ("nav_untrusted", Response.STOP), ("nav_stale", Response.STOP), ("source_silent", Response.STOP),
        ("can_conflict", Response.MODE), ("gcs_lost", Response.MODE), ("battery_critical", Response.MODE),
        ("battery_low", Response.MODE), ("fence_breach", Response.MODE)]
    assert [f.name for f in fs.failsafes(Response.MODE)] == ["can_conflict", "gcs_lost", "battery_critical",
                                                             "battery_low", "fence_breach"]


def test_defaults_are_healthy():
    assert fs.active(In(), LIM) == [] and fs.stop_reason(In(123.0), LIM) is None


def test_navigation_texts_as_the_runner_logs_them():
    assert fs.stop_reason(In(nav_age_s=math.inf, nav_started=False), LIM) == "waiting for navigation"
    assert fs.stop_reason(In(nav_age_s=0.731), LIM) == "navigation stale (age 0.73 s > 0.5 s)"
    assert fs.stop_reason(In(nav_age_s=math.nan), LIM) is not None              # NaN fails closed
    assert fs.stop_reason(In(nav_age_s=0.5), LIM) is None


def test_the_higher_priority_reason_wins():
    both = In(nav_age_s=1.0, source_silence_s=3.0, gcs_silence_s=9.0)
    assert [f.name for f, _ in fs.active(both, LIM)] == ["nav_stale", "source_silent", "gcs_lost"]
    assert fs.stop_reason(both, LIM).startswith("navigation stale")
    assert fs.stop_reason(In(source_silence_s=2.5), LIM) == "no MAVLink input for 2 s"
    assert fs.first(both, LIM, Response.STOP)[0] is fs.nav_stale and fs.first(In(), LIM) is None


def test_gcs_loss_only_after_a_gcs_was_heard():
    assert fs.gcs_lost(In(gcs_silence_s=None), LIM) is None
    assert fs.gcs_lost(In(gcs_silence_s=5.0), LIM) is None
    assert fs.gcs_lost(In(gcs_silence_s=5.01), LIM) == "GCS link lost"


def test_a_new_failsafe_is_one_registration(monkeypatch):
    monkeypatch.setattr(fs, "_FAILSAFES", dict(fs._FAILSAFES))

    @fs.failsafe("water_ingress", 15, Response.STOP)
    def water_ingress(inp, lim):
        return "water in the hull" if inp.now_s > 100.0 else None

    assert [f.name for f in fs.failsafes()] == ["nav_untrusted", "nav_stale", "water_ingress", "source_silent",
                                                "can_conflict", "gcs_lost", "battery_critical", "battery_low",
                                                "fence_breach"]
    assert fs.stop_reason(In(200.0, source_silence_s=9.0), LIM) == "water in the hull"
    with pytest.raises(ValueError):
        fs.failsafe("other", 15, Response.STOP)(water_ingress.check)


def test_an_untrusted_source_stops_before_staleness_and_names_why():
    lim = fs.FailsafeLimits()
    why = "navigation source rejected: position jump"
    assert fs.stop_reason(fs.FailsafeInputs(nav_untrusted=why, nav_age_s=10.0), lim) == why
    assert fs.stop_reason(fs.FailsafeInputs(nav_untrusted=None), lim) is None
