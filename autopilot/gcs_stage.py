"""The ground-station stage of a control step: the link's services after the command is
sent. A pure core over a link object (``recv``/``send``; None: no ground station, the
services still run and what they would send is dropped) and an optional ``.tlog``.

``step(now_s, ...)`` fills the telemetry state (``VehicleState``: mode, arming, navigation,
reference, thruster commands, battery, GPS, fence bits; with a link only: nothing else reads
it), takes at most
``GCS_MESSAGES_PER_STEP`` messages from the link (a flood waits in the socket buffer and what
overflows it is lost, not the loop's rate) and answers each (``gcs/station.py``: parameters,
missions, commands and modes; SETUP_SIGNING turns signing on), streams what is due, and
brings the services' changes to the pilot and the geofence (a new mission or current item,
DO_CHANGE_SPEED). Everything on the link goes to the ``.tlog``; who was heard (``seen``)
and what each outside message or link failsafe changed (``outside``, by ``mark`` before and
after) go to ``summary.json`` (``autopilot/outside.py``).
"""

from __future__ import annotations

from typing import Any, Callable

from .gcs.router import requires_signature
from .gcs.telemetry import VehicleState
from .modes import mode as find_mode
from .outside import GcsSeen, OutsideChanges, VehicleMark

#: at most this many ground-station messages are taken per control step
GCS_MESSAGES_PER_STEP = 64


class GcsStage:
    def __init__(self, station, pilot, geofence, gcs=None, tlog=None, n_esc: int = 0,
                 event: Callable[..., None] | None = None, counters: dict | None = None) -> None:
        self.station = station
        self.pilot = pilot
        self.geofence = geofence
        self.gcs = gcs
        self.tlog = tlog
        self.vehicle = VehicleState(raw=(0,) * n_esc)
        self.event = event or (lambda *a, **k: None)
        self.counters = counters if counters is not None else {}
        self._speed_changes = 0
        #: who was heard on the ground-station link, and what outside inputs changed (summary.json)
        self.seen = GcsSeen()
        self.outside = OutsideChanges()

    def mark(self) -> VehicleMark:
        """What an outside input can change, now (``autopilot.outside``)."""
        vm, st = self.station.vehicle, self.station
        mode = find_mode(vm.mode)
        return VehicleMark(vm.mode, vm.armed, st.missions.changed, st.param_service.stats["sets_accepted"],
                           vm.guided_seq, vm.speed_changes, bool(getattr(self.gcs, "signing", False)),
                           vm.stats["manual_inputs"] if mode is not None and mode.uses_sticks else None,
                           vm.stats["gcs_losses"])

    def send(self, msgs) -> None:
        if self.gcs is None:
            return
        for msg in msgs:
            try:
                self.gcs.send(msg)
            except (OSError, ValueError):
                self.counters["gcs_send_errors"] = self.counters.get("gcs_send_errors", 0) + 1
                continue
            if self.tlog is not None:
                self.tlog.write(msg)

    def text(self, text: str, severity: int) -> None:
        """A STATUSTEXT to the ground station."""
        self.send(self.station.text(text, severity))

    def step(self, now_s: float, meas, ctx, raw, ref_row, failsafe: bool, battery, nav, escs_reporting: bool) -> None:
        """``nav``: the navigation intake (its ``gps``, read with a link only)."""
        """Receive and answer the ground station, stream telemetry, take its changes (module doc)."""
        v = self.vehicle
        station = self.station
        vm = station.vehicle
        if self.gcs is not None:   # the telemetry state: only a link reads it (streams, requests)
            self._fill(v, vm, now_s, meas, ctx, raw, ref_row, failsafe, battery, nav.gps, escs_reporting)
            self._receive(now_s, ctx)
        # the same services run without a link (modes, failsafes, events); send drops
        # what they would send. A link failsafe can only trip once a ground station was heard.
        before = self.mark() if vm.gcs_seen else None
        self.send(station.poll(now_s, ctx, v))
        if before is not None and (after := self.mark()).link_failsafes != before.link_failsafes:
            self.outside.compare(before, after, now_s, "ground-station link failsafe")
        ev = station.drain_events()
        for t_ev, text in ev.texts:
            self.event(t_ev, text, False)  # the services announced them already
        if ev.home_changed:        # a mission's NAV_RETURN_TO_LAUNCH goes to the new home
            self.pilot.home_xy = vm.rtl_xy
        if ev.mission_changed:
            self.pilot.set_mission(station.missions.mission, station.missions.current_seq)
        for text in self.geofence.sync(station.missions):
            self.event(now_s, text, False)
        if vm.speed_changes != self._speed_changes:      # DO_CHANGE_SPEED (or a mode change ending it)
            self._speed_changes = vm.speed_changes
            self.pilot.command_speed(vm.speed_mps, now_s)

    def _fill(self, v, vm, now_s: float, meas, ctx, raw, ref_row, failsafe: bool, battery, gps,
              escs_reporting: bool) -> None:
        v.t_s, v.raw, v.failsafe = now_s, raw, failsafe
        v.armed, v.mode = vm.armed, vm.mode
        v.prearm_ok, v.escs_ok = vm.armed or not vm.prearm_failures(ctx), escs_reporting
        v.battery, v.battery_low = battery.state, battery.low_reason is not None
        v.gps = gps
        v.geofence_bits = self.geofence.sys_status_bits(ctx.fence_breach is not None)
        if meas is not None:
            v.x_m, v.y_m, v.psi_rad, v.u_mps, v.v_mps, v.r_radps = (meas.x_m, meas.y_m, meas.psi_rad, meas.u_mps,
                                                                    meas.v_mps, meas.r_radps)
        if ref_row is not None:
            v.xd_m, v.yd_m = ref_row[0], ref_row[1]
            v.x_e_m, v.y_e_m = v.x_m - v.xd_m, v.y_m - v.yd_m

    def _receive(self, now_s: float, ctx) -> None:
        gcs, counters, v = self.gcs, self.counters, self.vehicle
        for _ in range(GCS_MESSAGES_PER_STEP):  # bounded: a flood cannot stall the loop
            if (msg := gcs.recv(0.0)) is None:
                break
            counters["gcs_received"] = counters.get("gcs_received", 0) + 1
            self.seen.heard(msg, now_s)
            if self.tlog is not None:
                self.tlog.write(msg)
            before = self.mark()
            self._message(msg, now_s, ctx, v)
            self.outside.compare(before, self.mark(), now_s, f"system {msg.get_srcSystem()} ({msg.get_type()})")

    def _message(self, msg, now_s: float, ctx, v) -> None:
        """One message of the ground-station link: handled, its replies sent."""
        gcs, counters = self.gcs, self.counters
        if msg.get_type() == "SETUP_SIGNING":
            # it reached us: signing was off, or it was signed with the key in force
            if getattr(msg, "target_system", 1) in (0, 1):
                gcs.enable_signing(bytes(msg.secret_key), requires_signature)
                self.event(now_s, "MAVLink signing enabled by the ground station")
            return
        try:
            replies = self.station.handle(msg, now_s, ctx, v)
        except Exception as exc:  # noqa: BLE001 - a message we failed to handle must not stop the boat
            n = counters["gcs_handler_errors"] = counters.get("gcs_handler_errors", 0) + 1
            if n == 1:
                self.event(now_s, f"ground-station message {msg.get_type()} not handled: {exc!r} (counted)")
            return
        self.send(replies)

    @property
    def link(self) -> Any:
        return self.gcs
