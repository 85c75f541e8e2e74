"""The sweep engine: one function applied to many parameter sets, in parallel.

A *task* is a dict of parameters; the *task function* is a module-level
function ``fn(**task) -> dict`` returning the measured values.
:func:`run_sweep` runs ``fn`` on every task and returns one *row* per task, in
task order::

    row = {**task, **fn(**task), "version": <dplusplus version>, "host": <host name>}

``version`` and ``host`` are those of the process that ran the task, so rows
made on two machines (or on a dask cluster) say where they came from.  Rows
are plain values (numbers, strings, lists), written as JSON lines or CSV with
:func:`write_rows`, read back with :func:`read_rows` and combined with
:func:`merge_rows`.

Three ways to run, same rows:

* ``workers=1``: in this process (tests, debugging, profiling);
* default: a :class:`concurrent.futures.ProcessPoolExecutor` with one worker
  per core (``os.cpu_count()``), started with the ``forkserver`` context (or
  ``spawn`` where there is none).  Workers are fresh interpreters, never
  forks of this one, so numba's compiled state and any threads of the parent
  are not copied half-way;
* ``scheduler="tcp://HOST:PORT"``: a running dask.distributed scheduler
  (``dask.distributed.Client``, ``client.map``, ``client.gather``).  The
  workers must have the same dplusplus installed: they import ``fn`` by name.

A task that raises does not stop the sweep: its row holds the task, ``error``
(the exception's text and where it was raised), ``version`` and ``host``.  A
worker process that dies (a crash, ``os._exit``, the OOM killer) turns the
rows of every task not finished at that moment into error rows instead of
hanging or losing them.  The number of failed tasks is printed on stderr at
the end.  A task that never returns is not timed out: the task function must
bound its own work (e.g. a step limit).
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import socket
import sys
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Protocol, cast

from .. import __version__
from ..errors import InputError, parse_int, quote, shorten
from ..extras import require
from ..outputs import write_text
from .report import Row, tqdm_disable

__all__ = ["count_errors", "merge_rows", "read_rows", "run_sweep", "write_rows"]

TaskFn = Callable[..., dict[str, Any]]
#: A task's parameters: ``fn``'s keyword arguments, plain values.
Task = dict[str, Any]


class _Bar(Protocol):
    """What the backends need of the tqdm bar."""

    def update(self, n: int = 1) -> object: ...


#: Chunks per worker: small enough that slow and fast tasks even out over
#: the workers, large enough that the per-chunk pickling cost stays small.
CHUNKS_PER_WORKER = 8


# -- running one task -------------------------------------------------------
def _error_text(exc: BaseException) -> str:
    """``Type: message (at file:line in function)`` of the innermost frame."""
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        f = frames[-1]
        text += f" (at {Path(f.filename).name}:{f.lineno} in {f.name})"
    return text


def _run_task(fn: TaskFn, task: Task) -> Row:
    """Run ``fn(**task)`` and build its row; never raises for the task's errors.

    This runs inside the worker, so ``host`` and ``version`` are the worker's.
    """
    try:
        measured = fn(**task)
        if not isinstance(measured, dict):
            raise TypeError(f"{_name(fn)} returned {type(measured).__name__}, not a dict")
        clash = sorted(set(measured) & (set(task) | {"version", "host"}))
        if clash:
            # A measured value silently replacing a parameter would corrupt
            # merges keyed on the parameters.
            raise ValueError(f"{_name(fn)} returned keys that are task parameters or reserved: {clash}")
    except Exception as exc:  # noqa: BLE001 - the row records it, the sweep goes on
        measured = {"error": _error_text(exc)}
    return {**task, **measured, "version": __version__, "host": socket.gethostname()}


def _run_chunk(fn: TaskFn, tasks: list[Task]) -> list[Row]:
    return [_run_task(fn, t) for t in tasks]


def _crashed_row(task: Task, why: str) -> Row:
    """The row of a task whose worker died before it reported (run here, not there)."""
    return {**task, "error": why, "version": __version__, "host": None}


def _check_importable(fn: TaskFn) -> None:
    """Other processes unpickle ``fn`` by its module and name: fail early, clearly."""
    qual = getattr(fn, "__qualname__", "")
    if not qual or "<" in qual or getattr(fn, "__module__", None) is None:
        raise TypeError(
            f"run_sweep needs a module-level function to run in worker processes, "
            f"got {fn!r}; use workers=1 to run it in this process"
        )


def _name(fn: TaskFn) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


# -- the dask scheduler -----------------------------------------------------
#: Seconds to reach a dask scheduler before giving up (dask's own default is 30 s).
SCHEDULER_CONNECT_S: float = 3.0
#: The transports a scheduler address may name (dask.distributed's TCP ones).
SCHEDULER_SCHEMES = ("tcp", "tls")


def parse_scheduler(address: object) -> tuple[str, str, int]:
    """``tcp://HOST:PORT`` (or ``tls://``) -> (scheme, host, port), else an error.

    Raises
    ------
    TypeError
        If ``address`` is not a string.
    InputError
        If it is not SCHEME://HOST:PORT with a scheme of :data:`SCHEDULER_SCHEMES` and a
        port from 1 to 65535 in plain digits.
    """
    if not isinstance(address, str):
        raise TypeError(f"scheduler must be an address string (tcp://HOST:PORT), got {quote(address)}")
    scheme, sep, rest = address.partition("://")
    host, colon, port = rest.rpartition(":")
    if host.startswith("[") and host.endswith("]"):  # an IPv6 address
        host = host[1:-1]
    number = parse_int(port)
    if not sep or scheme not in SCHEDULER_SCHEMES or not colon or not host or "/" in rest:
        raise InputError(f"--scheduler: expected tcp://HOST:PORT, got {quote(address)}")
    if number is None or not 1 <= number <= 65535 or port.startswith(("+", "-")):
        raise InputError(f"--scheduler: the port must be a number from 1 to 65535, got {quote(port)}")
    return scheme, host, number


def check_scheduler(address: object) -> str:
    """``address`` if it names a dask scheduler that can be reached, else a one-line error.

    Checked before any work: the bench extra's dask packages, the address
    (:func:`parse_scheduler`), then a TCP connection within :data:`SCHEDULER_CONNECT_S` seconds.

    Raises
    ------
    InputError
        A malformed address, or a host that refuses or does not answer in time.
    MissingExtraError
        Without dask.distributed (the bench extra).
    """
    require("bench", "bench --scheduler", "dask", "distributed")
    _, host, port = parse_scheduler(address)
    try:
        with socket.create_connection((host, port), timeout=SCHEDULER_CONNECT_S):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise InputError(
            f"--scheduler: cannot reach {address} within {SCHEDULER_CONNECT_S:g} s: {shorten(why)}"
        ) from None
    assert isinstance(address, str)  # parse_scheduler refused anything else
    return address


# -- the backends -----------------------------------------------------------
def _mp_context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _in_process(fn: TaskFn, tasks: list[Task], bar: _Bar) -> list[Row]:
    rows = []
    for t in tasks:
        rows.append(_run_task(fn, t))
        bar.update(1)
    return rows


def _local_pool(fn: TaskFn, tasks: list[Task], workers: int, bar: _Bar) -> list[Row]:
    n = len(tasks)
    size = max(1, math.ceil(n / (workers * CHUNKS_PER_WORKER)))
    chunks = [(i, tasks[i : i + size]) for i in range(0, n, size)]
    rows: list[Row | None] = [None] * n
    pool = ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=_mp_context())
    try:
        futures = {pool.submit(_run_chunk, fn, chunk): (i, chunk) for i, chunk in chunks}
        for fut in as_completed(futures):
            i, chunk = futures[fut]
            try:
                done = fut.result()
            except BrokenProcessPool as exc:
                # Every unfinished future fails the same way; say so per row.
                done = [
                    _crashed_row(
                        t, f"worker process died before finishing this task ({type(exc).__name__}: {exc})"
                    )
                    for t in chunk
                ]
            except Exception as exc:  # noqa: BLE001 - e.g. fn or a result that cannot be pickled
                done = [_crashed_row(t, _error_text(exc)) for t in chunk]
            rows[i : i + len(chunk)] = done
            bar.update(len(chunk))
    finally:
        # On Ctrl-C (or any error here) do not wait for the queued chunks.
        pool.shutdown(wait=True, cancel_futures=True)
    return cast(list[Row], rows)  # every chunk filled its slots


def _dask(fn: TaskFn, tasks: list[Task], scheduler: str, bar: _Bar) -> list[Row]:
    from dask.distributed import Client
    from dask.distributed import as_completed as dask_completed

    try:
        client: Any = Client(scheduler, timeout=SCHEDULER_CONNECT_S)  # type: ignore[no-untyped-call, unused-ignore]
    except (OSError, TimeoutError) as err:  # it was up when checked, gone by now
        raise InputError(f"--scheduler: cannot reach {scheduler}: {shorten(str(err))}") from None
    with client:
        # pure=False: two equal tasks are two measurements, not one cached result.
        futures = client.map(_run_task, [fn] * len(tasks), tasks, pure=False)
        for _ in dask_completed(futures):  # type: ignore[no-untyped-call, unused-ignore]
            bar.update(1)
        rows: list[Row | None] = [None] * len(tasks)
        ok = []
        for i, fut in enumerate(futures):
            if fut.status == "finished":
                ok.append(i)
            else:  # _run_task never raises, so this is a lost worker (KilledWorker) or the like
                exc = fut.exception()
                rows[i] = _crashed_row(tasks[i], f"dask task failed ({_error_text(exc)})")
        for i, row in zip(ok, client.gather([futures[i] for i in ok])):
            rows[i] = row
    return cast(list[Row], rows)  # every task filled its slot


def run_sweep(
    fn: TaskFn,
    tasks: list[Task],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    desc: str = "",
) -> list[Row]:
    """Apply ``fn(**task)`` to every task; one row per task, in task order.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it by name) taking the task's
        keys as keyword arguments and returning a dict of measured values
        (none of them named like a parameter, ``version`` or ``host``).
    tasks : list of dict
        The parameter sets.  Values should be plain (numbers, strings, lists)
        so that rows can be written as JSON lines or CSV.
    workers : int, optional
        Local worker processes; default one per core.  1 runs every task in
        this process.  Ignored when ``scheduler`` is given.
    scheduler : str, optional
        Address of a dask.distributed scheduler, e.g. ``tcp://10.0.0.5:8786``; checked
        first by :func:`check_scheduler` (an :class:`~dplusplus.errors.InputError` if it
        is malformed or cannot be reached).
    progress : bool, optional
        tqdm bar on stderr; ``None`` shows it only when stderr is a terminal.
    desc : str
        Label of the progress bar and of the error report.

    Returns
    -------
    list of dict
        ``{**task, **fn(**task), "version": ..., "host": ...}`` per task; a
        failed task's row has ``"error"`` instead of the measured values.
    """
    from tqdm import tqdm

    tasks = [dict(t) for t in tasks]  # rows must not alias (or mutate) the caller's dicts
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if not tasks:
        return []
    workers = int(workers or os.cpu_count() or 1)
    if scheduler is not None:
        check_scheduler(scheduler)
    if scheduler or (workers > 1 and len(tasks) > 1):
        _check_importable(fn)
    label = desc or _name(fn)
    with tqdm(
        total=len(tasks),
        desc=desc or None,
        file=sys.stderr,
        disable=tqdm_disable(progress),
        unit="task",
        dynamic_ncols=True,
    ) as bar:
        if scheduler:
            rows = _dask(fn, tasks, scheduler, bar)
        elif workers == 1 or len(tasks) == 1:
            rows = _in_process(fn, tasks, bar)
        else:
            rows = _local_pool(fn, tasks, workers, bar)
    n_bad = count_errors(rows)
    if n_bad:
        first = next(r["error"] for r in rows if r.get("error"))
        print(f"sweep {label}: {n_bad} of {len(rows)} tasks failed; first error: {first}", file=sys.stderr)
    return rows


def count_errors(rows: Iterable[Row]) -> int:
    """How many rows record a failed task."""
    return sum(1 for r in rows if r.get("error"))


# -- files ------------------------------------------------------------------
def _plain(value: Any) -> Any:
    """JSON fallback for numpy scalars and arrays, tuples inside sets, paths."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write a {type(value).__name__} into a row")


def _dumps(value: Any) -> str:
    return json.dumps(value, default=_plain)


def _looks_like_json(text: str) -> bool:
    try:
        json.loads(text)
    except ValueError:
        return False
    return True


def _csv_cell(value: Any) -> str:
    """One CSV cell: JSON text, except strings that cannot be mistaken for JSON.

    Writing most strings bare keeps the CSV readable in a spreadsheet; a
    string that would read back as something else ("1", "null", "", "[1]")
    is written JSON-quoted, so :func:`_csv_value` restores every value exactly.
    """
    if isinstance(value, str) and value and not _looks_like_json(value):
        return value
    return _dumps(value)


def _csv_value(cell: str) -> Any:
    try:
        return json.loads(cell)
    except ValueError:
        return cell


def write_rows(rows: Sequence[Row], path: str | Path) -> Path:
    """Write rows as JSON lines (``.jsonl``) or CSV (``.csv``), by extension.

    CSV columns are the union of the rows' keys in order of first appearance;
    a key a row lacks is an empty cell.  Values are JSON-encoded in the cells
    (lists stay lists), so :func:`read_rows` gives back the same rows from
    either format (tuples become lists).  NaN and infinities are written as
    Python's JSON does (``NaN``, ``Infinity``).
    """
    path = Path(path)
    kind = _kind(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "jsonl":
        text = "".join(_dumps(r) + "\n" for r in rows)
    else:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(keys)
        w.writerows([_csv_cell(r[k]) if k in r else "" for k in keys] for r in rows)
        text = buf.getvalue()
    write_text(path, text, "dpp bench")
    return path


def read_rows(path: str | Path) -> list[Row]:
    """Read rows written by :func:`write_rows` (``.jsonl`` or ``.csv``)."""
    path = Path(path)
    kind = _kind(path)
    text = path.read_text(encoding="utf-8")
    if kind == "jsonl":
        return [json.loads(line) for line in text.splitlines() if line.strip()]
    reader = csv.reader(io.StringIO(text))
    keys = next(reader, [])
    return [{k: _csv_value(c) for k, c in zip(keys, cells) if c != ""} for cells in reader]


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".jsonl", ".csv"):
        raise ValueError(f"{path}: rows are written as .jsonl or .csv, not {suffix or 'no extension'!r}")
    return suffix[1:]


def merge_rows(*lists: Iterable[Row], keys: Sequence[str]) -> list[Row]:
    """Combine row lists (e.g. two machines' files), one row per parameter set.

    Parameters
    ----------
    *lists : iterables of dict
        Row lists, oldest first.
    keys : sequence of str
        The parameter keys that identify a task (e.g. ``list(tasks[0])``); a
        key a row lacks counts as ``None``.

    Returns
    -------
    list of dict
        The rows in order of first appearance of their parameters.  For equal
        parameters a row without ``error`` beats one with it; otherwise the
        later row wins (a re-run replaces the older measurement).
    """
    keys = list(keys)
    if not keys:
        raise ValueError("merge_rows needs the parameter keys that identify a task")
    merged: dict[str, Row] = {}
    for rows in lists:
        for row in rows:
            # Canonical JSON: values may be lists (unhashable); 1 and 1.0 stay distinct.
            ident = _dumps([row.get(k) for k in keys])
            old = merged.get(ident)
            if old is None or not (row.get("error") and not old.get("error")):
                merged[ident] = row
    return list(merged.values())
