"""The vehicle side of MAVLink FTP (FILE_TRANSFER_PROTOCOL), read-only, as a pure state
machine: requests and the time in, the replies to send out; no socket, no clock.

What it serves is a set of virtual files, each made when it is opened (``files``: path ->
``(query) -> bytes``); the vehicle serves ``@PARAM/param.pck``, ArduPilot's packed
parameter file (``autopilot/params/packed.py``), with ``?withdefaults=1`` and
``?start=N&count=C``. QGroundControl loads an ArduPilot vehicle's parameters this way
before it tries PARAM_REQUEST_LIST, as MAVProxy's ``param ftp`` and pymavlink's ``mavftp``
do. The protocol (mavlink.io "File Transfer Protocol (FTP)"; ArduPilot's ``GCS_FTP`` where
the spec leaves room):

* The payload: ``uint16 seq``, ``uint8 session``, ``opcode``, ``size``, ``req_opcode``,
  ``burst_complete``, a pad byte, ``uint32 offset``, 239 data bytes. A reply carries the
  request's ``seq + 1`` (a burst's packets count on from there), its session, ``req_opcode``
  the request's opcode, and ACK (128) or NAK (129); a NAK's data is its error code (and an
  errno for FailErrno).
* Sessions: OpenFileRO opens one and its ACK gives its id (the smallest free, 0..255) and
  the file's size (``uint32``); the file's content is fixed at that moment. At most
  ``max_sessions`` are open (then NAK NoSessionsAvailable); a session idle for
  ``reclaim_after_s`` may be taken for a new one when all are in use, and one idle for
  ``session_timeout_s`` is closed (ArduPilot's 3 s and 20 s). TerminateSession closes one
  (NAK InvalidSession if it is not open), ResetSessions all of the sender's. A session
  belongs to the system and component that opened it.
* ReadFile reads ``size`` bytes (at most 239) at ``offset``; BurstReadFile streams
  ``size``-byte packets (239 when 0) from ``offset`` to the end, at most
  ``burst_max_packets`` per request, the last one with ``burst_complete``; reading at or past
  the end is NAK EndOfFile (a burst sends it after its last data packet, as ArduPilot does).
* ListDirectory: ``/`` holds ``@PARAM``, ``@PARAM`` holds ``param.pck`` ("D"/"F" entries,
  NUL separated, the file with its size), from entry ``offset``; past the end NAK EndOfFile.
* CalcFileCRC32: the file's CRC-32 as ArduPilot and PX4 compute it (the reflected
  0xEDB88320 polynomial from 0, no final inversion).
* Everything that writes (CreateFile, WriteFile, RemoveFile, CreateDirectory,
  RemoveDirectory, OpenFileWO, TruncateFile, Rename) is NAK FileProtected: parameters are
  set with PARAM_SET, never by a file. An unknown path is NAK FileNotFound (what makes
  QGroundControl fall back to PARAM_REQUEST_LIST at once), a bad query FailErrno EINVAL,
  an unknown opcode UnknownCommand, a size beyond 239 InvalidDataSize.
* A request repeated with the same seq (its reply was lost) gets the same reply again,
  without acting twice (a second OpenFileRO does not open a second session).

Addressing: requests whose ``target_system`` is ours or 0 and ``target_component`` ours or
0; replies go to the sender.
"""

from __future__ import annotations

import errno
import struct
import zlib
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from core.fields import check_fields, spec

HEADER = struct.Struct("<HBBBBBBI")
DATA_LEN = 239
PAYLOAD_LEN = HEADER.size + DATA_LEN       # 251, FILE_TRANSFER_PROTOCOL.payload

# opcodes (mavlink.io; pymavlink.mavftp_op)
OP_NONE, OP_TERMINATE, OP_RESET, OP_LIST, OP_OPEN_RO, OP_READ = 0, 1, 2, 3, 4, 5
OP_CREATE, OP_WRITE, OP_REMOVE_FILE, OP_CREATE_DIR, OP_REMOVE_DIR, OP_OPEN_WO = 6, 7, 8, 9, 10, 11
OP_TRUNCATE, OP_RENAME, OP_CRC32, OP_BURST_READ = 12, 13, 14, 15
OP_ACK, OP_NAK = 128, 129
WRITE_OPCODES = frozenset({OP_CREATE, OP_WRITE, OP_REMOVE_FILE, OP_CREATE_DIR, OP_REMOVE_DIR, OP_OPEN_WO,
                           OP_TRUNCATE, OP_RENAME})

# NAK error codes
ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION = 1, 2, 3, 4
ERR_NO_SESSIONS, ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FILE_EXISTS, ERR_FILE_PROTECTED, ERR_FILE_NOT_FOUND = \
    5, 6, 7, 8, 9, 10

#: the senders whose last reply is kept for a repeated request
_MAX_SENDERS = 16
#: a virtual file: its query (``{"withdefaults": "1"}``) -> its content (ValueError: a bad query)
FileSource = Callable[[Mapping[str, str]], bytes]


@dataclass(frozen=True, slots=True)
class FtpConfig:
    """The server's bounds (module doc)."""

    max_sessions: int = spec(4, "", "Sessions open at once", ge=1, le=256)
    reclaim_after_s: float = spec(3.0, "s", "A session idle this long may be taken for a new one when all are in use",
                                  gt=0.0)
    session_timeout_s: float = spec(20.0, "s", "A session idle this long is closed", gt=0.0)
    burst_max_packets: int = spec(256, "", "Most packets one BurstReadFile request sends", ge=1)

    def __post_init__(self) -> None:
        check_fields(self, "ftp")


@dataclass(frozen=True, slots=True)
class Request:
    """One decoded FTP payload."""

    seq: int
    session: int
    opcode: int
    size: int
    req_opcode: int
    burst_complete: int
    offset: int
    data: bytes

    @classmethod
    def unpack(cls, payload: bytes) -> "Request":
        payload = bytes(payload).ljust(PAYLOAD_LEN, b"\0")
        seq, session, opcode, size, req_opcode, burst, _pad, offset = HEADER.unpack_from(payload)
        return cls(seq, session, opcode, size, req_opcode, burst, offset, payload[HEADER.size:PAYLOAD_LEN])

    @property
    def text(self) -> str:
        """The data as a path: ``size`` bytes, cut at a NUL."""
        return self.data[:min(self.size, DATA_LEN)].split(b"\0", 1)[0].decode("ascii", "replace")


@dataclass
class _Session:
    owner: tuple[int, int]
    path: str
    content: bytes
    last_s: float


def crc32(data: bytes) -> int:
    """ArduPilot's and PX4's ``crc_crc32(0, data)``: zlib's CRC-32 without its inversions."""
    return ~zlib.crc32(data, 0xFFFFFFFF) & 0xFFFFFFFF


class FtpServer:
    """The read-only MAVLink FTP server (module doc). ``mav`` is a pymavlink ``MAVLink``
    object (``file_transfer_protocol_encode``); ``files`` maps each path to its source."""

    #: the inbound messages it handles (the router registers exactly these)
    messages = frozenset({"FILE_TRANSFER_PROTOCOL"})

    def __init__(self, mav: Any, files: Mapping[str, FileSource], *, config: FtpConfig = FtpConfig(),
                 system_id: int | None = None, component_id: int | None = None) -> None:
        self._mav = mav
        self.files = dict(files)
        self.config = config
        self.system_id = int(mav.srcSystem if system_id is None else system_id)
        self.component_id = int(mav.srcComponent if component_id is None else component_id)
        self._sessions: dict[int, _Session] = {}
        #: per sender: (seq, session, opcode) of the last request and its replies
        self._last: dict[tuple[int, int], tuple[tuple[int, int, int], list]] = {}
        self.stats = {"requests": 0, "naks": 0, "repeats": 0, "sessions_opened": 0, "sessions_expired": 0,
                      "bytes_sent": 0}
        self._handlers: dict[int, Callable[[Request, tuple[int, int], float], list]] = {
            OP_NONE: lambda r, s, t: [self._ack(r, s)],
            OP_TERMINATE: self._on_terminate, OP_RESET: self._on_reset, OP_LIST: self._on_list,
            OP_OPEN_RO: self._on_open, OP_READ: self._on_read, OP_BURST_READ: self._on_burst,
            OP_CRC32: self._on_crc32}

    @property
    def sessions(self) -> int:
        """Sessions open now."""
        return len(self._sessions)

    # -- entry points -------------------------------------------------------------------

    def handle(self, msg: Any, now_s: float) -> list:
        """Process one FILE_TRANSFER_PROTOCOL message addressed to us; the replies to send."""
        if msg.get_type() != "FILE_TRANSFER_PROTOCOL" or msg.target_system not in (0, self.system_id) \
                or msg.target_component not in (0, self.component_id):
            return []
        src = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        req = Request.unpack(bytes(msg.payload))
        if req.opcode in (OP_ACK, OP_NAK):
            return []                                  # a reply sent to us: nothing to answer
        self.stats["requests"] += 1
        key = (req.seq, req.session, req.opcode)
        last = self._last.get(src)
        if last is not None and last[0] == key and req.opcode != OP_BURST_READ:
            self.stats["repeats"] += 1                 # our reply was lost: the same again
            return list(last[1])
        self._expire(now_s)
        if req.size > DATA_LEN:
            out = [self._nak(req, src, ERR_INVALID_DATA_SIZE)]
        elif req.opcode in WRITE_OPCODES:
            out = [self._nak(req, src, ERR_FILE_PROTECTED)]
        elif (handler := self._handlers.get(req.opcode)) is None:
            out = [self._nak(req, src, ERR_UNKNOWN_COMMAND)]
        else:
            out = handler(req, src, float(now_s))
        self._last.pop(src, None)
        self._last[src] = (key, out)
        if len(self._last) > _MAX_SENDERS:             # bounded: a flood of sender ids cannot grow it
            del self._last[next(iter(self._last))]
        return out

    def poll(self, now_s: float) -> list:
        """Close sessions idle beyond ``session_timeout_s``; nothing to send."""
        self._expire(now_s)
        return []

    # -- handlers -----------------------------------------------------------------------

    def _on_open(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        path, _, query = req.text.lstrip("/").partition("?")
        source = self.files.get(path)
        if source is None:
            return [self._nak(req, src, ERR_FILE_NOT_FOUND)]
        try:
            content = source(dict(p.partition("=")[::2] for p in query.split("&") if p))
        except ValueError:
            return [self._nak(req, src, ERR_FAIL_ERRNO, errno.EINVAL)]
        sid = self._free_session(now_s)
        if sid is None:
            return [self._nak(req, src, ERR_NO_SESSIONS)]
        self._sessions[sid] = _Session(src, path, content, now_s)
        self.stats["sessions_opened"] += 1
        return [self._ack(req, src, data=struct.pack("<I", len(content)), session=sid)]

    def _on_read(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        s = self._session(req, src, now_s)
        if s is None:
            return [self._nak(req, src, ERR_INVALID_SESSION)]
        chunk = s.content[req.offset:req.offset + min(req.size or DATA_LEN, DATA_LEN)]
        if not chunk:
            return [self._nak(req, src, ERR_EOF, offset=req.offset)]
        self.stats["bytes_sent"] += len(chunk)
        return [self._ack(req, src, data=chunk, offset=req.offset)]

    def _on_burst(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        s = self._session(req, src, now_s)
        if s is None:
            return [self._nak(req, src, ERR_INVALID_SESSION)]
        n = min(req.size or DATA_LEN, DATA_LEN)
        out = []
        offset = req.offset
        for i in range(self.config.burst_max_packets):
            chunk = s.content[offset:offset + n]
            if not chunk:
                out.append(self._nak(req, src, ERR_EOF, offset=offset, seq_step=i))
                break
            last = len(chunk) < n or i == self.config.burst_max_packets - 1
            out.append(self._ack(req, src, data=chunk, offset=offset, seq_step=i, burst_complete=last))
            self.stats["bytes_sent"] += len(chunk)
            offset += len(chunk)
        return out

    def _on_terminate(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        if self._session(req, src, now_s) is None:
            return [self._nak(req, src, ERR_INVALID_SESSION)]
        del self._sessions[req.session]
        return [self._ack(req, src)]

    def _on_reset(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        for sid in [sid for sid, s in self._sessions.items() if s.owner == src]:
            del self._sessions[sid]
        return [self._ack(req, src)]

    def _on_list(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        path = req.text.strip("/")
        if path == "":
            entries = [f"D{d}" for d in sorted({p.split("/", 1)[0] for p in self.files if "/" in p})]
        else:
            names = [p[len(path) + 1:] for p in self.files if p.startswith(path + "/")]
            if not names:
                return [self._nak(req, src, ERR_FILE_NOT_FOUND)]
            entries = [f"F{n}\t{len(self._content(path + '/' + n))}" for n in sorted(names)]
        data = b""
        for entry in entries[req.offset:]:
            raw = entry.encode("ascii") + b"\0"
            if len(data) + len(raw) > DATA_LEN:
                break
            data += raw
        if not data:
            return [self._nak(req, src, ERR_EOF, offset=req.offset)]
        return [self._ack(req, src, data=data, offset=req.offset)]

    def _on_crc32(self, req: Request, src: tuple[int, int], now_s: float) -> list:
        path, _, _query = req.text.lstrip("/").partition("?")
        if path not in self.files:
            return [self._nak(req, src, ERR_FILE_NOT_FOUND)]
        return [self._ack(req, src, data=struct.pack("<I", crc32(self._content(path))))]

    # -- helpers ------------------------------------------------------------------------

    def _content(self, path: str) -> bytes:
        return self.files[path]({})

    def _session(self, req: Request, src: tuple[int, int], now_s: float) -> _Session | None:
        s = self._sessions.get(req.session)
        if s is None or s.owner != src:
            return None
        s.last_s = now_s
        return s

    def _free_session(self, now_s: float) -> int | None:
        if len(self._sessions) >= self.config.max_sessions:
            idle = min(self._sessions, key=lambda sid: self._sessions[sid].last_s)
            if now_s - self._sessions[idle].last_s < self.config.reclaim_after_s:
                return None
            del self._sessions[idle]
            self.stats["sessions_expired"] += 1
        return next(sid for sid in range(256) if sid not in self._sessions)

    def _expire(self, now_s: float) -> None:
        for sid in [sid for sid, s in self._sessions.items() if now_s - s.last_s > self.config.session_timeout_s]:
            del self._sessions[sid]
            self.stats["sessions_expired"] += 1

    def _reply(self, req: Request, src: tuple[int, int], opcode: int, data: bytes = b"", *, offset: int = 0,
               session: int | None = None, seq_step: int = 0, burst_complete: bool = False) -> Any:
        header = HEADER.pack((req.seq + 1 + seq_step) & 0xFFFF, req.session if session is None else session, opcode,
                             len(data), req.opcode, int(burst_complete), 0, offset & 0xFFFFFFFF)
        payload = (header + data).ljust(PAYLOAD_LEN, b"\0")
        return self._mav.file_transfer_protocol_encode(0, src[0], src[1], list(payload))

    def _ack(self, req: Request, src: tuple[int, int], data: bytes = b"", **kw: Any) -> Any:
        return self._reply(req, src, OP_ACK, data, **kw)

    def _nak(self, req: Request, src: tuple[int, int], code: int, err: int | None = None, **kw: Any) -> Any:
        self.stats["naks"] += 1
        return self._reply(req, src, OP_NAK, bytes([code] if err is None else [code, err & 0xFF]), **kw)


__all__ = ["FtpConfig", "FtpServer", "Request", "crc32"]
