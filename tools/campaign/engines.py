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


class _Worker:
    """One local worker process, its pipe and the cases sent to it (oldest first)."""

    def __init__(self, proc, conn) -> None:
        self.proc, self.conn = proc, conn
        self.cases: deque[Case] = deque()


class LocalEngine:
    """``workers`` processes (forked from a server that has imported the runner once),
    each sent ``PREFETCH`` cases ahead over its pipe (no idle gap between cases) and
    running them in order: a worker that dies is known, and so is the case it was running."""

    name = "local"
    PREFETCH = 2

    def __init__(self, workers: int, task: Callable[[Case], Row] = run_case) -> None:
        self.workers = workers
        self.task = task
        self._todo: deque[Case] = deque()
        self._ctx = mp.get_context("forkserver")
        self._ctx.set_forkserver_preload(PRELOAD)
        self._pool: list[_Worker] = []

    def __enter__(self) -> "LocalEngine":
        return self

    def __exit__(self, *exc) -> None:
        for w in self._pool:
            try:
                w.conn.send(None)
            except OSError:
                pass
            w.conn.close()
        for w in self._pool:
            w.proc.join(timeout=1.0)
            if w.proc.is_alive():
                w.proc.terminate()
        self._pool = []

    def _start(self) -> _Worker:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child, self.task), daemon=True)
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def _dispatch(self) -> None:
        while self._todo and len(self._pool) < self.workers:
            self._pool.append(self._start())
        for w in self._pool:
            while self._todo and len(w.cases) < self.PREFETCH:
                try:
                    w.conn.send(self._todo[0])
                except OSError:  # that worker is gone: its sentinel tells
                    break
                w.cases.append(self._todo.popleft())

    def submit(self, case: Case) -> None:
        self._todo.append(case)

    def completed(self) -> Iterator[tuple[Case, Row | None]]:
        self._dispatch()
        while busy := [w for w in self._pool if w.cases]:
            by = {w.conn: w for w in busy} | {w.proc.sentinel: w for w in busy}
            for ready in wait(list(by)):
                w = by[ready]
                while w.cases:
                    dead = not w.proc.is_alive()
                    try:
                        row = w.conn.recv() if w.conn.poll() else None
                    except (EOFError, OSError):
                        row, dead = None, True
                    if row is not None:
                        yield w.cases.popleft(), row
                    elif not dead:
                        break  # still running its case
                    else:  # died running its oldest case; the others go back to the queue
                        lost = w.cases.popleft()
                        self._todo.extendleft(reversed(w.cases))
                        w.cases.clear()
                        w.conn.close()
                        w.proc.join(timeout=1.0)
                        self._pool.remove(w)
                        yield lost, None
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
