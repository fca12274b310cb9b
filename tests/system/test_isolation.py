"""Runs on one machine never touch each other (issue 19, item 1): two ``usv run`` at once take
different instances (every port + 10 N), each gets the figures of a run alone, and each
ground-station port carries one vehicle only; a ground station heard on a run's port is named
in ``summary.json`` ``gcs.seen``, and whatever an outside input changed is in
``outside_inputs``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from drivers.mavlink_link import MavlinkLink
from subprocesses import terminate
from tools import baselines

pytestmark = [pytest.mark.slow, pytest.mark.processes]

PY = sys.executable
ARGS = [
    "paper_circle",
    "--tf",
    repr(baselines.RUN_TF_S),
    "--no-rerun",
]  # the baseline's runs.json case
GCS_LINE = re.compile(r"usv run: instance (\d+).*: ground station udpout:127\.0\.0\.1:(\d+)")


def _start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [PY, "-m", "tools.cli", "run", *ARGS, "--out", str(out), *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _instance_line(proc: subprocess.Popen, timeout_s: float = 60.0) -> tuple[int, int, list[str]]:
    """(instance, ground-station port) from the line ``usv run`` prints; the lines before it."""
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if (m := GCS_LINE.search(line)) is not None:
            threading.Thread(target=proc.stderr.read, daemon=True).start()  # the rest: drained
            return int(m.group(1)), int(m.group(2)), lines
    raise AssertionError(f"usv run printed no ground-station address: {''.join(lines)}")


class Listener(threading.Thread):
    """A ground station on ``port`` that listens (``udpin``); optionally a GCS of system
    ``sysid`` heart-beating while the vehicle talks, and a command once."""

    def __init__(
        self, port: int, sysid: int | None = None, command=None, beat_for_s: float = 1e9
    ) -> None:
        super().__init__(daemon=True)
        self.port, self.sysid, self.command, self.beat_for_s = port, sysid, command, beat_for_s
        self.sources: set = set()  # where the datagrams came from
        self.heartbeats = 0
        self.stop = False
        self.ready = threading.Event()

    def run(self) -> None:
        with MavlinkLink(
            f"udpin:127.0.0.1:{self.port}", source_system=self.sysid or 250, source_component=190
        ) as gs:
            self.ready.set()
            t0 = None
            while not self.stop:
                self.sources = set(gs.connection.clients)  # every address that sent to this port
                m = gs.recv(0.05)
                if m is None:
                    continue
                if m.get_type() != "HEARTBEAT" or m.get_srcSystem() != 1:
                    continue
                self.heartbeats += 1
                t0 = t0 or time.monotonic()
                if self.sysid is not None and time.monotonic() - t0 < self.beat_for_s:
                    gs.send(gs.mav.heartbeat_encode(6, 8, 0, 0, 4))  # MAV_TYPE_GCS
                    if self.command is not None:
                        gs.send(self.command(gs.mav))
                        self.command = None


@pytest.fixture
def held_instance():
    """The first free instance held while the test runs, as another run would hold it: the
    runs under test take the next ones and show the default passing over a busy instance.
    (It also keeps them off 14550, where older programs on this machine may send.)"""
    from tools.instances import claim

    with claim(None) as held:
        yield held.instance.n


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def _alone() -> dict:
    return json.loads((baselines.BASELINE_DIR / "runs.json").read_text())["runs"]["paper_circle"]


def test_two_runs_at_once_take_two_instances_and_each_gets_the_figures_of_a_run_alone(
    tmp_path, held_instance
):
    a = _start(tmp_path / "a")
    b = _start(tmp_path / "b", "--can", "relay")  # the relay (default: multicast), bit for bit the same
    listeners = []
    try:
        (na, pa, lines_a), (nb, pb, lines_b) = _instance_line(a), _instance_line(b)
        assert na != nb and held_instance not in (na, nb)
        # "(instance K in use)", or "(instances J, K in use)" when another run holds one too
        skipped = {int(n) for m in re.finditer(r"\(instances? ([\d, ]+) in use\)", "".join(lines_a + lines_b))
                   for n in m.group(1).split(", ")}
        assert held_instance in skipped, lines_a + lines_b
        assert pa == 14550 + 10 * na and pb == 14550 + 10 * nb
        listeners = [Listener(pa), Listener(pb)]
        for li in listeners:
            li.start()
        assert a.wait(300) == 0 and b.wait(300) == 0
    finally:
        for li in listeners:
            li.stop = True
        for p in (a, b):
            terminate(p)
    sa, sb = _summary(tmp_path / "a"), _summary(tmp_path / "b")
    assert sa["links"]["instance"] == na and sb["links"]["instance"] == nb
    assert sb["links"]["can"] == f"ws://127.0.0.1:{54701 + 10 * nb}/"
    assert (
        sa["links"]["can"] == f"239.255.76.1:{54702 + 10 * na}"
        and sa["links"]["can_transport"] == "multicast"
    )
    assert "can_server" not in sa["processes"]
    alone = _alone()
    for s in (sa, sb):
        assert baselines.differences(alone, baselines.run_figures(s)) == []
        assert s["gcs"]["seen"] == [] and s["outside_inputs"]["changed_run"] is False
    # each ground-station port heard its own run and not the other (another program on this
    # machine may send to 14550 too: runs of other tools, older versions)
    own = [s["gcs"]["local_address"][1] for s in (sa, sb)]  # the port each run sends from
    for li, mine, other in zip(listeners, own, own[::-1]):
        ports = {port for _, port in li.sources}
        assert li.heartbeats > 0 and mine in ports and other not in ports, (
            li.port,
            li.sources,
            own,
        )


def test_a_busy_instance_is_refused_when_asked_for_and_skipped_by_default(tmp_path, capsys):
    from tools.cli import main as usv
    from tools.instances import claim

    with claim(None) as held:  # an instance in use (as another run holds it)
        n = held.instance.n
        assert usv(["run", *ARGS, "--instance", str(n), "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert f"--instance {n}: its claim port TCP 127.0.0.1:{54709 + 10 * n} is in use" in err
        assert len(err.strip().splitlines()) == 1
        with claim(None) as other:
            assert other.instance.n != n and n in other.skipped


def test_a_ground_station_heard_on_the_port_is_named_and_what_it_changed_is_said(
    tmp_path, held_instance
):
    """A GCS (system 250) that beats a while and goes: ``gcs.seen`` names it; the run equals a
    run alone unless ``outside_inputs`` says what changed it (a link failsafe, when the
    scenario enables it). A second GCS (251) that commands HOLD: that change is listed."""
    runs = {}
    for name, sysid, command in (
        ("appears", 250, None),
        (
            "commands",
            251,
            lambda mav: mav.command_long_encode(1, 1, 176, 0, 1.0, 4.0, 0, 0, 0, 0, 0),
        ),
    ):  # DO_SET_MODE custom, HOLD (4)
        out = tmp_path / name
        proc = _start(
            out, "--lockstep", "--speedup", "4"
        )  # paced: the same figures, time to connect
        li = None
        try:
            _, port, _ = _instance_line(proc)
            li = Listener(port, sysid, command, beat_for_s=1.0)
            li.start()
            assert proc.wait(300) == 0
        finally:
            if li is not None:
                li.stop = True
            terminate(proc)
        runs[name] = _summary(out)
    seen = runs["appears"]["gcs"]["seen"]
    assert [row["system_id"] for row in seen] == [250]
    row = seen[0]
    assert (
        0.0 <= row["first_seen_s"] < row["last_seen_s"] <= baselines.RUN_TF_S
        and row["gcs_heartbeats"] > 0
    )
    outside = runs["appears"]["outside_inputs"]
    if outside["changed_run"]:
        assert {c["by"] for c in outside["changes"]} == {"ground-station link failsafe"}, outside
    else:
        assert baselines.differences(_alone(), baselines.run_figures(runs["appears"])) == []
    changes = runs["commands"]["outside_inputs"]["changes"]
    assert runs["commands"]["outside_inputs"]["changed_run"] is True
    assert {"what": "mode", "by": "system 251 (COMMAND_LONG)", "change": "AUTO -> HOLD"} in [
        {k: c[k] for k in ("what", "by", "change") if k in c} for c in changes
    ]
