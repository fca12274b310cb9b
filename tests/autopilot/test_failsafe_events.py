"""Failsafes as events (autopilot/failsafe_events.py): pure, fed times and the checks' inputs.
One entry and one exit per outage whatever its reason text does, a change of failsafe while
one holds, the counts, and the STATUSTEXT limit."""

import pytest

from autopilot import failsafe as fs
from autopilot.failsafe_events import CHANGE, ENTRY, EXIT, FailsafeCounts, FailsafeSlot, TextLimiter

LIM = fs.FailsafeLimits(nav_timeout_s=0.5, source_timeout_s=2.0)
DT = 0.02


def _stop(slot, t, **inputs):
    hit = fs.first(fs.FailsafeInputs(t, **inputs), LIM, fs.Response.STOP)
    return slot.update(t, *((hit[0].name, hit[1]) if hit else (None, None)))


def _outage(slot, t0, t1, t_end):
    """Fixes every step but none in [t0, t1): the age the estimator would report."""
    events, last_fix = [], 0.0
    for k in range(int(round(t_end / DT))):
        t = k * DT
        if not t0 <= t < t1:
            last_fix = t
        if (ev := _stop(slot, t, nav_age_s=t - last_fix)) is not None:
            events.append(ev)
    return events


def test_a_navigation_outage_is_one_entry_and_one_exit_with_its_duration():
    counts = FailsafeCounts(["nav_stale"])
    slot = FailsafeSlot(counts)
    events = _outage(slot, 10.0, 12.5, 20.0)          # 2.5 s without fixes: ~100 steps stale
    assert [(e.kind, e.name) for e in events] == [(ENTRY, "nav_stale"), (EXIT, "nav_stale")]
    entry, exit_ = events
    assert entry.t_s == pytest.approx(10.5) and entry.reason == "navigation stale (age 0.52 s > 0.5 s)"
    assert exit_.t_s == pytest.approx(12.5) and exit_.duration_s == pytest.approx(2.0)
    assert exit_.reason == "navigation stale (age 2.50 s > 0.5 s)"    # the last text; the identity is the name
    assert counts.summary(20.0)["nav_stale"] == {"entries": 1, "total_s": pytest.approx(2.0),
                                                 "longest_s": pytest.approx(2.0), "active": False}


def test_counts_over_outages_and_one_still_active():
    counts = FailsafeCounts(["nav_stale", "source_silent"])
    slot = FailsafeSlot(counts)
    _outage(slot, 2.0, 3.0, 5.0)
    _outage(slot, 6.0, 9.0, 10.0)                      # (the slot is fed from t=0 again: fine for counts)
    s = counts.summary(10.0)
    assert s["nav_stale"]["entries"] == 2 and s["nav_stale"]["longest_s"] == pytest.approx(2.5)
    assert s["nav_stale"]["total_s"] == pytest.approx(0.5 + 2.5)
    assert s["source_silent"] == {"entries": 0, "total_s": 0.0, "longest_s": 0.0, "active": False}
    assert slot.update(11.0, "nav_stale", "x") is not None and counts.summary(12.5)["nav_stale"] == {
        "entries": 3, "total_s": pytest.approx(0.5 + 2.5 + 1.5), "longest_s": pytest.approx(2.5), "active": True}


def test_a_change_of_failsafe_while_one_holds_is_one_event():
    counts = FailsafeCounts(["nav_untrusted", "nav_stale"])
    slot = FailsafeSlot(counts)
    assert _stop(slot, 0.0) is None
    ev = _stop(slot, 1.0, nav_untrusted="navigation source rejected: position jump", nav_age_s=0.6)
    assert (ev.kind, ev.name) == (ENTRY, "nav_untrusted")
    assert _stop(slot, 1.5, nav_untrusted="navigation source rejected: frozen", nav_age_s=1.1) is None
    assert slot.reason == "navigation source rejected: frozen"       # same failsafe, new text
    ev = _stop(slot, 2.0, nav_age_s=1.6)                             # trusted again, still stale
    assert (ev.kind, ev.name, ev.previous, ev.duration_s) == (CHANGE, "nav_stale", "nav_untrusted", 1.0)
    ev = _stop(slot, 2.25)
    assert (ev.kind, ev.name, ev.duration_s) == (EXIT, "nav_stale", 0.25)
    s = counts.summary(3.0)
    assert (s["nav_untrusted"]["entries"], s["nav_stale"]["entries"]) == (1, 1)
    assert (s["nav_untrusted"]["total_s"], s["nav_stale"]["total_s"]) == (1.0, 0.25)


def test_the_wait_for_the_first_fix_is_held_but_not_counted():
    counts = FailsafeCounts(["nav_stale"])
    slot = FailsafeSlot(counts, initial=("nav_stale", "waiting for navigation"))
    assert _stop(slot, 0.0, nav_age_s=float("inf"), nav_started=False) is None
    ev = _stop(slot, 1.2)
    assert (ev.kind, ev.reason, ev.duration_s, ev.counted) == (EXIT, "waiting for navigation", 1.2, False)
    assert counts.summary(2.0)["nav_stale"]["entries"] == 0


def test_until_the_first_fix_a_silent_source_is_still_the_start_up_wait():
    counts = FailsafeCounts(["nav_stale", "source_silent"])
    slot = FailsafeSlot(counts, initial=("nav_stale", "waiting for navigation"))
    ev = _stop(slot, 0.0, source_silence_s=2.5)                   # a SITL slow to start (lockstep: t = 0)
    assert (ev.kind, ev.name, ev.previous, ev.counted) == (CHANGE, "source_silent", "nav_stale", False)
    assert _stop(slot, 0.0).counted is False                       # the first fix
    ev = _stop(slot, 30.0, source_silence_s=2.5)                   # a real silence later on
    assert (ev.kind, ev.counted) == (ENTRY, True)
    assert [counts.summary(31.0)[n]["entries"] for n in ("nav_stale", "source_silent")] == [0, 1]


def test_texts_are_limited_per_key_and_the_latest_held_one_goes_out():
    lim = TextLimiter(burst=3, interval_s=1.0)
    flap = [(k * DT, f"text {k}") for k in range(50)]              # a failsafe flapping every step
    sent = [text for t, text in flap if lim.offer(t, "stop", text)]
    assert sent == ["text 0", "text 1", "text 2"]
    assert lim.offer(0.0, "can_conflict", "other key")              # its own budget
    assert lim.due(0.5) == [] and lim.due(1.0) == [("text 49 (46 more not sent)", 0)]
    assert lim.suppressed == 46 and lim.due(5.0) == []
    assert lim.offer(5.0, "stop", "entry") and lim.offer(7.5, "stop", "exit")   # an outage: both sent
    with pytest.raises(ValueError):
        TextLimiter(burst=0)


# -- boundaries and exact figures (issue 12 item 7: the mutation run's survivors) ----------

def test_counts_of_a_failsafe_not_named_at_start_begin_at_zero():
    counts = FailsafeCounts([])
    counts.enter("can_conflict", 1.0)
    assert counts.summary(1.25)["can_conflict"] == {"entries": 1, "total_s": 0.25, "longest_s": 0.25,
                                                    "active": True}
    assert counts.exit("can_conflict", 1.5) == 0.5
    assert counts.summary(9.0)["can_conflict"] == {"entries": 1, "total_s": 0.5, "longest_s": 0.5, "active": False}
    assert counts.exit("can_conflict", 2.0) is None        # not held: no duration, counts unchanged
    assert counts.exit("never_entered", 2.0) is None
    assert counts.summary(9.0)["can_conflict"]["total_s"] == 0.5


def test_an_open_failsafe_counts_up_to_now_from_zero():
    counts = FailsafeCounts(["nav_stale"])
    counts.enter("nav_stale", 10.0)
    assert counts.summary(10.0)["nav_stale"]["total_s"] == 0.0
    assert counts.summary(10.3)["nav_stale"]["total_s"] == pytest.approx(0.3)
    assert counts.summary(9.0)["nav_stale"]["total_s"] == 0.0     # a clock behind the entry: never negative


def test_the_start_up_wait_ends_with_its_own_reason():
    slot = FailsafeSlot(FailsafeCounts(["nav_stale"]), initial=("nav_stale", "waiting for navigation"))
    assert slot.reason == "waiting for navigation"
    ev = slot.update(0.0, None)                                   # the first fix at once
    assert (ev.kind, ev.name, ev.reason, ev.counted) == (EXIT, "nav_stale", "waiting for navigation", False)


def test_a_change_event_carries_its_time_and_the_new_reason():
    slot = FailsafeSlot(FailsafeCounts(["nav_untrusted", "nav_stale"]))
    slot.update(1.0, "nav_untrusted", "navigation source rejected: frozen")
    ev = slot.update(2.5, "nav_stale", "navigation stale (age 1.00 s > 0.5 s)")
    assert (ev.kind, ev.t_s, ev.reason, ev.duration_s) == (CHANGE, 2.5, "navigation stale (age 1.00 s > 0.5 s)", 1.5)


def test_active_lists_only_the_failsafes_of_the_response_asked_for():
    inp = fs.FailsafeInputs(10.0, nav_age_s=9.0, source_silence_s=9.0, gcs_silence_s=99.0)
    lim = fs.FailsafeLimits(nav_timeout_s=0.5, source_timeout_s=2.0, gcs_timeout_s=5.0)
    assert [f.name for f, _ in fs.active(inp, lim)] == ["nav_stale", "source_silent", "gcs_lost"]
    assert [f.name for f, _ in fs.active(inp, lim, fs.Response.STOP)] == ["nav_stale", "source_silent"]
    assert [f.name for f, _ in fs.active(inp, lim, fs.Response.MODE)] == ["gcs_lost"]


def test_the_runner_text_limit_is_3_at_once_then_one_per_second():
    lim = TextLimiter()                                           # the runner's (docs/failsafes.md)
    assert [lim.offer(0.0, "stop", f"t{k}") for k in range(4)] == [True, True, True, False]
    assert lim.due(0.99) == [] and lim.due(1.0) == [("t3", 0)]    # one held text: no "more not sent"
    assert not lim.offer(1.0, "stop", "a") and not lim.offer(1.1, "stop", "b")
    assert lim.due(2.0) == [("b (1 more not sent)", 0)]


def test_the_refill_is_one_text_per_interval():
    lim = TextLimiter(burst=1, interval_s=2.0)
    assert lim.offer(10.0, "k", "a") and not lim.offer(10.5, "k", "b")
    assert lim.due(11.0) == [] and lim.due(11.99) == [] and lim.due(12.0) == [("b", 0)]


@pytest.mark.parametrize("burst,interval_s,ok", [(1, 1.0, True), (0, 1.0, False), (1, 1e-9, True),
                                                 (1, 0.0, False), (1, -1.0, False)])
def test_text_limiter_settings_at_their_bounds(burst, interval_s, ok):
    if ok:
        assert TextLimiter(burst=burst, interval_s=interval_s).burst == burst
    else:
        with pytest.raises(ValueError, match=r"text limiter: burst >= 1 and interval_s > 0, got"):
            TextLimiter(burst=burst, interval_s=interval_s)
