"""A generic Rerun sink: one process's part of a shared recording, written cheaply.

:class:`RerunSink` wraps its own ``rr.RecordingStream`` (``RerunConfig.application_id``,
``recording_id``; never the global recording) with the sinks of ``RerunConfig.mode``
(file, file + spawned viewer, file + gRPC connection, off), a duration timeline
(``time_name``) and optionally a wall-clock one (``wall_time_name``). Per-step scalars go
into batched tables (:meth:`RerunSink.series`: a list append per step, one Arrow record
batch per table per flush, bounded by ``max_rows``); 2D primitives (points, line strips,
arrows), text events and a static meta document per process (``meta_prefix``, with an
``/end`` marker at close) are logged row-wise. ``add_rerun_arguments`` /
``config_from_args`` are the command-line options; :class:`WebViewerServer` serves the
web viewer of rerun-sdk (recordings or live data) to browsers. What is recorded where (entity paths,
styles, blueprint, meta) is the caller's: ``core/recording*.py`` for this project.
Costs, memory and the Rerun specifics are in ``docs/recordings.md``. Nothing here imports
``rerun`` until a sink is enabled.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import queue
import shutil
import socket
import sys
import threading
import time
import uuid
import warnings
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, Mapping, Sequence
from urllib.parse import urlsplit

import numpy as np

from . import json_files

DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"

Mode = Literal["file", "spawn", "connect", "off"]
Writer = Literal["thread", "inline"]
OnFull = Literal["wait", "drop"]

GREY = (127, 127, 127)
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (188, 189, 34), (23, 190, 207))
NO_STYLES: Mapping[str, tuple[str, tuple[int, int, int]]] = MappingProxyType({})


def default_series_name(path: str) -> str:
    """A legend name from an entity path: its parts after the first (``/a/b/c`` -> ``b c``)."""
    parts = path.strip("/").split("/")
    return " ".join(parts[1:]) if len(parts) > 1 else parts[0]


# -- configuration --------------------------------------------------------------------------


def new_recording_id() -> str:
    """A fresh recording id to hand to every process of one run."""
    return str(uuid.uuid4())


@dataclass(frozen=True)
class RerunConfig:
    """Where and how a process records.

    mode: ``"file"`` (default) writes ``path``; ``"spawn"`` also starts a live viewer
    (``rerun`` next to the interpreter) and tees to it; ``"connect"`` tees to the gRPC
    ``url`` (a viewer or server, ``rerun+http://HOST:PORT/proxy``), the file still written;
    ``"off"`` makes every call a no-op and writes nothing.

    writer: ``"thread"`` (default) makes every Rerun call on the sink's own thread: the
    caller's methods hand an operation to a bounded queue (``queue_size``) and return. When
    the writer has fallen that far behind, ``on_full`` decides: ``"wait"`` (default) blocks
    the caller until there is room (nothing is lost: what a lockstep run needs, where the
    recording is part of the result), ``"drop"`` drops the operation and counts it in
    ``stats["dropped"]`` (and its rows in ``["dropped_rows"]``): what a real-time loop
    needs, which must never wait for its recording. ``close()`` hands over the rest and
    waits for all of it (nothing is lost at a clean stop). While that thread runs, the interpreter's GIL switch interval is
    ``switch_interval_s`` (process-wide, restored at close; CPython's 5 ms default would let
    the writer hold the caller up to 5 ms). ``"inline"``: every call on the caller's thread,
    as the same operations in the same order (the recordings are the same). A project names its recording
    (``application_id``, timelines, ``events_path``, ``meta_prefix``, ``series_styles``) in a
    subclass of defaults.
    """

    mode: Mode = "file"
    path: Path | None = None
    recording_id: str | None = None
    process: str = "main"               # this process's name in the recording (its part)
    url: str | None = None
    recording_name: str | None = None
    flush_every_s: float = 2.0          # seconds (time_name) between flushes of the per-step tables
    max_rows: int = 1024                # rows per table before a forced flush (bounds memory)
    wall_time: bool = False             # also stamp the wall_time_name timeline (real-time runs)
    write_footer: bool = False          # True: RRD manifest (random access) but 0.2-0.5 kB of RAM per chunk
    spawn_port: int = 9876
    connect_timeout_s: float = 1.0      # TCP probe of a connect/spawn URL before teeing to it
    close_timeout_s: float = 5.0
    writer: Writer = "thread"           # "thread": Rerun calls on the sink's own thread; "inline": the caller's
    queue_size: int = 1024              # operations the writer thread may fall behind by
    on_full: OnFull = "wait"            # a full queue: "wait" for room (nothing lost), "drop" (counted)
    switch_interval_s: float | None = 0.0005  # the interpreter's GIL switch interval while a writer thread runs
    application_id: str = "recording"
    time_name: str = "time"             # the duration timeline set_time stamps
    wall_time_name: str = "wall_time"   # the timestamp timeline (with wall_time)
    events_path: str = "/events"        # where event() logs
    meta_prefix: str | None = None      # a meta document at <meta_prefix>/<process> (None: none)
    series_styles: Mapping[str, tuple[str, tuple[int, int, int]]] = field(default_factory=lambda: NO_STYLES, repr=False)  # path -> (name, colour)

    def __post_init__(self) -> None:
        if self.mode not in ("file", "spawn", "connect", "off"):
            raise ValueError(f"rerun: mode must be file, spawn, connect or off, got {self.mode!r}")
        if self.mode != "off" and self.path is None:
            raise ValueError(f"rerun: mode {self.mode!r} needs a path for the .rrd file")
        if self.mode == "connect" and not self.url:
            raise ValueError("rerun: mode 'connect' needs a url (rerun+http://HOST:PORT/proxy)")
        for name in ("flush_every_s", "close_timeout_s"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"rerun: {name} must be a finite number > 0, got {v!r}")
        if self.max_rows < 1:
            raise ValueError("rerun: max_rows must be >= 1")
        if self.writer not in ("thread", "inline"):
            raise ValueError(f"rerun: writer must be thread or inline, got {self.writer!r}")
        if self.on_full not in ("wait", "drop"):
            raise ValueError(f"rerun: on_full must be wait or drop, got {self.on_full!r}")
        if isinstance(self.queue_size, bool) or not isinstance(self.queue_size, int) or self.queue_size < 1:
            raise ValueError(f"rerun: queue_size must be an integer >= 1, got {self.queue_size!r}")
        if self.switch_interval_s is not None and not (0 < self.switch_interval_s <= 0.1):
            raise ValueError(f"rerun: switch_interval_s must be in (0, 0.1] s or None, got {self.switch_interval_s!r}")
        if self.path is not None and not isinstance(self.path, Path):
            object.__setattr__(self, "path", Path(self.path))
        if not self.process or "/" in self.process:
            raise ValueError(f"rerun: process must be a non-empty name without '/', got {self.process!r}")

    @property
    def enabled(self) -> bool:
        return self.mode != "off"


def add_rerun_arguments(p: argparse.ArgumentParser) -> None:
    """``--rerun FILE``, ``--no-rerun``, ``--rerun-spawn``, ``--rerun-connect URL``,
    ``--rerun-recording-id ID`` (see :func:`config_from_args`)."""
    g = p.add_argument_group("Rerun recording")
    g.add_argument("--rerun", dest="rerun_path", type=Path, default=None, metavar="FILE.rrd",
                   help="write the Rerun recording here (default: in the output directory)")
    g.add_argument("--no-rerun", dest="no_rerun", action="store_true", help="do not record")
    g.add_argument("--rerun-spawn", dest="rerun_spawn", action="store_true",
                   help="also open a live Rerun viewer")
    g.add_argument("--rerun-connect", dest="rerun_connect", default=None, metavar="URL",
                   help=f"also stream to a Rerun viewer/server (e.g. {DEFAULT_GRPC_URL})")
    g.add_argument("--rerun-recording-id", dest="rerun_recording_id", default=None, metavar="ID",
                   help="recording id shared by the processes of one run")


def config_from_args(args: argparse.Namespace, *, process: str, default_path: Path | None,
                     config_class: type[RerunConfig] = RerunConfig, **overrides: Any) -> RerunConfig:
    """A ``config_class`` (a :class:`RerunConfig`) from :func:`add_rerun_arguments` options."""
    path = getattr(args, "rerun_path", None) or default_path
    if getattr(args, "no_rerun", False) or path is None:
        return config_class(mode="off", process=process, **overrides)
    mode: Mode = "file"
    url = getattr(args, "rerun_connect", None)
    if url:
        mode = "connect"
    elif getattr(args, "rerun_spawn", False):
        mode = "spawn"
    return config_class(mode=mode, path=Path(path), url=url, process=process,
                        recording_id=getattr(args, "rerun_recording_id", None), **overrides)


# -- the sink -------------------------------------------------------------------------------

TICK_EPS_S = 1e-6   # k * dt sums drift by ulps: a tick due at 0.2 s fires at t = 0.19999999


def next_tick(prev: float, now: float, every: float) -> float:
    """Next due time on the grid prev + n * every (a fixed rate, no drift), past ``now``."""
    nxt = prev + every
    return nxt if nxt > now + TICK_EPS_S else now + every


def _scalar_field(pa, path: str):
    # The metadata rr.send_columns(path, ..., rr.Scalars.columns(scalars=...)) produces.
    return pa.field(path, pa.float64(), metadata={
        b"rerun:entity_path": path.encode(), b"rerun:archetype": b"rerun.archetypes.Scalars",
        b"rerun:component": b"Scalars:scalars", b"rerun:component_type": b"rerun.components.Scalar",
        b"rerun:kind": b"data"})


class SeriesTable:
    """Per-step scalars of several entities sampled together; ``append`` is the hot call."""

    __slots__ = ("_sink", "paths", "group", "_fields", "_list_fields", "_rows", "_t", "_wall", "_max", "_width")

    def __init__(self, sink: "RerunSink", paths: Sequence[str], fields: list, max_rows: int,
                 group: str | None = None) -> None:
        self._sink = sink
        self.paths = tuple(paths)
        self.group = group
        self._fields = fields
        pa = sink._pa
        self._list_fields = [pa.field(f.name, pa.list_(pa.float64()), metadata=f.metadata) for f in fields]
        self._rows: list = []
        self._t: list[float] = []
        self._wall: list[float] | None = [] if sink.config.wall_time else None
        self._max = max_rows
        self._width = len(self.paths)

    def append(self, values: Sequence[float]) -> None:
        """One row (len(paths) floats, NaN = no sample) at the sink's current time."""
        s = self._sink
        self._rows.append(values)
        self._t.append(s._t)
        if self._wall is not None:
            self._wall.append(s._wall)
        if len(self._rows) >= self._max:
            self.flush()

    def __len__(self) -> int:
        return len(self._rows)

    def flush(self) -> None:
        """Hand the buffered rows to the writer (one Arrow record batch). A row of the wrong
        length is a ``ValueError`` here, on the caller's thread."""
        if not self._rows:
            return
        rows, t, wall = self._rows, self._t, self._wall
        self._rows, self._t = [], []
        if wall is not None:
            self._wall = []
        k = self._width
        for r in rows:
            if len(r) != k:
                raise ValueError(f"rerun: rows of table {self.paths} must have {k} values, got a row of {len(r)}")
        self._sink._submit(self._sink._send_table, self, rows, t, wall)


class _NullTable:
    __slots__ = ("paths",)

    def __init__(self, paths: Sequence[str]) -> None:
        self.paths = tuple(paths)

    def append(self, values: Sequence[float]) -> None:  # noqa: ARG002
        return None

    def __len__(self) -> int:
        return 0

    def flush(self) -> None:
        return None


class RerunSink:
    """One process's writer of a shared recording (a context manager).

    Wraps its own ``rr.RecordingStream(application_id=..., recording_id=...)``, never the
    global recording. Sinks by ``config.mode`` (see :class:`RerunConfig`). ``close()``
    (idempotent; also on ``with`` exit) flushes the tables, writes the end marker
    ``<meta_prefix>/<process>/end`` and closes the file. A subclass says what the meta
    document holds (:meth:`meta_document`) and which blueprint goes with the file
    (:meth:`blueprint`); ``config_class`` is the config its keyword arguments build.

    Two halves: the caller's methods (``set_time``, the tables' ``append``, ``points``,
    ``event``, ...) keep the time and the buffers and submit operations; the writer
    (``config.writer``: the sink's thread, or inline) runs each operation with the
    recording stream at the time it was submitted. A subclass's own operations are methods
    run through :meth:`_submit` that log with the writer's primitives (``_primitive``,
    ``_arrows_now``, ``_log_now``), never with the caller's.
    """

    config_class: type[RerunConfig] = RerunConfig

    def __init__(self, config: RerunConfig | None = None, **kwargs: Any) -> None:
        cfg = config if config is not None else self.config_class(**kwargs)
        if config is not None and kwargs:
            cfg = replace(cfg, **kwargs)
        self.config = cfg
        self.recording_id = cfg.recording_id or new_recording_id()
        self._t = 0.0
        self._wall = math.nan
        self._op_t = 0.0            # the writer's: the time of the operation it runs
        self._op_wall = math.nan
        self._tables: list[SeriesTable] = []
        self._single: dict[str, SeriesTable] = {}
        self._hlines: dict[str, float] = {}
        self._next_flush = -math.inf
        self._styled: set[str] = set()
        self.stats = {"rows": 0, "flushes": 0, "batches": 0, "events": 0, "dropped": 0, "dropped_rows": 0,
                      "waits": 0, "errors": 0}
        #: the first exception an operation raised on the writer thread (counted in ``errors``)
        self.last_error: str | None = None
        self.live: str | None = None   # the gRPC URL teed to, if any
        self.closed = False
        self._open = False             # operations are accepted (enabled and not closing)
        self._rec = None
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._switch_interval: float | None = None   # the interpreter's, to restore at close
        if not cfg.enabled:
            return
        rr = _import_rerun()
        import pyarrow as pa  # noqa: PLC0415

        self._rr, self._pa = rr, pa
        self.sdk_version: str = getattr(rr, "__version__", "?")
        t_name, w_name = cfg.time_name, cfg.wall_time_name
        self._time_fields = [pa.field(t_name, pa.duration("ns"),
                                      metadata={b"rerun:kind": b"index", b"rerun:index_name": t_name.encode()})]
        if cfg.wall_time:
            self._time_fields.append(pa.field(w_name, pa.timestamp("ns"),
                                              metadata={b"rerun:kind": b"index", b"rerun:index_name": w_name.encode()}))
        rec = rr.RecordingStream(application_id=cfg.application_id, recording_id=self.recording_id)
        rec.set_log_time_enabled(False)   # our timelines only: lockstep files stay deterministic
        cfg.path.parent.mkdir(parents=True, exist_ok=True)
        bp = self.blueprint()
        file_sink = rr.FileSink(str(cfg.path), write_footer=cfg.write_footer)
        url = None
        if cfg.mode == "spawn":
            url = self._spawn_viewer(cfg, rec)
        elif cfg.mode == "connect":
            url = cfg.url if _reachable(cfg.url, cfg.connect_timeout_s) else None
            if url is None:
                warnings.warn(f"rerun: no viewer/server answers at {cfg.url}; writing {cfg.path} only",
                              RuntimeWarning, stacklevel=2)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*write_footer.*")
            if url is not None:
                rec.set_sinks(rr.GrpcSink(url), file_sink, default_blueprint=bp)
            else:
                rec.set_sinks(file_sink, default_blueprint=bp)
        self.live = url
        self._rec = rec
        if cfg.recording_name:
            rec.send_recording_name(cfg.recording_name)
        meta = self.meta_document() if cfg.meta_prefix is not None else None
        if meta is not None:
            rec.log(self.meta_path, rr.TextDocument(json_files.dumps(meta, indent=1), media_type="text/plain"),
                    static=True)
            # rec.log rows wait in the SDK's batcher while send_record_batch chunks go straight out:
            # push the meta document to the head of the file, so that a file cut short (process
            # killed) still says what it is.
            try:
                rec.flush(timeout_sec=cfg.close_timeout_s)
            except Exception:  # noqa: BLE001 - a slow live sink; the file gets it at the next tick
                pass
        if cfg.writer == "thread":
            self._queue = queue.Queue(maxsize=cfg.queue_size)
            self._thread = threading.Thread(target=self._writer_loop, name=f"rerun-writer-{cfg.process}",
                                            daemon=True)
            if cfg.switch_interval_s is not None:
                self._switch_interval = sys.getswitchinterval()
                sys.setswitchinterval(min(self._switch_interval, cfg.switch_interval_s))
            self._thread.start()
        self._open = True
        if live_note := (f"live view at {url}" if url else None):
            self.event(live_note, level="DEBUG")

    # -- what a subclass says ---------------------------------------------------------------

    def meta_document(self) -> dict | None:
        """The static document at :attr:`meta_path` (written first, when enabled)."""
        cfg = self.config
        return {"process": cfg.process, "application_id": cfg.application_id, "recording_id": self.recording_id,
                "rerun_sdk": self.sdk_version, "timelines": self.timelines(), "started_utc": utc_now()}

    def blueprint(self) -> Any:
        """The default blueprint sent with the file and viewer (None: none)."""
        return None

    def series_name(self, path: str) -> str:
        """The legend name of a series without a style of its own."""
        return default_series_name(path)

    @property
    def meta_path(self) -> str | None:
        prefix = self.config.meta_prefix
        return None if prefix is None else f"{prefix}/{self.config.process}"

    def timelines(self) -> dict[str, str]:
        cfg = self.config
        return {cfg.time_name: "duration"} | ({cfg.wall_time_name: "timestamp"} if cfg.wall_time else {})

    # -- setup helpers ----------------------------------------------------------------------

    def _spawn_viewer(self, cfg: RerunConfig, rec) -> str | None:
        exe = rerun_cli()
        url = f"rerun+http://127.0.0.1:{cfg.spawn_port}/proxy"
        if _reachable(url, 0.2):
            return url   # a viewer is already listening there: join it
        try:
            # connect=False: we tee GrpcSink + FileSink ourselves; `recording` only passes the
            # SDK's "is this recording enabled" check (the global recording is never created)
            self._rr.spawn(port=cfg.spawn_port, connect=False, recording=rec,
                           executable_path=str(exe) if exe is not None else None)
        except Exception as e:  # noqa: BLE001 - no display, no executable: keep the file
            warnings.warn(f"rerun: could not spawn a viewer ({e}); writing {cfg.path} only",
                          RuntimeWarning, stacklevel=3)
            return None
        if _reachable(url, cfg.connect_timeout_s):
            return url
        # e.g. no display: the viewer exits, the SDK waits ~6 s for its port and carries on
        warnings.warn(f"rerun: the spawned viewer does not listen on port {cfg.spawn_port}; "
                      f"writing {cfg.path} only", RuntimeWarning, stacklevel=3)
        return None

    @property
    def enabled(self) -> bool:
        return self._open

    @property
    def buffered_rows(self) -> int:
        """Rows waiting in the per-step tables (bounded by max_rows per table)."""
        return sum(len(tb) for tb in self._tables)

    def drop_counts(self) -> dict[str, int]:
        """What the writer lost or cost the caller so far: operations and rows dropped (a full
        queue, ``on_full="drop"``), waits for room (``"wait"``), failed operations."""
        st = self.stats
        return {"dropped": st["dropped"], "dropped_rows": st["dropped_rows"], "waits": st["waits"],
                "errors": st["errors"]}

    def __enter__(self) -> "RerunSink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the writer -------------------------------------------------------------------------

    def _submit(self, fn: Any, *args: Any) -> None:
        """Run ``fn(*args)`` on the writer at the current time (inline: now). Arguments are
        handed over: the caller must not mutate them afterwards. A full queue waits or
        drops the operation (``config.on_full``; counted)."""
        q = self._queue
        if q is None:
            self._op_t, self._op_wall = self._t, self._wall
            fn(*args)
            return
        try:
            q.put_nowait((fn, args, self._t, self._wall))
        except queue.Full:
            if self.config.on_full == "wait" and self._submit_wait(fn, *args, timeout_s=self.config.close_timeout_s):
                self.stats["waits"] += 1
                return
            self.stats["dropped"] += 1
            if fn == self._send_table:
                self.stats["dropped_rows"] += len(args[1])

    def _submit_wait(self, fn: Any, *args: Any, timeout_s: float) -> bool:
        """Like :meth:`_submit`, but waits up to ``timeout_s`` for room (close: nothing is
        dropped unless the writer is stuck); False if it could not be handed over."""
        q = self._queue
        if q is None:
            self._submit(fn, *args)
            return True
        if not (self._thread is not None and self._thread.is_alive()):
            return False
        try:
            q.put((fn, args, self._t, self._wall), timeout=timeout_s)
            return True
        except queue.Full:
            return False

    def _writer_loop(self) -> None:
        q = self._queue
        assert q is not None
        while True:
            item = q.get()
            if item is None:
                return
            fn, args, self._op_t, self._op_wall = item
            try:
                fn(*args)
            except Exception as exc:  # noqa: BLE001 - one bad operation must not end the recording
                self.stats["errors"] += 1
                if self.last_error is None:
                    self.last_error = f"{type(exc).__name__}: {exc}"

    # -- time -------------------------------------------------------------------------------

    def set_time(self, t_s: float, wall_s: float | None = None) -> None:
        """Current simulated time [s] (and wall time, epoch s; default ``time.time()`` when
        ``wall_time`` is on). Flushes the tables every ``flush_every_s``."""
        if not self._open:
            return
        self._t = t_s
        if self.config.wall_time:
            self._wall = time.time() if wall_s is None else wall_s
        if t_s + TICK_EPS_S >= self._next_flush:
            if self._next_flush != -math.inf:
                self.flush()
            self._next_flush = next_tick(self._next_flush, t_s, self.config.flush_every_s)

    def _stamp(self) -> None:
        """(writer) The recording stream's time: the running operation's."""
        rec = self._rec
        cfg = self.config
        rec.set_time(cfg.time_name, duration=self._op_t)
        if cfg.wall_time and math.isfinite(self._op_wall):
            rec.set_time(cfg.wall_time_name, timestamp=self._op_wall)

    # -- per-step scalars -------------------------------------------------------------------

    def series(self, paths: Sequence[str], *, names: Sequence[str] | None = None,
               colors: Sequence[Sequence[int]] | None = None) -> SeriesTable | _NullTable:
        """A table of scalar entities sampled together (``table.append(values)`` per step).

        Styling (``SeriesLines`` names/colours) is logged once, static; defaults from
        ``config.series_styles``, else a name from the path and a palette colour.
        """
        paths = list(paths)
        if len(set(paths)) != len(paths):
            raise ValueError(f"rerun: duplicate entity paths in a table: {paths}")
        for p in paths:
            if not p.startswith("/"):
                raise ValueError(f"rerun: entity paths start with '/', got {p!r}")
        if not self._open:
            return _NullTable(paths)
        for i, p in enumerate(paths):
            name = names[i] if names is not None else None
            color = colors[i] if colors is not None else None
            self._style(p, name, color, i)
        tb = SeriesTable(self, paths, [_scalar_field(self._pa, p) for p in paths], self.config.max_rows)
        self._tables.append(tb)
        return tb

    def series_group(self, path: str, names: Sequence[str], *,
                     colors: Sequence[Sequence[int]] | None = None) -> SeriesTable | _NullTable:
        """Like :meth:`series` but one entity whose rows hold ``len(names)`` scalars (one
        line each in the viewer, legend from ``names``): the row id and time are shared,
        so the file is ~4.5x smaller than one entity per signal (5.5 vs 25 bytes a sample).
        NaN stays NaN here (no per-signal gaps as nulls)."""
        if not path.startswith("/"):
            raise ValueError(f"rerun: entity paths start with '/', got {path!r}")
        names = [str(n) for n in names]
        if not self._open:
            return _NullTable(names)
        if path not in self._styled:
            cols = [list(c) for c in colors] if colors is not None else \
                [list(PALETTE[i % len(PALETTE)]) for i in range(len(names))]
            self._submit(self._log_now, path, "SeriesLines", {"names": names, "colors": cols}, True)
            self._styled.add(path)
        pa = self._pa
        fld = _scalar_field(pa, path)
        fld = pa.field(path, pa.list_(pa.float64()), metadata=fld.metadata)
        tb = SeriesTable(self, names, [fld], self.config.max_rows, group=path)
        self._tables.append(tb)
        return tb

    def scalar(self, path: str, value: float) -> None:
        """One scalar at the current time (a one-column table per path; less cheap than a
        table row of many)."""
        if not self._open:
            return
        tb = self._single.get(path)
        if tb is None:
            tb = self._single[path] = self.series([path])
        tb.append((value,))

    def hline(self, path: str, value: float, *, name: str | None = None,
              color: Sequence[int] | None = None) -> None:
        """A constant (e.g. a force limit): one point now and one at every flush, so the
        time-series view draws a horizontal line over the run."""
        if not self._open:
            return
        self._style(path, name, color if color is not None else GREY, 0)
        self._hlines[path] = float(value)
        self._submit(self._log_hlines, dict(self._hlines))

    def _style(self, path: str, name: str | None, color, i: int) -> None:
        if path in self._styled:
            return
        d_name, d_color = self.config.series_styles.get(path, (self.series_name(path), PALETTE[i % len(PALETTE)]))
        self._submit(self._log_now, path, "SeriesLines", {"names": name or d_name, "colors": [color or d_color]}, True)
        self._styled.add(path)

    def _send_table(self, tb: SeriesTable, rows: list, t: list, wall: list | None) -> None:
        """(writer) One table's rows as one Arrow record batch."""
        pa = self._pa
        try:
            vals = np.asarray(rows, dtype=np.float64)
        except (ValueError, TypeError) as e:
            raise ValueError(f"rerun: rows of table {tb.paths} are not {len(tb.paths)} floats each: {e}") from None
        if vals.ndim != 2 or vals.shape[1] != len(tb.paths):
            raise ValueError(f"rerun: rows of table {tb.paths} must have {len(tb.paths)} values, got shape {vals.shape}")
        self.stats["rows"] += vals.shape[0]
        t_ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
        arrays = [pa.array(t_ns, type=pa.duration("ns"))]
        if wall is not None:
            arrays.append(pa.array(np.rint(np.asarray(wall, dtype=np.float64) * 1e9).astype(np.int64),
                                   type=pa.timestamp("ns")))
        fields = list(self._time_fields)
        if tb.group is not None:
            n, k = vals.shape
            offsets = pa.array(np.arange(0, n * k + 1, k, dtype=np.int32))
            arrays.append(pa.ListArray.from_arrays(offsets, pa.array(vals.ravel())))
            fields.append(tb._fields[0])
            self._rec.send_record_batch(pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields)))
            self.stats["batches"] += 1
            return
        nan = np.isnan(vals)
        keep = [j for j in range(vals.shape[1]) if not nan[:, j].all()]
        if not keep:
            return
        for j in keep:
            col = vals[:, j]
            m = nan[:, j]
            if m.any():
                # a null *row* (no sample), not a list holding a null: Rerun's Float64 scalars are
                # non-nullable (`rerun rrd verify` rejects pa.array(col, mask=m) wrapped as lists)
                offsets = np.concatenate([[0], np.cumsum(~m)]).astype(np.int32)
                arrays.append(pa.ListArray.from_arrays(pa.array(offsets), pa.array(col[~m]), mask=pa.array(m)))
                fields.append(tb._list_fields[j])
            else:
                arrays.append(pa.array(col))
                fields.append(tb._fields[j])
        self._rec.send_record_batch(pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields)))
        self.stats["batches"] += 1

    def _log_hlines(self, hlines: Mapping[str, float]) -> None:
        """(writer) One point of every constant line now."""
        if not hlines:
            return
        self._stamp()
        for p, v in hlines.items():
            self._rec.log(p, self._rr.Scalars(v))

    def flush(self) -> None:
        """Send the buffered rows now (also every ``flush_every_s`` and at close)."""
        if not self._open:
            return
        for tb in self._tables:
            tb.flush()
        if self._hlines:
            self._submit(self._log_hlines, dict(self._hlines))
        self.stats["flushes"] += 1

    # -- events and arbitrary entities ------------------------------------------------------

    def event(self, text: str, level: str = "INFO", *, t_s: float | None = None) -> None:
        """A text event on ``/events`` at the current (or given) simulated time, now."""
        if not self._open:
            return
        self._submit(self._event_now, str(text), level, t_s)
        self.stats["events"] += 1

    def _event_now(self, text: str, level: str, t_s: float | None) -> None:
        self._stamp()
        if t_s is not None:
            self._rec.set_time(self.config.time_name, duration=t_s)
        self._rec.log(self.config.events_path, self._rr.TextLog(text, level=level))

    def log(self, path: str, entity: Any, *, static: bool = False) -> None:
        """Any Rerun archetype at the current time (or static): not for per-step use."""
        if not self._open:
            return
        self._submit(self._log_entity, path, entity, static)

    def _log_entity(self, path: str, entity: Any, static: bool) -> None:
        if not static:
            self._stamp()
        self._rec.log(path, entity, static=static)

    def document(self, path: str, text: str, *, static: bool = True) -> None:
        """A plain-text ``TextDocument`` (static by default): a report beside the data."""
        if not self._open:
            return
        self._submit(self._log_now, path, "TextDocument", {"text": str(text), "media_type": "text/plain"}, static)

    def _log_now(self, path: str, archetype: str, fields: dict, static: bool) -> None:
        """(writer) ``rr.<archetype>(**fields)`` at ``path``."""
        self._log_entity(path, getattr(self._rr, archetype)(**fields), static)

    # -- 2D primitives ----------------------------------------------------------------------

    def points(self, path: str, positions: Any = None, *, static: bool = False, **style: Any) -> None:
        """``Points2D`` at ``positions`` ((N, 2)); ``positions=None``: the style only (radii,
        colors, labels), e.g. static once so that per-update rows carry geometry only."""
        if self._open:
            self._submit(self._primitive, path, "Points2D", positions, static, style)

    def line_strips(self, path: str, strips: Any = None, *, static: bool = False, **style: Any) -> None:
        """``LineStrips2D`` of ``strips`` (a list of (N, 2)); ``strips=None``: the style only."""
        if self._open:
            self._submit(self._primitive, path, "LineStrips2D", strips, static, style)

    def arrows(self, path: str, origins: Any = None, vectors: Any = None, *, static: bool = False,
               **style: Any) -> None:
        """``Arrows2D`` from ``origins`` along ``vectors``; both None: the style only."""
        if self._open:
            self._submit(self._arrows_now, path, origins, vectors, static, style)

    def _arrows_now(self, path: str, origins: Any, vectors: Any, static: bool, style: dict) -> None:
        """(writer) ``Arrows2D``; both None: the style only."""
        if origins is None and vectors is None:
            self._primitive(path, "Arrows2D", None, static, style)
            return
        if not static:
            self._stamp()
        self._rec.log(path, self._rr.Arrows2D(origins=origins, vectors=vectors, **style), static=static)

    def _primitive(self, path: str, archetype: str, data: Any, static: bool, style: dict) -> None:
        """(writer) ``rr.<archetype>(data, **style)``; ``data=None``: the style only."""
        cls = getattr(self._rr, archetype)
        if not static:
            self._stamp()
        self._rec.log(path, cls.from_fields(**style) if data is None else cls(data, **style), static=static)

    # -- close ------------------------------------------------------------------------------

    def close(self) -> None:
        """Flush, write the end marker, close the file (and the live connection). Idempotent.
        With a writer thread: every operation submitted before is run first (waiting up to
        ``close_timeout_s`` for room in the queue and again for the thread to finish)."""
        if self.closed:
            return
        self.closed = True
        rec = self._rec
        if rec is None:
            return
        timeout = self.config.close_timeout_s
        try:
            try:
                self.flush()
            finally:
                self._open = False
            if not self._submit_wait(self._finish, timeout_s=timeout):
                self.stats["dropped"] += 1
                warnings.warn("rerun: the writer thread did not take the end of the recording; it is cut short",
                              RuntimeWarning, stacklevel=2)
            self._stop_writer(timeout)
        finally:
            if self._queue is None or self._thread is None or not self._thread.is_alive():
                rec.disconnect()
                self._rec = None
            if self.last_error is not None:
                warnings.warn(f"rerun: {self.stats['errors']} operation(s) failed on the writer thread; the first: "
                              f"{self.last_error}", RuntimeWarning, stacklevel=2)

    def _stop_writer(self, timeout_s: float) -> None:
        thread = self._thread
        if thread is None:
            return
        try:
            self._queue.put(None, timeout=timeout_s)
        except queue.Full:
            pass
        thread.join(timeout_s)
        if thread.is_alive():
            warnings.warn(f"rerun: the writer thread did not finish within {timeout_s:g} s", RuntimeWarning,
                          stacklevel=3)
        if self._switch_interval is not None:
            sys.setswitchinterval(self._switch_interval)
            self._switch_interval = None

    def _finish(self) -> None:
        """(writer) The end marker (with the counters) and the stream's last flush."""
        rec = self._rec
        end = {"closed": True, "t_last_s": self._op_t, **self.stats, "closed_utc": utc_now()}
        if self.meta_path is not None:
            rec.log(self.meta_path + "/end",
                    self._rr.TextDocument(json_files.dumps(end, indent=None), media_type="text/plain"), static=True)
        try:
            rec.flush(timeout_sec=self.config.close_timeout_s)
        except Exception as e:  # noqa: BLE001 - a gone viewer must not lose the file
            warnings.warn(f"rerun: flush did not complete ({e}); the file sink is closed regardless",
                          RuntimeWarning, stacklevel=2)


def _import_rerun():
    """``import rerun`` (only when recording). The SDK warns on stderr for every
    ``FileSink(write_footer=False)``; its Rust log filter is read from RUST_LOG at import,
    so a first import here quiets that one message unless the user set RUST_LOG."""
    quiet = "rerun" not in sys.modules and "RUST_LOG" not in os.environ
    if quiet:
        os.environ["RUST_LOG"] = "warn,re_log_encoding::rrd::file_sink=error"
    try:
        return importlib.import_module("rerun")
    finally:
        if quiet:
            del os.environ["RUST_LOG"]


def _reachable(url: str | None, timeout_s: float) -> bool:
    """A TCP probe: a gRPC sink with nobody listening stalls set_sinks/flush/disconnect ~5 s each."""
    if not url:
        return False
    u = urlsplit(url)
    port = u.port or (443 if u.scheme in ("rerun", "rerun+https") else 80)
    try:
        with socket.create_connection((u.hostname or "127.0.0.1", port), timeout=timeout_s):
            return True
    except OSError:
        return False


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def rerun_cli() -> Path | None:
    """The ``rerun`` executable of this interpreter's environment (pip rerun-sdk ships it)."""
    exe = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if exe.exists():
        return exe
    found = shutil.which("rerun")
    return Path(found) if found else None


# -- the web viewer -------------------------------------------------------------------------

DEFAULT_WEB_PORT = 9090
DEFAULT_SERVE_GRPC_PORT = 9876


class WebViewerServer:
    """The Rerun web viewer that ships in rerun-sdk, served over HTTP with a gRPC server.

    Runs ``rerun --serve-web --web-viewer-port WEB --port GRPC --bind BIND [FILE.rrd ...]``
    (the ``rerun`` of this environment: the viewer's HTML, JS and Wasm are inside it, nothing
    is downloaded). With files, it serves them; without, processes log to :attr:`grpc_url`
    (a ``GrpcSink``, ``RerunConfig(mode="connect")``) and every browser that opens
    :meth:`url` sees the recording live (the server keeps what it got, up to
    ``memory_limit``, for late browsers). The server runs in its own session; ``close()``
    stops its process group. ``detach=True``: leaving the ``with`` block does not stop it
    (as ``--viewer spawn`` leaves its viewer running for the user).
    """

    def __init__(self, paths: Sequence[Path] = (), *, web_port: int = DEFAULT_WEB_PORT,
                 grpc_port: int = DEFAULT_SERVE_GRPC_PORT, bind: str = "0.0.0.0", memory_limit: str = "25%",
                 detach: bool = False, log: Path | None = None, start_timeout_s: float = 30.0) -> None:
        import subprocess  # noqa: PLC0415

        from .child_process import NotReady, spawn, wait_ready  # noqa: PLC0415

        for name, port in (("web_port", web_port), ("grpc_port", grpc_port)):
            if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
                raise ValueError(f"rerun web viewer: {name} must be a port number in 1..65535, got {port!r}")
        if web_port == grpc_port:
            raise ValueError(f"rerun web viewer: the web and gRPC ports must differ, both are {web_port}")
        exe = rerun_cli()
        if exe is None:
            raise ValueError("the web viewer needs the 'rerun' executable next to this Python (pip install rerun-sdk)")
        for port in (web_port, grpc_port):
            if _reachable(f"http://127.0.0.1:{port}", 0.2):
                raise ValueError(f"rerun web viewer: port {port} is in use (choose others)")
        self.web_port, self.grpc_port = web_port, grpc_port
        argv = [str(exe), "--serve-web", "--web-viewer-port", str(web_port), "--port", str(grpc_port),
                "--bind", bind, "--server-memory-limit", memory_limit, *map(str, paths)]
        out = open(log, "ab") if log is not None else subprocess.DEVNULL  # noqa: SIM115
        try:
            # its own session: `rerun` is a Python launcher with the viewer binary as its child
            self.process = spawn(argv, stdout=out, stderr=out, new_session=True)
        finally:
            if log is not None:
                out.close()
        self.detached = detach
        try:
            wait_ready(self.process, lambda: _reachable(f"http://127.0.0.1:{web_port}", 0.2)
                       and _reachable(self.grpc_url, 0.2), start_timeout_s, poll_s=0.1)
        except NotReady:
            self.close()
            raise OSError(f"rerun web viewer: {' '.join(argv)} did not start serving"
                          + (f" (see {log})" if log is not None else "")) from None

    @property
    def grpc_url(self) -> str:
        """Where a logging process connects (this machine)."""
        return f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"

    def url(self, host: str = "localhost") -> str:
        """The address to open in a browser that reaches this machine as ``host`` (both
        ports: the page is fetched from WEB, the data from GRPC)."""
        from urllib.parse import quote  # noqa: PLC0415

        return f"http://{host}:{self.web_port}/?url={quote(f'rerun+http://{host}:{self.grpc_port}/proxy', safe='')}"

    def wait(self) -> int:
        return self.process.wait()

    def close(self) -> None:
        """Stop the server and its children (a no-op when it has ended)."""
        import signal  # noqa: PLC0415

        from .child_process import stop  # noqa: PLC0415

        stop(self.process, (signal.SIGTERM, signal.SIGKILL), 5.0, group=True)   # its session's group

    def __enter__(self) -> "WebViewerServer":
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.detached:
            self.close()


__all__ = [
    "DEFAULT_GRPC_URL", "DEFAULT_SERVE_GRPC_PORT", "DEFAULT_WEB_PORT", "GREY", "PALETTE", "RerunConfig", "RerunSink",
    "SeriesTable", "TICK_EPS_S", "WebViewerServer",
    "add_rerun_arguments", "config_from_args", "default_series_name", "new_recording_id", "next_tick", "rerun_cli",
    "utc_now",
]
