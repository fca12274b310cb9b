"""A MAVLink 2 link: a small, non-raising wrapper around ``pymavlink.mavutil``.

Process-wide side effect (the one global of this module): importing it sets the
environment variable ``MAVLINK20=1`` *before* pymavlink is imported. pymavlink chooses
the wire version from that variable (it tests only for its presence, so ``MAVLINK20=0``
also means MAVLink 2) and keeps the chosen dialect module in the global
``mavutil.mavlink``; both are per process, not per connection. ``MavlinkLink`` also passes
``dialect=`` explicitly, which makes pymavlink re-read the variable, so a link is MAVLink 2
even if pymavlink was imported earlier by someone else.

URL forms are pymavlink's (``mavutil.mavlink_connection``):

* ``udpin:HOST:PORT``  bind and listen; replies go to every peer that has sent to us, so a
  ``udpin`` end cannot send anything before it has received a datagram;
* ``udpout:HOST:PORT`` send to a fixed peer (and receive its replies);
* ``tcp:HOST:PORT``    client (pymavlink retries the connect, printing "sleeping");
* ``tcpin:HOST:PORT``  server, one client, accepted on the first ``recv``;
* a serial device path such as ``/dev/ttyUSB0`` (``baud=`` applies).

Receiving never raises on bad input: pymavlink's robust parser turns garbage into
``BAD_DATA`` messages, which ``recv`` counts in ``stats["bad_data"]`` and skips. On UDP
every datagram is parsed on its own: pymavlink keeps an incomplete packet at the end of
a datagram in its buffer and would glue the next datagram (often a valid message) onto
it; this link discards such a truncated tail (counted in ``stats["bad_data"]`` and
``stats["truncated"]``) before reading the next datagram, since MAVLink over UDP never
splits a packet across datagrams. A datagram that is a clean sequence of frames (the usual
case: one ``send`` or ``send_many`` is one datagram) is cut into frames by their headers
and each goes straight to pymavlink's ``decode``, skipping the parser's byte-by-byte
framing, with the same result and parser state (``_split_datagram``; anything else goes
through ``parse_char``); pymavlink's connection bookkeeping (``post_message``) runs for
every message as before. ``accept_only`` skips the frames a reader does not use by their
message id, before any decoding. ``recv`` waits on the socket itself (a blocking wait with
a deadline); ``fileno`` and ``pending`` let one ``selectors`` wait cover several links.
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"  # process-wide; must precede the pymavlink import below

import socket  # noqa: E402
import struct  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import deque  # noqa: E402
from typing import Any, Callable, Iterable, Sequence  # noqa: E402

from pymavlink import mavutil  # noqa: E402

#: The longest ``recv`` may keep draining garbage past its timeout (a flood of bad data).
DRAIN_LIMIT_S = 0.02

# MAVLink framing constants (the same in every dialect module pymavlink generates)
_MARKER_V1 = 0xFE
_MARKER_V2 = 0xFD
_HEADER_LEN_V1 = 6
_HEADER_LEN_V2 = 10
_IFLAG_SIGNED = 0x01
_SIGNATURE_LEN = 13

#: what ``_poll`` returns for a datagram whose frames ``accept_only`` all left out
_FILTERED = object()


def _no_bookkeeping(msg: Any) -> None:  # noqa: ARG001 - post_message's place when it is off
    return None


def passphrase_key(passphrase: str) -> bytes:
    """The signing key MAVProxy's ``signing setup PASSPHRASE`` uses: sha256 of the text."""
    import hashlib

    return hashlib.sha256(passphrase.encode("utf-8")).digest()


_NET_SCHEMES = ("udpin", "udpout", "udp", "udpbcast", "tcpin", "tcp")


def check_url(url: str, flag: str = "--mavlink") -> str:
    """``url`` if it is a MAVLink connection pymavlink opens (``SCHEME:HOST:PORT`` with a
    network scheme, or a serial device path); otherwise a ``ValueError`` naming ``flag``."""
    scheme, _, rest = url.partition(":")
    if scheme in _NET_SCHEMES:
        host, _, port = rest.rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return url
    elif url.startswith("/") or url.upper().startswith("COM"):
        return url     # a serial device (``/dev/ttyUSB0``, ``/dev/ttyACM0,57600``)
    raise ValueError(f"{flag} {url!r} is not a MAVLink connection: use SCHEME:HOST:PORT with SCHEME one of "
                     f"{', '.join(_NET_SCHEMES)}, or a serial device path")


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port on ``host`` that was free a moment ago (bind to port 0, read, close).

    For tests; another process could take the port before it is used again.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


class MavlinkLink:
    """One MAVLink 2 connection with counters; a context manager.

    ``bookkeeping=False`` skips pymavlink's ``post_message`` on UDP (its last message per
    type and system, packet-loss counts, the ``_timestamp`` of each message): a third of the
    receive cost, for a link whose reader keeps its own state (the autopilot's navigation).

    ``stats``: ``sent``, ``received`` (good messages returned by ``recv``), ``bad_data``
    (BAD_DATA from the parser plus discarded truncated UDP tails), ``truncated``,
    ``unknown`` (well-framed messages whose id the dialect does not define; skipped),
    ``filtered`` (frames :meth:`accept_only` left out, never decoded), ``io_errors``
    (transport errors swallowed by ``recv``).
    """

    def __init__(self, url: str, *, source_system: int = 1, source_component: int = 1,
                 dialect: str = "ardupilotmega", baud: int = 115200, bookkeeping: bool = True) -> None:
        if not isinstance(url, str) or not url:
            raise ValueError(f"MAVLink url must be a non-empty string, got {url!r}")
        for name, val in (("source_system", source_system), ("source_component", source_component)):
            if isinstance(val, bool) or not isinstance(val, int) or not 0 <= val <= 255:
                raise ValueError(f"{name} must be an integer in [0, 255], got {val!r}")
        self.url = url
        self.stats: dict[str, int] = {"sent": 0, "received": 0, "bad_data": 0, "truncated": 0,
                                      "unknown": 0, "filtered": 0, "io_errors": 0}
        self.last_error: BaseException | None = None
        self._conn = mavutil.mavlink_connection(url, baud=baud, source_system=source_system,
                                                source_component=source_component, dialect=dialect)
        # a datagram transport (udpin/udpout/udp, not multicast or a log file)
        self._datagram = isinstance(self._conn, mavutil.mavudp)
        self._parser_cls: type | None = None
        self._dialect: Any = None
        self._closed = False
        self._ready: deque = deque()        # decoded messages of the last datagram, not yet returned
        #: the time ``recv`` spent waiting for data [ns] (a loop's receive cost is its time less this)
        self.waited_ns = 0
        self._accept: frozenset[int] | None = None   # accept_only's message ids (None: all)
        # pymavlink's per-message connection bookkeeping (UDP; a stream transport always runs it)
        self._post = self._conn.post_message if bookkeeping else _no_bookkeeping

    # -- properties ---------------------------------------------------------------------

    @property
    def mav(self) -> Any:
        """pymavlink's ``MAVLink`` object of this link: ``link.mav.heartbeat_encode(...)``."""
        return self._conn.mav

    @property
    def connection(self) -> Any:
        """The underlying ``mavutil`` connection (escape hatch)."""
        return self._conn

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def local_address(self) -> tuple[str, int] | None:
        """The (host, port) this end of a network link sends from (None: serial, closed)."""
        sock = getattr(self._conn, "port", None)
        try:
            return tuple(sock.getsockname()[:2]) if hasattr(sock, "getsockname") else None
        except OSError:
            return None

    # -- sending ------------------------------------------------------------------------

    def enable_signing(self, secret_key: bytes, needs_signature: Callable[[str], bool] | None = None) -> None:
        """MAVLink 2 signing with a 32-byte key (``passphrase_key`` gives MAVProxy's key of
        a passphrase): outgoing messages are signed; incoming unsigned messages are accepted
        only where ``needs_signature(message name)`` is False, and wrongly signed ones never
        (pymavlink drops both; they count as ``bad_data``)."""
        if not isinstance(secret_key, (bytes, bytearray)) or len(secret_key) != 32:
            raise ValueError("MAVLink signing needs a 32-byte key")
        from pymavlink.dialects.v20 import ardupilotmega as dialect

        def allow_unsigned(_mav: Any, msg_id: int) -> bool:
            cls = dialect.mavlink_map.get(msg_id)
            return needs_signature is None or (cls is not None and not needs_signature(cls.msgname))

        self._conn.setup_signing(bytes(secret_key), sign_outgoing=True, allow_unsigned_callback=allow_unsigned)

    @property
    def signing(self) -> bool:
        return self._conn.mav.signing.secret_key is not None

    def send_many(self, msgs: Sequence[Any]) -> None:
        """Pack ``msgs`` (in order, consecutive sequence numbers) and write them with one
        transport write: one UDP datagram for a burst (MAVLink is a byte stream; a datagram
        may carry several packets, and the receiving parser takes them all). Same errors
        as :meth:`send`; a message that does not pack leaves nothing written."""
        if self._closed:
            raise RuntimeError(f"MAVLink link {self.url} is closed")
        mav = self._conn.mav
        seq0 = mav.seq
        parts = []
        try:
            for m in msgs:
                parts.append(m.pack(mav))
                mav.seq = (mav.seq + 1) % 256
        except struct.error as exc:
            mav.seq = seq0
            kind = m.get_type() if hasattr(m, "get_type") else type(m).__name__
            raise ValueError(f"cannot pack {kind}: {exc}") from exc
        buf = b"".join(parts)
        mav.total_packets_sent += len(parts)
        mav.total_bytes_sent += len(buf)
        self._conn.write(buf)
        self.stats["sent"] += len(parts)

    def send(self, msg: Any) -> None:
        """Pack ``msg`` with this link's ids and sequence number and write it.

        Raises ``RuntimeError`` on a closed link and ``ValueError`` when a field does not
        fit its wire type (e.g. an int16 out of range). Transport errors on UDP are
        swallowed by pymavlink.
        """
        if self._closed:
            raise RuntimeError(f"MAVLink link {self.url} is closed")
        try:
            self._conn.mav.send(msg)
        except struct.error as exc:
            kind = msg.get_type() if hasattr(msg, "get_type") else type(msg).__name__
            raise ValueError(f"cannot pack {kind}: {exc}") from exc
        self.stats["sent"] += 1

    # -- receiving ----------------------------------------------------------------------

    def accept_only(self, names: Iterable[str] | None) -> None:
        """Decode only these messages (names of the dialect, e.g. ``"ATTITUDE"``); every
        other well-framed UDP frame is skipped by its header's message id before it is
        decoded or checked, and counted in ``stats["filtered"]``. ``None``: decode all
        (the default). For a link whose reader uses only a few messages (the autopilot's
        navigation input); an unknown name is a ``ValueError``. On stream transports
        (TCP, serial) everything is decoded as before."""
        if names is None:
            self._accept = None
            return
        ids = set()
        for name in names:
            msg_id = getattr(mavutil.mavlink, f"MAVLINK_MSG_ID_{name}", None)
            if not isinstance(name, str) or not isinstance(msg_id, int):
                raise ValueError(f"accept_only: {name!r} is not a message of the dialect")
            ids.add(msg_id)
        self._accept = frozenset(ids)

    def fileno(self) -> int:
        """The transport's file descriptor (for a ``selectors`` wait over several links and
        buses); a link may hold decoded messages already (:meth:`pending`), which no
        readiness of the descriptor shows."""
        return self._conn.fd

    def pending(self) -> bool:
        """True when :meth:`recv` has messages (or bytes) already read from the transport."""
        return bool(self._ready) or self._conn.mav.buf_len() > 0

    def recv(self, timeout_s: float = 0.0) -> Any | None:
        """The next good message, waiting up to ``timeout_s``; ``None`` if there is none.

        The wait blocks on the transport's descriptor until data comes or the deadline
        passes (no polling). Never raises on received data: BAD_DATA and unknown ids are
        counted and skipped, and so are the frames :meth:`accept_only` leaves out;
        transport errors are counted in ``io_errors`` (``last_error`` keeps the last one).
        """
        if self._closed:
            return None
        ready = self._ready
        stats = self.stats
        if ready:   # the rest of the last datagram, decoded already
            stats["received"] += 1
            return ready.popleft()
        monotonic = time.monotonic
        deadline = None
        while True:
            msg = self._poll()
            if msg is None:
                now = monotonic()
                if deadline is None:
                    deadline = now + max(0.0, float(timeout_s))
                if now >= deadline or self._closed:
                    return None
                self._wait(deadline - now)
                continue
            if msg is not _FILTERED:
                kind = msg.get_type()
                if kind == "BAD_DATA":
                    stats["bad_data"] += 1
                elif kind.startswith("UNKNOWN_"):
                    stats["unknown"] += 1
                else:
                    stats["received"] += 1
                    return msg
            if deadline is None:
                deadline = monotonic() + max(0.0, float(timeout_s))
            elif monotonic() - deadline > DRAIN_LIMIT_S:
                return None

    def _poll(self) -> Any | None:
        conn = self._conn
        try:
            if not self._datagram:
                return conn.recv_msg()
            ready = self._ready
            if ready:
                return ready.popleft()
            mav = conn.mav
            if mav.buf_len() > 0:
                msg = mav.parse_char(b"")  # messages still buffered from the last datagram
                if msg is not None:
                    self._post(msg)
                    return msg
                if mav.buf_len() > 0:  # an incomplete packet at the end of that datagram
                    self._discard_parser_buffer(mav)
            # The parser buffer is empty now: what mavudp.recv_msg does (its pre_message is a
            # no-op), without feeding the parser when no datagram came (nothing to parse).
            data = conn.recv()
            if not data:
                return None
            if conn.first_byte:
                conn.auto_mavlink_version(data)
                mav = conn.mav  # auto_mavlink_version may replace the parser
            msgs = self._split_datagram(mav, data)
            if msgs is None:   # not a clean sequence of frames: pymavlink's parser does it all
                msg = mav.parse_char(data)
                if msg is not None:
                    self._post(msg)
                return msg
            if not msgs:
                return _FILTERED
            post = self._post
            for msg in msgs:
                post(msg)
            if len(msgs) > 1:
                ready.extend(msgs[1:])
            return msgs[0]
        except Exception as exc:  # noqa: BLE001 - a link must outlive anything it receives
            self.stats["io_errors"] += 1
            self.last_error = exc
            self._ready.clear()
            try:
                self._discard_parser_buffer(conn.mav)
            except Exception:  # noqa: BLE001
                pass
            return None

    def _split_datagram(self, mav: Any, data: bytes) -> list | None:
        """The messages of a datagram that is a clean sequence of MAVLink frames, each
        decoded by pymavlink's ``decode`` (the same messages, counters and parser state as
        ``parse_char`` over the datagram), frames :meth:`accept_only` leaves out skipped by
        their header's message id before any decoding (counted in ``stats["filtered"]``);
        None for anything else (garbage, a truncated frame, unknown incompatibility flags,
        a parser with a callback or not in robust mode), which goes to ``parse_char``."""
        n = len(data)
        if n < 3 or not mav.robust_parsing or mav.callback is not None:
            return None
        dialect = self._dialect_of(mav)
        if dialect is None:
            return None
        accept = self._accept
        frames = []
        i = 0
        while i < n:
            magic = data[i]
            if magic == _MARKER_V2:
                if i + _HEADER_LEN_V2 > n:
                    return None
                header_len = _HEADER_LEN_V2
                flags = data[i + 2]
                if flags & ~_IFLAG_SIGNED:   # parse_char's BAD_DATA path, with its own message
                    return None
                length = data[i + 1] + header_len + 2 + (_SIGNATURE_LEN if flags & _IFLAG_SIGNED else 0)
                msg_id = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            elif magic == _MARKER_V1:
                if i + _HEADER_LEN_V1 > n:
                    return None
                header_len = _HEADER_LEN_V1
                length = data[i + 1] + header_len + 2
                msg_id = data[i + 5]
            else:
                return None
            if i + length > n:
                return None
            frames.append((i, length, header_len, msg_id))
            i += length
        out = []
        for start, length, header_len, msg_id in frames:
            mav.total_bytes_received += length
            mav.have_prefix_error = False
            mav.expected_length = header_len + 2
            mav.total_packets_received += 1
            if accept is not None and msg_id not in accept:
                self.stats["filtered"] += 1
                continue
            mbuf = bytearray(data[start:start + length])
            try:
                msg = mav.decode(mbuf)
            except dialect.MAVError as reason:
                msg = dialect.MAVLink_bad_data(mbuf, reason.message)
                mav.total_receive_errors += 1
            out.append(msg)
        return out

    def _dialect_of(self, mav: Any) -> Any:
        """The dialect module of a parser (its MAVError and MAVLink_bad_data), else None."""
        cls = type(mav)
        if cls is not self._parser_cls:
            self._dialect = None
            for base in cls.__mro__:  # the generated MAVLink class, or a subclass of it
                module = sys.modules.get(base.__module__)
                if hasattr(module, "MAVError") and hasattr(module, "MAVLink_bad_data"):
                    self._dialect = module
                    break
            self._parser_cls = cls
        return self._dialect

    def _discard_parser_buffer(self, mav: Any) -> None:
        """Reset pymavlink's parser state (``buf``, ``buf_index``, ``expected_length``)."""
        if mav.buf_len() > 0:
            self.stats["bad_data"] += 1
            self.stats["truncated"] += 1
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavutil.mavlink.HEADER_LEN_V1 + 2

    def _wait(self, remaining_s: float) -> None:
        t0 = time.perf_counter_ns()
        try:
            self._conn.select(remaining_s)
        except Exception as exc:  # noqa: BLE001
            self.stats["io_errors"] += 1
            self.last_error = exc
            time.sleep(min(remaining_s, 0.01))
        self.waited_ns += time.perf_counter_ns() - t0

    # -- lifetime -----------------------------------------------------------------------

    def close(self) -> None:
        """Close the transport; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            self._conn.close()
        except Exception as exc:  # noqa: BLE001
            self.last_error = exc

    def __enter__(self) -> MavlinkLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"MavlinkLink({self.url!r}, {state}, stats={self.stats})"
