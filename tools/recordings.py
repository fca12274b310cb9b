"""Recordings of runs: the processes' parts of one recording joined into the file a user opens.

``merge_recordings(parts, out)`` joins the ``.rrd`` files the processes of one run wrote
(``autopilot.rrd``, ``sitl.rrd``: one application and recording id) into ``out`` with the
``rerun`` CLI (``rrd optimize``, or ``rrd merge``), or the SDK where the CLI is missing;
:class:`MergeError` names what is wrong (a missing or unreadable part, parts of different
recordings). Reading a recording back: ``tools/review_data.py``.
"""

from __future__ import annotations

import os
import subprocess
import warnings
from pathlib import Path
from typing import Sequence

from core.recording import APPLICATION_ID
from drivers.rerun_sink import rerun_cli


class MergeError(RuntimeError):
    pass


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
