"""Rerun recordings: core/recording_sink.py (on drivers/rerun_sink.py) writes, tools/review_data.py reads back."""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from drivers.can_bus import find_free_port
from core.recording import PATHS, map_to_ned, ned_to_map
from core.recording_blueprint import default_blueprint
from core.recording_sink import RecordingConfig, RecordingSink, config_from_args
from drivers.rerun_sink import add_rerun_arguments, new_recording_id, rerun_cli
from tools.recordings import MergeError, merge_recordings
from tools.review_data import RecordingError, load_recording

DT = 0.02  # 50 Hz


def _signals(t: float) -> tuple[float, ...]:
    return (math.sin(0.1 * t), math.cos(0.1 * t), 3.0 * math.sin(0.05 * t), 2.5 * math.sin(0.05 * t))


def _write_run(path: Path, tf_s: float, *, process: str = "autopilot", recording_id: str | None = None,
               **cfg) -> tuple[dict, list[int]]:
    """Synthetic 50 Hz autopilot-like data; returns the per-step costs and buffer sizes."""
    n = int(round(tf_s / DT))
    costs, buffered = [], []
    with RecordingSink(RecordingConfig(path=path, process=process, recording_id=recording_id, **cfg)) as sink:
        errors = sink.series([PATHS.x_e, PATHS.y_e, PATHS.tau_u_commanded, PATHS.tau_u_applied])
        gapped = sink.series(["/adaptive/du_hat", PATHS.s1])      # NaN every 10th step / always NaN
        thr = sink.series([PATHS.thruster(0, "command"), PATHS.thruster(1, "command")])
        sink.hline(PATHS.tau_u_limit_max, 10.0)
        sink.map_static(reference=[(20 * math.cos(a), 20 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 50)])
        for k in range(n):
            t = k * DT
            a = time.perf_counter()
            sink.set_time(t)
            errors.append(_signals(t))
            gapped.append((math.nan if k % 10 == 0 else 0.5 * t, math.nan))
            thr.append((float(k % 100), -float(k % 100)))
            costs.append(time.perf_counter() - a)
            sink.map(20 * math.cos(0.05 * t), 20 * math.sin(0.05 * t), 0.05 * t + math.pi / 2,
                     target=(0.0, 0.0), current=(0.2, 0.1))
            if k % 1000 == 0:
                sink.event(f"step {k}", level="WARN" if k % 2000 == 0 else "INFO")
            buffered.append(sink.buffered_rows)
        stats = dict(sink.stats)
    return {"costs": np.asarray(costs), "stats": stats, "n": n}, buffered


@pytest.mark.slow
def test_roundtrip_600s(tmp_path, capsys):
    path = tmp_path / "ap.rrd"
    out, buffered = _write_run(path, 600.0)
    n = out["n"]
    assert n == 30000
    # bounded buffers: three tables, at most flush_every_s of rows each (+1)
    assert max(buffered) <= 3 * (int(2.0 / DT) + 1)
    assert buffered[-1] <= 3 * (int(2.0 / DT) + 1)

    a = time.perf_counter()
    rec = load_recording(path)
    load_s = time.perf_counter() - a
    t = np.arange(n) * DT
    sig = np.array([_signals(x) for x in t])
    for j, p in enumerate([PATHS.x_e, PATHS.y_e, PATHS.tau_u_commanded, PATHS.tau_u_applied]):
        s = rec[p]
        assert len(s) == n
        np.testing.assert_allclose(s.t, t, rtol=0, atol=1e-9)       # sim_time stored as int64 ns
        np.testing.assert_array_equal(s.values, sig[:, j])           # float64, stored exactly
    assert rec[PATHS.x_e].name == "x_e [m]"
    du = rec["/adaptive/du_hat"]                                      # NaN -> no sample
    keep = np.arange(n) % 10 != 0
    assert len(du) == keep.sum()
    np.testing.assert_array_equal(du.values, 0.5 * t[keep])
    assert PATHS.s1 not in rec                                        # all-NaN column never sent
    np.testing.assert_array_equal(rec[PATHS.thruster(1, "command")].values, -(np.arange(n) % 100.0))
    lim = rec[PATHS.tau_u_limit_max]
    assert np.all(lim.values == 10.0) and lim.t[-1] == pytest.approx(t[-1])

    for p in (PATHS.boat, PATHS.hull, PATHS.trail, PATHS.target, PATHS.current, PATHS.reference, PATHS.events,
              PATHS.x_e, "/meta/autopilot"):
        assert p in rec.entity_paths, p
    tb, xy = rec.map_track()
    assert abs(len(tb) - 600.0 / 0.2) <= 2                            # 5 Hz map
    np.testing.assert_allclose(xy[0], (20.0, 0.0), atol=1e-4)          # float32 positions, NED back
    ev = rec.events
    assert [e.text for e in ev] == [f"step {k}" for k in range(0, n, 1000)]
    np.testing.assert_allclose([e.t_s for e in ev], np.arange(0, n, 1000) * DT, atol=1e-9)
    assert ev[0].level == "WARN" and ev[1].level == "INFO"
    assert rec.complete and rec.processes == ["autopilot"]
    assert rec.meta["autopilot"]["schema_version"] == 1
    assert rec.ends["autopilot"]["rows"] == 3 * n

    from rerun.chunk import RrdReader
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert RrdReader(path).blueprints(), "default blueprint written with the file"
    c = out["costs"] * 1e6
    with capsys.disabled():
        print(f"\n[rerun] per step (set_time + 3 table appends, 8 scalars): median {np.median(c):.2f} us, "
              f"p99 {np.percentile(c, 99):.0f} us; file {path.stat().st_size / 1e6:.2f} MB for 600 s; "
              f"load {load_s:.2f} s; {out['stats']}")


def _chunk_rows(path: Path) -> dict[str, list]:
    """Every entity's rows in a file, chunk layout aside: per entity path, the sorted rows of
    (column name, value) without the row ids (and the meta documents without their wall
    times); what two writers of the same operations must both have written."""
    import json

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chunks = list(RrdReader(path).stream().to_chunks())
    rows: dict[str, list] = {}
    for c in chunks:
        if c.entity_path == "/__properties":        # the recording's start (wall) time
            continue
        table = c.to_record_batch().to_pylist()
        for row in table:
            row.pop("rerun.controls.RowId", None)
            if c.entity_path.startswith("/meta/"):
                doc = json.loads(row["TextDocument:text"][0])
                for key in ("started_utc", "closed_utc"):
                    doc.pop(key, None)
                row["TextDocument:text"] = doc
            rows.setdefault(c.entity_path, []).append(repr(sorted(row.items())))
    return {k: sorted(v) for k, v in rows.items()}


def test_writer_thread_writes_what_the_inline_writer_writes(tmp_path):
    """The same operations give the same rows, whether Rerun is called on the sink's own
    thread (the default: nothing on the caller's) or on the caller's."""
    rid = new_recording_id()
    threaded, _ = _write_run(tmp_path / "thread.rrd", 60.0, recording_id=rid, writer="thread")
    inline, _ = _write_run(tmp_path / "inline.rrd", 60.0, recording_id=rid, writer="inline")
    a, b = _chunk_rows(tmp_path / "thread.rrd"), _chunk_rows(tmp_path / "inline.rrd")
    assert set(a) == set(b) and {PATHS.x_e, PATHS.hull, PATHS.events, "/meta/autopilot/end"} <= set(a)
    for path in a:
        assert a[path] == b[path], path
    assert len(a[PATHS.x_e]) == 3000 + 1 and len(a[PATHS.trail]) == 299 + 1   # samples + the static style
    assert threaded["stats"]["dropped"] == 0


def test_a_full_queue_drops_and_counts_or_waits(tmp_path):
    """on_full="drop": a writer that cannot keep up costs the caller nothing and loses
    operations, counted in the stats and the end marker; "wait" (the default) loses none.
    Either way close() runs everything handed over and is idempotent."""
    import threading

    for on_full in ("drop", "wait"):
        path = tmp_path / f"{on_full}.rrd"
        gate = threading.Event()
        sink = RecordingSink(path=path, queue_size=8, on_full=on_full, max_rows=10)
        tb = sink.series([PATHS.loop_period])
        sink._submit(gate.wait)                       # the writer is stuck until the gate opens
        if on_full == "wait":
            threading.Timer(0.3, gate.set).start()    # opens while the caller waits for room
        a = time.perf_counter()
        for k in range(200):
            sink.set_time(k * DT)
            tb.append((float(k),))
            sink.event(f"e{k}") if k % 20 == 0 else None
        held = time.perf_counter() - a
        gate.set()
        sink.close()
        sink.close()
        rec = load_recording(path)
        if on_full == "drop":
            assert held < 0.25                         # never waited for the writer
            dropped = sink.stats["dropped"]
            assert dropped > 0 and sink.stats["dropped_rows"] > 0 and rec.ends["usv"]["dropped"] == dropped
            assert len(rec[PATHS.loop_period]) == 200 - sink.stats["dropped_rows"]
        else:
            assert held >= 0.2 and sink.stats["dropped"] == 0 and sink.stats["waits"] > 0
            assert len(rec[PATHS.loop_period]) == 200 and len(rec.events) == 10
        assert rec.complete and not sink.enabled
        sink.event("after close")                      # a no-op, as on a disabled sink


def test_forced_flush_bounds_buffer_without_time(tmp_path):
    with RecordingSink(path=tmp_path / "a.rrd", max_rows=64) as sink:
        tb = sink.series(["/loop/period"])
        sink.set_time(0.0)
        for _ in range(1000):                       # time never advances: only max_rows flushes
            tb.append((0.02,))
            assert len(tb) < 64
    rec = load_recording(tmp_path / "a.rrd")
    assert len(rec["/loop/period"]) == 1000


@pytest.mark.slow
def test_two_processes_one_recording_merged(tmp_path):
    rid = new_recording_id()
    _write_run(tmp_path / "autopilot.rrd", 60.0, process="autopilot", recording_id=rid)
    with RecordingSink(path=tmp_path / "sitl.rrd", process="sitl", recording_id=rid, blueprint=False) as sink:
        truth = sink.series([PATHS.true_d_u, PATHS.true_d_r])
        for k in range(3000):
            sink.set_time(k * DT)
            truth.append((math.sin(k * DT), math.cos(k * DT)))
        sink.event("sitl done")
    parts = [tmp_path / "autopilot.rrd", tmp_path / "sitl.rrd"]
    outs = {}
    if rerun_cli() is not None:
        outs["optimize"] = merge_recordings(parts, tmp_path / "run.rrd")
        outs["merge"] = merge_recordings(parts, tmp_path / "run_merge.rrd", compact=False)
    outs["sdk"] = merge_recordings(parts, tmp_path / "run_sdk.rrd", use_cli=False)
    for how, out in outs.items():
        rec = load_recording(out)
        assert rec.recording_id == rid, how
        assert rec.processes == ["autopilot", "sitl"] and rec.complete, how
        assert len(rec[PATHS.true_d_u]) == 3000 and len(rec[PATHS.x_e]) == 3000, how
        np.testing.assert_array_equal(rec[PATHS.true_d_r].values, np.cos(np.arange(3000) * DT))
        assert {"sitl done", "step 0"} <= {e.text for e in rec.events}, how
        if rerun_cli() is not None:   # the viewer's own loader accepts every column (NaN gaps as null rows)
            import subprocess
            r = subprocess.run([str(rerun_cli()), "rrd", "verify", str(out)], capture_output=True, text=True)
            assert r.returncode == 0, (how, r.stderr[-500:])
    # a stranger's file is refused
    _write_run(tmp_path / "other.rrd", 1.0, process="other")
    with pytest.raises(MergeError, match="not one recording"):
        merge_recordings([parts[0], tmp_path / "other.rrd"], tmp_path / "bad.rrd")
    with pytest.raises(MergeError, match="is not a file"):
        merge_recordings([tmp_path / "missing.rrd"], tmp_path / "bad.rrd")


def test_disabled_sink_is_free_and_writes_nothing(tmp_path, capsys):
    cfg = RecordingConfig(mode="off")
    with RecordingSink(cfg) as sink:
        assert not sink.enabled
        tb = sink.series([PATHS.x_e, PATHS.y_e])
        costs = []
        for k in range(20000):
            a = time.perf_counter()
            sink.set_time(k * DT)
            tb.append((1.0, 2.0))
            sink.map(0.0, 0.0, 0.0)
            costs.append(time.perf_counter() - a)
        sink.event("nothing")
        sink.scalar("/loop/period", 0.02)
        assert sink.buffered_rows == 0 and not sink.map_due()
    assert list(tmp_path.iterdir()) == []
    with capsys.disabled():
        print(f"\n[rerun] disabled: set_time + append + map median {np.median(costs) * 1e9:.0f} ns")


_free_port = find_free_port


def test_connect_tees_to_grpc_and_still_writes_file(tmp_path):
    import rerun as rr

    server = rr.RecordingStream(application_id="usv-test-server", recording_id=new_recording_id())
    url = server.serve_grpc(grpc_port=_free_port())
    try:
        with RecordingSink(path=tmp_path / "live.rrd", mode="connect", url=url) as sink:
            assert sink.live == url
            tb = sink.series([PATHS.x_e])
            for k in range(200):
                sink.set_time(k * DT)
                tb.append((float(k),))
        assert len(load_recording(tmp_path / "live.rrd")[PATHS.x_e]) == 200
    finally:
        server.disconnect()
    # nobody listening: the file only, without the SDK's ~5 s connect stalls
    a = time.perf_counter()
    with pytest.warns(RuntimeWarning, match="no viewer"):
        sink = RecordingSink(path=tmp_path / "nolive.rrd", mode="connect", url=f"rerun+http://127.0.0.1:{_free_port()}/proxy")
    with sink:
        assert sink.live is None
        sink.scalar("/loop/period", 0.02)
    assert time.perf_counter() - a < 4.0
    assert len(load_recording(tmp_path / "nolive.rrd")["/loop/period"]) == 1


def test_wall_time_timeline(tmp_path):
    with RecordingSink(path=tmp_path / "rt.rrd", wall_time=True) as sink:
        tb = sink.series([PATHS.loop_period])
        for k in range(100):
            sink.set_time(k * DT, wall_s=1.8e9 + k * DT)
            tb.append((DT,))
        sink.event("real time")
    rec = load_recording(tmp_path / "rt.rrd")
    s = rec[PATHS.loop_period]
    np.testing.assert_allclose(s.wall, 1.8e9 + np.arange(100) * DT, atol=1e-6)
    assert {"sim_time", "wall_time"} <= rec.timelines
    assert rec.events[0].wall_s == pytest.approx(1.8e9 + 99 * DT, abs=1e-6)


# -- reading errors -------------------------------------------------------------------------


def _small(path: Path, **kw) -> Path:
    _write_run(path, 20.0, **kw)
    return path


def test_truncated_file_error_names_file(tmp_path):
    full = _small(tmp_path / "full.rrd")
    data = full.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError) as ei:
        load_recording(cut)
    msg = str(ei.value)
    assert str(cut) in msg and "truncated" in msg and "--continue-on-error" in msg
    with pytest.raises(MergeError, match="cannot read") as ei:
        merge_recordings([cut], tmp_path / "salvaged.rrd")
    assert str(cut) in str(ei.value)
    # salvage as the message says, then the recording loads as incomplete
    if rerun_cli() is not None:
        merge_recordings([cut], tmp_path / "salvaged.rrd", continue_on_error=True)
        with pytest.warns(RuntimeWarning, match="incomplete"):
            rec = load_recording(tmp_path / "salvaged.rrd")
        assert not rec.complete and 0 < len(rec[PATHS.x_e]) < 1000
        with pytest.raises(RecordingError, match="did not close"):
            load_recording(tmp_path / "salvaged.rrd", require_complete=True)


@pytest.mark.parametrize("content, match", [
    (b"", "empty file"),
    (b"garbage, not a recording\n" * 40, "not a Rerun .rrd file"),
    (b"RRF2" + bytes(range(256)) * 4, "corrupt|truncated"),
])
def test_garbage_files(tmp_path, content, match):
    p = tmp_path / "bad.rrd"
    p.write_bytes(content)
    with pytest.raises(RecordingError, match=match) as ei:
        load_recording(p)
    assert str(p) in str(ei.value)


def test_missing_and_directory(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        load_recording(tmp_path / "nope.rrd")
    with pytest.raises(RecordingError, match="is a directory"):
        load_recording(tmp_path)


def test_foreign_and_newer_recordings_refused(tmp_path):
    import json

    import rerun as rr

    def write(path, app, meta):
        rec = rr.RecordingStream(application_id=app, recording_id=new_recording_id())
        rec.save(path)
        if meta is not None:
            rec.log("/meta/x", rr.TextDocument(json.dumps(meta)), static=True)
        rec.set_time("sim_time", duration=1.0)
        rec.log("/errors/x_e", rr.Scalars(1.0))
        rec.flush()
        rec.disconnect()
        return path

    with pytest.raises(RecordingError, match="application 'other'"):
        load_recording(write(tmp_path / "a.rrd", "other", {"schema": "usv-rerun", "schema_version": 1}))
    with pytest.raises(RecordingError, match="no /meta"):
        load_recording(write(tmp_path / "b.rrd", "usv", None))
    with pytest.raises(RecordingError, match="schema version 99"):
        load_recording(write(tmp_path / "c.rrd", "usv", {"schema": "usv-rerun", "schema_version": 99}))
    with pytest.warns(RuntimeWarning, match="incomplete"):
        rec = load_recording(write(tmp_path / "d.rrd", "usv", {"schema": "usv-rerun", "schema_version": 1}))
    assert rec["/errors/x_e"].values.tolist() == [1.0] and not rec.complete


# -- configuration --------------------------------------------------------------------------


def test_config_and_helpers(tmp_path):
    with pytest.raises(ValueError, match="needs a path"):
        RecordingConfig(mode="file")
    with pytest.raises(ValueError, match="needs a url"):
        RecordingConfig(mode="connect", path=tmp_path / "x.rrd")
    with pytest.raises(ValueError, match="mode must be"):
        RecordingConfig(mode="tv", path=tmp_path / "x.rrd")
    import argparse
    p = argparse.ArgumentParser()
    add_rerun_arguments(p)
    assert config_from_args(p.parse_args(["--no-rerun"]), process="sitl", default_path=tmp_path / "s.rrd").mode == "off"
    c = config_from_args(p.parse_args(["--rerun-connect", "rerun+http://h:1/proxy", "--rerun-recording-id", "r1"]),
                         process="sitl", default_path=tmp_path / "s.rrd")
    assert (c.mode, c.url, c.recording_id, c.path) == ("connect", "rerun+http://h:1/proxy", "r1", tmp_path / "s.rrd")
    ned = np.array([[3.0, 4.0], [-1.0, 2.0]])
    np.testing.assert_array_equal(map_to_ned(ned_to_map(ned)), ned)
    import rerun.blueprint as rrb
    assert isinstance(default_blueprint(), rrb.Blueprint)
    with RecordingSink(path=tmp_path / "x.rrd") as sink:
        with pytest.raises(ValueError, match="must have 2 values"):
            tb = sink.series(["/a", "/b"])
            tb.append((1.0, 2.0, 3.0))
            tb.flush()
        sink.close()
        sink.close()  # idempotent


def test_series_group_one_entity_many_lines(tmp_path):
    names = ["x", "y", "psi"]
    with RecordingSink(path=tmp_path / "g.rrd", process="sitl") as sink:
        st = sink.series_group("/sitl/state", names)
        for k in range(500):
            sink.set_time(k * DT)
            st.append((k * 1.0, -k * 1.0, math.nan if k == 7 else 0.5))
    s = load_recording(tmp_path / "g.rrd")["/sitl/state"]
    assert s.values.shape == (500, 3) and s.names == tuple(names)
    np.testing.assert_array_equal(s.values[:, 0], np.arange(500.0))
    assert math.isnan(s.values[7, 2]) and s.values[8, 2] == 0.5


def test_generic_driver_sink_writes_only_what_it_is_told(tmp_path):
    """drivers.rerun_sink knows no schema: its own application id and timeline, no
    blueprint, the meta document where told; usv review refuses such a file."""
    import json

    from rerun.chunk import RrdReader

    from drivers.rerun_sink import RerunConfig, RerunSink

    path = tmp_path / "g.rrd"
    with RerunSink(RerunConfig(path=path, application_id="other", process="p", meta_prefix="/info")) as sink:
        tb = sink.series(["/a/b"])
        sink.set_time(1.5)
        tb.append((2.0,))
        sink.points("/pts", [(1.0, 2.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = RrdReader(path)
        assert {s.application_id for s in reader.recordings()} == {"other"} and not reader.blueprints()
        all_chunks = list(RrdReader(path).stream().to_chunks())
    chunks = {c.entity_path: c for c in all_chunks}
    assert {"/a/b", "/pts", "/info/p", "/info/p/end"} <= set(chunks) and "/meta/p" not in chunks
    assert {n for c in all_chunks if c.entity_path == "/a/b" for n in c.timeline_names} == {"time"}
    meta = json.loads(chunks["/info/p"].to_record_batch().column("TextDocument:text")[0].as_py()[0])
    assert (meta["process"], meta["application_id"], "schema" in meta) == ("p", "other", False)
    with pytest.raises(RecordingError, match="application 'other'"):
        load_recording(path)
