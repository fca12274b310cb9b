"""The published figures against the checked-in baselines (``tests/baselines/*.json``), to the
last digit. A change meant to move them regenerates them with ``usv baselines --write``
(``tools/baselines.py``) and the diff shows in review."""

from __future__ import annotations

import json

import pytest

from drivers import json_files
from tools import baselines as bl


def _check(name: str) -> None:
    diffs = bl.check(bl.baseline(name))
    assert not diffs, (
        f"{len(diffs)} figure(s) of {name} differ from tests/baselines/{name}.json "
        f"(if the change is meant to move them: {bl.COMMAND}):\n  " + "\n  ".join(diffs[:40])
    )


@pytest.mark.parametrize("name", [b.name for b in bl.BASELINES if not b.slow])
def test_in_process_figures_equal_the_baseline(name):
    _check(name)


@pytest.mark.slow
@pytest.mark.processes
@pytest.mark.parametrize("name", [b.name for b in bl.BASELINES if b.slow])
def test_two_process_figures_equal_the_baseline(name):
    _check(name)


def test_every_baseline_is_checked_in_as_strict_json():
    for b in bl.BASELINES:
        text = (bl.BASELINE_DIR / b.file).read_text()
        doc = json_files.loads_strict(text)
        # sorted and indented: a regenerated file differs only where a figure moved
        assert text == json_files.dumps(doc, sort_keys=True) + "\n", b.file


def test_the_paper_figures_are_the_published_ones():
    """The numbers README, docs/controller.md and the integrator's check quote."""
    rep = json.loads((bl.BASELINE_DIR / "reproduce.json").read_text())["controllers"]["asmc"]
    assert (rep["miac_x_m"], rep["miac_y_m"], rep["steady_max_error_m"]) == (
        1.2524916814489755,
        15.05325089178009,
        0.9506859028791655,
    )
    run = json.loads((bl.BASELINE_DIR / "run_paper_circle.json").read_text())
    assert (
        run["miac_x_m"],
        run["miac_y_m"],
        run["steady_max_error_m"],
        run["saturated_fraction"],
    ) == (1.25698191818978, 14.967836383141451, 0.929382929320319, 0.001166627779074031)


def test_differences_name_every_figure_that_moved():
    old = {"a": {"x": 1.0, "y": None}, "b": [1, 2], "c": "same"}
    new = {"a": {"x": 1.0000000000000002, "y": 3.0}, "b": [1, 2], "c": "same", "d": 1}
    assert bl.differences(old, new) == [
        "a.x: 1.0 -> 1.0000000000000002",
        "a.y: null -> 3.0",
        "d: (new) -> 1",
    ]
    assert bl.differences(old, old) == []
    assert bl.differences({"n": 1}, {"n": 1.0}) == ["n: 1 -> 1.0"]  # an int that became a float


def test_the_command_reports_and_exits_1_on_a_difference(tmp_path, capsys, monkeypatch):
    from tools.cli import main as usv

    fake = bl.Baseline(
        "fake",
        lambda: {"controllers": {"asmc": {"miac_y_m": 15.05325089178009 * 1.05}}},
        slow=False,
    )
    monkeypatch.setattr(bl, "BASELINES", (fake,))
    # every figure 5 % off would pass a loose bound; the baseline sees it
    json_files.write(
        tmp_path / fake.file,
        {"controllers": {"asmc": {"miac_y_m": 15.05325089178009}}},
        sort_keys=True,
    )
    assert usv(["baselines", "--dir", str(tmp_path)]) == 1
    out = capsys.readouterr()
    assert (
        "controllers.asmc.miac_y_m: 15.05325089178009 -> 15.805913436369096" in out.out
        and bl.COMMAND in out.err
    )
    assert usv(["baselines", "--write", "--dir", str(tmp_path)]) == 0
    assert usv(["baselines", "--dir", str(tmp_path)]) == 0
    assert usv(["baselines", "--only", "nonesuch"]) == 2
