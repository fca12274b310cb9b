"""The in-process link: one SITL step and one autopilot step joined in memory, in the order
of a lockstep run through both processes (``sitl/runner.py``, ``autopilot/runner.py``).

What each side sends is what the other would receive from the wire, without the bytes:

* MAVLink: the SITL's navigation source publishes records (``drivers.mavlink_records``)
  whose fields are the wire's values (integers as sent, floats as float32), so the
  autopilot reads exactly what it decodes from a datagram; the sender is the SITL's link
  (system 1, component 220);
* CAN: each transfer is handed on as the decoded message a ``Decoder`` returns for its
  frames (``drivers.dronecan_codec.received_of``: the same checks, clamps and float16 /
  float64 conversions), with the transfer ids each publisher would use. Nothing reads
  the autopilot's 1 Hz NodeStatus on the SITL's side (the SITL only counts frames), so it
  is not handed on.

Step ``k`` of ``Loopback.run`` (``t_k = k T``):

1. the SITL's burst at ``t_k`` (``SitlStep.publish``), fed in order at the autopilot's
   time (its last tick, 0 before the first); its ``SYSTEM_TIME`` ticks the autopilot's
   clock (millisecond resolution, as on the wire);
2. every autopilot step due on that clock (one per tick; the schedule of the process);
3. the SITL's HEARTBEAT when due (after the tick, as its own datagram);
4. the SITL's CAN feedback of ``t_k`` (ESC status, NodeStatus, BatteryInfo), taken by the
   autopilot after its step (a two-process run drains the bus after the step too; there
   the relay's delay may land a transfer one step later: docs/campaigns.md);
5. the autopilot's command to the SITL's command intake, then ``SitlStep.advance``.

The autopilot's wall time is the simulated time: a link in the same process cannot fall
silent, and the wall-clock figures (latency, loop periods) are not measured.
"""

from __future__ import annotations

import math
from typing import Callable

from autopilot.step import AutopilotStep
from core.scheduler import FixedRateSchedule
from drivers.dronecan_codec import TransferIdCounter, received_of
from sitl.step import SitlStep

#: the lockstep tick's resolution: ``SYSTEM_TIME.time_boot_ms`` (autopilot/clock.py)
TICK_TOLERANCE_S = 0.5e-3


class Loopback:
    def __init__(self, sitl: SitlStep, autopilot: AutopilotStep, n_steps: int) -> None:
        self.sitl = sitl
        self.autopilot = autopilot
        self.n_steps = int(n_steps)
        self.schedule = FixedRateSchedule(autopilot.view.dt_s, 0.0, tolerance_s=TICK_TOLERANCE_S)
        self.sitl_tid = TransferIdCounter()    # the SITL's nodes' transfer ids
        self.autopilot_tid = TransferIdCounter()
        self.clock_s = -math.inf               # the autopilot's clock: its last tick
        self.diverged_at_s: float | None = None
        self.steps = 0

    def run(self, progress: Callable[[float], None] | None = None, every: int = 1) -> None:
        sitl, ap = self.sitl, self.autopilot
        dt = sitl.dt
        schedule = self.schedule
        sitl_tid, ap_tid = self.sitl_tid, self.autopilot_tid
        sent: list = []
        send = sent.append
        n = self.n_steps
        for k in range(n + 1):
            t = k * dt
            clock = self.clock_s
            now = clock if clock > -math.inf else 0.0
            for msg in sitl.publish(k):
                tick = ap.feed_mavlink(msg, now, t)
                if tick is not None:
                    self.clock_s = clock = tick
            while schedule.due(clock):
                deadline = schedule.next_deadline_s
                ap.step(deadline, send, t, dt, 0)
                schedule.complete(deadline, deadline)
            now = clock if clock > -math.inf else 0.0
            hb = sitl.heartbeat(k)
            if hb is not None:
                ap.feed_mavlink(hb, now, t)
            pubs = sitl.feedback_due(k)
            if pubs:
                for pub in pubs:
                    ap.feed_can(received_of(pub, sitl_tid.next(pub.dtid)), now, t)
            ap.after_can(now, t)
            if k == n:
                sitl.finish(k)
                break
            for pub in sent:
                sitl.command(received_of(pub, ap_tid.next(pub.dtid)), t)
            sent.clear()
            ok = sitl.advance(k)
            self.steps = k + 1
            if not ok:
                self.diverged_at_s = t + dt
                break
            if progress is not None and k % every == 0:
                progress(t)
