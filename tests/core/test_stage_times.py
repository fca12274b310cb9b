"""core.stage_times: the per-stage histograms give the percentiles of what they were fed
(within a bin's +-3 %), laps sum within a step, a stage that did not run is no sample."""

import random

import pytest

from core.stage_times import BINS, StageTimes, _bin, _bin_mid_ns


def test_bins_are_contiguous_and_a_sixteenth_of_an_octave_wide():
    last = -1
    for ns in list(range(0, 4096)) + [2 ** k + j for k in range(12, 39) for j in (-1, 0, 1)]:
        b = _bin(ns)
        assert b >= last
        last = b
        assert abs(_bin_mid_ns(b) - ns) <= max(0.5, ns / 32.0 + 1e-9)   # half a bin: 1/32 of the value
    assert _bin(2 ** 60) == BINS - 1


def test_percentiles_of_a_known_distribution():
    rng = random.Random(3)
    xs = [int(rng.lognormvariate(9.0, 1.0)) for _ in range(50_000)]
    t = StageTimes(("a",))
    for x in xs:
        t.add(0, x)
    xs.sort()
    s = t.summary()["a"]
    assert s["samples"] == len(xs)
    assert s["p50"] == pytest.approx(xs[len(xs) // 2 - 1] / 1000.0, rel=0.035)
    assert s["p99"] == pytest.approx(xs[int(0.99 * len(xs)) - 1] / 1000.0, rel=0.035)
    assert s["max"] == pytest.approx(xs[-1] / 1000.0, abs=0.01)
    assert s["mean"] == pytest.approx(sum(xs) / len(xs) / 1000.0, abs=0.01)


def test_laps_sum_within_a_step_and_skipped_stages_are_no_sample():
    now = [0]
    t = StageTimes(("a", "b", "c"), clock_ns=lambda: now[0])
    for _ in range(10):
        t.start()
        now[0] += 1000
        t.lap(0)
        now[0] += 500
        t.lap(1)
        now[0] += 700
        t.lap(0)          # a stage entered twice in a step: one sample, the sum
        t.pending(1, 300)
        t.commit()
    s = t.summary()
    assert s["a"]["samples"] == 10 and s["a"]["max"] == 1.7
    assert s["b"]["samples"] == 10 and s["b"]["max"] == 0.8
    assert s["c"] == {"p50": None, "p99": None, "mean": None, "max": None, "samples": 0}
    means = t.window_means_us()
    assert means[:2] == [1.7, 0.8] and means[2] != means[2]        # NaN: did not run
    assert t.window_means_us()[0] != t.window_means_us()[0]         # reset


def test_without_a_clock_nothing_is_timed():
    t = StageTimes(("a",))
    t.start()
    t.lap(0)
    t.commit()
    assert t.summary()["a"]["samples"] == 0
