"""usv run's rate figures without processes: the missed-steps line and the speed-up a
calibration's lockstep factor allows (tools/run.py)."""

from tools import run as usv_run


def test_a_run_that_missed_steps_says_how_many_of_how_many():
    assert usv_run.missed_line({"loop": {"steps": 990, "missed": 0}}, "real time") is None
    assert usv_run.missed_line({}, "real time") is None
    line = usv_run.missed_line({"loop": {"steps": 990, "missed": 10}}, "real time x10")
    assert line.startswith("usv run: 10 of 1000 control steps missed (1.00 %, real time x10)")


def test_the_next_probe_keeps_what_the_last_kept_up_with_and_a_fifth_in_hand():
    assert usv_run.next_speedup(10.0, 0.0829) == 7.3
    assert usv_run.next_speedup(10.0, 0.5) == 4.0
    assert usv_run.next_speedup(1.2, 0.9) == 1.0
