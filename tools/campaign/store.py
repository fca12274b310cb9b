"""The results of a sweep in ``DIR``: ``results.csv`` gets each row as its case finishes
(appended and flushed: a killed sweep loses nothing already done), ``results.parquet``
is rewritten from all rows now and then and at the end. ``--resume`` reads the CSV back
(a last line cut by a kill is dropped) and runs only the cases it lacks."""

from __future__ import annotations

import csv
import math
import os
import time
from pathlib import Path
from typing import Any

from .cases import STATUSES, Case
from .grid import FLIGHT_METRICS, METRICS, TRUTH_METRICS, SweepError

RESULT_COLUMNS = ("controller", *METRICS, *TRUTH_METRICS, *FLIGHT_METRICS, "status", "message", "wall_s")


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return value


def _float(text: str) -> float:
    return math.nan if text == "" else float(text)


class ResultStore:
    """One sweep's rows: ``case_id``, the key columns, ``RESULT_COLUMNS``."""

    def __init__(self, out: Path, key_columns: list[str], parquet_every_s: float = 10.0) -> None:
        self.out = out
        self.columns = ["case_id", *key_columns, *RESULT_COLUMNS]
        self.key_columns = key_columns
        self.csv_path = out / "results.csv"
        self.parquet_path = out / "results.parquet"
        self.rows: list[dict[str, Any]] = []
        self._file = None
        self._writer = None
        self._parquet_every_s = parquet_every_s
        self._parquet_at = time.monotonic()

    @staticmethod
    def row(case: Case, result: dict[str, Any]) -> dict[str, Any]:
        """A case's complete row: its key columns from the case, the rest from the run."""
        return {"case_id": case.case_id, **{k: v for k, v in case.params.items()}, "controller": case.controller,
                **{k: result[k] for k in RESULT_COLUMNS if k != "controller"}}

    def load(self, cases: dict[str, Case]) -> list[dict[str, Any]]:
        """The rows ``results.csv`` already holds (for ``--resume``), each once."""
        if not self.csv_path.exists():
            return []
        text = self.csv_path.read_text()
        lines = text.splitlines(keepends=True)
        if lines and not lines[-1].endswith("\n"):
            lines.pop()  # cut by a kill while it was being written
        reader = csv.DictReader(lines)
        if lines and list(reader.fieldnames or []) != self.columns:
            raise SweepError(f"--resume: {self.csv_path} has the columns of another sweep")
        rows: dict[str, dict[str, Any]] = {}
        for rec in reader:
            cid = rec["case_id"]
            if cid not in cases:
                raise SweepError(f"--resume: {self.csv_path} holds case {cid}, which this sweep does not have")
            if rec["status"] not in STATUSES or cid in rows:
                continue
            result = {m: _float(rec[m]) for m in (*METRICS, *TRUTH_METRICS, *FLIGHT_METRICS)}
            result.update(status=rec["status"], message=rec["message"], wall_s=_float(rec["wall_s"]))
            rows[cid] = self.row(cases[cid], result)
        return list(rows.values())

    def open(self, existing: list[dict[str, Any]]) -> None:
        """Start ``results.csv`` afresh with ``existing`` rows, then append."""
        self.out.mkdir(parents=True, exist_ok=True)
        self.rows = list(existing)
        tmp = self.csv_path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow([_cell(r[c]) for c in self.columns])
        os.replace(tmp, self.csv_path)
        self._file = self.csv_path.open("a", newline="")
        self._writer = csv.writer(self._file)

    def add(self, case: Case, result: dict[str, Any]) -> dict[str, Any]:
        r = self.row(case, result)
        self.rows.append(r)
        self._writer.writerow([_cell(r[c]) for c in self.columns])
        self._file.flush()
        if time.monotonic() - self._parquet_at > self._parquet_every_s:
            self.write_parquet()
        return r

    def write_parquet(self) -> None:
        """All rows so far into ``results.parquet`` (written aside, then moved in place)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = {c: [r[c] for r in self.rows] for c in self.columns}
        arrays = {}
        for c, v in cols.items():
            kind = _arrow_type(c, v, pa)
            arrays[c] = pa.array([str(x) for x in v] if kind == pa.string() else v, type=kind)
        tmp = self.parquet_path.with_suffix(".parquet.tmp")
        pq.write_table(pa.table(arrays), tmp)
        os.replace(tmp, self.parquet_path)
        self._parquet_at = time.monotonic()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        self.write_parquet()


def _arrow_type(column: str, values: list, pa):
    if column in METRICS or column in TRUTH_METRICS or column in FLIGHT_METRICS or column == "wall_s":
        return pa.float64()
    kinds = {type(v) for v in values}
    if kinds and kinds <= {bool}:
        return pa.bool_()
    if kinds and kinds <= {int}:
        return pa.int64()
    if kinds and kinds <= {int, float}:
        return pa.float64()
    return pa.string()  # strings, or values of mixed kinds written as text
