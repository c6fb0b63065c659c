"""Parameter sweeps: one case per value of one parameter, run in parallel, one JSON file per case.

:func:`sweep` runs ``case.with_param(param, v)`` for every ``v`` in ``values`` through a task
(``"compare"``, ``"shell"``, ``"two-body"`` or any picklable module-level callable) on any
executor with the :class:`concurrent.futures.Executor` interface:

* default: a local :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` (default
  ``os.cpu_count()``) processes, start method ``spawn`` (see :data:`START_METHOD`);
* ``workers=1`` or ``executor="serial"``: in this process, in order (debugging, benchmarks);
* ``executor=``: any object whose ``submit(fn, *args)`` returns futures, e.g. a
  ``ThreadPoolExecutor``, a ``ProcessPoolExecutor`` of your own (see :func:`process_pool`) or a
  ``distributed.Client`` (its futures are waited on with ``distributed.as_completed``);
* ``scheduler="tcp://host:port"``: a ``distributed.Client`` to that scheduler, created and closed
  by the sweep (needs ``shellfriction[dask]``).

The worker receives the plain dict ``case.to_dict()``, rebuilds the case with
:meth:`Case.from_dict`, runs the task, calls ``.summary()`` on a :class:`Result` and returns a
JSON-able dict (numpy types converted, NaN/inf -> None). Every exception of the task (including
:class:`~shellfriction.errors.SolverError`) and every failure of the executor (a crashed worker,
a cancelled future) makes that case ``"failed"`` with its message; the other cases still run.
A value that ``with_param`` refuses (:class:`~shellfriction.errors.ParameterError`) is recorded as
failed without being submitted.

Files (``out`` = a directory, created if needed), all written atomically by the parent process:

* ``manifest.json`` at the start: ``param``, ``values``, ``task``, ``base_case``, ``files``, the
  executor, ``status`` "running"; rewritten at the end with ``status`` "complete" (or
  "interrupted" after a KeyboardInterrupt, "aborted" after another exception) and the counts
  ``n_ok``, ``n_failed``, ``n_resumed``.
* ``case_<index:03d>_<param>=<value>.json`` (value formatted ``%.6g``) as each case finishes:
  ``index, param, value, task, case`` (the case dict, None for an invalid value), ``status``
  ("ok" | "failed"), ``result``, ``error`` ("Type: message" or None), ``traceback`` (the last
  lines, or None), ``seconds`` (task wall time), ``started``, ``finished`` (UTC ISO 8601),
  ``host``, ``pid``.

``resume=True`` loads instead of recomputing every case whose file has status "ok", the same
case dict and the same task name; failed cases are retried. An interruption (KeyboardInterrupt)
cancels the pending futures (and stops the workers of a pool the sweep created), leaves the
finished files and re-raises.

BLAS threads: N single-threaded worker processes, not N processes x N BLAS threads (on a 2-core
machine the oversubscription made the small LAPACK calls 5-20x slower). OpenBLAS / MKL / OpenMP
read ``*_NUM_THREADS`` once, when they are loaded, and a spawned worker imports the parent's
``__main__`` module (and so usually numpy) *before* the pool's initializer runs, so setting the
variables in the initializer alone is too late. Hence, for a process pool the sweep sets
:data:`PIN_ENV` in its own ``os.environ`` while it submits (workers are spawned by ``submit``
and inherit it; the previous values are restored afterwards) and the initializer
:func:`pin_threads` sets them again (and applies ``threadpoolctl`` when installed); Dask's nanny
sets the same variables in its workers by default (``distributed.nanny.pre-spawn-environ``), and
the sweep also calls :func:`pin_threads` via ``client.run`` and inside each task that runs in
another process. The serial mode cannot change the BLAS threads of this process (the libraries
are loaded already) except through ``threadpoolctl``, which it uses for the duration of the
sweep when installed; otherwise start Python with the variables set (the Makefile does).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import datetime
import functools
import importlib
import io as _stdio
import json
import math
import multiprocessing
import numbers
import os
import pickle
import signal
import socket
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping

import numpy as np

from .config import DELTA_KEYS, KEYS, Case
from .errors import ParameterError
from .geometry import valid_b_range
from .io import _to_jsonable, atomic_write_text, package_version, write_json

__all__ = ["TASKS", "PIN_ENV", "START_METHOD", "PAPER_SWEEPS", "SweepResult", "sweep",
           "sweep_many", "paper_sweeps", "pin_threads", "process_pool", "resolve_task"]

#: registered tasks: name -> "module:function", imported lazily (in the worker, and once in the
#: parent to report a missing module early). A Result is turned into ``result.summary()``.
TASKS = {
    "compare": "shellfriction.compare:compare_summary",
    "shell": "shellfriction.shell_model:solve",
    "two-body": "shellfriction.two_body:solve",
}

#: environment of every worker process: one BLAS / OpenMP thread per process
PIN_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: start method of the default process pool. "spawn", not "fork": the parent may run threads
#: (tqdm's monitor, a Dask client's event loop, BLAS pools) and a forked child inherits locks held
#: by them (deadlocks) and the parent's BLAS state. "spawn" rather than "forkserver": every worker
#: is a fresh interpreter started from the parent's *current* environment and sys.path (so the
#: pinned thread variables and e.g. a test directory reach it), the same on Linux, macOS and
#: Windows, and the same as Dask's workers (``distributed.worker.multiprocessing-method``);
#: a forkserver is one process per parent, started on first use with the environment of that
#: moment and reused by every later pool, and it does not exist on Windows. The cost, about a
#: second of imports per worker, is paid once per pool. As for any spawn pool, a script must
#: guard its entry point with ``if __name__ == "__main__":``.
START_METHOD = "spawn"

_RECORD_KEYS = ("index", "param", "value", "task", "case", "status", "result", "error",
                "traceback", "seconds", "started", "finished", "host", "pid")
_TB_LINES = 30
_PINNED = False


# ====================================================================== worker-side functions
def pin_threads() -> None:
    """Pin this process to one BLAS / OpenMP thread: set :data:`PIN_ENV` in ``os.environ`` (for
    libraries loaded later and for child processes) and, when ``threadpoolctl`` is installed, limit
    the thread pools of the libraries already loaded. The initializer of :func:`process_pool`."""
    global _PINNED
    os.environ.update(PIN_ENV)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        pass
    else:
        threadpool_limits(limits=1)
    _PINNED = True


def _init_worker() -> None:
    """Initializer of the pool's workers: pin the threads and ignore Ctrl-C (the parent handles
    it: it cancels the pending cases and stops the workers)."""
    pin_threads()
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _load(spec: str) -> Callable:
    """The object named by ``"package.module:qualified.name"``."""
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"task {spec!r}: expected 'module:function'")
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _message(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _traceback(exc: BaseException) -> str:
    lines = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).splitlines()
    return "\n".join(lines[-_TB_LINES:])


def _run_point(spec, case_dict: dict, parent_pid: int) -> dict:
    """Worker function: rebuild the case, run the task, return the outcome (never raises an
    Exception: a failure becomes ``status="failed"`` with its message)."""
    if os.getpid() != parent_pid and not _PINNED:
        pin_threads()                        # another process (e.g. a Dask worker)
    started, t0 = _now(), time.perf_counter()
    result = error = tb = None
    try:
        fn = _load(spec) if isinstance(spec, str) else spec
        out = fn(Case.from_dict(case_dict))
        summary = getattr(out, "summary", None)
        if callable(summary):
            out = summary()
        result = _to_jsonable(out, strict=True)
        status = "ok"
    except Exception as exc:                 # noqa: BLE001 - every failure is recorded
        status, error, tb = "failed", _message(exc), _traceback(exc)
    return dict(status=status, result=result, error=error, traceback=tb,
                seconds=time.perf_counter() - t0, started=started, finished=_now(),
                host=socket.gethostname(), pid=os.getpid())


# ====================================================================== tasks and values
def resolve_task(task) -> tuple[str, object]:
    """``(name, spec)`` of a task: a registered name (:data:`TASKS`), a ``"module:function"``
    string or a callable. The spec is what the worker gets (the import string, or the callable
    itself). The function is imported here once, so a missing module fails early."""
    if isinstance(task, str):
        spec = TASKS.get(task, task)
        if ":" not in spec:
            raise ValueError(f"unknown task {task!r}: one of {', '.join(TASKS)} or "
                             "'module:function' or a callable")
        try:
            fn = _load(spec)
        except (ImportError, AttributeError) as exc:
            raise ImportError(f"task {task!r} ({spec}) cannot be imported: {exc}") from exc
        if not callable(fn):
            raise TypeError(f"task {task!r} ({spec}) is not callable")
        return task, spec
    if callable(task):
        return _callable_name(task), task
    raise TypeError(f"task must be a name, 'module:function' or a callable, got {task!r}")


def _callable_name(fn) -> str:
    if isinstance(fn, functools.partial):
        args = ", ".join([repr(a) for a in fn.args] +
                         [f"{k}={v!r}" for k, v in sorted(fn.keywords.items())])
        return f"partial({_callable_name(fn.func)}, {args})"
    mod = getattr(fn, "__module__", None) or type(fn).__module__
    name = getattr(fn, "__qualname__", None) or type(fn).__qualname__
    return f"{mod}:{name}"


def _clean_value(v):
    """Python int / float for numbers (numpy scalars included); anything else unchanged."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool):
        return v
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        return float(v)
    return v


def _fmt_value(v) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    text = "".join(c if c.isalnum() or c in "+-._" else "_" for c in str(v))
    return text[:40] or "_"


def _jsonable(obj):
    """``obj`` as it reads back from a JSON file (for comparing a new case with a stored one)."""
    return json.loads(json.dumps(_to_jsonable(obj, strict=True), allow_nan=False))


def _check_param(param: str) -> None:
    if param not in KEYS and param not in DELTA_KEYS:
        raise ParameterError("param", param, "a case key or a δ key: "
                             + ", ".join(sorted((*KEYS, *DELTA_KEYS))))


# ======================================================================== the sweep plan
@dataclass
class _Point:
    index: int
    value: object
    case: dict | None                     # JSON-normalised case dict; None: invalid value
    path: Path | None
    error: str | None = None              # the with_param error of an invalid value
    tb: str | None = None


@dataclass
class _Plan:
    """One parameter's sweep: its points, records and files."""

    param: str
    values: list
    base: Case
    task_name: str
    out: Path | None
    points: list = field(default_factory=list)
    records: list = field(default_factory=list)     # by index; None until done
    resumed: list = field(default_factory=list)
    pending: list = field(default_factory=list)     # points to submit

    @property
    def manifest_path(self) -> Path | None:
        return None if self.out is None else self.out / "manifest.json"

    def record(self, p: _Point, outcome: dict) -> dict:
        rec = dict(index=p.index, param=self.param, value=p.value, task=self.task_name,
                   case=p.case)
        rec.update({k: outcome.get(k) for k in _RECORD_KEYS if k not in rec})
        return rec

    def manifest(self, status: str, executor: str) -> dict:
        done = [r for r in self.records if r is not None]
        return dict(kind="shellfriction-sweep", version=package_version(), status=status,
                    param=self.param, values=self.values, task=self.task_name,
                    base_case=self.base.to_dict(), n=len(self.values),
                    files=[None if p.path is None else p.path.name for p in self.points],
                    executor=executor, updated=_now(),
                    n_ok=sum(r["status"] == "ok" for r in done),
                    n_failed=sum(r["status"] != "ok" for r in done),
                    n_resumed=len(self.resumed))

    def write_manifest(self, status: str, executor: str) -> None:
        if self.out is not None:
            write_json(self.manifest_path, self.manifest(status, executor))


def _make_plan(case: Case, param: str, values, task_name: str, out, resume: bool) -> _Plan:
    if not isinstance(case, Case):
        raise TypeError(f"case must be a shellfriction.config.Case, got {type(case).__name__}")
    _check_param(param)
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TypeError(f"values must be a sequence of numbers, got {values!r}")
    values = [_clean_value(v) for v in values]
    out = None if out is None else Path(out)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    plan = _Plan(param=param, values=values, base=case, task_name=task_name, out=out)
    plan.records = [None] * len(values)
    for i, v in enumerate(values):
        path = None if out is None else out / f"case_{i:03d}_{param}={_fmt_value(v)}.json"
        try:
            cdict = _jsonable(case.with_param(param, v).to_dict())
        except (ParameterError, ValueError, TypeError) as exc:
            p = _Point(i, v, None, path, _message(exc), _traceback(exc))
        else:
            p = _Point(i, v, cdict, path)
        plan.points.append(p)
        if p.case is not None and resume and path is not None:
            old = _load_record(path)
            if (old is not None and old.get("status") == "ok" and old.get("case") == p.case
                    and old.get("task") == task_name and old.get("param") == param
                    and old.get("index") == i):
                plan.records[i] = old
                plan.resumed.append(i)
                continue
        if p.case is not None:
            plan.pending.append(p)
    return plan


def _load_record(path: Path) -> dict | None:
    try:
        with open(path, encoding="utf-8") as f:
            rec = json.load(f)
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None


# ============================================================================== executors
def process_pool(workers: int | None = None) -> cf.ProcessPoolExecutor:
    """The default executor: a ``ProcessPoolExecutor`` of ``workers`` (default
    ``os.cpu_count()``) processes, start method :data:`START_METHOD`, initializer pinning one
    BLAS thread per worker. Create one to share it between calls of :func:`sweep`."""
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    return cf.ProcessPoolExecutor(max_workers=n,
                                  mp_context=multiprocessing.get_context(START_METHOD),
                                  initializer=_init_worker)


def _is_dask_client(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "scheduler_info")


def _dask_client(address: str):
    try:
        import distributed
    except ImportError as exc:
        raise ImportError("scheduler= needs Dask's distributed scheduler: "
                          "pip install shellfriction[dask]") from exc
    return distributed.Client(address)


@contextlib.contextmanager
def _pinned_environ():
    """Set :data:`PIN_ENV` in this process's environment for the block (spawned workers inherit
    it), then restore the previous values."""
    old = {k: os.environ.get(k) for k in PIN_ENV}
    os.environ.update(PIN_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _limited_here():
    """One BLAS thread in this process for the block if threadpoolctl is installed (restored
    afterwards); otherwise nothing (the variables cannot act on libraries already loaded)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


class _Runner:
    """How the cases are run: ``kind`` "serial", "pool" (a ProcessPoolExecutor), "dask" or
    "executor" (any other object with ``submit``); ``owned``: created (and closed) by us."""

    def __init__(self, kind: str, executor=None, owned: bool = False, label: str = ""):
        self.kind, self.executor, self.owned, self.label = kind, executor, owned, label

    def submit(self, fn, *args):
        if self.kind == "dask":
            return self.executor.submit(fn, *args, pure=False)
        return self.executor.submit(fn, *args)

    def close(self, interrupted: bool = False) -> None:
        if not self.owned or self.executor is None:
            return
        if self.kind == "pool":
            procs = list((getattr(self.executor, "_processes", None) or {}).values())
            self.executor.shutdown(wait=not interrupted, cancel_futures=interrupted)
            if interrupted:                  # stop the cases still running, now
                for proc in procs:
                    with contextlib.suppress(Exception):
                        proc.terminate()
                for proc in procs:
                    with contextlib.suppress(Exception):
                        proc.join(5)
        elif self.kind == "dask":
            with contextlib.suppress(Exception):
                self.executor.close()


def _check_runner_args(executor, scheduler, workers) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if executor is not None and scheduler is not None:
        raise ValueError("give either executor= or scheduler=, not both")
    serial = isinstance(executor, str) and executor == "serial"
    if workers is not None and (scheduler is not None or
                                (executor is not None and not (serial and workers == 1))):
        raise ValueError("workers= sizes the default process pool; it cannot be combined "
                         "with executor= or scheduler=")
    if isinstance(executor, str) and executor != "serial":
        raise ValueError(f"executor must be 'serial' or an Executor, got {executor!r}")
    if scheduler is not None and not isinstance(scheduler, str):
        raise TypeError(f"scheduler must be an address string, got {scheduler!r}")
    if executor is not None and not isinstance(executor, str) and \
            not callable(getattr(executor, "submit", None)):
        raise TypeError(f"executor must have a submit() method, got {executor!r}")


def _open_runner(executor, scheduler, workers, n_pending: int) -> _Runner:
    _check_runner_args(executor, scheduler, workers)
    if isinstance(executor, str):
        return _Runner("serial", label="serial")
    if executor is None and scheduler is None and workers == 1:
        return _Runner("serial", label="serial")
    if scheduler is not None:
        client = _dask_client(scheduler)
        return _Runner("dask", client, owned=True, label=f"distributed.Client({scheduler})")
    if executor is not None:
        if _is_dask_client(executor):
            address = getattr(getattr(executor, "scheduler", None), "address", "?")
            return _Runner("dask", executor, label=f"distributed.Client({address})")
        kind = "pool" if isinstance(executor, cf.ProcessPoolExecutor) else "executor"
        return _Runner(kind, executor, label=type(executor).__name__)
    n = min(workers or os.cpu_count() or 1, max(n_pending, 1))
    return _Runner("pool", process_pool(n), owned=True,
                   label=f"ProcessPoolExecutor({START_METHOD}, {n} workers)")


def _as_completed(futures: list):
    if all(isinstance(f, cf.Future) for f in futures):
        yield from cf.as_completed(futures)
        return
    if futures and type(futures[0]).__module__.split(".")[0] == "distributed":
        from distributed import as_completed
        yield from as_completed(futures)
        return
    pending = list(futures)                  # any other future type: poll done()
    while pending:
        done = [f for f in pending if f.done()]
        if not done:
            time.sleep(0.02)
            continue
        for f in done:
            pending.remove(f)
            yield f


# ============================================================================== progress
class _Progress:
    """A tqdm bar on stderr (or a one-line counter if tqdm is missing); nothing if disabled."""

    def __init__(self, total: int, initial: int, desc: str, enabled: bool):
        self.total, self.done, self.failed, self.desc = total, initial, 0, desc
        self.bar, self.enabled = None, enabled and total > 0
        if not self.enabled:
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:
            self._line()
        else:
            self.bar = tqdm(total=total, initial=initial, desc=desc, unit="case",
                            file=sys.stderr, dynamic_ncols=True)

    def _line(self, end: str = "") -> None:
        extra = f", {self.failed} failed" if self.failed else ""
        sys.stderr.write(f"\r{self.desc}: {self.done}/{self.total}{extra}{end}")
        sys.stderr.flush()

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status != "ok"
        if not self.enabled:
            return
        if self.bar is not None:
            if self.failed:
                self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        else:
            self._line()

    def close(self) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.close()
        else:
            self._line("\n")


# ================================================================================ results
@dataclass
class SweepResult:
    """The outcome of one sweep. ``records`` are the per-case dicts (the JSON files' content),
    in the order of ``values``; ``resumed`` the indices loaded from existing files."""

    param: str
    values: list
    records: list
    task: str = ""
    out: Path | None = None
    resumed: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the successful cases."""
        return np.array([r["status"] == "ok" for r in self.records], dtype=bool)

    @property
    def results(self) -> list:
        """The task results (None for failed cases)."""
        return [r["result"] if r["status"] == "ok" else None for r in self.records]

    def failed(self) -> list[dict]:
        """The records of the failed cases."""
        return [r for r in self.records if r["status"] != "ok"]

    def table(self) -> dict:
        """Columns ``values``, ``rel_u2``, ``rel_u3`` (from ``result["relative_error"]`` when the
        task reports it, else None), ``status``, ``seconds`` and ``error``."""
        def rel(r, comp):
            res = r.get("result")
            err = res.get("relative_error") if isinstance(res, dict) else None
            v = err.get(comp) if isinstance(err, dict) else None
            return float(v) if isinstance(v, numbers.Real) and not isinstance(v, bool) else None
        return {"values": list(self.values),
                "rel_u2": [rel(r, "u2") for r in self.records],
                "rel_u3": [rel(r, "u3") for r in self.records],
                "status": [r["status"] for r in self.records],
                "seconds": [r.get("seconds") for r in self.records],
                "error": [r.get("error") for r in self.records]}

    def to_csv(self, path) -> Path:
        """Write :meth:`table` as CSV (header row, None as an empty cell) atomically."""
        t = self.table()
        buf = _stdio.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([self.param if k == "values" else k for k in t])
        for row in zip(*t.values()):
            w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v
                        for v in row])
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(path, buf.getvalue())

    @classmethod
    def from_dir(cls, out) -> "SweepResult":
        """Read a sweep back from its directory (manifest and case files; a missing case file
        becomes a failed record "not computed")."""
        out = Path(out)
        man = _load_record(out / "manifest.json")
        if man is None or man.get("kind") != "shellfriction-sweep":
            raise ValueError(f"{out}: no sweep manifest.json")
        records = []
        for i, (v, name) in enumerate(zip(man["values"], man["files"])):
            rec = _load_record(out / name) if name else None
            if rec is None:
                rec = dict.fromkeys(_RECORD_KEYS) | dict(
                    index=i, param=man["param"], value=v, task=man["task"], status="failed",
                    error="not computed")
            records.append(rec)
        return cls(man["param"], list(man["values"]), records, man["task"], out)


# ================================================================================== sweeps
def _run_plans(plans: list[_Plan], spec, *, executor, scheduler, workers, progress,
               desc: str) -> None:
    """Run the pending points of all plans on one runner, filling the plans' records."""
    _check_runner_args(executor, scheduler, workers)
    pending = [(plan, p) for plan in plans for p in plan.pending]
    n_pending = len(pending)
    runner = _open_runner(executor, scheduler, workers, n_pending) if n_pending else \
        _Runner("serial", label="none (all resumed)")
    if runner.kind == "pool" and not isinstance(spec, str):
        try:
            pickle.dumps(spec)
        except Exception as exc:             # noqa: BLE001
            runner.close()
            raise TypeError("a task for a process pool must be picklable (a module-level "
                            f"function, not a lambda or a local function): {exc}") from exc
    total = sum(len(plan.values) for plan in plans)
    bar = _Progress(total, sum(len(plan.resumed) for plan in plans), desc, progress)

    def finish(plan: _Plan, p: _Point, outcome: dict) -> None:
        rec = plan.record(p, outcome)
        plan.records[p.index] = rec
        if p.path is not None:
            write_json(p.path, rec)
        bar.update(rec["status"])

    status = "aborted"
    parent = os.getpid()
    futures: dict = {}
    try:
        for plan in plans:
            plan.write_manifest("running", runner.label)
            for p in plan.points:                        # invalid values: failed at once
                if p.case is None:
                    host = socket.gethostname()
                    finish(plan, p, dict(status="failed", error=p.error, traceback=p.tb,
                                         seconds=0.0, started=_now(), finished=_now(),
                                         host=host, pid=parent))
        if runner.kind == "serial":
            with _limited_here():
                for plan, p in pending:
                    finish(plan, p, _run_point(spec, p.case, parent))
        else:
            if runner.kind == "dask":
                with contextlib.suppress(Exception):
                    runner.executor.run(pin_threads)
            env = _pinned_environ() if runner.kind == "pool" else contextlib.nullcontext()
            with env:
                for plan, p in pending:
                    futures[runner.submit(_run_point, spec, p.case, parent)] = (plan, p)
                for fut in _as_completed(list(futures)):
                    plan, p = futures.pop(fut)
                    try:
                        outcome = fut.result()
                    except Exception as exc:     # noqa: BLE001 - executor-level failure
                        outcome = dict(status="failed", error=_message(exc),
                                       traceback=_traceback(exc), finished=_now())
                    finish(plan, p, outcome)
        status = "complete"
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            status = "interrupted"
        for fut in futures:
            with contextlib.suppress(Exception):
                fut.cancel()
        runner.close(interrupted=True)
        raise
    else:
        runner.close()
    finally:
        bar.close()
        for plan in plans:
            with contextlib.suppress(Exception):
                plan.write_manifest(status, runner.label)


def _result(plan: _Plan) -> SweepResult:
    return SweepResult(plan.param, plan.values, plan.records, plan.task_name, plan.out,
                       sorted(plan.resumed))


def sweep(case: Case, param: str, values, *, task="compare", out=None, executor=None,
          scheduler=None, workers: int | None = None, progress: bool = True,
          resume: bool = True) -> SweepResult:
    """Run ``task`` on ``case.with_param(param, v)`` for each ``v`` in ``values``.

    Parameters
    ----------
    case : Case, the base case.
    param : a case key (e.g. ``"nu_F"``) or a δ key (``delta_tau, delta_b, delta_h, delta_E,
        delta_nu``).
    values : sequence of numbers.
    task : ``"compare"`` (default), ``"shell"``, ``"two-body"``, ``"module:function"`` or a
        picklable callable ``f(case) -> dict | Result``.
    out : directory for ``manifest.json`` and one ``case_<i>_<param>=<v>.json`` per case, or
        None (no files).
    executor : None (a local process pool), ``"serial"`` or an object with ``submit`` (a
        ``concurrent.futures.Executor``, a ``distributed.Client``).
    scheduler : address of a Dask scheduler, e.g. ``"tcp://host:8786"``.
    workers : size of the default process pool (default ``os.cpu_count()``); 1 = serial.
    progress : show a progress bar on stderr.
    resume : load the cases already computed in ``out`` (status "ok", same case and task).

    Returns
    -------
    SweepResult. Failed cases are recorded, not raised; KeyboardInterrupt is re-raised after
    cancelling the pending cases.
    """
    name, spec = resolve_task(task)
    plan = _make_plan(case, param, values, name, out, resume)
    _run_plans([plan], spec, executor=executor, scheduler=scheduler, workers=workers,
               progress=progress, desc=f"sweep {param}")
    return _result(plan)


def sweep_many(case: Case, sweeps: Mapping[str, Iterable], *, task="compare", out=None,
               executor=None, scheduler=None, workers: int | None = None,
               progress: bool = True, resume: bool = True) -> dict[str, SweepResult]:
    """Several sweeps of the same base case, e.g. ``sweep_many(case, paper_sweeps(case))``,
    sharing one executor: all cases are submitted at once (no idle workers between sweeps).
    Files go to ``out/<param>/``. Returns ``{param: SweepResult}`` in the order of ``sweeps``.
    The other arguments are those of :func:`sweep`."""
    if not isinstance(sweeps, Mapping) or not sweeps:
        raise TypeError("sweeps must be a non-empty mapping {param: values}")
    name, spec = resolve_task(task)
    root = None if out is None else Path(out)
    plans = [_make_plan(case, param, values, name, None if root is None else root / param,
                        resume) for param, values in sweeps.items()]
    _run_plans(plans, spec, executor=executor, scheduler=scheduler, workers=workers,
               progress=progress, desc=f"{len(plans)} sweeps")
    return {plan.param: _result(plan) for plan in plans}


# ===================================================================== the paper's sweeps
def _valid(case: Case, param: str, values) -> list:
    out = []
    for v in values:
        try:
            case.with_param(param, v)
        except ParameterError:
            continue
        out.append(v)
    return out


def paper_sweeps(case: Case | None = None) -> dict[str, list]:
    """The parameter lists of the paper's Figs. 6-11 around ``case`` (default the paper's case),
    each with the base value and at least 8 values:

    * ``nu_F``: 9 values log-spaced from 0.1 to 10 (``np.logspace(-1, 1, 9)``);
    * ``delta_tau`` = tau_max / tau_0: 1, 1.25, ..., 4 (13 values);
    * ``delta_h`` = h / L: 2^(-5 + k/3), k = 0..9, from 1/32 to 1/4 (10 values, the powers of
      two exact);
    * ``delta_E`` = E / E_bar: 2^(k/2), k = 0..12, from 1 to 64 (13 values);
    * ``delta_nu`` = nu / nu_bar: 11 values from 0.4 to 1.9 (nu = 0.1 ... 0.475 for
      nu_bar = 0.25; the top end is lowered to keep nu <= 0.95 * 0.5 for a larger nu_bar);
    * ``delta_b`` = b / a: 9 values across :func:`~shellfriction.geometry.valid_b_range`
      (sqrt(aL) < b < a^2 / L) with a margin of 6 % at the bottom and 5 % at the top (0.75 ... 1.9
      for a = 2, L = 1), plus 1 (the base circle).

    The case-dependent lists (delta_nu, delta_b) keep only values that ``case.with_param``
    accepts (the diffeomorphism and Condition 1 with ``case.condition_1_tol``)."""
    case = Case() if case is None else case
    sweeps = {
        "nu_F": [float(v) for v in np.logspace(-1, 1, 9)],
        "delta_tau": [1 + 0.25 * k for k in range(13)],
        "delta_h": [2.0 ** -5 * 2.0 ** (k / 3) for k in range(10)],
        "delta_E": [2.0 ** (k / 2) for k in range(13)],
    }
    nu_hi = 1.9 if case.nu_bar <= 0 else min(1.9, 0.95 * 0.5 / case.nu_bar)
    sweeps["delta_nu"] = _valid(case, "delta_nu",
                                [round(float(v), 6) for v in np.linspace(0.4, nu_hi, 11)])
    lo, hi = valid_b_range(case.a, case.L)
    r_lo = math.ceil(round(lo / case.a * 1.06 * 100, 9)) / 100
    r_hi = math.floor(round(hi / case.a * 0.95 * 100, 9)) / 100
    b = {round(float(v), 6) for v in np.linspace(r_lo, r_hi, 9)}
    if r_lo < 1 < r_hi:
        b.add(1.0)
    sweeps["delta_b"] = _valid(case, "delta_b", sorted(b))
    return sweeps


#: :func:`paper_sweeps` of the paper's case
PAPER_SWEEPS = paper_sweeps()
