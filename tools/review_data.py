"""Read a run's Rerun recording back in Python, without a viewer.

``load_recording(path)`` reads an ``.rrd`` written by :class:`core.recording_sink.RecordingSink`
(one process's part or the merged run file) with the SDK's chunk reader
(``rerun.chunk.RrdReader(path).stream()``, no extra dependencies) and returns a
:class:`Recording`: per-entity numpy series on ``sim_time`` (seconds), the text events with
their times, the other temporal components (map geometry) row by row, the static ones, and
each writing process's ``/meta/<process>`` document.

    rec = load_recording("out/run/paper_circle/run.rrd")
    t, x_e = rec["/errors/x_e"].t, rec["/errors/x_e"].values
    for ev in rec.events: print(ev.t_s, ev.level, ev.text)

Errors are :class:`RecordingError` (a ``ValueError``) and name the file: missing, a
directory, empty, not an RRD, truncated or corrupt (with the salvage command), several
recordings in one file, another application id, no ``/meta`` (not written by the sink),
or a newer schema version. A file that reads but lacks a process's end marker
(``/meta/<process>/end``: the process did not close its sink) loads with
``Recording.complete == False`` and a warning, or raises with ``require_complete=True``.

``python -m tools.review_data FILE.rrd`` prints a summary.
"""

from __future__ import annotations

import json
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.recording import APPLICATION_ID, META_PREFIX, SCHEMA, SCHEMA_VERSION, SIM_TIME, WALL_TIME, map_to_ned

_SCALARS = "Scalars:scalars"
_ROW_ID = "rerun.controls.RowId"


class RecordingError(ValueError):
    """A recording that cannot be read; the message names the file and the reason."""


@dataclass(frozen=True)
class Series:
    """One scalar entity: ``t`` (sim_time, s, ascending) and ``values`` ((n,), or (n, k)
    when rows hold k scalars); ``wall`` (epoch s) where a wall_time was stamped."""

    path: str
    t: np.ndarray
    values: np.ndarray
    wall: np.ndarray | None = None
    name: str | None = None                    # legend name (SeriesLines), first of names
    names: tuple[str, ...] | None = None       # all legend names (a series_group: one per column)

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass(frozen=True)
class Event:
    t_s: float
    level: str
    text: str
    path: str = "/events"
    wall_s: float | None = None


@dataclass
class Recording:
    path: Path
    application_id: str
    recording_id: str
    rrd_version: str
    meta: dict[str, dict[str, Any]]            # process -> its /meta/<process> document
    ends: dict[str, dict[str, Any]]            # process -> its /meta/<process>/end document
    series: dict[str, Series]
    events: list[Event]
    temporal: dict[str, dict[str, tuple[np.ndarray, list]]]   # path -> component -> (t, rows)
    static: dict[str, dict[str, Any]]          # path -> component -> last value (python)
    timelines: set[str] = field(default_factory=set)

    @property
    def entity_paths(self) -> list[str]:
        """Every entity with data (scalars, events, other temporal or static data)."""
        paths = set(self.series) | set(self.temporal) | set(self.static) | {e.path for e in self.events}
        return sorted(p for p in paths if p != "/__properties")

    @property
    def processes(self) -> list[str]:
        return sorted(self.meta)

    @property
    def complete(self) -> bool:
        """Every writing process closed its sink (wrote its end marker)."""
        return bool(self.meta) and all(p in self.ends for p in self.meta)

    def __getitem__(self, path: str) -> Series:
        try:
            return self.series[path]
        except KeyError:
            raise KeyError(f"{self.path}: no scalar series {path!r} (have {sorted(self.series)})") from None

    def __contains__(self, path: object) -> bool:
        return path in self.series

    def component(self, path: str, component: str) -> tuple[np.ndarray, list]:
        """Times and per-row values of a non-scalar temporal component, e.g.
        ``("/map/boat", "Points2D:positions")`` -> (t, [array (1, 2), ...])."""
        try:
            return self.temporal[path][component]
        except KeyError:
            have = {p: sorted(c) for p, c in self.temporal.items()}
            raise KeyError(f"{self.path}: no temporal {component!r} on {path!r} (have {have})") from None

    def map_track(self, path: str = "/map/boat") -> tuple[np.ndarray, np.ndarray]:
        """(t, (n, 2) NED north/east) of a one-point-per-row map entity."""
        t, rows = self.component(path, "Points2D:positions")
        xy = np.array([r[0] for r in rows], dtype=float).reshape(-1, 2)
        return t, map_to_ned(xy)

    def summary(self) -> str:
        lines = [f"{self.path}: application {self.application_id!r}, recording {self.recording_id}, "
                 f"rrd {self.rrd_version}, processes {self.processes}, complete {self.complete}"]
        for p in sorted(self.series):
            s = self.series[p]
            span = f"{s.t[0]:.2f}..{s.t[-1]:.2f} s" if len(s) else "empty"
            lines.append(f"  {p}: {len(s)} samples, {span}")
        for p in sorted(self.temporal):
            for c, (t, _rows) in sorted(self.temporal[p].items()):
                lines.append(f"  {p} [{c}]: {t.shape[0]} rows")
        lines.append(f"  events: {len(self.events)}")
        return "\n".join(lines)


# -- loading --------------------------------------------------------------------------------


def _check_file(p: Path) -> str:
    if not p.exists():
        raise RecordingError(f"{p}: no such file")
    if p.is_dir():
        raise RecordingError(f"{p}: is a directory, not a Rerun .rrd file")
    size = p.stat().st_size
    if size == 0:
        raise RecordingError(f"{p}: empty file (0 bytes), not a Rerun recording")
    with p.open("rb") as f:
        head = f.read(8)
    if len(head) < 8 or not head.startswith(b"RRF"):
        raise RecordingError(f"{p}: not a Rerun .rrd file (starts with {head[:8]!r}, expected b'RRF...')")
    return f"{head[4]}.{head[5]}.{head[6]}"   # the encoding SDK version, e.g. 0.41.0


def _open(p: Path, size_note: str):
    from rerun.chunk import RrdReader  # noqa: PLC0415

    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*no footer.*")  # part files are written footer-less
            reader = RrdReader(p)
            stores = reader.recordings()
    except Exception as e:  # noqa: BLE001 - the bindings raise RuntimeError/ValueError
        msg = str(e)
        if "exceeds file size" in msg or "unexpected end" in msg.lower() or "eof" in msg.lower():
            raise RecordingError(
                f"{p}: truncated Rerun recording ({size_note}): {msg}. The writing process probably did not "
                f"close its sink; `rerun rrd merge --continue-on-error {p} -o salvaged.rrd` keeps what precedes "
                f"the cut") from None
        raise RecordingError(f"{p}: corrupt or unreadable Rerun recording ({size_note}): {msg}") from None
    return reader, stores


def load_recording(path: str | Path, *, recording_id: str | None = None,
                   require_complete: bool = False, application_id: str = APPLICATION_ID) -> Recording:
    """Read an ``.rrd`` written by ``core.recording_sink.RecordingSink`` (see the module docstring)."""
    p = Path(path)
    rrd_version = _check_file(p)
    size_note = f"{p.stat().st_size} bytes, written by rerun {rrd_version}"
    reader, stores = _open(p, size_note)
    if not stores:
        raise RecordingError(f"{p}: holds no recording ({size_note})")
    if recording_id is not None:
        stores = [s for s in stores if s.recording_id == recording_id]
        if not stores:
            raise RecordingError(f"{p}: no recording with id {recording_id}")
    if len(stores) > 1:
        ids = ", ".join(f"{s.application_id}/{s.recording_id}" for s in stores)
        raise RecordingError(f"{p}: holds {len(stores)} recordings ({ids}); pass recording_id=")
    store = stores[0]
    if store.application_id != application_id:
        raise RecordingError(f"{p}: recording of application {store.application_id!r}, not {application_id!r} "
                             f"(not a usv run recording)")
    try:
        # collect() compacts the many small per-flush chunks (~30x fewer to convert)
        chunks = list(reader.stream(store=store).collect().stream())
    except Exception as e:  # noqa: BLE001
        raise RecordingError(f"{p}: corrupt Rerun recording while reading chunks ({size_note}): {e}") from None

    acc = _Accumulator()
    for chunk in chunks:
        acc.add(chunk)
    rec = acc.build(p, store.application_id, store.recording_id, rrd_version)

    if not rec.meta:
        raise RecordingError(f"{p}: no {META_PREFIX}/<process> document: not written by core.recording_sink "
                             f"(entities: {rec.entity_paths[:8]}...)")
    for proc, m in rec.meta.items():
        if m.get("schema") != SCHEMA:
            raise RecordingError(f"{p}: {META_PREFIX}/{proc} has schema {m.get('schema')!r}, expected {SCHEMA!r}")
        v = m.get("schema_version")
        if not isinstance(v, int) or v > SCHEMA_VERSION:
            raise RecordingError(f"{p}: {META_PREFIX}/{proc} is schema version {v!r}; this reader knows up to "
                                 f"{SCHEMA_VERSION} (written by {m.get('producer', '?')}): update usv-asmc")
    if not rec.complete:
        missing = [q for q in rec.meta if q not in rec.ends]
        msg = (f"{p}: incomplete recording: {missing} did not close the sink (no {META_PREFIX}/<process>/end); "
               f"the data stop where the file does")
        if require_complete:
            raise RecordingError(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    return rec


class _Accumulator:
    def __init__(self) -> None:
        self.scalars: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]] = {}
        self.temporal: dict[str, dict[str, list[tuple[np.ndarray, list]]]] = {}
        self.static: dict[str, dict[str, Any]] = {}
        self.events: list[Event] = []
        self.timelines: set[str] = set()

    def add(self, chunk) -> None:
        ep = chunk.entity_path
        rb = chunk.to_record_batch()
        names = rb.schema.names
        if chunk.is_static:
            d = self.static.setdefault(ep, {})
            for name in names:
                if name != _ROW_ID:
                    col = rb.column(name)
                    if len(col):
                        d[name] = col[len(col) - 1].as_py()
            return
        self.timelines.update(chunk.timeline_names)
        if SIM_TIME not in names:
            return  # not on our timeline (e.g. log_time-only data of another writer)
        t = _ns(rb.column(SIM_TIME)) / 1e9
        wall = _ns(rb.column(WALL_TIME)) / 1e9 if WALL_TIME in names else None
        if "TextLog:text" in names:
            texts = rb.column("TextLog:text").to_pylist()
            levels = rb.column("TextLog:level").to_pylist() if "TextLog:level" in names else [None] * len(texts)
            for i, (tx, lv) in enumerate(zip(texts, levels)):
                if tx:
                    self.events.append(Event(float(t[i]), (lv or ["INFO"])[0], tx[0], ep,
                                             None if wall is None else float(wall[i])))
        for name in names:
            if name in (_ROW_ID, SIM_TIME, WALL_TIME) or name.startswith("TextLog:"):
                continue
            field_ = rb.schema.field(name)
            if (field_.metadata or {}).get(b"rerun:kind") == b"index":
                continue
            col = rb.column(name)
            if name == _SCALARS:
                vals, sel = _flatten_scalars(col)
                self.scalars.setdefault(ep, []).append((t[sel], vals, None if wall is None else wall[sel]))
            else:
                valid = ~np.asarray(col.is_null().to_numpy(zero_copy_only=False), dtype=bool)
                rows = [_row(col[i]) for i in np.flatnonzero(valid)]
                self.temporal.setdefault(ep, {}).setdefault(name, []).append((t[valid], rows))

    def build(self, p: Path, app: str, rid: str, rrd_version: str) -> Recording:
        series = {}
        for ep, parts in self.scalars.items():
            t = np.concatenate([a for a, _, _ in parts])
            vals = np.concatenate([v for _, v, _ in parts])
            wall = np.concatenate([w for _, _, w in parts]) if all(w is not None for _, _, w in parts) else None
            order = np.argsort(t, kind="stable")
            style = self.static.get(ep, {}).get("SeriesLines:names")
            series[ep] = Series(ep, t[order], vals[order], None if wall is None else wall[order],
                                style[0] if style else None, tuple(style) if style else None)
        temporal = {}
        for ep, comps in self.temporal.items():
            temporal[ep] = {}
            for comp, parts in comps.items():
                t = np.concatenate([a for a, _ in parts])
                rows = [r for _, rs in parts for r in rs]
                order = np.argsort(t, kind="stable")
                temporal[ep][comp] = (t[order], [rows[i] for i in order])
        self.events.sort(key=lambda e: e.t_s)
        meta, ends = {}, {}
        for ep, comps in self.static.items():
            if not ep.startswith(META_PREFIX + "/"):
                continue
            text = comps.get("TextDocument:text")
            try:
                doc = json.loads(text[0]) if text else None
            except (TypeError, ValueError):
                doc = None
            if not isinstance(doc, dict):
                continue
            rel = ep[len(META_PREFIX) + 1:]
            if rel.endswith("/end"):
                ends[rel[:-4]] = doc
            else:
                meta[rel] = doc
        return Recording(p, app, rid, rrd_version, meta, ends, series, self.events, temporal, self.static,
                         self.timelines)


def _ns(col) -> np.ndarray:
    import pyarrow as pa  # noqa: PLC0415

    return np.asarray(col.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.float64)


def _flatten_scalars(col) -> tuple[np.ndarray, np.ndarray]:
    """``list<double>`` rows -> (values, row mask): (n,) when each row holds one scalar,
    (n, k) when each holds k; null/empty rows dropped."""
    import pyarrow.compute as pc  # noqa: PLC0415

    lengths = pc.list_value_length(col).fill_null(0).to_numpy(zero_copy_only=False)
    sel = lengths > 0
    flat = np.asarray(pc.list_flatten(col).to_numpy(zero_copy_only=False), dtype=np.float64)
    k = lengths[sel]
    if k.size and np.all(k == 1):
        return flat, sel
    if k.size and np.all(k == k[0]):
        return flat.reshape(-1, int(k[0])), sel
    if not k.size:
        return flat, sel
    # ragged rows: keep the first value of each
    starts = np.concatenate([[0], np.cumsum(k)[:-1]])
    return flat[starts], sel


def _row(scalar) -> Any:
    """One row of a list component -> numpy array where numeric, else python values."""
    v = scalar.as_py()
    try:
        a = np.asarray(v, dtype=float)
        return a
    except (TypeError, ValueError):
        return v


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print("usage: python -m tools.review_data FILE.rrd [...]", file=sys.stderr)
        return 2
    rc = 0
    for a in args:
        try:
            print(load_recording(a).summary())
        except RecordingError as e:
            print(f"error: {e}", file=sys.stderr)
            rc = 1
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
