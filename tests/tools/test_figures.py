"""The paper-figure PNGs of ``tools.figures`` (Figures 3-10 of Qiu et al. 2019)."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest

from core.interface import ForceBox
from tools.figures import DPI, FIGSIZE_IN, FIGURES, decimate, write_figures
from tools.inprocess import RunLog, run_inprocess
from core.scenario import load_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EXPECTED = [
    "fig03_trajectory.png", "fig04_position.png", "fig05_tracking_errors.png",
    "fig06_velocity_errors.png", "fig07_control_inputs.png", "fig08_disturbances.png",
    "fig09_nn_terms.png", "fig10_alpha_u.png",
]


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height from the IHDR chunk, which must come first."""
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def logs() -> dict[str, RunLog]:
    sc = load_scenario()
    return {name: run_inprocess(sc, name, t_final_s=20.0) for name in ("asmc", "smc_baseline")}


def test_the_baseline_really_lacks_the_estimates(logs):
    # the premise of the "missing signal still renders" check below
    assert np.all(np.isnan(logs["smc_baseline"].signals["du_hat_N"]))
    assert np.any(np.isfinite(logs["asmc"].signals["du_hat_N"]))


@pytest.mark.slow
def test_writes_the_eight_paper_figures(logs, tmp_path):
    out = tmp_path / "figs"  # not yet there: write_figures creates it
    paths = write_figures(logs, out, ForceBox(), published_note="published: MIAC x_e 0.318 m, y_e 17.11 m")
    assert [p.name for p in paths] == EXPECTED == [name for name, _ in FIGURES]
    nominal_w, nominal_h = FIGSIZE_IN[0] * DPI, FIGSIZE_IN[1] * DPI
    for p in paths:
        assert p.parent == out and p.is_file()
        data = p.read_bytes()
        assert data.startswith(PNG_SIGNATURE), p.name
        w, h = png_size(data)
        # tight layout may trim a little; nothing absurd
        assert 0.6 * nominal_w <= w <= 1.05 * nominal_w, (p.name, w)
        assert 0.6 * nominal_h <= h <= 1.05 * nominal_h, (p.name, h)


@pytest.mark.slow
def test_figures_are_not_blank(logs, tmp_path):
    import matplotlib.image as mpimg

    for p in write_figures(logs, tmp_path, ForceBox()):
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[2] in (3, 4)
        rgb = img[..., :3]
        assert float(rgb.std()) > 0.02, p.name
        # some coloured (non-grey) ink: the controllers' curves were drawn
        chroma = rgb.max(axis=2) - rgb.min(axis=2)
        assert np.count_nonzero(chroma > 0.3) > 200, p.name


@pytest.mark.slow
def test_a_controller_without_the_signal_still_renders(logs, tmp_path):
    # only the baseline: no disturbance estimates, no NN terms at all
    paths = write_figures({"smc_baseline": logs["smc_baseline"]}, tmp_path, ForceBox())
    assert len(paths) == 8
    for p in paths:
        assert p.read_bytes().startswith(PNG_SIGNATURE)


@pytest.mark.slow
def test_any_controller_names_and_a_diverged_run(logs, tmp_path):
    lg = logs["asmc"]
    n = lg.t_s.size // 2
    blown = dataclasses.replace(
        lg, controller="mystery", t_s=lg.t_s[:n], state=lg.state[:n] * np.linspace(1, 1e6, n)[:, None],
        ref=lg.ref[:n], disturbance=lg.disturbance[:n], signals={k: v[:n] * 1e6 for k, v in lg.signals.items()},
        diverged_at_s=float(lg.t_s[n - 1]))
    no_errors = dataclasses.replace(lg, signals={k: (np.full_like(v, np.nan) if k in ("x_e_m", "y_e_m") else v)
                                                 for k, v in lg.signals.items()})
    paths = write_figures({"mystery": blown, "other": no_errors, "asmc": lg}, tmp_path, ForceBox())
    assert [p.name for p in paths] == EXPECTED


def test_decimate_keeps_extremes_and_bounds_the_length():
    t = np.arange(30001) * 0.02
    y = np.sin(t)
    y[12345] = 50.0
    y[20000] = -7.0
    y[100] = np.nan
    td, yd = decimate(t, y, max_points=1000)
    assert td.size <= 1100
    assert np.all(np.diff(td) > 0)
    assert np.nanmax(yd) == 50.0 and np.nanmin(yd) == -7.0
    short_t, short_y = decimate(t[:50], y[:50], max_points=1000)
    assert short_t.size == 50 and np.array_equal(short_y, y[:50], equal_nan=True)


@pytest.mark.slow
def test_the_full_paper_run_is_fast(tmp_path, paper_runs):
    import time

    lg = paper_runs["asmc"]
    assert lg.t_s.size == 30001
    t0 = time.perf_counter()
    write_figures({"asmc": lg, "copy": lg}, tmp_path, ForceBox())
    assert time.perf_counter() - t0 < 10.0
