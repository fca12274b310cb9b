"""One process's part of a run's recording: the generic Rerun sink with the project's schema.

``RecordingConfig`` is ``drivers.rerun_sink.RerunConfig`` with the schema's names
(application id, timelines, ``/events``, ``/meta``, series styles) and the map's settings;
``RecordingSink`` adds the meta document every part carries (``core.recording``'s schema
and version), the default blueprint (``recording_blueprint``) and the map: the boat, its
hull, its trail, the reference point (:meth:`RecordingSink.map`, at most every
``map_every_s``), the desired path and waypoints (:meth:`RecordingSink.map_static`) and the
current/wind arrows at the boat (:meth:`RecordingSink.map_arrows`, what the SITL knows). The
hot loop pays a list append per step (and the map, at its rate, an operation handed to the
sink's writer thread)::

    with RecordingSink(RecordingConfig(path=out / "autopilot.rrd", recording_id=rid, process="autopilot")) as sink:
        errors = sink.series([PATHS.x_e, PATHS.y_e])        # once: styling logged static
        for k in range(n):
            sink.set_time(t)                                 # flushes every flush_every_s
            errors.append((x_e, y_e))                        # a list append, no Rerun call
            sink.map(x, y, psi, target=(xd, yd))             # returns at once unless due

Costs and the file layout: ``docs/recordings.md``.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from drivers.rerun_sink import TICK_EPS_S, RerunConfig, RerunSink, next_tick, utc_now
from drivers.rerun_sink import config_from_args as _config_from_args

from .recording import (APPLICATION_ID, BLACK, BLUE, GREEN, GREY, MAP_FRAME, META_PREFIX, ORANGE, PATHS, PURPLE,
                        RED, SCHEMA, SCHEMA_VERSION, SERIES_STYLE, SIM_TIME, WALL_TIME, hull_outline, ned_to_map,
                        series_name)


@dataclass(frozen=True)
class RecordingConfig(RerunConfig):
    """Where and how a process records (``RerunConfig``), with the schema's names."""

    process: str = "usv"
    application_id: str = APPLICATION_ID
    time_name: str = SIM_TIME
    wall_time_name: str = WALL_TIME
    events_path: str = PATHS.events
    meta_prefix: str | None = META_PREFIX
    series_styles: Mapping[str, tuple[str, tuple[int, int, int]]] = field(default_factory=lambda: SERIES_STYLE, repr=False)
    map_every_s: float = 0.2            # simulated seconds between map updates (5 Hz)
    blueprint: bool = True              # write default_blueprint() with the file/viewer
    hull_length_m: float = 2.0
    hull_beam_m: float = 1.08
    n_thrusters: int = 2                # for the blueprint
    current_arrow_m_per_mps: float = 10.0
    wind_arrow_m_per_mps: float = 1.0
    meta_extra: dict | None = None      # merged into /meta/<process> (e.g. scenario, controller)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.map_every_s > 0 and math.isfinite(self.map_every_s)):
            raise ValueError(f"rerun: map_every_s must be a finite number > 0, got {self.map_every_s!r}")


def config_from_args(args: argparse.Namespace, *, process: str, default_path: Path | None,
                     **overrides: Any) -> RecordingConfig:
    """A :class:`RecordingConfig` from ``drivers.rerun_sink.add_rerun_arguments`` options."""
    return _config_from_args(args, process=process, default_path=default_path, config_class=RecordingConfig,
                             **overrides)  # type: ignore[return-value]


def _package_version() -> str:
    try:
        from importlib.metadata import version  # noqa: PLC0415

        return version("usv-asmc")
    except Exception:  # noqa: BLE001
        return "unknown"


class RecordingSink(RerunSink):
    """One process's writer of the shared run recording (a context manager)."""

    config_class = RecordingConfig
    config: RecordingConfig

    def __init__(self, config: RecordingConfig | None = None, **kwargs: Any) -> None:
        super().__init__(config, **kwargs)
        self.stats["map_updates"] = 0
        self._next_map = -math.inf
        self._trail_prev: tuple[float, float] | None = None
        self._map_styled = False
        cfg = self.config
        self._hull = hull_outline(cfg.hull_length_m, cfg.hull_beam_m)

    def meta_document(self) -> dict:
        cfg = self.config
        return {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "process": cfg.process,
                "application_id": cfg.application_id, "recording_id": self.recording_id,
                "producer": f"usv-asmc {_package_version()}", "rerun_sdk": self.sdk_version,
                "timelines": self.timelines(), "map_frame": MAP_FRAME, "started_utc": utc_now()} | (cfg.meta_extra or {})

    def series_name(self, path: str) -> str:
        return series_name(path)

    def blueprint(self) -> Any:
        from .recording_blueprint import default_blueprint  # noqa: PLC0415 - imports rerun.blueprint

        return default_blueprint(self.config.n_thrusters) if self.config.blueprint else None

    # -- map --------------------------------------------------------------------------------

    def map_due(self) -> bool:
        """Whether :meth:`map` would log now (lets a caller skip building its arguments)."""
        return self.enabled and self._t + TICK_EPS_S >= self._next_map

    def map(self, x_m: float, y_m: float, psi_rad: float, *,
            target: tuple[float, float] | None = None,
            current: tuple[float, float] | None = None,
            wind: tuple[float, float] | None = None) -> bool:
        """Boat at NED (x north, y east) with heading psi, at most every ``map_every_s``.

        Logs ``/map/boat``, ``/map/hull``, a ``/map/trail`` segment from the previous
        update, and, when given, ``/map/target`` (NED point) and ``/map/current``,
        ``/map/wind`` (NED velocity vectors [m/s], drawn as arrows at the boat).
        Returns True when it logged (the geometry is built by the writer).
        """
        if not self.enabled or self._t + TICK_EPS_S < self._next_map:
            return False
        self._next_map = next_tick(self._next_map, self._t, self.config.map_every_s)
        self._submit(self._map_now, x_m, y_m, psi_rad, target, current, wind)
        self.stats["map_updates"] += 1
        return True

    def _map_now(self, x_m: float, y_m: float, psi_rad: float, target, current, wind) -> None:
        """(writer) One map update."""
        if not self._map_styled:
            self._style_map()
        # Geometry only, per update: radii/colours/labels are static (a styled Points2D row
        # costs ~100 us, a bare one ~28 us).
        p = (float(y_m), -float(x_m))
        self._primitive(PATHS.boat, "Points2D", [p], False, {})
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        hb = self._hull
        north = x_m + hb[:, 0] * c - hb[:, 1] * s
        east = y_m + hb[:, 0] * s + hb[:, 1] * c
        self._primitive(PATHS.hull, "LineStrips2D", [np.column_stack([east, -north])], False, {})
        if self._trail_prev is not None:
            self._primitive(PATHS.trail, "LineStrips2D", [[self._trail_prev, p]], False, {})
        self._trail_prev = p
        if target is not None:
            self._primitive(PATHS.target, "Points2D", [(float(target[1]), -float(target[0]))], False, {})
        self._arrows_at(p, current, wind)

    def map_arrows(self, x_m: float, y_m: float, *, current: tuple[float, float] | None = None,
                   wind: tuple[float, float] | None = None) -> None:
        """``/map/current`` and ``/map/wind`` (NED velocities [m/s]) as arrows at the boat
        (NED x north, y east) now, without the map's rate or styling."""
        if self.enabled:
            self._submit(self._arrows_at, (float(y_m), -float(x_m)), current, wind)

    def _arrows_at(self, p: tuple[float, float], current, wind) -> None:
        """(writer)"""
        cfg = self.config
        for path, vec, scale in ((PATHS.current, current, cfg.current_arrow_m_per_mps),
                                 (PATHS.wind, wind, cfg.wind_arrow_m_per_mps)):
            if vec is not None:
                self._arrows_now(path, [p], [(float(vec[1]) * scale, -float(vec[0]) * scale)], False, {})

    def _style_map(self) -> None:
        """(writer) The map's static styling, before its first update."""
        cfg = self.config
        self._primitive(PATHS.boat, "Points2D", None, True, dict(radii=-5.0, colors=[BLUE]))
        self._primitive(PATHS.hull, "LineStrips2D", None, True, dict(radii=-1.5, colors=[BLUE]))
        self._primitive(PATHS.trail, "LineStrips2D", None, True, dict(radii=-1.0, colors=[ORANGE]))
        self._primitive(PATHS.target, "Points2D", None, True, dict(radii=-4.0, colors=[BLACK], labels=["reference"]))
        self._arrows_now(PATHS.current, None, None, True,
                         dict(colors=[GREEN], labels=[f"current (x{cfg.current_arrow_m_per_mps:g} m per m/s)"]))
        self._arrows_now(PATHS.wind, None, None, True,
                         dict(colors=[PURPLE], labels=[f"wind (x{cfg.wind_arrow_m_per_mps:g} m per m/s)"]))
        self._map_styled = True

    def map_static(self, *, reference: Iterable[Sequence[float]] | None = None,
                   waypoints: Iterable[Sequence[float]] | None = None) -> None:
        """The desired path (NED (north, east) points, (N, 2)) and waypoints, once, static."""
        if not self.enabled:
            return
        if reference is not None:
            ref = ned_to_map(np.asarray(reference, dtype=float).reshape(-1, 2))
            self.line_strips(PATHS.reference, [ref], colors=[GREY], radii=-1.0, static=True)
        if waypoints is not None:
            wp = ned_to_map(np.asarray(waypoints, dtype=float).reshape(-1, 2))
            self.points(PATHS.waypoints, wp, radii=-4.0, colors=[RED], labels=[str(i) for i in range(len(wp))],
                        static=True)
