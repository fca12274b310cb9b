"""The CAN wire: bus configuration, opening a python-can bus, and a local can_remote server.

On a boat the thruster bus is SocketCAN (``interface="socketcan", channel="can0"``). Where
there is no SocketCAN (this development machine has no AF_CAN), two processes share a bus
through python-can-remote: :class:`CanRemoteServer` runs ``python -m can_remote`` serving one
virtual bus on 127.0.0.1, and each process opens ``CanConfig("remote", server.url)``. In one
process, ``interface="virtual"`` buses with the same channel share frames.

Logging: :func:`open_logger` is ``can.Logger(path)`` (.asc/.blf/.log/.csv by suffix, a listener
of a ``can.Notifier``) except for .asc, where :class:`AscWriter` writes a correct header:
python-can 4.6.1's ASC writer prints the header's milliseconds unpadded (19.059 s as
"19.59"), and starts the relative times at the first frame's exact time while the header
holds it truncated to the millisecond, so readers placed frames up to 0.9 s off.
"""

from __future__ import annotations

import ipaddress
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import warnings
import weakref
from datetime import datetime
from dataclasses import asdict, dataclass, fields
from typing import IO, Any, Mapping

import can

from .child_process import NotReady, port_accepts, spawn, stop, wait_ready

DEFAULT_REMOTE_PORT = 54701
"""python-can-remote's default port."""

CLASSIC_CAN_MAX_BITRATE = 1_000_000


class CanConfigError(ValueError):
    """A CAN configuration that cannot be used; the message names the field(s)."""


@dataclass(frozen=True)
class CanConfig:
    """Which CAN bus to open.

    ``interface``: a python-can interface name ("socketcan", "virtual", "remote", ...);
    ``channel``: its channel ("can0", a virtual bus name, "ws://127.0.0.1:54701/");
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


def open_bus(cfg: CanConfig) -> can.BusABC:
    """Open the bus ``cfg`` names (use it as a context manager, or call ``shutdown()``).

    python-can's configuration files and CAN_* environment variables are ignored: the bus is
    exactly the one configured. Raises ``can.CanInitializationError`` (or the interface's
    own error) with the config in the message when the bus cannot be opened.
    """
    kwargs: dict[str, Any] = asdict(cfg)
    try:
        with warnings.catch_warnings():
            # Interfaces built on older python-can APIs may pass the deprecated 'bustype'.
            warnings.filterwarnings("ignore", message=r".*'bustype'.*", category=DeprecationWarning)
            return can.Bus(ignore_config=True, **kwargs)
    except (OSError, can.CanError) as exc:
        raise can.CanInitializationError(f"cannot open CAN bus {cfg}: {exc}") from exc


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
