"""The Rerun web viewer in a browser: ``usv review RECORDING --web`` serves a run's
recording, headless Chromium opens it, and the default blueprint's views draw data.

A view "draws data" when its region of the screenshot holds pixels of the series colours
(saturated: max - min channel > 100; the viewer's own chrome is grey and white there);
the page before the viewer has loaded is the blank reference. Regions are fractions of a
1600-pixel-wide page with the viewer's side panels open (Rerun 0.41 and
``core/recording_blueprint.py``): the map, the position errors, the d_u estimate.
The browser test needs Debian's ``chromium`` (``.ci/run`` installs it) and is skipped
without one; the port checks and the live run's server need no browser and always run.
"""

from __future__ import annotations

import io
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivers.can_bus import find_free_port
from tools.browser import HeadlessBrowser, find_chromium
from tools.cli import main as usv

needs_chromium = pytest.mark.skipif(find_chromium() is None, reason="no Chromium (apt-get install chromium)")

#: (name, x0, x1, y0, y1) as fractions of the screenshot of a 1600 x 1000 window.
VIEWS = (("map", 0.14, 0.39, 0.08, 0.60), ("position errors", 0.42, 0.80, 0.07, 0.15),
         ("d_u estimate vs true", 0.42, 0.80, 0.45, 0.53))
MIN_PIXELS = 150
LOAD_TIMEOUT_S = 400.0


def coloured_pixels(png: bytes) -> dict[str, int]:
    """Per view region, the number of saturated (series-coloured) pixels."""
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    spread = img.max(axis=2) - img.min(axis=2)
    h, w = spread.shape
    return {name: int(np.count_nonzero(spread[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)] > 100 / 255))
            for name, x0, x1, y0, y1 in VIEWS}


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("webrun")
    assert usv(["run", "--tf", "30", "--out", str(out), "--gcs", "none"]) == 0
    return out / "run.rrd"


def _served_url(proc: subprocess.Popen, timeout_s: float = 60.0) -> str:
    deadline = time.monotonic() + timeout_s
    for line in proc.stderr:
        if "web viewer at " in line:
            return line.split("web viewer at ", 1)[1].strip()
        assert time.monotonic() < deadline, "usv review --web printed no URL"
    raise AssertionError(f"usv review --web ended with {proc.wait()} before serving")


@needs_chromium
@pytest.mark.slow
@pytest.mark.processes
def test_review_web_serves_the_recording_and_the_blueprint_draws_data(recording, tmp_path):
    web, grpc = find_free_port(), find_free_port()
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "review", str(recording), "--web", str(web), str(grpc)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        url = _served_url(proc)
        assert url == f"http://localhost:{web}/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{grpc}%2Fproxy"
        with HeadlessBrowser(url, width=1600, height=1000) as browser:
            blank = coloured_pixels(browser.screenshot())     # before the viewer has loaded
            deadline = time.monotonic() + LOAD_TIMEOUT_S
            while True:
                png = browser.screenshot()
                counts = coloured_pixels(png)
                if all(n >= MIN_PIXELS for n in counts.values()) or time.monotonic() > deadline:
                    break
                time.sleep(5.0)
        (tmp_path / "viewer.png").write_bytes(png)
        assert all(n < MIN_PIXELS for n in blank.values()), blank
        assert all(n >= MIN_PIXELS for n in counts.values()), (counts, tmp_path / "viewer.png")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_web_ports_are_checked():
    assert usv(["review", "nonexistent.rrd", "--web", "x"]) == 2
    from tools.web_viewer import ports

    assert ports([], "--web") == (9090, 9876) and ports(["8000"], "--web") == (8000, 9876)
    assert ports([], "--viewer web", (9110, 9896)) == (9110, 9896)          # instance 2's
    with pytest.raises(ValueError, match="1..65535"):
        ports(["70000"], "--web")
    with pytest.raises(ValueError, match="at most"):
        ports(["1", "2", "3"], "--web")
    from drivers.rerun_sink import WebViewerServer

    with pytest.raises(ValueError, match="must differ"):
        WebViewerServer(web_port=9000, grpc_port=9000)


@pytest.mark.slow
@pytest.mark.processes
def test_run_viewer_web_serves_the_live_run_and_leaves_the_server_running(tmp_path):
    import os
    import signal
    import urllib.request

    web, grpc = find_free_port(), find_free_port()
    done = subprocess.run([sys.executable, "-m", "tools.cli", "run", "--tf", "5", "--out", str(tmp_path), "--gcs", "none",
                           "--viewer", "web", str(web), str(grpc)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stderr.splitlines() if "web viewer at " in x)
    pgid = int(line.rsplit("kill -- -", 1)[1].rstrip(")"))
    try:
        assert f"http://localhost:{web}/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{grpc}%2Fproxy" in line
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as page:   # the viewer's page
            assert page.status == 200 and b"rerun" in page.read().lower()
        from tools.review_data import load_recording

        # both processes teed their part to the server (each says so in the recording)
        live = [e for e in load_recording(tmp_path / "run.rrd").events if e.text.startswith("live view at")]
        assert [e.text for e in live] == [f"live view at rerun+http://127.0.0.1:{grpc}/proxy"] * 2
    finally:
        os.killpg(pgid, signal.SIGTERM)
