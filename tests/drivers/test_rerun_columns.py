"""The Rerun sink's hand-written Arrow batches are the chunks ``rr.send_columns`` writes.

``drivers/rerun_sink.py`` builds its record batches itself against rerun's column schema
(entity, archetype, component metadata; duration index; list-of-float64 scalars): 6x
cheaper per flush than ``send_columns``. This test writes the same rows both ways and
compares the chunks read back from the two files (index and data columns, their types and
rerun metadata, row for row), so a rerun-sdk upgrade that changes the schema fails here.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
rr = pytest.importorskip("rerun")

from rerun.chunk import RrdReader  # noqa: E402

from drivers.rerun_sink import RerunConfig, RerunSink  # noqa: E402

DT = 0.02
N = 300  # 6 s at 50 Hz: three flushes of the sink (flush_every_s = 2)


def _rows():
    t = np.arange(N) * DT
    a = np.sin(t)
    b = np.cos(3.0 * t)
    gap = 0.5 * t
    gap[::7] = math.nan  # a sample missing every 7th step
    group = np.column_stack([t, -t, np.exp(-t)])  # one entity, three lines
    return t, a, b, gap, group


def _by_sink(path: Path) -> None:
    t, a, b, gap, group = _rows()
    with RerunSink(RerunConfig(path=path, application_id="cmp", process="p")) as sink:
        table = sink.series(["/a", "/b", "/gap"])
        lines = sink.series_group("/group", ["x", "y", "z"])
        for k in range(N):
            sink.set_time(t[k])
            table.append((a[k], b[k], gap[k]))
            lines.append(tuple(group[k]))


def _by_send_columns(path: Path) -> None:
    t, a, b, gap, group = _rows()
    rec = rr.RecordingStream(application_id="cmp")
    rec.set_log_time_enabled(False)
    rec.save(str(path))
    t_ns = np.rint(t * 1e9).astype(np.int64).astype("timedelta64[ns]")
    keep = ~np.isnan(gap)
    for entity, index, values in (
        ("/a", t_ns, a),
        ("/b", t_ns, b),
        ("/gap", t_ns[keep], gap[keep]),
        ("/group", t_ns, group),
    ):
        rr.send_columns(
            entity,
            indexes=[rr.TimeColumn("time", duration=index)],
            columns=rr.Scalars.columns(scalars=values),
            recording=rec,
        )
    rec.flush()


def _temporal(path: Path) -> dict[str, pa.Table]:
    """Per entity, its temporal chunks as one table without the row ids."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # footer-less files
        chunks = [c for c in RrdReader(path).stream().to_chunks() if not c.is_static]
    out: dict[str, list] = {}
    for c in chunks:
        rb = c.to_record_batch()
        assert rb.schema.metadata[b"rerun:entity_path"].decode() == c.entity_path
        keep = [i for i, f in enumerate(rb.schema) if f.metadata.get(b"rerun:kind") != b"control"]
        out.setdefault(c.entity_path, []).append(
            pa.Table.from_batches([rb.select(keep).replace_schema_metadata(None)])
        )
    return {e: pa.concat_tables(ts) for e, ts in out.items()}


def _schema(table: pa.Table) -> list:
    return [(f.name, f.type, dict(f.metadata or {})) for f in table.schema]


def test_hand_written_batches_equal_send_columns_chunks(tmp_path):
    _by_sink(tmp_path / "sink.rrd")
    _by_send_columns(tmp_path / "columns.rrd")
    ours, theirs = _temporal(tmp_path / "sink.rrd"), _temporal(tmp_path / "columns.rrd")
    assert set(ours) == set(theirs) == {"/a", "/b", "/gap", "/group"}
    for entity in ("/a", "/b", "/group"):
        assert _schema(ours[entity]) == _schema(theirs[entity]), entity
        assert ours[entity].to_pydict() == theirs[entity].to_pydict(), entity
    # a missing sample is a null row in ours (one batch for the whole table), an absent row
    # in send_columns: the same data once the null rows are dropped
    assert _schema(ours["/gap"]) == _schema(theirs["/gap"])
    gap = ours["/gap"].filter(ours["/gap"]["Scalars:scalars"].is_valid())
    assert gap.num_rows == theirs["/gap"].num_rows == N - len(range(0, N, 7))
    assert gap.to_pydict() == theirs["/gap"].to_pydict()
