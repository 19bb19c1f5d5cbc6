"""Batches of independent fits through dask.distributed, their results in one table.

Cluster. :func:`dask_client` gives a ``distributed.Client``: by default of a
``LocalCluster`` started for the batch (2 worker processes, 1 thread each), or, with
``scheduler="tcp://HOST:PORT"``, of a running cluster (``dask scheduler`` on one machine,
``dask worker tcp://HOST:PORT`` on the others, monofit installed on each). Tasks carry
their inputs (scene text, seeds, settings) and return their outputs (a table row, file
contents), so workers need no shared file system.

Table. A :class:`ResultTable` is a CSV file with one row per finished task, keyed by
``key_columns`` (for a calibration study: the fit ``index`` and its ``seed``). A row is
appended and synced to disk as soon as its task finishes
(:func:`monofit.formats.files.append_text`), so a study stopped at any moment (Ctrl-C, a killed
job, a lost node) keeps every finished fit; only the fits in flight are lost. An
interruption in the middle of writing a row can leave a partial last line, which the next
open drops (and logs).

Resume. :func:`run_batch` submits only the tasks whose key is not in the table yet, and
appends their rows in the order they finish. A task that raises inside the fit returns a
row with ``status = "failed"`` and the message (it is not redone: the same seed would fail
the same way); a task lost to the infrastructure (a worker killed, a connection dropped)
writes no row and is redone by the next run.
"""
from __future__ import annotations

import csv
import io
import logging
import math
import re
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..formats.files import append_text, write_text

__all__ = ["BatchSummary", "ResultTable", "Task", "as_finished", "dask_client", "format_cell",
           "run_batch"]

logger = logging.getLogger(__name__)

#: Default local cluster: worker processes and threads per worker.
DEFAULT_WORKERS = 2
DEFAULT_THREADS = 1
_SCHEDULER = re.compile(r"^[a-z][a-z0-9+]*://[^\s:/]+(:\d+)?/?$")


# --------------------------------------------------------------------------- the cluster


@contextmanager
def dask_client(scheduler: str | None = None, *, n_workers: int = DEFAULT_WORKERS,
                threads_per_worker: int = DEFAULT_THREADS, processes: bool = True):
    """A ``distributed.Client``: of a new LocalCluster, or of the cluster at `scheduler`.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:PORT``); None starts a LocalCluster,
        closed again on exit.
    n_workers, threads_per_worker : int
        Of the LocalCluster (ignored with `scheduler`).
    processes : bool
        LocalCluster workers as processes (default) or threads of this process.

    Raises
    ------
    InputError
        dask.distributed is not installed, `scheduler` is not an address, or no scheduler
        answers there.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - a declared dependency
        raise InputError("dask.distributed is not installed "
                         "(pip install \"dask[distributed]\")") from None
    if scheduler is not None:
        if not _SCHEDULER.match(scheduler):
            raise InputError(f"--scheduler {scheduler!r}: expected an address like "
                             "tcp://HOST:PORT")
        try:
            client = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: no scheduler answers there "
                             f"({exc})") from None
        with client:
            yield client
        return
    if n_workers < 1 or threads_per_worker < 1:
        raise InputError(f"--workers must be positive, got {n_workers!r}")
    with LocalCluster(n_workers=n_workers, threads_per_worker=threads_per_worker,
                      processes=processes, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


# --------------------------------------------------------------------------- the table


def format_cell(value) -> str:
    """A CSV cell: None as empty, booleans as true/false, floats exact (repr)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if not math.isnan(value) else "nan"
    return str(value)


class ResultTable:
    """A CSV table of finished tasks, one row each, appended and synced per row.

    Parameters
    ----------
    path : str or Path
        The CSV file; created (header only) when absent.
    columns : sequence of str
        Every column, in order. An existing file must have exactly this header.
    key_columns : sequence of str
        The columns that identify a task (values compared as their CSV text).

    Raises
    ------
    InputError
        The file exists with another header (a table of another study).
    """

    def __init__(self, path: str | Path, columns: Sequence[str],
                 key_columns: Sequence[str] = ("index", "seed")) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        self.key_columns = tuple(key_columns)
        missing = [c for c in self.key_columns if c not in self.columns]
        if missing:
            raise ValueError(f"key columns {missing} are not columns of the table")
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("repeated column names")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists():
            write_text(self.path, self._line(self.columns))
        self._rows = self._read()

    @staticmethod
    def _line(cells: Iterable[str]) -> str:
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(list(cells))
        return buffer.getvalue()

    def _read(self) -> list[dict[str, str]]:
        text = self.path.read_text(encoding="utf-8")
        if text and not text.endswith("\n"):
            complete = text[: text.rfind("\n") + 1]
            logger.warning("%s: dropping a partial last line (a row cut by an interruption; "
                           "its task will be redone)", self.path)
            write_text(self.path, complete if complete else self._line(self.columns))
            text = complete
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            write_text(self.path, self._line(self.columns))
            return []
        if tuple(header) != self.columns:
            extra = [c for c in header if c not in self.columns]
            absent = [c for c in self.columns if c not in header]
            raise InputError(
                f"{self.path}: the table's columns differ from this study's "
                f"(not expected: {extra or 'none'}; missing: {absent or 'none'}; or another "
                "order): it belongs to another study; choose another --out or remove it"
            )
        rows = []
        for number, cells in enumerate(reader, start=2):
            if len(cells) != len(self.columns):
                raise InputError(f"{self.path}, line {number}: {len(cells)} cells for "
                                 f"{len(self.columns)} columns")
            rows.append(dict(zip(self.columns, cells)))
        return rows

    @property
    def rows(self) -> list[dict[str, str]]:
        """The rows (as CSV text), in the order they were written."""
        return list(self._rows)

    def key(self, values: dict) -> tuple[str, ...]:
        """The key of a row or task: its key columns as CSV text."""
        return tuple(format_cell(values[c]) for c in self.key_columns)

    def done(self) -> set[tuple[str, ...]]:
        """Keys of the rows in the table."""
        return {self.key(row) for row in self._rows}

    def append(self, row: dict) -> None:
        """Append one row (unknown keys refused; missing ones empty), synced to disk."""
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ValueError(f"row has columns the table does not: {sorted(unknown)}")
        cells = [format_cell(row.get(c)) for c in self.columns]
        append_text(self.path, self._line(cells))
        self._rows.append(dict(zip(self.columns, cells)))


# --------------------------------------------------------------------------- the batch


@dataclass(frozen=True)
class Task:
    """One independent job: its key (the table's key columns) and the arguments."""

    key: dict
    args: tuple


@dataclass(frozen=True)
class BatchSummary:
    """What :func:`run_batch` did.

    Attributes
    ----------
    n_tasks : int
        Tasks asked for.
    n_skipped : int
        Already in the table (not redone).
    n_done : int
        Finished and appended by this run (failed fits included).
    n_failed : int
        Of those, rows with ``status = "failed"``.
    n_lost : int
        Tasks lost to the infrastructure (no row written; redone next time).
    wall_s : float
    """

    n_tasks: int
    n_skipped: int
    n_done: int
    n_failed: int
    n_lost: int
    wall_s: float


def as_finished(function: Callable, arguments: Sequence[tuple], *, client=None,
                keys: Sequence[str] | None = None) -> Iterator[tuple[int, object, bool]]:
    """Run ``function(*args)`` for each args of `arguments`; yield results as they finish.

    Yields ``(position, value, ok)``: the position in `arguments`, and the return value
    (``ok`` True) or the exception that lost the task (``ok`` False: a worker died, a
    connection dropped, or `function` raised). Without `client` the calls run here, in
    order (an exception propagates). Stopping the iteration early (an interruption)
    cancels the tasks still pending.

    Parameters
    ----------
    function : callable
        Importable by the workers (a module-level function).
    arguments : sequence of tuple
    client : distributed.Client, optional
    keys : sequence of str, optional
        dask task keys, one per call (unique); default: generated.
    """
    if client is None:
        for position, args in enumerate(arguments):
            yield position, function(*args), True
        return
    from distributed import as_completed

    futures = {}
    for position, args in enumerate(arguments):
        options = {"pure": False}
        if keys is not None:
            options["key"] = keys[position]
        futures[client.submit(function, *args, **options)] = position
    try:
        for future in as_completed(list(futures)):
            try:
                value = future.result()
            except Exception as exc:  # noqa: BLE001 - reported to the caller, not raised
                yield futures[future], exc, False
                continue
            yield futures[future], value, True
    finally:
        client.cancel(list(futures))


def run_batch(
    function: Callable[..., dict],
    tasks: Sequence[Task],
    table: ResultTable,
    *,
    client=None,
    name: str = "monofit",
    progress: Callable[[int, int, dict], None] | None = None,
) -> BatchSummary:
    """Run the tasks not yet in `table`; append each row as its task finishes.

    Parameters
    ----------
    function : callable
        ``function(*task.args) -> dict``, a row of `table` (key columns included); it
        should catch the failures of the method itself and return them as a row with
        ``status = "failed"``. Must be importable by the workers (a module-level function).
    tasks : sequence of Task
    table : ResultTable
    client : distributed.Client, optional
        Run on its cluster; None runs the tasks here, one after the other.
    name : str
        Prefix of the dask task keys.
    progress : callable, optional
        ``progress(n_finished, n_to_do, row)`` after every appended row.

    Returns
    -------
    BatchSummary
    """
    clock = time.perf_counter()
    done = table.done()
    todo = [task for task in tasks if table.key(task.key) not in done]
    n_failed = n_lost = n_done = 0
    # A token per run: a task cancelled by an interrupted run may linger on the scheduler
    # for a moment, and a resubmission under its key would be cancelled with it.
    token = uuid.uuid4().hex[:8]
    keys = [f"{name}-" + "-".join(table.key(task.key)) + f"-{token}" for task in todo]
    results = as_finished(function, [task.args for task in todo], client=client, keys=keys)
    try:
        for position, value, ok in results:
            if not ok:
                n_lost += 1
                logger.warning("task %s lost (%s: %s): no row written; the next run redoes "
                               "it", keys[position], type(value).__name__, value)
                continue
            table.append(value)
            n_done += 1
            n_failed += value.get("status") == "failed"
            if progress is not None:
                progress(n_done, len(todo), value)
    finally:
        results.close()  # an interruption cancels the tasks in flight at once
    return BatchSummary(n_tasks=len(tasks), n_skipped=len(tasks) - len(todo), n_done=n_done,
                        n_failed=n_failed, n_lost=n_lost, wall_s=time.perf_counter() - clock)
