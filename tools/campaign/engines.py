"""Where cases run: ``local`` (worker processes on this machine) or ``dask``
(``dask.distributed``: a ``LocalCluster``, or an existing cluster at ``--address``).

An engine takes cases (``submit``) and yields ``(case, row)`` as they finish
(``completed``), the row ``None`` when the worker running the case died.
:func:`run_cases` resubmits such a case once and records it failed the second time.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Callable, Iterator

from .cases import Case, failed_row, run_case
from .grid import SweepError

Row = dict[str, Any]
#: imported once by the local workers' fork server (the runner, and what scenario loading imports lazily)
PRELOAD = ["tools.campaign.cases", "sitl.sensors"]


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_cases(engine, cases: list[Case], on_row: Callable[[Case, Row], None]) -> None:
    """Run every case; a case whose worker dies is resubmitted once, then recorded failed."""
    lost: set[str] = set()
    for case in cases:
        engine.submit(case)
    for case, row in engine.completed():
        if row is None:
            if case.case_id not in lost:
                lost.add(case.case_id)
                engine.submit(case)
                continue
            row = failed_row(case, "the worker running this case died twice")
        on_row(case, row)


def _serve(conn, task) -> None:
    """A local worker: run the cases sent until ``None`` (or the parent is gone)."""
    try:
        while (case := conn.recv()) is not None:
            conn.send(task(case))
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        pass


class LocalEngine:
    """``workers`` processes (forked from a server that has imported the runner once),
    one case at a time each over a pipe: a worker that dies is known with its case."""

    name = "local"

    def __init__(self, workers: int, task: Callable[[Case], Row] = run_case) -> None:
        self.workers = workers
        self.task = task
        self._todo: deque[Case] = deque()
        self._ctx = mp.get_context("forkserver")
        self._ctx.set_forkserver_preload(PRELOAD)
        self._busy: dict[Any, tuple[Any, Any, Case]] = {}  # conn -> (process, conn, case)
        self._idle: list[tuple[Any, Any]] = []

    def __enter__(self) -> "LocalEngine":
        return self

    def __exit__(self, *exc) -> None:
        for proc, conn in self._idle + [(p, c) for p, c, _ in self._busy.values()]:
            try:
                conn.send(None)
            except OSError:
                pass
            conn.close()
            proc.join(timeout=1.0)
            if proc.is_alive():
                proc.terminate()
        self._idle, self._busy = [], {}

    def _start(self) -> tuple[Any, Any]:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child, self.task), daemon=True)
        proc.start()
        child.close()
        return proc, parent

    def _dispatch(self) -> None:
        while self._todo and (self._idle or len(self._busy) < self.workers):
            proc, conn = self._idle.pop() if self._idle else self._start()
            try:
                conn.send(self._todo[0])
            except OSError:  # that worker is gone: start another
                conn.close()
                continue
            self._busy[conn] = (proc, conn, self._todo.popleft())

    def submit(self, case: Case) -> None:
        self._todo.append(case)

    def completed(self) -> Iterator[tuple[Case, Row | None]]:
        self._dispatch()
        while self._busy:
            sentinels = {p.sentinel: c for p, c, _ in self._busy.values()}
            for ready in wait([*self._busy, *sentinels]):
                conn = sentinels.get(ready, ready)
                if conn not in self._busy:
                    continue  # its result and its exit in the same wait
                proc, _, case = self._busy.pop(conn)
                try:
                    row = conn.recv() if conn.poll() else None
                except (EOFError, OSError):
                    row = None
                if row is None:  # the process died with the case
                    conn.close()
                    proc.join(timeout=1.0)
                else:
                    self._idle.append((proc, conn))
                yield case, row
                self._dispatch()


class DaskEngine:
    """Cases as ``dask.distributed`` tasks: on ``--address`` (an existing scheduler) or
    on a ``LocalCluster`` of ``workers`` single-threaded worker processes (whose
    scheduler gives up on a task at its first dead worker: the resubmission is ours)."""

    name = "dask"

    def __init__(self, workers: int, address: str | None = None, task: Callable[[Case], Row] = run_case) -> None:
        try:
            import dask  # noqa: F401
            import distributed  # noqa: F401
        except ImportError:
            raise SweepError("--engine dask needs dask.distributed: pip install 'usv-asmc[cluster]'") from None
        self.workers = workers
        self.address = address
        self.task = task
        self._cluster = self._client = self._ac = None
        self._cases: dict[str, Case] = {}
        self._attempt: dict[str, int] = {}

    def __enter__(self) -> "DaskEngine":
        import logging

        import dask
        from distributed import Client, LocalCluster, as_completed

        if self.address:
            try:
                self._client = Client(self.address, timeout="20s")
            except OSError as exc:
                raise SweepError(f"--address {self.address}: no Dask scheduler there ({exc})") from None
        else:
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                             dashboard_address=None, silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
        self._ac = as_completed()
        return self

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def submit(self, case: Case) -> None:
        n = self._attempt[case.case_id] = self._attempt.get(case.case_id, 0) + 1
        fut = self._client.submit(self.task, case, key=f"case-{case.case_id}-{n}", pure=False)
        self._cases[fut.key] = case
        self._ac.add(fut)

    def completed(self) -> Iterator[tuple[Case, Row | None]]:
        from distributed import KilledWorker

        for fut in self._ac:
            case = self._cases.pop(fut.key)
            try:
                row = fut.result()
            except KilledWorker:
                row = None
            except Exception as exc:  # the task could not run (e.g. the project missing on a worker)
                row = failed_row(case, f"{type(exc).__name__}: {exc}")
            fut.release()
            yield case, row


def make_engine(name: str, workers: int, address: str | None = None):
    if name == "local":
        return LocalEngine(workers)
    if name == "dask":
        return DaskEngine(workers, address)
    raise SweepError(f"--engine: unknown engine {name!r} (local or dask)")
