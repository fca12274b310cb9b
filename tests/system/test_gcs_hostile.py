"""Hostile input on the ground-station port: 100 000 random and mutated MAVLink frames while
the autopilot runs, paced at real time (a lockstep: on a busy machine a stall slows the run
down, it never takes a control step away, so the counts are exact). Every step runs; mission
and parameters stay. The real-time loop's rate under a flood is a speed figure: ``usv bench``
``gcs_flood`` (``steps_fraction``)."""

from __future__ import annotations

import pytest

import json
import socket
import threading
import time

from core.geodesy import Home, geodetic_from_ned
from drivers.mavlink_link import MavlinkLink, free_udp_port
from tools.bench import hostile_datagrams
from tools.cli import main as usv

pytestmark = [pytest.mark.slow, pytest.mark.processes, pytest.mark.gcs]

N_FRAMES = 100_000
#: the run's length: the attack (about 3 s of set-up, 32-36 s of flood, the read-back) must
#: end well inside it on a loaded 2-core machine
TF_S = 75.0


class Attacker(threading.Thread):
    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.error = None
        self.before: dict = {}
        self.after: dict = {}
        self.mission_before = self.mission_after = None
        self.sent = 0
        self.blast_s = 0.0

    def run(self) -> None:
        try:
            self.attack()
        except BaseException as exc:  # noqa: BLE001
            self.error = exc

    def recv(self, gs, kind, timeout_s=15.0, cond=lambda m: True):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            m = gs.recv(0.05)
            if m is not None and m.get_type() == kind and cond(m):
                return m
            gs.send(gs.mav.heartbeat_encode(6, 8, 0, 0, 4))
        raise AssertionError(f"no {kind}")

    def ask(self, gs, send, kind, cond=lambda m: True):
        """Send a request until its answer comes (UDP: a flood may have filled the buffer)."""
        for _ in range(8):
            send()
            try:
                return self.recv(gs, kind, timeout_s=2.0, cond=cond)
            except AssertionError:
                continue
        raise AssertionError(f"no {kind} after 8 requests")

    def params(self, gs) -> dict:
        """The whole list, as a ground station reads it: what UDP lost is asked for by index."""
        first = self.ask(gs, lambda: gs.send(gs.mav.param_request_list_encode(1, 1)), "PARAM_VALUE")
        vals = {first.param_index: (first.param_id, first.param_value)}
        for _ in range(8):
            while len(vals) < first.param_count:
                try:
                    m = self.recv(gs, "PARAM_VALUE", timeout_s=2.0)
                except AssertionError:
                    break
                vals[m.param_index] = (m.param_id, m.param_value)
            missing = [i for i in range(first.param_count) if i not in vals]
            if not missing:
                return dict(vals.values())
            for i in missing:
                gs.send(gs.mav.param_request_read_encode(1, 1, b"", i))
        raise AssertionError(f"parameters {missing} never arrived")

    def mission(self, gs) -> list:
        n = self.ask(gs, lambda: gs.send(gs.mav.mission_request_list_encode(1, 1, 0)), "MISSION_COUNT").count
        items = []
        for i in range(n):
            m = self.ask(gs, lambda i=i: gs.send(gs.mav.mission_request_int_encode(1, 1, i, 0)), "MISSION_ITEM_INT",
                         cond=lambda m, i=i: m.seq == i)
            items.append((m.seq, m.command, m.x, m.y, m.param2))
        gs.send(gs.mav.mission_ack_encode(1, 1, 0, 0))
        return items

    def attack(self) -> None:
        with MavlinkLink(f"udpin:127.0.0.1:{self.port}", source_system=255, source_component=190) as gs:
            self.recv(gs, "HEARTBEAT")
            home = Home(63.4305, 10.3951, 0.0)
            # home in item 0 (the vehicle is ArduPilot), then two waypoints
            pts = [geodetic_from_ned(0.0, 0.0, 0.0, home), geodetic_from_ned(20.0, 0.0, 0.0, home),
                   geodetic_from_ned(20.0, 20.0, 0.0, home)]
            gs.send(gs.mav.mission_count_encode(1, 1, len(pts), 0))
            for _ in pts:
                req = self.recv(gs, "MISSION_REQUEST_INT")
                lat, lon, _ = pts[req.seq]
                gs.send(gs.mav.mission_item_int_encode(1, 1, req.seq, 6, 16, 0, 1, 0, 2.0, 0, 0,
                                                       int(lat * 1e7), int(lon * 1e7), 0.0, 0))
            assert self.recv(gs, "MISSION_ACK").type == 0
            self.mission_before = self.mission(gs)
            self.before = self.params(gs)
            # the autopilot's address, learnt from what it sends us
            target = gs.connection.last_address or next(iter(gs.connection.clients))
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            t0 = time.monotonic()
            for i, data in enumerate(hostile_datagrams(N_FRAMES)):   # the bench's gcs_flood frames
                sock.sendto(data, target)
                self.sent += 1
                if i % 100 == 99:
                    time.sleep(0.03)  # ~3300 frames/s: about what a 50 Hz loop takes in (64 a step)
            self.blast_s = time.monotonic() - t0
            sock.close()
            time.sleep(0.5)
            self.after = self.params(gs)
            self.mission_after = self.mission(gs)


def test_flood_leaves_rate_mission_and_parameters(tmp_path):
    port = free_udp_port()
    att = Attacker(port)
    att.start()
    assert usv(["run", "otter_gcs", "--tf", repr(TF_S), "--lockstep", "--speedup", "1", "--no-rerun",
                "--gcs", f"udpout:127.0.0.1:{port}", "--out", str(tmp_path / "o")]) == 0
    att.join(30)
    if att.error is not None:
        raise att.error
    ap = json.loads((tmp_path / "o" / "autopilot.json").read_text())
    loop = ap["loop"]
    print(f"\nhostile: {att.sent} frames in {att.blast_s:.1f} s; link {ap['gcs']}; loop {loop}")
    assert att.sent == N_FRAMES
    assert att.before == att.after and len(att.before) >= 80
    assert att.mission_before == att.mission_after and len(att.mission_before) == 3      # home + 2
    # the autopilot read the flood itself (pymavlink counts a frame it rejects; random bytes
    # with no start marker are skipped without a count, and what overflowed the socket
    # buffer the kernel dropped)
    assert ap["gcs"]["bad_data"] + ap["gcs"]["unknown"] > 0.25 * N_FRAMES
    assert loop["steps"] == 50 * TF_S + 1 and loop["overruns"] == 0 and loop["missed"] == 0
