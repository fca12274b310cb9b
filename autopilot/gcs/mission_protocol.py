"""The vehicle side of the MAVLink mission protocol, as a pure state machine.

``MissionService`` is fed the MAVLink messages a ground station sends and the time, and
returns the messages to send back; it owns no socket and reads no clock::

    svc = MissionService(link_mav)               # a pymavlink MAVLink object, used to encode
    for msg in svc.handle(incoming, now_s):       # every received message
        conn.mav.send(msg)
    for msg in svc.poll(now_s):                   # periodically (re-requests, timeouts)
        conn.mav.send(msg)
    if svc.changed != seen: seen = svc.changed; rebuild guidance from svc.mission, svc.current_seq

The target is the mavlink.io mission protocol (https://mavlink.io/en/services/mission.html).
Where ArduPilot differs, this follows the standard, except for one choice given at
construction:

* **Numbering** (``numbering``, ``mission_numbering``): by default seq 0 is the first
  mission item (the standard). With ``ARDUPILOT`` numbering, which the vehicle uses because
  it says it is ArduPilot (``identity.MISSION_NUMBERING``), seq 0 is home: a download
  serves ``home_item()`` as item 0 and the mission from seq 1, an upload's item 0 is taken
  as home's slot and dropped (never flown, never validated), and MISSION_CURRENT,
  MISSION_SET_CURRENT and DO_JUMP targets count with home at 0. Inside, ``mission`` is
  always the flown items, numbered 0..n-1. Fence and rally plans have no home item.
* **Uploads are atomic**: the received items are validated (``mission_items``) and replace
  the active mission only when the whole upload succeeded; on any error, cancellation or
  timeout the previous mission, its current item and ``changed`` stay untouched.
* An error MISSION_ACK ends the transfer (the standard's "errors are unrecoverable").

Upload (GCS -> vehicle): MISSION_COUNT -> MISSION_REQUEST_INT(0) -> MISSION_ITEM_INT(0) ->
... -> MISSION_ACK(ACCEPTED or the error). Details:

* Each item is checked as it arrives (``validate_item``: unsupported command, frame, bad
  parameter, coordinates) and an invalid one is answered at once with its specific
  MAV_MISSION_RESULT; the whole mission is checked again (``validate_mission``) before it
  replaces the active one. ``count > max_items`` gets MAV_MISSION_NO_SPACE in reply to
  MISSION_COUNT. ``count == 0`` clears the mission (ACCEPTED), as the standard says.
* Timeouts (the standard's recommended values, all configurable): an expected item not
  received within ``item_timeout_s`` (250 ms) is re-requested, at most ``max_retries`` (5)
  times; the upload is also bounded by ``default_timeout_s`` (1500 ms) without progress
  (no new item accepted), which also ends a GCS that only ever sends wrong items. With the
  defaults both limits fall together, 1.5 s after the last progress. When the vehicle gives
  up it sends MISSION_ACK(MAV_MISSION_OPERATION_CANCELLED) -- the standard's cancellation
  message, so the GCS stops at once instead of at its own timeout -- and returns to idle.
* An out-of-sequence item is dropped and the expected item re-requested at once (not an
  error; it does not use up a retry).
* A second MISSION_COUNT from the same GCS mid-upload starts a new upload with the new
  count (the old partial upload is discarded; the GCS restarted). A MISSION_COUNT from a
  *different* GCS while an upload is in progress gets MAV_MISSION_DENIED (the first upload
  continues; retry once it has finished or timed out).
* Cancellation: a MISSION_ACK with any result other than ACCEPTED from the uploading GCS
  (MAV_MISSION_OPERATION_CANCELLED in particular) ends the upload silently (both sides
  return to idle, as the standard's "Canceling Operations" describes).
* If the final ACK is lost the GCS re-sends the last item: the vehicle, idle by then,
  repeats that ACK. Other items arriving while idle are ignored.
* Legacy: MISSION_ITEM (float degrees) is accepted in place of MISSION_ITEM_INT; the first
  request is MISSION_REQUEST_INT, later ones take the form of the last item received
  (MISSION_REQUEST after a MISSION_ITEM).

Download (vehicle -> GCS): MISSION_REQUEST_LIST -> MISSION_COUNT; each MISSION_REQUEST_INT
(seq) -> MISSION_ITEM_INT(seq), each legacy MISSION_REQUEST(seq) -> MISSION_ITEM(seq) (the
form asked for; ``legacy_request_reply="item_int"`` answers MISSION_ITEM_INT instead, as
the current standard text recommends); a seq beyond the mission -> MISSION_ACK
(MAV_MISSION_INVALID_SEQUENCE); the GCS's closing MISSION_ACK is consumed. Serving is
stateless (the GCS drives the retries, and an upload in progress does not affect what is
served: the active mission). The ``current`` flag of a served item is 1 for ``current_seq``.

A MISSION_REQUEST_LIST or MISSION_CLEAR_ALL from a GCS that is uploading abandons its upload
(it has started something else).

Others: MISSION_CLEAR_ALL -> mission emptied, MISSION_ACK(ACCEPTED). MISSION_SET_CURRENT(seq)
-> MISSION_CURRENT broadcast, or a STATUSTEXT broadcast when seq is not in the mission (as
the standard says); :meth:`set_current` is the same for MAV_CMD_DO_SET_MISSION_CURRENT.
MISSION_WRITE_PARTIAL_LIST / MISSION_REQUEST_PARTIAL_LIST (ArduPilot extensions, not part of
the standard) get MISSION_ACK(MAV_MISSION_UNSUPPORTED) at once, so a GCS does not wait for a
timeout.

Addressing: a message is handled only if ``target_system`` is ours or 0 and
``target_component`` is ours or 0 (MAV_COMP_ID_ALL); replies go to the system/component
that sent the request (for an upload: the one that sent MISSION_COUNT).

Plan types: MAV_MISSION_TYPE_MISSION (0), FENCE (1) and RALLY (2), each stored separately
(``mission``, ``plan(mission_type)``) and uploaded, downloaded and cleared by the same
transfers, which carry the type in every message (the fence and rally items and their
checks: ``fence_items``); one upload at a time, of any type. MISSION_CLEAR_ALL with
MAV_MISSION_TYPE_ALL (255) clears all three. Another type (or ALL elsewhere) is answered
with MISSION_ACK(MAV_MISSION_UNSUPPORTED) carrying it, and changes nothing. ``changed`` and
``installs`` count the MISSION plan only (what the pilot flies); ``revisions[type]`` counts
the installs of each type.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

from .fence_items import (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, validate_fence, validate_fence_item,
                          validate_rally, validate_rally_item)
from autopilot.mavlink.enums import Severity, mavlink
from .mission_numbering import STANDARD, MissionNumbering
from autopilot.mavlink.mission_items import (
    DEFAULT_MAX_ITEMS,
    DEFAULT_MAX_JUMP_REPEAT,
    DEFAULT_MAX_SPEED_MPS,
    DEFAULT_MAX_STEPS,
    MISSION_TYPE_MISSION,
    MavMissionResult,
    MissionItem,
    int_xy,
    DO_JUMP,
    renumbered,
    validate_item,
    validate_mission,
)

R = MavMissionResult
MISSION_TYPE_ALL = mavlink.MAV_MISSION_TYPE_ALL
#: the plan types this vehicle stores
PLAN_TYPES = (MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)

#: MISSION_STATE (MISSION_CURRENT.mission_state)
MISSION_STATE_UNKNOWN = mavlink.MISSION_STATE_UNKNOWN
MISSION_STATE_NO_MISSION = mavlink.MISSION_STATE_NO_MISSION
MISSION_STATE_NOT_STARTED = mavlink.MISSION_STATE_NOT_STARTED
MISSION_STATE_ACTIVE = mavlink.MISSION_STATE_ACTIVE
MISSION_STATE_PAUSED = mavlink.MISSION_STATE_PAUSED
MISSION_STATE_COMPLETE = mavlink.MISSION_STATE_COMPLETE
#: MISSION_CURRENT.mission_mode (the spec's values; pymavlink has no enum for them)
MISSION_MODE_UNKNOWN, MISSION_MODE_ACTIVE, MISSION_MODE_SUSPENDED = 0, 1, 2


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    mission_type: int = MISSION_TYPE_MISSION
    items: list[MissionItem] = field(default_factory=list)
    legacy: bool = False
    deadline_s: float = 0.0
    progress_s: float = 0.0
    retries: int = 0

    @property
    def expected(self) -> int:
        return len(self.items)


class MissionService:
    """Vehicle-side mission protocol (module doc). Not thread-safe; one per vehicle.

    ``mav`` is a pymavlink ``MAVLink`` object; only its ``*_encode`` methods are used (the
    caller sends the returned messages, e.g. with ``conn.mav.send``). Our own ids default
    to ``mav.srcSystem`` / ``mav.srcComponent``.
    """

    def __init__(self, mav: Any, *, system_id: int | None = None, component_id: int | None = None,
                 mission: Sequence[MissionItem] = (), max_items: int = DEFAULT_MAX_ITEMS,
                 max_speed_mps: float = DEFAULT_MAX_SPEED_MPS, max_jump_repeat: int = DEFAULT_MAX_JUMP_REPEAT,
                 max_steps: int = DEFAULT_MAX_STEPS, item_timeout_s: float = 0.25, default_timeout_s: float = 1.5,
                 max_retries: int = 5, legacy_request_reply: str = "item",
                 numbering: MissionNumbering = STANDARD, home_item: Callable[[], MissionItem] | None = None) -> None:
        if legacy_request_reply not in ("item", "item_int"):
            raise ValueError("legacy_request_reply must be 'item' or 'item_int'")
        if numbering.home_item and home_item is None:
            raise ValueError("a numbering with a home item needs home_item (the item a download serves as seq 0)")
        #: the wire numbering of MISSION items (module doc) and where the home item comes from
        self.numbering = numbering
        self._home_item = home_item
        if not (item_timeout_s > 0 and default_timeout_s > 0 and max_retries >= 0 and max_items >= 0):
            raise ValueError("timeouts must be > 0, max_retries and max_items >= 0")
        self._mav = mav
        self.system_id = int(mav.srcSystem if system_id is None else system_id)
        self.component_id = int(mav.srcComponent if component_id is None else component_id)
        self._limits = dict(max_speed_mps=max_speed_mps, max_jump_repeat=max_jump_repeat)
        self._max_items = max_items
        self._max_steps = max_steps
        self.item_timeout_s = float(item_timeout_s)
        self.default_timeout_s = float(default_timeout_s)
        self.max_retries = int(max_retries)
        self._legacy_reply_int = legacy_request_reply == "item_int"
        mission = renumbered(mission)
        ok, _, text = validate_mission(mission, max_items=max_items, max_steps=max_steps, **self._limits)
        if not ok:
            raise ValueError(f"initial mission: {text}")
        self._mission: tuple[MissionItem, ...] = mission
        #: the fence and rally plans (MISSION is ``_mission``)
        self._plans: dict[int, tuple[MissionItem, ...]] = {MISSION_TYPE_FENCE: (), MISSION_TYPE_RALLY: ()}
        #: per plan type: incremented on every install (upload, clear)
        self.revisions: dict[int, int] = {t: 0 for t in PLAN_TYPES}
        limits = self._limits
        #: per plan type: (one item of ``count``, the whole plan) checks
        self._checks: dict[int, tuple[Callable, Callable]] = {
            MISSION_TYPE_MISSION: (lambda it, n: validate_item(it, n, **limits),
                                   lambda items: validate_mission(items, max_items=max_items, max_steps=max_steps,
                                                                  **limits)),
            MISSION_TYPE_FENCE: (validate_fence_item, lambda items: validate_fence(items, max_items=max_items)),
            MISSION_TYPE_RALLY: (validate_rally_item, lambda items: validate_rally(items, max_items=max_items)),
        }
        self._current_seq = 0
        #: (MISSION_STATE, mission_mode) for MISSION_CURRENT, kept up to date by the autopilot
        self.progress: tuple[int, int] = (MISSION_STATE_NOT_STARTED, MISSION_MODE_UNKNOWN)
        #: incremented whenever the GCS changes the active mission or its current item
        self.changed = 0
        #: incremented whenever a mission is installed (upload, clear)
        self.installs = 0
        self._upload: _Upload | None = None
        self._last_ack: tuple[tuple[int, int], int, int, int] | None = None   # (partner, last seq, result, type)
        #: counters for logs and tests
        self.stats = {"uploads_accepted": 0, "uploads_failed": 0, "re_requests": 0, "ignored": 0}
        #: the vehicle's own check of a complete, valid upload (items, mission type) -> why it is
        #: refused now or None (the autopilot's: a mission that leaves the fence while AUTO flies);
        #: a refusal is MAV_MISSION_DENIED and its text in ``notices``
        self.acceptance: Callable[[tuple[MissionItem, ...], int], str | None] | None = None
        self.notices: list[str] = []
        self._handlers: dict[str, Callable[[Any, float, tuple[int, int], int], list]] = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial,
            "MISSION_REQUEST_PARTIAL_LIST": self._on_partial,
        }

    # --- public state -------------------------------------------------------------------

    @property
    def messages(self) -> frozenset[str]:
        """The message types ``handle`` acts on."""
        return frozenset(self._handlers)

    @property
    def mission(self) -> tuple[MissionItem, ...]:
        """The active mission (items numbered 0..n-1)."""
        return self._mission

    def plan(self, mission_type: int) -> tuple[MissionItem, ...]:
        """The stored plan of ``mission_type`` (MISSION, FENCE or RALLY)."""
        return self._mission if mission_type == MISSION_TYPE_MISSION else self._plans[mission_type]

    @property
    def current_seq(self) -> int:
        return self._current_seq

    @property
    def uploading(self) -> bool:
        return self._upload is not None

    # --- entry points -------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float) -> list:
        """Process one received message; return the messages to send."""
        handler = self._handlers.get(msg.get_type())
        if handler is None or not self.addressed_to_us(msg):
            return []
        src = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        mission_type = int(getattr(msg, "mission_type", MISSION_TYPE_MISSION) or 0)
        if mission_type not in PLAN_TYPES and not (mission_type == MISSION_TYPE_ALL
                                                   and msg.get_type() == "MISSION_CLEAR_ALL"):
            if msg.get_type() == "MISSION_ACK":
                return []
            return [self._ack(src, R.MAV_MISSION_UNSUPPORTED, mission_type)]
        return handler(msg, float(now_s), src, mission_type)

    def addressed_to_us(self, msg: Any) -> bool:
        """``target_system`` ours or 0 and ``target_component`` ours or 0 (MAV_COMP_ID_ALL)."""
        return getattr(msg, "target_system", 0) in (0, self.system_id) and \
            getattr(msg, "target_component", 0) in (0, self.component_id)

    def poll(self, now_s: float) -> list:
        """Timeouts: re-request the expected item, or give up (module doc)."""
        up = self._upload
        if up is None or now_s < up.deadline_s - 1e-9:
            return []
        if up.retries >= self.max_retries or now_s - up.progress_s >= self.default_timeout_s - 1e-9:
            return self._fail_upload(R.MAV_MISSION_OPERATION_CANCELLED)
        up.retries += 1
        self.stats["re_requests"] += 1
        return [self._request(up, now_s)]

    def install(self, items: Sequence[MissionItem], mission_type: int = MISSION_TYPE_MISSION) -> None:
        """Install a plan from inside the autopilot (a file), checked as an upload would be;
        ``ValueError`` with the refusal's message otherwise."""
        items = renumbered(items)
        ok, _code, text = self._checks[mission_type][1](items)
        if not ok:
            raise ValueError(text)
        self._install(items, mission_type)

    def set_current(self, seq: int) -> list:
        """Make item ``seq`` (0..n-1, not a wire seq) the current one (MISSION_START,
        MAV_CMD_DO_SET_MISSION_CURRENT after ``numbering.index``): a MISSION_CURRENT broadcast
        on success, a STATUSTEXT broadcast otherwise."""
        if not (isinstance(seq, int) and 0 <= seq < len(self._mission)):
            return self.set_current_refused(self.numbering.wire(seq) if isinstance(seq, int) else seq)
        self._current_seq = seq
        self.changed += 1
        return [self.current_message()]

    def set_current_refused(self, wire_seq: int) -> list:
        """The STATUSTEXT broadcast for a set-current seq that names no item."""
        text = f"Mission set current: seq {wire_seq} not in mission of {len(self._mission)} items"
        return [self._mav.statustext_encode(int(Severity.WARNING), text.encode()[:50])]

    def note_progress(self, seq: int) -> list:
        """The autopilot reports the item it is executing (does not bump ``changed``):
        MISSION_CURRENT when it changed."""
        if seq == self._current_seq or not 0 <= seq < len(self._mission):
            return []
        self._current_seq = seq
        return [self.current_message()]

    def current_message(self) -> Any:
        """MISSION_CURRENT: the current item, and ``progress`` (mission state and mode, told
        by the autopilot; NO_MISSION without items)."""
        state, mode = self.progress
        seq = self.numbering.wire(self._current_seq)
        if not self._mission:
            state, seq = MISSION_STATE_NO_MISSION, 0
        return self._mav.mission_current_encode(seq, len(self._mission), state, mode)

    def reached_message(self, seq: int) -> Any:
        """MISSION_ITEM_REACHED for item ``seq`` (0..n-1), in wire numbering."""
        return self._mav.mission_item_reached_encode(self.numbering.wire(int(seq)))

    # --- handlers -----------------------------------------------------------------------

    def _on_count(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        up = self._upload
        if up is not None and up.partner != src:
            return [self._ack(src, R.MAV_MISSION_DENIED, mt)]
        self._upload = None  # a new count from the uploading GCS restarts the transfer
        count = int(msg.count)
        self._last_ack = None
        if count > self._max_items:
            return [self._ack(src, R.MAV_MISSION_NO_SPACE, mt)]
        if count == 0:
            self._install((), mt)
            return [self._ack(src, R.MAV_MISSION_ACCEPTED, mt)]
        self._upload = _Upload(partner=src, count=count, mission_type=mt, progress_s=now_s)
        return [self._request(self._upload, now_s)]

    def _on_item(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        up = self._upload
        seq = int(msg.seq)
        if up is None or up.partner != src:
            last = self._last_ack
            if up is None and last is not None and last[0] == src and last[1] == seq and last[3] == mt:
                return [self._ack(src, R(last[2]), mt)]   # our final ACK was lost: repeat it
            self.stats["ignored"] += 1
            return []
        up.legacy = msg.get_type() == "MISSION_ITEM"
        if seq != up.expected:
            if now_s - up.progress_s >= self.default_timeout_s:
                return self._fail_upload(R.MAV_MISSION_OPERATION_CANCELLED)
            self.stats["re_requests"] += 1
            return [self._request(up, now_s)]
        item = MissionItem.from_message(msg)
        check_item, check_plan = self._checks[up.mission_type]
        offset = self._offset(up.mission_type)
        if seq >= offset:                       # (an ArduPilot upload's item 0 is home's slot: dropped)
            item = _shifted(item, -offset)
            ok, code, _text = check_item(item, up.count - offset)
            if not ok:
                return self._fail_upload(R(code), last_seq=seq)
        up.items.append(item)
        up.progress_s = now_s
        up.retries = 0
        if up.expected < up.count:
            return [self._request(up, now_s)]
        self._upload = None
        items = tuple(up.items[self._offset(up.mission_type):])
        ok, code, _text = check_plan(items)
        if not ok:
            self.stats["uploads_failed"] += 1
            return [self._finish(src, seq, R(code), up.mission_type)]
        if self.acceptance is not None and (why := self.acceptance(items, up.mission_type)) is not None:
            self.stats["uploads_failed"] += 1
            self.notices.append(why)
            return [self._finish(src, seq, R.MAV_MISSION_DENIED, up.mission_type)]
        self._install(items, up.mission_type)
        self.stats["uploads_accepted"] += 1
        return [self._finish(src, seq, R.MAV_MISSION_ACCEPTED, up.mission_type)]

    def _on_request_list(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        self._abort_from(src)
        return [self._mav.mission_count_encode(src[0], src[1], len(self.plan(mt)) + self._offset(mt), mt)]

    def _on_request(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        seq = int(msg.seq)
        plan = self.plan(mt)
        offset = self._offset(mt)
        if not 0 <= seq < len(plan) + offset:
            return [self._ack(src, R.MAV_MISSION_INVALID_SEQUENCE, mt)]
        if seq < offset:
            item = self._home_item()
        else:
            item = _shifted(plan[seq - offset], offset)
        current = 1 if seq == self._current_seq + offset and mt == MISSION_TYPE_MISSION else 0
        if msg.get_type() == "MISSION_REQUEST" and not self._legacy_reply_int:
            encode, (x, y) = self._mav.mission_item_encode, (item.x, item.y)
        else:
            encode, (x, y) = self._mav.mission_item_int_encode, int_xy(item)
        return [encode(src[0], src[1], seq, item.frame, item.command, current, item.autocontinue, item.param1,
                       item.param2, item.param3, item.param4, x, y, item.z, mt)]

    def _on_ack(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        up = self._upload
        if up is not None and up.partner == src and int(msg.type) != R.MAV_MISSION_ACCEPTED:
            self._upload = None          # cancelled by the GCS: both sides return to idle
            self.stats["uploads_failed"] += 1
        return []                        # otherwise: the end of a download

    def _on_clear_all(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        self._abort_from(src)
        for t in (PLAN_TYPES if mt == MISSION_TYPE_ALL else (mt,)):
            self._install((), t)
        return [self._ack(src, R.MAV_MISSION_ACCEPTED, mt)]

    def _on_set_current(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        seq = int(msg.seq)
        index = self.numbering.index(seq, len(self._mission))
        return self.set_current(index) if index is not None else self.set_current_refused(seq)

    def _on_partial(self, msg: Any, now_s: float, src: tuple[int, int], mt: int) -> list:
        return [self._ack(src, R.MAV_MISSION_UNSUPPORTED, mt)]

    # --- helpers ------------------------------------------------------------------------

    def _offset(self, mission_type: int) -> int:
        """The wire seq of a plan's first item: 1 for an ArduPilot-numbered mission (home at 0)."""
        return self.numbering.offset if mission_type == MISSION_TYPE_MISSION else 0

    def _install(self, items: tuple[MissionItem, ...], mission_type: int = MISSION_TYPE_MISSION) -> None:
        self.revisions[mission_type] += 1
        if mission_type != MISSION_TYPE_MISSION:
            self._plans[mission_type] = items
            return
        self._mission = items
        self._current_seq = 0
        self.changed += 1
        self.installs += 1

    def _abort_from(self, src: tuple[int, int]) -> None:
        if self._upload is not None and self._upload.partner == src:
            self._upload = None
            self.stats["uploads_failed"] += 1

    def _fail_upload(self, code: R, last_seq: int | None = None) -> list:
        up = self._upload
        assert up is not None
        self._upload = None
        self.stats["uploads_failed"] += 1
        if last_seq is None:
            return [self._ack(up.partner, code, up.mission_type)]
        return [self._finish(up.partner, last_seq, code, up.mission_type)]

    def _finish(self, partner: tuple[int, int], last_seq: int, code: R, mission_type: int) -> Any:
        self._last_ack = (partner, last_seq, int(code), mission_type)
        return self._ack(partner, code, mission_type)

    def _ack(self, partner: tuple[int, int], code: R, mission_type: int = MISSION_TYPE_MISSION) -> Any:
        return self._mav.mission_ack_encode(partner[0], partner[1], int(code), mission_type)

    def _request(self, up: _Upload, now_s: float) -> Any:
        up.deadline_s = now_s + self.item_timeout_s
        encode = self._mav.mission_request_encode if up.legacy else self._mav.mission_request_int_encode
        return encode(up.partner[0], up.partner[1], up.expected, up.mission_type)


def _shifted(item: MissionItem, by: int) -> MissionItem:
    """``item`` renumbered by ``by`` (wire <-> mission numbering), its DO_JUMP target too."""
    if by == 0:
        return item
    if item.command == DO_JUMP:
        return replace(item, seq=item.seq + by, param1=item.param1 + by)
    return replace(item, seq=item.seq + by)
