"""The CAN wire: bus configuration, opening a python-can bus, and a local can_remote server.

On a boat the thruster bus is SocketCAN (``interface="socketcan", channel="can0"``); a Linux
host with the ``vcan`` module gives two processes the same bus without hardware
(``ip link add dev vcan0 type vcan && ip link set up vcan0``, then ``socketcan``/``vcan0``).
Where there is no SocketCAN (this development machine has no AF_CAN), two processes share a
bus in one of two ways:

- ``CanConfig("udp_multicast", "GROUP:PORT")``: :class:`LoopbackMulticastBus`, python-can's
  ``udp_multicast`` bus (its wire format, msgpack frames on an IPv4 multicast group) with
  three fixes: a bus drops the frames it sent itself (python-can's delivers them back, so an
  autopilot saw its own node id), its sockets stay on the loopback interface (python-can's
  joins the group on the default interface and its frames leave the host: here the group
  is joined on 127.0.0.1, sent through 127.0.0.1 with a TTL of 0), and the group and port
  are the run's own (``core.instance``). No relay process: a frame is one datagram;
- ``CanConfig("remote", server.url)``: python-can-remote, the fallback:
  :class:`CanRemoteServer` runs ``python -m can_remote`` serving one virtual bus on
  127.0.0.1 over TCP (WebSocket), and each process is a client.

In one process, ``interface="virtual"`` buses with the same channel share frames.

Logging: :func:`open_logger` is ``can.Logger(path)`` (.asc/.blf/.log/.csv by suffix, a listener
of a ``can.Notifier``) except for .asc, where :class:`AscWriter` writes a correct header:
python-can 4.6.1's ASC writer prints the header's milliseconds unpadded (19.059 s as
"19.59"), and starts the relative times at the first frame's exact time while the header
holds it truncated to the millisecond, so readers placed frames up to 0.9 s off.
"""

from __future__ import annotations

import contextlib
import ipaddress
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from datetime import datetime
from dataclasses import asdict, dataclass, fields
from typing import IO, Any, Mapping

import can
from can.interfaces.udp_multicast.bus import GeneralPurposeUdpMulticastBus, UdpMulticastBus

from .child_process import NotReady, port_accepts, spawn, stop, wait_ready

DEFAULT_REMOTE_PORT = 54701
"""python-can-remote's default port."""

MULTICAST_DEFAULT_PORT = 43113
"""python-can's udp_multicast default port (a ``udp_multicast`` channel without ``:PORT``)."""
LOOPBACK = "127.0.0.1"

CLASSIC_CAN_MAX_BITRATE = 1_000_000


class CanConfigError(ValueError):
    """A CAN configuration that cannot be used; the message names the field(s)."""


class CanOpenError(can.CanInitializationError, OSError):
    """A configured bus that cannot be opened here (no relay answering, no such SocketCAN
    interface, no SocketCAN at all): one line naming the bus and how to get one. An
    ``OSError`` too, so a command line reports it as bad input (exit 2)."""


def _open_hint(cfg: "CanConfig", exc: BaseException) -> str:
    """What to do about a bus that did not open (the end of :class:`CanOpenError`'s line)."""
    if cfg.interface == "remote":
        url = cfg.channel if "://" in cfg.channel else f"ws://{cfg.channel}"
        host, _, port = url.split("://", 1)[1].rstrip("/").rpartition(":")
        return (f"no CAN relay answers at {cfg.channel}: start one with 'python -m can_remote --interface=virtual "
                f"--channel=0 -H {host or LOOPBACK} -p {port or DEFAULT_REMOTE_PORT}' (usv run starts its own), or "
                f"use --can-interface udp_multicast (no relay)")
    if cfg.interface == "socketcan":
        text = str(exc)
        if "Address family not supported" in text or "AF_CAN" in text:
            return ("this host has no SocketCAN; on Linux load it and add a virtual bus ('modprobe vcan; ip link add "
                    "dev vcan0 type vcan; ip link set up vcan0'), or use --can-interface udp_multicast")
        return (f"no SocketCAN interface {cfg.channel!r} here (see 'ip link'; a virtual one: 'ip link add dev "
                f"vcan0 type vcan; ip link set up vcan0')")
    if cfg.interface == "udp_multicast":
        return "the loopback interface refused the multicast group (is 'lo' up?); --can-interface remote uses the relay"
    return "check --can-interface and --can-channel"


@dataclass(frozen=True)
class CanConfig:
    """Which CAN bus to open.

    ``interface``: a python-can interface name ("socketcan", "virtual", "remote",
    "udp_multicast" (opened as :class:`LoopbackMulticastBus`), ...);
    ``channel``: its channel ("can0", a virtual bus name, "ws://127.0.0.1:54701/",
    "239.255.76.1:54702": an IPv4 multicast group and port);
    ``bitrate``: bit/s of the classic CAN bus (ignored by virtual/socketcan, where the link
    sets it); ``receive_own_messages``: whether this bus also receives what it sends.
    """

    interface: str
    channel: str
    bitrate: int = 1_000_000
    receive_own_messages: bool = False

    def __post_init__(self) -> None:
        problems = _config_problems(asdict(self))
        if problems:
            raise CanConfigError("invalid CAN config: " + "; ".join(problems))

    @classmethod
    def from_dict(cls, table: Mapping[str, Any], where: str = "can") -> "CanConfig":
        """A config from a TOML table, e.g. ``{interface = "socketcan", channel = "can0"}``.

        An integer channel is taken as its decimal string (TOML ``channel = 0`` and the
        can_remote server's ``--channel=0`` must name the same virtual bus). Unknown keys,
        missing keys and bad values raise :class:`CanConfigError` naming every bad field as
        ``[where].field``.
        """
        if not isinstance(table, Mapping):
            raise CanConfigError(f"[{where}] must be a table, got {type(table).__name__}")
        known = {f.name for f in fields(cls)}
        values = dict(table)
        if isinstance(values.get("channel"), int) and not isinstance(values.get("channel"), bool):
            values["channel"] = str(values["channel"])
        problems = [f"[{where}].{key}: unknown key" for key in sorted(set(values) - known, key=str)]
        problems += [f"[{where}].{key}: missing" for key in ("interface", "channel") if key not in values]
        present = {k: v for k, v in values.items() if k in known}
        problems += [f"[{where}].{p}" for p in _config_problems(present)]
        if problems:
            raise CanConfigError("invalid CAN config: " + "; ".join(problems))
        return cls(**present)


def _config_problems(values: Mapping[str, Any]) -> list[str]:
    """Messages ``field: what is wrong`` for the fields present in ``values``."""
    problems = []
    if "interface" in values:
        interface = values["interface"]
        if not isinstance(interface, str) or not interface:
            problems.append(f"interface: must be a non-empty string, got {interface!r}")
        elif interface not in can.VALID_INTERFACES:
            problems.append(
                f"interface: unknown python-can interface {interface!r} "
                f"(known: {', '.join(sorted(can.VALID_INTERFACES))})"
            )
    if "channel" in values:
        channel = values["channel"]
        if not isinstance(channel, str) or not channel:
            problems.append(f"channel: must be a non-empty string, got {channel!r}")
        elif values.get("interface") == "udp_multicast":
            try:
                multicast_address(channel)
            except ValueError as exc:
                problems.append(f"channel: {exc}")
    if "bitrate" in values:
        bitrate = values["bitrate"]
        if isinstance(bitrate, bool) or not isinstance(bitrate, int):
            problems.append(f"bitrate: must be an integer (bit/s), got {bitrate!r}")
        elif not 0 < bitrate <= CLASSIC_CAN_MAX_BITRATE:
            problems.append(f"bitrate: must be in (0, {CLASSIC_CAN_MAX_BITRATE}] bit/s, got {bitrate}")
    if "receive_own_messages" in values:
        flag = values["receive_own_messages"]
        if not isinstance(flag, bool):
            problems.append(f"receive_own_messages: must be true or false, got {flag!r}")
    return problems


def multicast_address(channel: str) -> tuple[str, int]:
    """``"GROUP[:PORT]"`` -> ``(group, port)``: an IPv4 multicast group (224.0.0.0/4) and a
    port (default :data:`MULTICAST_DEFAULT_PORT`); anything else is a ``ValueError``."""
    group, sep, port_text = channel.rpartition(":") if ":" in channel else (channel, "", "")
    try:
        ok = ipaddress.ip_address(group).version == 4 and ipaddress.ip_address(group).is_multicast
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"udp_multicast channel {channel!r} is not GROUP:PORT with an IPv4 multicast GROUP "
                         f"(224.0.0.0 to 239.255.255.255), e.g. 239.255.76.1:54702")
    if not sep:
        return group, MULTICAST_DEFAULT_PORT
    if not (port_text.isdigit() and 0 < int(port_text) < 65536):
        raise ValueError(f"udp_multicast channel {channel!r}: port {port_text!r} is not in [1, 65535]")
    return group, int(port_text)


def open_bus(cfg: CanConfig) -> can.BusABC:
    """Open the bus ``cfg`` names (use it as a context manager, or call ``shutdown()``).

    python-can's configuration files and CAN_* environment variables are ignored: the bus is
    exactly the one configured; ``udp_multicast`` is :class:`LoopbackMulticastBus` (never
    python-can's own, whose frames leave the host). A bus that cannot be opened raises
    :class:`CanOpenError` (a ``can.CanInitializationError`` and an ``OSError``): one line
    naming the bus, the reason and what to do.
    """
    kwargs: dict[str, Any] = asdict(cfg)
    try:
        if cfg.interface == "udp_multicast":
            group, port = multicast_address(cfg.channel)
            return LoopbackMulticastBus(group, port, receive_own_messages=cfg.receive_own_messages)
        with warnings.catch_warnings():
            # Interfaces built on older python-can APIs may pass the deprecated 'bustype'.
            warnings.filterwarnings("ignore", message=r".*'bustype'.*", category=DeprecationWarning)
            return can.Bus(ignore_config=True, **kwargs)
    except (OSError, can.CanError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise CanOpenError(f"cannot open CAN bus {cfg.interface} {cfg.channel}: {reason}; "
                           f"{_open_hint(cfg, exc)}") from exc


# ---------------------------------------------------------------------------------------------
# A relay-free bus between processes: multicast on the loopback interface


class _LoopbackMulticast(GeneralPurposeUdpMulticastBus):
    """python-can's multicast socket pair, kept on ``lo``: the receiving socket is bound to
    the group and port and joins the group on 127.0.0.1 only (``IP_MULTICAST_ALL`` off: no
    other group's datagrams); frames go out of a second socket bound to 127.0.0.1 with
    ``IP_MULTICAST_IF`` 127.0.0.1, ``IP_MULTICAST_TTL`` 0 (never past this host) and
    ``IP_MULTICAST_LOOP`` on (to the other processes here). That socket's address names
    this bus's own frames, which :meth:`recv` drops unless ``receive_own``."""

    def __init__(self, group: str, port: int, receive_own: bool) -> None:
        self.receive_own = receive_own
        self.dropped_own = 0
        super().__init__(group, port, hop_limit=0)
        send = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            send.bind((LOOPBACK, 0))
            send.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(LOOPBACK))
            send.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            send.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        except OSError as exc:
            send.close()
            self._socket.close()
            raise can.CanInitializationError(f"could not configure the sending socket: {exc}") from exc
        self.send_socket = send
        self.own_address = send.getsockname()

    def _create_socket(self, address_family: socket.AddressFamily) -> socket.socket:
        if address_family != socket.AF_INET:
            raise OSError("loopback multicast is IPv4 only")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if hasattr(socket, "SO_REUSEPORT"):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            # a receiver that falls behind keeps up to this much (the kernel caps it at net.core.rmem_max;
            # the default 208 kB held 256 frames): what overflows is lost, as on a real bus
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
            ip_multicast_all = getattr(socket, "IP_MULTICAST_ALL", 49)   # Linux
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.IPPROTO_IP, ip_multicast_all, 0)
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self.timestamp_nanosecond = True
            except OSError:
                self.timestamp_nanosecond = False
            sock.bind((self.group, self.port))
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                            socket.inet_aton(self.group) + socket.inet_aton(LOOPBACK))
            return sock
        except OSError:
            sock.close()
            raise

    def send(self, data: bytes, timeout: float | None = None) -> None:
        if timeout != self._last_send_timeout:
            self._last_send_timeout = timeout
            self.send_socket.settimeout(timeout)
        try:
            if self.send_socket.sendto(data, self._send_destination) < len(data):
                raise TimeoutError()
        except TimeoutError:
            raise can.CanTimeoutError() from None
        except OSError as error:
            raise can.CanOperationError("failed to send via socket") from error

    def recv(self, timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            got = super().recv(None if deadline is None else max(0.0, deadline - time.monotonic()))
            if got is None:
                return None
            if self.receive_own or tuple(got[1][:2]) != self.own_address:
                return got
            self.dropped_own += 1
            if deadline is not None and time.monotonic() >= deadline:
                return None

    def shutdown(self) -> None:
        super().shutdown()
        with contextlib.suppress(OSError):
            self.send_socket.close()


_SO_TIMESTAMPNS = 35   # as python-can's udp_multicast (Linux)
#: SO_RCVBUF asked for by a multicast bus's receiving socket
RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024


class LoopbackMulticastBus(UdpMulticastBus):
    """A CAN bus shared by the processes of one host, without a relay: python-can's
    ``udp_multicast`` bus (its wire format) on ``group:port``, with the fixes of
    :class:`_LoopbackMulticast` (own frames dropped, loopback only). Classic CAN frames
    (``fd=False``); a datagram that is not a frame is counted in ``undecodable`` and skipped.
    """

    def __init__(self, group: str, port: int, receive_own_messages: bool = False, fd: bool = False,
                 **kwargs: Any) -> None:
        # not UdpMulticastBus.__init__: it would open python-can's socket, joined on the default interface
        can.BusABC.__init__(self, f"{group}:{port}", **kwargs)
        self._multicast = _LoopbackMulticast(group, port, receive_own_messages)
        self._can_protocol = can.CanProtocol.CAN_FD if fd else can.CanProtocol.CAN_20
        self.channel_info = f"loopback multicast {group}:{port}"
        self.undecodable = 0

    @property
    def own_address(self) -> tuple[str, int]:
        """Where this bus's frames come from (the sending socket's address)."""
        return self._multicast.own_address

    @property
    def sockets(self) -> tuple[socket.socket, socket.socket]:
        """(receiving, sending) socket, for inspection."""
        return self._multicast._socket, self._multicast.send_socket

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                return super()._recv_internal(None if deadline is None else max(0.0, deadline - time.monotonic()))
            except can.CanOperationError as exc:
                if not isinstance(exc.__cause__, Exception) or "unpack" not in str(exc):
                    raise
                self.undecodable += 1
                if deadline is not None and time.monotonic() >= deadline:
                    return None, False


# ---------------------------------------------------------------------------------------------
# Frame logs


class AscWriter(can.ASCWriter):
    """python-can's ASC writer with a header readers place correctly: the milliseconds of
    ``date`` and ``Begin Triggerblock`` zero-padded to three digits, and the relative frame
    times counted from that millisecond (``can.LogReader(path, relative_timestamp=False)``
    gives the frames' absolute times back to the microsecond the format holds)."""

    def _format_header_datetime(self, dt: datetime) -> str:
        return dt.strftime(self.FORMAT_DATE.format(f"{dt.microsecond // 1000:03d}"))

    def log_event(self, message: str, timestamp: float | None = None) -> None:
        if message and not self.header_written:
            # the block starts on the millisecond the header can say, not between two
            start_ms = math.floor((timestamp or 0.0) * 1000.0)
            start = datetime.fromtimestamp(start_ms / 1000.0)
            self.started = self.last_timestamp = start.timestamp()
            self.file.write(f"Begin Triggerblock {self._format_header_datetime(start)}\n")
            self.header_written = True
            super().log_event("Start of measurement", self.started)
        super().log_event(message, timestamp)


def open_logger(path: str | os.PathLike) -> can.Listener:
    """A frame logger for ``path`` by its suffix (``can.Logger``), .asc by :class:`AscWriter`."""
    if str(path).lower().endswith(".asc"):
        return AscWriter(path)
    return can.Logger(path)


# ---------------------------------------------------------------------------------------------
# A local python-can-remote server


class CanRemoteServerError(RuntimeError):
    """The can_remote server did not start (the message carries its stderr)."""


def find_free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (another process may still take it before you do)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def _port_is_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            return False
        return True


# Runs can_remote's own ``__main__`` (exactly ``python -m can_remote ARGS``) after starting a
# watchdog thread that ends the server when its parent process is gone, so that a parent
# killed with SIGKILL leaves no orphan holding the port. SIGTERM/SIGHUP close it cleanly (its
# log ends with "Closing server", exit 0); SIGINT is ignored: a Ctrl-C at the terminal is for
# its owner, which stops it last. It runs in its own process group.
_BOOTSTRAP = """\
import os, runpy, signal, sys, threading, time
parent_pid = int(sys.argv.pop(1))
def _stop(signum, frame):  # can_remote's main closes the server on KeyboardInterrupt
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt
signal.signal(signal.SIGINT, signal.SIG_IGN)  # its owner stops it (a terminal's Ctrl-C is not for it)
signal.signal(signal.SIGTERM, _stop)
signal.signal(signal.SIGHUP, _stop)
def _watch_parent():
    while True:
        if os.getppid() != parent_pid:
            os._exit(0)
        time.sleep(0.2)
threading.Thread(target=_watch_parent, name="parent-watchdog", daemon=True).start()
sys.argv[0] = "can_remote"
runpy.run_module("can_remote", run_name="__main__", alter_sys=True)
"""


class CanRemoteServer:
    """``python -m can_remote --interface=virtual --channel=0 -H 127.0.0.1 -p PORT`` as a child.

    Use as a context manager (or ``start()`` / ``close()``)::

        with CanRemoteServer(port=find_free_port()) as server:
            with open_bus(server.client_config()) as a, open_bus(server.client_config()) as b:
                ...

    ``start`` waits (at most ``startup_timeout_s``) until the port accepts connections and
    raises :class:`CanRemoteServerError` with the server's stderr if it does not come up.
    ``close`` (idempotent; also run by ``__exit__`` when the body raises, by garbage
    collection and at interpreter exit) terminates the server, killing it after
    ``stop_timeout_s``. The child also exits by itself when its parent process dies.

    Only loopback hosts are accepted unless ``allow_non_loopback=True``: the server has no
    authentication, and can_remote's own default is 0.0.0.0.
    """

    def __init__(
        self,
        port: int = DEFAULT_REMOTE_PORT,
        host: str = "127.0.0.1",
        *,
        interface: str = "virtual",
        channel: str = "0",
        startup_timeout_s: float = 10.0,
        stop_timeout_s: float = 3.0,
        python_executable: str = sys.executable,
        allow_non_loopback: bool = False,
    ) -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536:
            raise ValueError(f"port must be an integer in [1, 65535], got {port!r}")
        try:
            is_loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            raise ValueError(f"host must be an IP address, got {host!r}") from None
        if not is_loopback and not allow_non_loopback:
            raise ValueError(f"host {host!r} is not a loopback address (pass allow_non_loopback=True)")
        if startup_timeout_s <= 0 or stop_timeout_s <= 0:
            raise ValueError("startup_timeout_s and stop_timeout_s must be > 0")
        self.port = port
        self.host = host
        self.interface = interface
        self.channel = channel
        self.startup_timeout_s = float(startup_timeout_s)
        self.stop_timeout_s = float(stop_timeout_s)
        self.python_executable = python_executable
        self._proc: subprocess.Popen | None = None
        self._stderr: IO[bytes] | None = None
        self._finalizer: weakref.finalize | None = None

    @property
    def url(self) -> str:
        """The channel clients pass with ``interface="remote"``."""
        return f"ws://{self.host}:{self.port}/"

    @property
    def pid(self) -> int | None:
        """The server's process id while it runs."""
        return self._proc.pid if self._proc is not None else None

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    @property
    def returncode(self) -> int | None:
        """The server's exit code once it has exited (None while it runs or before start)."""
        return self._proc.poll() if self._proc is not None else None

    def client_config(self, receive_own_messages: bool = False) -> CanConfig:
        """A :class:`CanConfig` for a client bus of this server."""
        return CanConfig("remote", self.url, receive_own_messages=receive_own_messages)

    def command(self) -> list[str]:
        """The can_remote arguments (as given to ``python -m can_remote``)."""
        return [
            f"--interface={self.interface}",
            f"--channel={self.channel}",
            "-H",
            self.host,
            "-p",
            str(self.port),
        ]

    def stderr_text(self) -> str:
        """What the server wrote to stderr so far (its log)."""
        if self._stderr is None or self._stderr.closed:
            return ""
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    def start(self) -> "CanRemoteServer":
        """Start the server and wait until it accepts connections."""
        if self._proc is not None:
            raise CanRemoteServerError("server already started (close() it first)")
        if not _port_is_free(self.host, self.port):
            raise CanRemoteServerError(f"port {self.host}:{self.port} is already in use")
        # A file, not a pipe: the server logs every connection and nobody reads a pipe.
        self._stderr = tempfile.TemporaryFile(prefix="can_remote-", suffix=".log")
        env = dict(os.environ)
        env["PYTHONWARNINGS"] = "ignore::DeprecationWarning"  # its Bus(bustype=...) call
        try:
            self._proc = spawn([self.python_executable, "-c", _BOOTSTRAP, str(os.getpid()), *self.command()],
                               stderr=self._stderr, env=env)
            self._finalizer = weakref.finalize(self, stop, self._proc, (signal.SIGTERM, signal.SIGKILL),
                                               self.stop_timeout_s)
            self._wait_until_up()
        except BaseException:
            self.close()
            raise
        return self

    def _wait_until_up(self) -> None:
        assert self._proc is not None
        try:
            wait_ready(self._proc, lambda: port_accepts(self.host, self.port), self.startup_timeout_s)
        except NotReady as exc:
            if exc.returncode is not None:
                raise CanRemoteServerError(f"can_remote exited with code {exc.returncode} before serving "
                                           f"{self.url}; stderr:\n{self.stderr_text()}") from None
            raise CanRemoteServerError(f"can_remote did not accept connections on {self.host}:{self.port} within "
                                       f"{self.startup_timeout_s:g} s; stderr:\n{self.stderr_text()}") from None

    def close(self) -> None:
        """Stop the server (terminate, then kill after ``stop_timeout_s``); idempotent."""
        proc, self._proc = self._proc, None
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        if proc is not None:
            stop(proc, (signal.SIGTERM, signal.SIGKILL), self.stop_timeout_s)
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> "CanRemoteServer":
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.close()
