"""Rerun recordings of a run: the writing side (``tools/review_data.py`` reads them back).

One recording per run is shared by the SITL and the autopilot: both open a
:class:`RerunSink` with the same ``recording_id`` (application id ``"usv"``); each writes
its own ``.rrd`` and :func:`merge_recordings` joins them into the file a user opens with
``rerun FILE``. Time is simulated time on the ``sim_time`` timeline (a duration), plus
``wall_time`` (a timestamp) when :attr:`RerunConfig.wall_time` is set (real-time runs).

The hot loop pays a list append per step::

    cfg = RerunConfig(path=out / "autopilot.rrd", recording_id=rid, process="autopilot")
    with RerunSink(cfg) as rr_sink:
        errors = rr_sink.series([PATHS.x_e, PATHS.y_e])        # once: styling logged static
        for k in range(n):
            rr_sink.set_time(t)                                  # flushes every flush_every_s
            errors.append((x_e, y_e))                            # a list append, no Rerun call
            rr_sink.map(x, y, psi, target=(xd, yd))              # returns at once unless due
            if something:
                rr_sink.event("failsafe: navigation stale", level="WARN")

Per-step values are buffered in Python lists (at most ``max_rows`` rows per table) and
flushed as one Arrow record batch per table (``RecordingStream.send_record_batch``: one
chunk per entity with the same columns and metadata as ``rr.send_columns`` +
``rr.Scalars.columns``, ~3.7x cheaper for 40 entities: 0.75 vs 2.8 ms). NaN values become
"no sample" (null rows); a column that is NaN over a whole flush is not sent. Map entities
are logged row-wise (geometry only; styling static) at most every ``map_every_s`` of
simulated time; text events at once (they reach the file at the SDK batcher's next tick).

Memory: per-step buffers are bounded; the file sink streams to disk. ``write_footer`` is
off by default: the SDK keeps ~0.2-0.5 kB of RAM per chunk for the RRD footer otherwise
(measured: +52 MB per simulated hour, 40 entities flushed every 2 s). The merged file (``rerun rrd optimize``/``merge``)
gets a footer. Not thread-safe: one sink per process, used from the loop's thread.

Map frame: Rerun's 2D view is y-down and ignores view coordinates (rerun issue #1387), so
map entities are logged at ``(east, -north)`` in metres: north is up on screen, east to
the right, as in ``tools/figures.py``. :func:`ned_to_map` / :func:`map_to_ned` convert.

Nothing here imports ``rerun`` until a sink is enabled: ``RerunConfig(mode="off")``
(``--no-rerun``) costs one attribute test per call.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
import warnings
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Literal, Sequence
from urllib.parse import urlsplit

import numpy as np

APPLICATION_ID = "usv"
SCHEMA = "usv-rerun"
SCHEMA_VERSION = 1
SIM_TIME = "sim_time"
WALL_TIME = "wall_time"
META_PREFIX = "/meta"
DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"

Mode = Literal["file", "spawn", "connect", "off"]


# -- entity paths ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EntityPaths:
    """Every entity path of a recording, in one place (``PATHS``)."""

    # map (2D, metres, frame (east, -north))
    map: str = "/map"
    boat: str = "/map/boat"                  # Points2D, the vessel position
    hull: str = "/map/hull"                  # LineStrips2D, closed hull outline at the heading
    trail: str = "/map/trail"                # LineStrips2D, one segment per map tick (blueprint shows all history)
    reference: str = "/map/reference"        # LineStrips2D, the desired path (static)
    target: str = "/map/target"              # Points2D, the current reference point
    waypoints: str = "/map/waypoints"        # Points2D (static)
    current: str = "/map/current"            # Arrows2D at the boat, ocean current
    wind: str = "/map/wind"                  # Arrows2D at the boat, wind
    # controller signals
    x_e: str = "/errors/x_e"
    y_e: str = "/errors/y_e"
    u_e: str = "/velocity_errors/u_e"
    v_e: str = "/velocity_errors/v_e"
    s1: str = "/surfaces/s1"
    s2: str = "/surfaces/s2"
    tau_u_commanded: str = "/forces/tau_u/commanded"
    tau_u_applied: str = "/forces/tau_u/applied"
    tau_u_limit_max: str = "/forces/tau_u/limit_max"
    tau_u_limit_min: str = "/forces/tau_u/limit_min"
    tau_r_commanded: str = "/forces/tau_r/commanded"
    tau_r_applied: str = "/forces/tau_r/applied"
    tau_r_limit_max: str = "/forces/tau_r/limit_max"
    tau_r_limit_min: str = "/forces/tau_r/limit_min"
    zeta_u: str = "/auxiliary/zeta_u"
    zeta_r: str = "/auxiliary/zeta_r"
    beta_u: str = "/auxiliary/beta_u"
    beta_r: str = "/auxiliary/beta_r"
    du_hat: str = "/adaptive/du_hat"
    dr_hat: str = "/adaptive/dr_hat"
    theta1: str = "/adaptive/theta1"
    theta2: str = "/adaptive/theta2"
    nn_u: str = "/adaptive/nn_u"
    nn_r: str = "/adaptive/nn_r"
    alpha_u: str = "/alpha_u"
    alpha_v: str = "/alpha_v"
    # SITL truth
    true_d_u: str = "/disturbance/true/d_u"
    true_d_v: str = "/disturbance/true/d_v"
    true_d_r: str = "/disturbance/true/d_r"
    true_x: str = "/position/true/x"          # the boat's real position (NED north, east [m])
    true_y: str = "/position/true/y"
    # the autopilot's reference position at each control step (NED north, east [m])
    reference_x: str = "/position/reference/x"
    reference_y: str = "/position/reference/y"
    # loop and events
    loop_period: str = "/loop/period"
    loop_overruns: str = "/loop/overruns"
    nav_age: str = "/loop/nav_age"
    events: str = "/events"

    @staticmethod
    def thruster(i: int, what: str) -> str:
        """``/thrusters/<i>/<what>``: ``command`` (raw ESC command), ``rpm`` (ESC feedback),
        ``thrust`` (SITL, N)."""
        return f"/thrusters/{int(i)}/{what}"

    @staticmethod
    def force(axis: str, kind: str) -> str:
        """``/forces/<tau_u|tau_r>/<commanded|applied|limit_max|limit_min|...>``."""
        return f"/forces/{axis}/{kind}"

    @staticmethod
    def meta(process: str) -> str:
        return f"{META_PREFIX}/{process}"


PATHS = EntityPaths()

#: ``ControlOutput`` field name (``core.interface.SIGNALS``) -> entity path.
SIGNAL_PATHS: dict[str, str] = {
    "tau_cu_N": PATHS.tau_u_commanded, "tau_cr_Nm": PATHS.tau_r_commanded,
    "tau_u_N": PATHS.tau_u_applied, "tau_r_Nm": PATHS.tau_r_applied,
    "x_e_m": PATHS.x_e, "y_e_m": PATHS.y_e, "u_e_mps": PATHS.u_e, "v_e_mps": PATHS.v_e,
    "s1": PATHS.s1, "s2": PATHS.s2, "alpha_u_mps": PATHS.alpha_u, "alpha_v_mps": PATHS.alpha_v,
    "du_hat_N": PATHS.du_hat, "dr_hat_Nm": PATHS.dr_hat, "theta1_hat": PATHS.theta1, "theta2_hat": PATHS.theta2,
    "nn_u_N": PATHS.nn_u, "nn_r": PATHS.nn_r, "zeta_u": PATHS.zeta_u, "zeta_r": PATHS.zeta_r,
    "beta_u": PATHS.beta_u, "beta_r": PATHS.beta_r,
}

_BLUE, _ORANGE, _GREEN, _RED, _PURPLE = (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189)
_GREY, _BLACK = (127, 127, 127), (30, 30, 30)
_PALETTE = (_BLUE, _ORANGE, _GREEN, _RED, _PURPLE, (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207))

#: Display name and colour of the known series (others: a name from the path, a palette colour).
SERIES_STYLE: dict[str, tuple[str, tuple[int, int, int]]] = {
    PATHS.x_e: ("x_e [m]", _BLUE), PATHS.y_e: ("y_e [m]", _ORANGE),
    PATHS.u_e: ("u_e [m/s]", _BLUE), PATHS.v_e: ("v_e [m/s]", _ORANGE),
    PATHS.s1: ("s1", _BLUE), PATHS.s2: ("s2", _ORANGE),
    PATHS.tau_u_commanded: ("tau_u commanded [N]", _BLUE), PATHS.tau_u_applied: ("tau_u applied [N]", _ORANGE),
    PATHS.tau_u_limit_max: ("tau_u max", _GREY), PATHS.tau_u_limit_min: ("tau_u min", _GREY),
    PATHS.tau_r_commanded: ("tau_r commanded [N m]", _GREEN), PATHS.tau_r_applied: ("tau_r applied [N m]", _RED),
    PATHS.tau_r_limit_max: ("tau_r max", _GREY), PATHS.tau_r_limit_min: ("tau_r min", _GREY),
    PATHS.du_hat: ("d_u hat [N]", _BLUE), PATHS.dr_hat: ("d_r hat [N m]", _GREEN),
    PATHS.true_d_u: ("d_u true [N]", _BLACK), PATHS.true_d_v: ("d_v true [N]", _GREY),
    PATHS.true_d_r: ("d_r true [N m]", _PURPLE),
    PATHS.theta1: ("theta1 hat", _ORANGE), PATHS.theta2: ("theta2 hat", _RED),
    PATHS.loop_period: ("loop period [s]", _BLUE), PATHS.loop_overruns: ("overruns", _RED),
}


def default_series_name(path: str) -> str:
    parts = path.strip("/").split("/")
    if parts[0] == "thrusters" and len(parts) >= 3:
        return f"thruster {parts[1]} {' '.join(parts[2:])}"
    return " ".join(parts[1:]) if len(parts) > 1 else parts[0]


# -- map frame ------------------------------------------------------------------------------


def ned_to_map(ned) -> np.ndarray:
    """NED positions (..., 2) as (north, east) -> Rerun 2D map (east, -north): north up on
    the y-down canvas."""
    a = np.asarray(ned, dtype=float)
    return np.stack([a[..., 1], -a[..., 0]], axis=-1)


def map_to_ned(map_xy) -> np.ndarray:
    """Map positions (..., 2) -> NED (..., 2) as (north, east)."""
    a = np.asarray(map_xy, dtype=float)
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def hull_outline(length_m: float, beam_m: float) -> np.ndarray:
    """Closed body-frame outline (x forward, y starboard) of a pointed hull, (6, 2)."""
    L, B = 0.5 * length_m, 0.5 * beam_m
    return np.array([[L, 0.0], [0.4 * L, B], [-L, B], [-L, -B], [0.4 * L, -B], [L, 0.0]])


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
    """

    mode: Mode = "file"
    path: Path | None = None
    recording_id: str | None = None
    process: str = "usv"
    url: str | None = None
    recording_name: str | None = None
    flush_every_s: float = 2.0          # simulated seconds between flushes of the per-step tables
    max_rows: int = 1024                # rows per table before a forced flush (bounds memory)
    map_every_s: float = 0.2            # simulated seconds between map updates (5 Hz)
    wall_time: bool = False             # also stamp a wall_time timeline (real-time runs)
    blueprint: bool = True              # write default_blueprint() with the file/viewer
    write_footer: bool = False          # True: RRD manifest (random access) but 0.2-0.5 kB of RAM per chunk
    spawn_port: int = 9876
    connect_timeout_s: float = 1.0      # TCP probe of a connect/spawn URL before teeing to it
    close_timeout_s: float = 5.0
    hull_length_m: float = 2.0
    hull_beam_m: float = 1.08
    n_thrusters: int = 2                # for the blueprint
    current_arrow_m_per_mps: float = 10.0
    wind_arrow_m_per_mps: float = 1.0
    meta_extra: dict | None = None      # merged into /meta/<process> (e.g. scenario, controller)

    def __post_init__(self) -> None:
        if self.mode not in ("file", "spawn", "connect", "off"):
            raise ValueError(f"rerun: mode must be file, spawn, connect or off, got {self.mode!r}")
        if self.mode != "off" and self.path is None:
            raise ValueError(f"rerun: mode {self.mode!r} needs a path for the .rrd file")
        if self.mode == "connect" and not self.url:
            raise ValueError("rerun: mode 'connect' needs a url (rerun+http://HOST:PORT/proxy)")
        for name in ("flush_every_s", "map_every_s", "close_timeout_s"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"rerun: {name} must be a finite number > 0, got {v!r}")
        if self.max_rows < 1:
            raise ValueError("rerun: max_rows must be >= 1")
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
                     **overrides: Any) -> RerunConfig:
    """A :class:`RerunConfig` from :func:`add_rerun_arguments` options."""
    path = getattr(args, "rerun_path", None) or default_path
    if getattr(args, "no_rerun", False) or path is None:
        return RerunConfig(mode="off", process=process, **overrides)
    mode: Mode = "file"
    url = getattr(args, "rerun_connect", None)
    if url:
        mode = "connect"
    elif getattr(args, "rerun_spawn", False):
        mode = "spawn"
    return RerunConfig(mode=mode, path=Path(path), url=url, process=process,
                       recording_id=getattr(args, "rerun_recording_id", None), **overrides)


# -- the sink -------------------------------------------------------------------------------

_EPS_S = 1e-6   # k * dt sums drift by ulps: a tick due at 0.2 s fires at t = 0.19999999


def _next_tick(prev: float, now: float, every: float) -> float:
    """Next due time on the grid prev + n * every (a fixed rate, no drift), past ``now``."""
    nxt = prev + every
    return nxt if nxt > now + _EPS_S else now + every


def _scalar_field(pa, path: str):
    # The metadata rr.send_columns(path, ..., rr.Scalars.columns(scalars=...)) produces.
    return pa.field(path, pa.float64(), metadata={
        b"rerun:entity_path": path.encode(), b"rerun:archetype": b"rerun.archetypes.Scalars",
        b"rerun:component": b"Scalars:scalars", b"rerun:component_type": b"rerun.components.Scalar",
        b"rerun:kind": b"data"})


class SeriesTable:
    """Per-step scalars of several entities sampled together; ``append`` is the hot call."""

    __slots__ = ("_sink", "paths", "group", "_fields", "_list_fields", "_rows", "_t", "_wall", "_max")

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
        if not self._rows:
            return
        rows, t, wall = self._rows, self._t, self._wall
        self._rows, self._t = [], []
        if wall is not None:
            self._wall = []
        self._sink._send_table(self, rows, t, wall)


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
    """One process's writer of the shared run recording (a context manager).

    Wraps its own ``rr.RecordingStream(application_id="usv", recording_id=...)``, never
    the global recording. Sinks by ``config.mode`` (see :class:`RerunConfig`). ``close()``
    (idempotent; also on ``with`` exit) flushes the tables, writes the end marker
    ``/meta/<process>/end`` and closes the file.
    """

    def __init__(self, config: RerunConfig | None = None, **kwargs: Any) -> None:
        cfg = config if config is not None else RerunConfig(**kwargs)
        if config is not None and kwargs:
            cfg = replace(cfg, **kwargs)
        self.config = cfg
        self.recording_id = cfg.recording_id or new_recording_id()
        self._t = 0.0
        self._wall = math.nan
        self._tables: list[SeriesTable] = []
        self._single: dict[str, SeriesTable] = {}
        self._hlines: dict[str, float] = {}
        self._next_flush = -math.inf
        self._next_map = -math.inf
        self._trail_prev: tuple[float, float] | None = None
        self._styled: set[str] = set()
        self._map_styled = False
        self.stats = {"rows": 0, "flushes": 0, "batches": 0, "events": 0, "map_updates": 0}
        self.live: str | None = None   # the gRPC URL teed to, if any
        self.closed = False
        self._rec = None
        if not cfg.enabled:
            return
        rr = _import_rerun()
        import pyarrow as pa  # noqa: PLC0415

        self._rr, self._pa = rr, pa
        self._hull = hull_outline(cfg.hull_length_m, cfg.hull_beam_m)
        self._time_fields = [pa.field(SIM_TIME, pa.duration("ns"),
                                      metadata={b"rerun:kind": b"index", b"rerun:index_name": SIM_TIME.encode()})]
        if cfg.wall_time:
            self._time_fields.append(pa.field(WALL_TIME, pa.timestamp("ns"),
                                              metadata={b"rerun:kind": b"index", b"rerun:index_name": WALL_TIME.encode()}))
        rec = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=self.recording_id)
        rec.set_log_time_enabled(False)   # sim_time (and wall_time) only: lockstep files stay deterministic
        cfg.path.parent.mkdir(parents=True, exist_ok=True)
        bp = default_blueprint(cfg.n_thrusters) if cfg.blueprint else None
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
        meta = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "process": cfg.process,
                "application_id": APPLICATION_ID, "recording_id": self.recording_id,
                "producer": f"usv-asmc {_package_version()}", "rerun_sdk": getattr(rr, "__version__", "?"),
                "timelines": {SIM_TIME: "duration"} | ({WALL_TIME: "timestamp"} if cfg.wall_time else {}),
                "map_frame": "x = east [m], y = -north [m] (north up in the y-down 2D view)",
                "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")} | (cfg.meta_extra or {})
        rec.log(PATHS.meta(cfg.process), rr.TextDocument(json.dumps(meta, indent=1), media_type="text/plain"),
                static=True)
        # rec.log rows wait in the SDK's batcher while send_record_batch chunks go straight out:
        # push the meta document to the head of the file, so that a file cut short (process
        # killed) still says what it is.
        try:
            rec.flush(timeout_sec=cfg.close_timeout_s)
        except Exception:  # noqa: BLE001 - a slow live sink; the file gets it at the next tick
            pass
        if live_note := (f"live view at {url}" if url else None):
            self.event(live_note, level="DEBUG")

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
        return self._rec is not None

    @property
    def buffered_rows(self) -> int:
        """Rows waiting in the per-step tables (bounded by max_rows per table)."""
        return sum(len(tb) for tb in self._tables)

    def __enter__(self) -> "RerunSink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- time -------------------------------------------------------------------------------

    def set_time(self, t_s: float, wall_s: float | None = None) -> None:
        """Current simulated time [s] (and wall time, epoch s; default ``time.time()`` when
        ``wall_time`` is on). Flushes the tables every ``flush_every_s``."""
        if self._rec is None:
            return
        self._t = t_s
        if self.config.wall_time:
            self._wall = time.time() if wall_s is None else wall_s
        if t_s + _EPS_S >= self._next_flush:
            if self._next_flush != -math.inf:
                self.flush()
            self._next_flush = _next_tick(self._next_flush, t_s, self.config.flush_every_s)

    def _stamp(self) -> None:
        rec = self._rec
        rec.set_time(SIM_TIME, duration=self._t)
        if self.config.wall_time and math.isfinite(self._wall):
            rec.set_time(WALL_TIME, timestamp=self._wall)

    # -- per-step scalars -------------------------------------------------------------------

    def series(self, paths: Sequence[str], *, names: Sequence[str] | None = None,
               colors: Sequence[Sequence[int]] | None = None) -> SeriesTable | _NullTable:
        """A table of scalar entities sampled together (``table.append(values)`` per step).

        Styling (``SeriesLines`` names/colours) is logged once, static; defaults from
        :data:`SERIES_STYLE`, else a name from the path and a palette colour.
        """
        paths = list(paths)
        if len(set(paths)) != len(paths):
            raise ValueError(f"rerun: duplicate entity paths in a table: {paths}")
        for p in paths:
            if not p.startswith("/"):
                raise ValueError(f"rerun: entity paths start with '/', got {p!r}")
        if self._rec is None:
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
        if self._rec is None:
            return _NullTable(names)
        if path not in self._styled:
            cols = [list(c) for c in colors] if colors is not None else \
                [list(_PALETTE[i % len(_PALETTE)]) for i in range(len(names))]
            self._rec.log(path, self._rr.SeriesLines(names=names, colors=cols), static=True)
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
        if self._rec is None:
            return
        tb = self._single.get(path)
        if tb is None:
            tb = self._single[path] = self.series([path])
        tb.append((value,))

    def hline(self, path: str, value: float, *, name: str | None = None,
              color: Sequence[int] | None = None) -> None:
        """A constant (e.g. a force limit): one point now and one at every flush, so the
        time-series view draws a horizontal line over the run."""
        if self._rec is None:
            return
        self._style(path, name, color if color is not None else _GREY, 0)
        self._hlines[path] = float(value)
        self._log_hlines()

    def _style(self, path: str, name: str | None, color, i: int) -> None:
        if path in self._styled:
            return
        d_name, d_color = SERIES_STYLE.get(path, (default_series_name(path), _PALETTE[i % len(_PALETTE)]))
        self._rec.log(path, self._rr.SeriesLines(names=name or d_name, colors=[color or d_color]), static=True)
        self._styled.add(path)

    def _send_table(self, tb: SeriesTable, rows: list, t: list, wall: list | None) -> None:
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

    def _log_hlines(self) -> None:
        if not self._hlines:
            return
        self._stamp()
        for p, v in self._hlines.items():
            self._rec.log(p, self._rr.Scalars(v))

    def flush(self) -> None:
        """Send the buffered rows now (also every ``flush_every_s`` and at close)."""
        if self._rec is None:
            return
        for tb in self._tables:
            tb.flush()
        self._log_hlines()
        self.stats["flushes"] += 1

    # -- events and arbitrary entities ------------------------------------------------------

    def event(self, text: str, level: str = "INFO", *, t_s: float | None = None) -> None:
        """A text event on ``/events`` at the current (or given) simulated time, now."""
        if self._rec is None:
            return
        self._stamp()
        if t_s is not None:
            self._rec.set_time(SIM_TIME, duration=t_s)
        self._rec.log(PATHS.events, self._rr.TextLog(str(text), level=level))
        self.stats["events"] += 1

    def log(self, path: str, entity: Any, *, static: bool = False) -> None:
        """Any Rerun archetype at the current time (or static): not for per-step use."""
        if self._rec is None:
            return
        if not static:
            self._stamp()
        self._rec.log(path, entity, static=static)

    # -- map --------------------------------------------------------------------------------

    def map_due(self) -> bool:
        """Whether :meth:`map` would log now (lets a caller skip building its arguments)."""
        return self._rec is not None and self._t + _EPS_S >= self._next_map

    def map(self, x_m: float, y_m: float, psi_rad: float, *,
            target: tuple[float, float] | None = None,
            current: tuple[float, float] | None = None,
            wind: tuple[float, float] | None = None) -> bool:
        """Boat at NED (x north, y east) with heading psi, at most every ``map_every_s``.

        Logs ``/map/boat``, ``/map/hull``, a ``/map/trail`` segment from the previous
        update, and, when given, ``/map/target`` (NED point) and ``/map/current``,
        ``/map/wind`` (NED velocity vectors [m/s], drawn as arrows at the boat).
        Returns True when it logged.
        """
        if self._rec is None or self._t + _EPS_S < self._next_map:
            return False
        self._next_map = _next_tick(self._next_map, self._t, self.config.map_every_s)
        rr, rec, cfg = self._rr, self._rec, self.config
        if not self._map_styled:
            self._style_map()
        self._stamp()
        # Geometry only, per update: radii/colours/labels are static (a styled Points2D row
        # costs ~100 us, a bare one ~28 us).
        p = (float(y_m), -float(x_m))
        rec.log(PATHS.boat, rr.Points2D([p]))
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        hb = self._hull
        north = x_m + hb[:, 0] * c - hb[:, 1] * s
        east = y_m + hb[:, 0] * s + hb[:, 1] * c
        rec.log(PATHS.hull, rr.LineStrips2D([np.column_stack([east, -north])]))
        if self._trail_prev is not None:
            rec.log(PATHS.trail, rr.LineStrips2D([[self._trail_prev, p]]))
        self._trail_prev = p
        if target is not None:
            rec.log(PATHS.target, rr.Points2D([(float(target[1]), -float(target[0]))]))
        for path, vec, scale in ((PATHS.current, current, cfg.current_arrow_m_per_mps),
                                 (PATHS.wind, wind, cfg.wind_arrow_m_per_mps)):
            if vec is not None:
                rec.log(path, rr.Arrows2D(origins=[p], vectors=[(float(vec[1]) * scale, -float(vec[0]) * scale)]))
        self.stats["map_updates"] += 1
        return True

    def _style_map(self) -> None:
        rr, rec, cfg = self._rr, self._rec, self.config
        rec.log(PATHS.boat, rr.Points2D.from_fields(radii=-5.0, colors=[_BLUE]), static=True)
        rec.log(PATHS.hull, rr.LineStrips2D.from_fields(radii=-1.5, colors=[_BLUE]), static=True)
        rec.log(PATHS.trail, rr.LineStrips2D.from_fields(radii=-1.0, colors=[_ORANGE]), static=True)
        rec.log(PATHS.target, rr.Points2D.from_fields(radii=-4.0, colors=[_BLACK], labels=["reference"]), static=True)
        rec.log(PATHS.current, rr.Arrows2D.from_fields(
            colors=[_GREEN], labels=[f"current (x{cfg.current_arrow_m_per_mps:g} m per m/s)"]), static=True)
        rec.log(PATHS.wind, rr.Arrows2D.from_fields(
            colors=[_PURPLE], labels=[f"wind (x{cfg.wind_arrow_m_per_mps:g} m per m/s)"]), static=True)
        self._map_styled = True

    def map_static(self, *, reference: Iterable[Sequence[float]] | None = None,
                   waypoints: Iterable[Sequence[float]] | None = None) -> None:
        """The desired path (NED (north, east) points, (N, 2)) and waypoints, once, static."""
        if self._rec is None:
            return
        rr = self._rr
        if reference is not None:
            ref = ned_to_map(np.asarray(reference, dtype=float).reshape(-1, 2))
            self._rec.log(PATHS.reference, rr.LineStrips2D([ref],
                                                           colors=[_GREY], radii=-1.0), static=True)
        if waypoints is not None:
            wp = ned_to_map(np.asarray(waypoints, dtype=float).reshape(-1, 2))
            self._rec.log(PATHS.waypoints, rr.Points2D(wp, radii=-4.0,
                                                       colors=[_RED],
                                                       labels=[str(i) for i in range(len(wp))]), static=True)

    # -- close ------------------------------------------------------------------------------

    def close(self) -> None:
        """Flush, write the end marker, close the file (and the live connection). Idempotent."""
        if self.closed:
            return
        self.closed = True
        rec = self._rec
        if rec is None:
            return
        try:
            self.flush()
            end = {"closed": True, "t_last_s": self._t, **self.stats,
                   "closed_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}
            rec.log(PATHS.meta(self.config.process) + "/end",
                    self._rr.TextDocument(json.dumps(end), media_type="text/plain"), static=True)
            try:
                rec.flush(timeout_sec=self.config.close_timeout_s)
            except Exception as e:  # noqa: BLE001 - a gone viewer must not lose the file
                warnings.warn(f"rerun: flush did not complete ({e}); the file sink is closed regardless",
                              RuntimeWarning, stacklevel=2)
        finally:
            rec.disconnect()
            self._rec = None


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


def _package_version() -> str:
    try:
        from importlib.metadata import version  # noqa: PLC0415

        return version("usv-asmc")
    except Exception:  # noqa: BLE001
        return "unknown"


# -- blueprint ------------------------------------------------------------------------------


def default_blueprint(n_thrusters: int = 2):
    """Map and events on the left; errors, forces, estimates vs truth, thrusters and the
    loop on the right; the ``sim_time`` timeline selected."""
    import rerun.blueprint as rrb  # noqa: PLC0415

    history = rrb.VisibleTimeRanges(timeline=SIM_TIME, start=rrb.TimeRangeBoundary.infinite(),
                                    end=rrb.TimeRangeBoundary.cursor_relative())
    left = rrb.Vertical(
        rrb.Spatial2DView(name="map (north up, metres)", origin=PATHS.map, overrides={PATHS.trail: history}),
        rrb.TextLogView(name="events", origin=PATHS.events),
        row_shares=[4, 1],
    )
    thrusters = [rrb.TimeSeriesView(name="thruster commands", contents=[f"/thrusters/{i}/command" for i in range(n_thrusters)]),
                 rrb.TimeSeriesView(name="thruster rpm / thrust",
                                    contents=[f"/thrusters/{i}/{w}" for i in range(n_thrusters) for w in ("rpm", "thrust")])]
    right = rrb.Vertical(
        rrb.TimeSeriesView(name="position errors", origin="/errors"),
        rrb.Tabs(rrb.TimeSeriesView(name="velocity errors", origin="/velocity_errors"),
                 rrb.TimeSeriesView(name="sliding surfaces", origin="/surfaces"),
                 rrb.TimeSeriesView(name="auxiliary / alpha", contents=["/auxiliary/**", "/alpha_u", "/alpha_v"])),
        rrb.Tabs(rrb.TimeSeriesView(name="tau_u", origin="/forces/tau_u"),
                 rrb.TimeSeriesView(name="tau_r", origin="/forces/tau_r")),
        rrb.Tabs(rrb.TimeSeriesView(name="d_u: estimate vs true", contents=[PATHS.du_hat, PATHS.true_d_u]),
                 rrb.TimeSeriesView(name="d_r: estimate vs true", contents=[PATHS.dr_hat, PATHS.true_d_r]),
                 rrb.TimeSeriesView(name="adaptive gains", contents=[PATHS.theta1, PATHS.theta2, PATHS.nn_u, PATHS.nn_r])),
        rrb.Tabs(*thrusters),
        rrb.TimeSeriesView(name="loop", origin="/loop"),
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[2, 3]), rrb.TimePanel(timeline=SIM_TIME))


# -- merging --------------------------------------------------------------------------------


class MergeError(RuntimeError):
    pass


def rerun_cli() -> Path | None:
    """The ``rerun`` executable of this interpreter's environment (pip rerun-sdk ships it)."""
    exe = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if exe.exists():
        return exe
    found = shutil.which("rerun")
    return Path(found) if found else None


def merge_recordings(parts: Sequence[Path], out: Path, *, compact: bool = True, use_cli: bool | None = None,
                     continue_on_error: bool = False, timeout_s: float = 300.0) -> Path:
    """Join the processes' ``.rrd`` files of one recording into ``out``.

    With the ``rerun`` CLI (next to ``sys.executable``): ``rerun rrd optimize`` (merges and
    compacts chunks: about half the size) or ``rerun rrd merge`` (``compact=False``).
    Without it: the SDK reads the parts (``rerun.chunk.RrdReader``) and writes one store
    (``LazyChunkStream.merge(...).write_rrd``); blueprints are then not carried over.
    ``continue_on_error`` (CLI only) keeps what precedes the damage of a part cut short
    (a process killed before ``close()``). Raises :class:`MergeError` naming the problem
    (missing or unreadable part, parts of different recordings, no CLI when required).
    """
    parts = [Path(p) for p in parts]
    out = Path(out)
    if not parts:
        raise MergeError("merge_recordings: no input files")
    for p in parts:
        if not p.is_file():
            raise MergeError(f"merge_recordings: {p} is not a file")
    if continue_on_error and (use_cli is False or rerun_cli() is None):
        raise MergeError("merge_recordings: continue_on_error needs the rerun CLI")
    ids = _recording_ids(parts, skip_unreadable=continue_on_error)
    distinct = {i for v in ids.values() for i in v}
    if len(distinct) > 1 or (not distinct and not continue_on_error):
        listing = ", ".join(f"{p.name}: {sorted(v) or 'no recording'}" for p, v in ids.items())
        raise MergeError(f"merge_recordings: parts are not one recording ({listing})")
    app_id, rec_id = next(iter(distinct)) if distinct else (APPLICATION_ID, "")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    exe = rerun_cli() if use_cli is not False else None
    if use_cli and exe is None:
        raise MergeError("merge_recordings: the rerun CLI is not installed next to the interpreter or on PATH")
    if exe is not None:
        cmd = [str(exe), "rrd", "optimize" if compact else "merge", *(["--continue-on-error"] if continue_on_error else []),
               *map(str, parts), "-o", str(tmp)]
        env = dict(os.environ, RERUN_APP_ONLY="true")
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env, check=False)
        if r.returncode != 0 or not tmp.is_file():
            tmp.unlink(missing_ok=True)
            tail = (r.stderr or r.stdout).strip().splitlines()[-5:]
            raise MergeError(f"merge_recordings: `{' '.join(cmd[:3])} ...` failed ({r.returncode}): " + " | ".join(tail))
    else:
        from rerun.chunk import LazyChunkStream, RrdReader  # noqa: PLC0415

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*no footer.*")
            streams = [RrdReader(p).stream() for p in parts]
        try:
            LazyChunkStream.merge(*streams).write_rrd(tmp, application_id=app_id, recording_id=rec_id)
        except Exception as e:
            tmp.unlink(missing_ok=True)
            raise MergeError(f"merge_recordings: SDK merge failed: {e}") from e
    tmp.replace(out)
    return out


def _recording_ids(parts: list[Path], skip_unreadable: bool = False) -> dict[Path, set[tuple[str, str]]]:
    from rerun.chunk import RrdReader  # noqa: PLC0415

    ids = {}
    for p in parts:
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=".*no footer.*")
                ids[p] = {(s.application_id, s.recording_id) for s in RrdReader(p).recordings()}
        except Exception as e:  # noqa: BLE001
            if skip_unreadable:
                continue
            raise MergeError(f"merge_recordings: cannot read {p}: {e} "
                             f"(continue_on_error=True keeps what precedes the damage)") from e
    return ids


__all__ = [
    "APPLICATION_ID", "SCHEMA", "SCHEMA_VERSION", "SIM_TIME", "WALL_TIME", "PATHS", "EntityPaths", "SIGNAL_PATHS",
    "SERIES_STYLE", "RerunConfig", "RerunSink", "SeriesTable", "default_blueprint", "merge_recordings",
    "MergeError", "new_recording_id", "add_rerun_arguments", "config_from_args", "ned_to_map", "map_to_ned",
    "hull_outline", "rerun_cli",
]
