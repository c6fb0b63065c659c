"""Parameter sweeps: one case per value of one parameter, run in parallel, one JSON file per case.

:func:`sweep` runs ``case.with_param(param, v)`` for every ``v`` in ``values`` through a task
(``"compare"``, ``"shell"``, ``"two-body"`` or any picklable module-level callable) on any
executor with the :class:`concurrent.futures.Executor` interface:

* default: a local :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` (default
  ``os.cpu_count()``) processes (see :mod:`shellfriction.workers`: start method, BLAS threads,
  workers that die with their parent, scripts without a main guard);
* ``workers=1`` or ``executor="serial"``: in this process, in order (debugging, benchmarks);
* ``executor=``: any object whose ``submit(fn, *args)`` returns futures, e.g. a
  ``ThreadPoolExecutor``, a ``ProcessPoolExecutor`` of your own (see :func:`process_pool`) or a
  ``distributed.Client`` (its futures are waited on with ``distributed.as_completed``);
* ``scheduler="tcp://host:port"``: a ``distributed.Client`` to that scheduler, created and closed
  by the sweep (needs ``shellfriction[dask]``).

The worker receives the plain dict ``case.to_dict()``, rebuilds the case with
:meth:`Case.from_dict`, runs the task, calls ``.summary()`` on a :class:`Result` and returns a
JSON-able dict (numpy types converted, NaN/inf -> None). Every exception of the task (including
:class:`~shellfriction.errors.SolverError`) makes that case ``"failed"`` with its message; the
other cases still run. A value that ``with_param`` refuses
(:class:`~shellfriction.errors.ParameterError`) is recorded as failed without being submitted.

What a sweep with ``out`` guarantees:

* **one writer**: the directory is locked for the whole run (:class:`~shellfriction.dirlock.
  DirLock`, the file ``sweep.lock`` naming pid, host and start time); a second sweep on it, in
  this or another process, gets :class:`~shellfriction.dirlock.LockedError` naming the holder.
  A lock left by a process that was killed is taken over, with a warning;
* **one sweep per directory**: the manifest keeps a fingerprint of the base case, the parameter
  and the task; a directory that holds another sweep is refused
  (:class:`SweepConflictError`), the same sweep is resumed (finished cases are not recomputed;
  the list of values may change);
* **nothing passes for a success**: the manifest's ``status`` is "complete" only when every case
  was attempted (``n_failed`` counts the failed ones, ``failed_files`` names their files); a
  process pool that breaks (a worker killed, e.g. out of memory) makes the sweep "failed" and
  raises :class:`SweepError`; SIGINT, SIGTERM and SIGHUP stop the workers, mark the manifest
  "interrupted" and re-raise (KeyboardInterrupt, or :class:`~shellfriction.workers.Interrupted`,
  a SystemExit with status 128 + signum); after a SIGKILL, :func:`sweep_status` and the next
  run report the stale "running" manifest as "interrupted";
* **the summary follows the files**: at the end (also after a failure or an interruption)
  ``table.csv`` is rewritten from the case files; the plot ``sweep_<param>.png/.pdf`` too when
  asked for (``plot=True``) or already there (``plot=None``).

Files (``out`` = a directory, created if needed), all written atomically by the parent process:

* ``manifest.json`` at the start: ``param``, ``values``, ``task``, ``base_case``,
  ``fingerprint``, ``files``, the executor, ``pid``, ``host``, ``status`` "running"; rewritten
  at the end with ``status`` "complete", "interrupted" or "failed" (with ``error``) and the
  counts ``n_ok``, ``n_failed``, ``n_resumed``, ``failed_files``.
* ``case_<index:03d>_<param>=<value>.json`` (value formatted ``%.6g``) as each case finishes:
  ``index, param, value, task, case`` (the case dict, None for an invalid value), ``status``
  ("ok" | "failed"), ``result``, ``error`` ("Type: message" or None), ``traceback`` (the last
  lines, or None), ``seconds`` (task wall time), ``started``, ``finished`` (UTC ISO 8601),
  ``host``, ``pid``.
* ``table.csv`` (:meth:`SweepResult.to_csv`) and, when plotted, ``sweep_<param>.png/.pdf``.

``resume=True`` loads instead of recomputing every case whose file has status "ok", the same
case dict and the same task name; failed cases are retried.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import functools
import hashlib
import io as _stdio
import json
import logging
import math
import numbers
import os
import pickle
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .config import DELTA_KEYS, KEYS, Case
from .dirlock import DirLock, LockedError, describe, is_locked
from .errors import ParameterError, ShellFrictionError
from .geometry import valid_b_range
from .io import _to_jsonable, atomic_write_text, package_version, write_json
from .workers import (GUARD_HINT, PIN_ENV, START_METHOD, Interrupted, Progress, Runner,
                      SweepSetupError, _load, _message, _now, _run_point, _traceback,
                      as_completed, check_main_guard, check_runner_args, in_worker_bootstrap,
                      interruptible, launching_without_main, limited_here, needs_main,
                      open_runner, pin_threads, pinned_environ, process_pool)

__all__ = ["TASKS", "PIN_ENV", "START_METHOD", "PAPER_SWEEPS", "SweepResult", "SweepError",
           "SweepConflictError", "LockedError", "Interrupted", "sweep", "sweep_many",
           "sweep_status", "paper_sweeps", "pin_threads", "process_pool", "resolve_task"]

log = logging.getLogger("shellfriction.sweep")

#: registered tasks: name -> "module:function", imported lazily (in the worker, and once in the
#: parent to report a missing module early). A Result is turned into ``result.summary()``.
TASKS = {
    "compare": "shellfriction.compare:compare_summary",
    "shell": "shellfriction.shell_model:solve",
    "two-body": "shellfriction.two_body:solve",
}

#: parameters plotted on a logarithmic axis (unless :mod:`shellfriction.plot` says otherwise)
LOG_PARAMS = ("nu_F", "delta_h", "delta_E")

_RECORD_KEYS = ("index", "param", "value", "task", "case", "status", "result", "error",
                "traceback", "seconds", "started", "finished", "host", "pid")
MANIFEST, TABLE = "manifest.json", "table.csv"


class SweepError(ShellFrictionError, RuntimeError):
    """A sweep could not run all its cases (e.g. its process pool broke). The finished cases
    are kept in the directory; the manifest says "failed" with this message."""


class SweepConflictError(ShellFrictionError, ValueError):
    """The output directory holds another sweep (other base case, parameter or task) or a
    ``manifest.json`` that is not a sweep's."""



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


# ======================================================================== the sweep plan
@dataclass
class _Point:
    index: int
    value: object
    case: dict | None                     # JSON-normalised case dict; None: invalid value
    path: Path | None
    error: str | None = None              # the with_param error of an invalid value
    tb: str | None = None


def fingerprint(base_case: Mapping, param: str, task: str) -> str:
    """What makes two runs the same sweep: a hash of the base case dict, the parameter and the
    task name (not the values, which may change between runs)."""
    text = json.dumps({"base_case": _jsonable(dict(base_case)), "param": param, "task": task},
                      sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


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
    status: str = "new"
    error: str | None = None
    started: str = field(default_factory=lambda: _now())
    lock: DirLock | None = None

    @property
    def manifest_path(self) -> Path | None:
        return None if self.out is None else self.out / MANIFEST

    @property
    def fingerprint(self) -> str:
        return fingerprint(self.base.to_dict(), self.param, self.task_name)

    def record(self, p: _Point, outcome: dict) -> dict:
        rec = dict(index=p.index, param=self.param, value=p.value, task=self.task_name,
                   case=p.case)
        rec.update({k: outcome.get(k) for k in _RECORD_KEYS if k not in rec})
        return rec

    def manifest(self, executor: str) -> dict:
        done = [r for r in self.records if r is not None]
        failed = [p.path.name for p, r in zip(self.points, self.records)
                  if r is not None and r["status"] != "ok" and p.path is not None]
        return dict(kind="shellfriction-sweep", version=package_version(), status=self.status,
                    error=self.error, param=self.param, values=self.values,
                    task=self.task_name, base_case=self.base.to_dict(),
                    fingerprint=self.fingerprint, n=len(self.values),
                    files=[None if p.path is None else p.path.name for p in self.points],
                    executor=executor, pid=os.getpid(), host=socket.gethostname(),
                    started=self.started, updated=_now(),
                    n_ok=sum(r["status"] == "ok" for r in done),
                    n_failed=sum(r["status"] != "ok" for r in done),
                    n_resumed=len(self.resumed), failed_files=failed)

    def write_manifest(self, executor: str) -> None:
        if self.out is not None:
            write_json(self.manifest_path, self.manifest(executor))


def _make_plan(case: Case, param: str, values, task_name: str, out) -> _Plan:
    """The points of one sweep (no file is touched)."""
    if not isinstance(case, Case):
        raise TypeError(f"case must be a shellfriction.config.Case, got {type(case).__name__}")
    _check_param(param)
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TypeError(f"values must be a sequence of numbers, got {values!r}")
    values = [_clean_value(v) for v in values]
    out = None if out is None else Path(out)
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
    return plan


def _check_out(out: Path) -> None:
    """Create the directory ``out``; a ParameterError if it is a file or cannot be created."""
    if out.exists() and not out.is_dir():
        raise ParameterError("out", str(out), "a directory", "it is an existing file")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError("out", str(out), "a directory that can be created",
                             f"{type(exc).__name__}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ParameterError("out", str(out), "a writable directory", "permission denied")


def _differences(old: dict, plan: _Plan) -> str:
    """What differs between the sweep in a manifest and ``plan``, in words."""
    diffs = []
    if old.get("param") != plan.param:
        diffs.append(f"parameter {old.get('param')!r} there, {plan.param!r} here")
    if old.get("task") != plan.task_name:
        diffs.append(f"task {old.get('task')!r} there, {plan.task_name!r} here")
    there, here = old.get("base_case") or {}, _jsonable(plan.base.to_dict())
    if isinstance(there, dict):
        keys = [k for k in here if _jsonable(there.get(k)) != here[k]]
        keys += [k for k in there if k not in here]
        if keys:
            shown = ", ".join(f"{k} = {there.get(k)!r} there, {here.get(k)!r} here"
                              for k in keys[:4])
            diffs.append("base case: " + shown + (" ..." if len(keys) > 4 else ""))
    return "; ".join(diffs) or "another fingerprint"


def _check_manifest(plan: _Plan) -> None:
    """Refuse a directory that holds another sweep; report a stale "running" manifest."""
    path = plan.manifest_path
    if not path.exists():
        return
    man = _load_record(path)
    if man is None or man.get("kind") != "shellfriction-sweep":
        raise SweepConflictError(f"{plan.out} holds a {MANIFEST} that is not a shellfriction "
                                 "sweep manifest; choose another directory")
    old = man.get("fingerprint") or fingerprint(man.get("base_case") or {},
                                                man.get("param"), man.get("task"))
    if old != plan.fingerprint:
        raise SweepConflictError(
            f"{plan.out} holds another sweep ({_differences(man, plan)}); its files would be "
            "mixed with this one: choose another directory or remove that one")
    if man.get("status") == "running":       # we hold the lock: its writer is gone
        who = describe(plan.lock.stale) if plan.lock is not None and plan.lock.stale else \
            f"pid {man.get('pid', '?')} on host {man.get('host', '?')}"
        log.warning("%s: the previous run of this sweep (%s) did not finish: it was "
                    "interrupted; its finished cases are kept and resumed", plan.out, who)


def _resume(plan: _Plan, resume: bool) -> None:
    """Fill ``plan.records`` from the matching case files; list the points still to run."""
    for p in plan.points:
        if p.case is None:
            continue
        if resume and p.path is not None:
            old = _load_record(p.path)
            if (old is not None and old.get("status") == "ok" and old.get("case") == p.case
                    and old.get("task") == plan.task_name and old.get("param") == plan.param
                    and old.get("index") == p.index):
                plan.records[p.index] = old
                plan.resumed.append(p.index)
                continue
        plan.pending.append(p)


def _open_dir(plan: _Plan, resume: bool) -> None:
    """Create and lock the plan's directory, check its manifest, find the finished cases."""
    if plan.out is None:
        _resume(plan, resume)
        return
    _check_out(plan.out)
    lock = DirLock(plan.out, what="sweep")
    try:
        lock.acquire()
    except PermissionError as exc:
        raise ParameterError("out", str(plan.out), "a writable directory",
                             f"{type(exc).__name__}: {exc.strerror or exc}") from None
    plan.lock = lock
    try:
        _check_manifest(plan)
        _resume(plan, resume)
    except BaseException:
        _close_dir(plan)
        raise


def _close_dir(plan: _Plan) -> None:
    lock, plan.lock = plan.lock, None
    if lock is not None:
        lock.release()


def _load_record(path: Path) -> dict | None:
    try:
        with open(path, encoding="utf-8") as f:
            rec = json.load(f)
    except (OSError, ValueError, RecursionError):
        return None
    return rec if isinstance(rec, dict) else None


def sweep_status(out) -> str | None:
    """The status of the sweep in directory ``out`` (None if it holds none): the manifest's
    "running", "complete", "interrupted" or "failed", except that a "running" manifest whose
    writer no longer holds the directory's lock (it was killed) reads "interrupted"."""
    man = _load_record(Path(out) / MANIFEST)
    if man is None or man.get("kind") != "shellfriction-sweep":
        return None
    status = man.get("status")
    if status == "running" and not is_locked(out):
        return "interrupted"
    return status


@dataclass
class SweepResult:
    """The outcome of one sweep. ``records`` are the per-case dicts (the JSON files' content),
    in the order of ``values``; ``resumed`` the indices loaded from existing files; ``status``
    the manifest's status ("complete", "interrupted", ...; see :func:`sweep_status`)."""

    param: str
    values: list
    records: list
    task: str = ""
    out: Path | None = None
    resumed: list = field(default_factory=list)
    status: str = ""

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
        man = _load_record(out / MANIFEST)
        if man is None or man.get("kind") != "shellfriction-sweep":
            raise ValueError(f"{out}: no sweep manifest.json")
        records = []
        for i, (v, name) in enumerate(zip(man["values"], man["files"])):
            safe = isinstance(name, str) and Path(name).name == name and \
                name.startswith("case_") and name.endswith(".json")
            rec = _load_record(out / name) if safe else None
            if rec is None:
                rec = dict.fromkeys(_RECORD_KEYS) | dict(
                    index=i, param=man["param"], value=v, task=man["task"], status="failed",
                    error="not computed")
            records.append(rec)
        return cls(man["param"], list(man["values"]), records, man["task"], out,
                   status=sweep_status(out) or "")




# ================================================================================== sweeps
def _uses_pool(executor, scheduler, workers) -> bool:
    """Whether the cases will run in a local process pool."""
    if scheduler is not None or isinstance(executor, str):
        return False
    if executor is None:
        return workers != 1
    return isinstance(executor, cf.ProcessPoolExecutor)


def _check_spec(spec, pool: bool) -> None:
    if not pool:
        return
    if not isinstance(spec, str):
        try:
            pickle.dumps(spec)
        except Exception as exc:             # noqa: BLE001
            raise TypeError("a task for a process pool must be picklable (a module-level "
                            f"function, not a lambda or a local function): {exc}") from exc
    check_main_guard(spec)


def _pool_death(procs: list) -> str:
    """Why a process pool broke, from its workers' exit codes (the SIGTERM that the pool sends
    to the other workers once it is broken is not the cause, unless it is all there is)."""
    import signal

    codes = set()
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(1)
        code = getattr(proc, "exitcode", None)
        if code is not None and code != 0:
            codes.add(code)
    if len(codes) > 1:
        codes.discard(-signal.SIGTERM)
    if not codes:
        return "a worker process ended abruptly"
    parts = []
    for code in sorted(codes):
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            parts.append(f"killed by {name}" + (" (out of memory?)" if name == "SIGKILL"
                                                 else ""))
        else:
            parts.append(f"ended with exit status {code}")
    return "a worker process was " + " / ".join(parts) if all(c < 0 for c in codes) else \
        "a worker process " + " / ".join(parts).replace("killed", "was killed")


def _run_plans(plans: list[_Plan], spec, guard, *, executor, scheduler, workers, progress,
               desc: str, check_memory: bool) -> None:
    """Run the pending points of all plans on one runner, filling the plans' records and
    statuses (the manifests are rewritten at the end, whatever happens). Raises SweepError if
    the process pool broke; re-raises KeyboardInterrupt / Interrupted / any other error."""
    pending = [(plan, p) for plan in plans for p in plan.pending]
    runner = open_runner(executor, scheduler, workers, len(pending)) if pending else \
        Runner("serial", label="none (all resumed)")
    total = sum(len(plan.values) for plan in plans)
    bar = Progress(total, sum(len(plan.resumed) for plan in plans), desc, progress)

    def finish(plan: _Plan, p: _Point, outcome: dict) -> None:
        rec = plan.record(p, outcome)
        with guard.critical():
            plan.records[p.index] = rec
            if p.path is not None:
                write_json(p.path, rec)
        bar.update(rec["status"])

    parent = os.getpid()
    futures: dict = {}
    broken: list = []
    procs: list = []
    try:
        for plan in plans:
            plan.status = "running"
            with guard.critical():
                plan.write_manifest(runner.label)
            for p in plan.points:                        # invalid values: failed at once
                if p.case is None:
                    finish(plan, p, dict(status="failed", error=p.error, traceback=p.tb,
                                         seconds=0.0, started=_now(), finished=_now(),
                                         host=socket.gethostname(), pid=parent))
        if runner.kind == "serial":
            with limited_here():
                for plan, p in pending:
                    finish(plan, p, _run_point(spec, p.case, parent, check_memory))
        else:
            if runner.kind == "dask":
                with contextlib.suppress(Exception):
                    runner.executor.run(pin_threads)
            pool = runner.kind == "pool"
            with pinned_environ() if pool else contextlib.nullcontext(), \
                    launching_without_main(pool and not needs_main(spec)):
                for plan, p in pending:
                    fut = runner.submit(_run_point, spec, p.case, parent, check_memory)
                    futures[fut] = (plan, p)
                procs = runner.processes()
                for fut in as_completed(list(futures)):
                    plan, p = futures.pop(fut)
                    try:
                        outcome = fut.result()
                    except cf.process.BrokenProcessPool as exc:
                        broken.append((plan, p, exc))
                        continue
                    except Exception as exc:     # noqa: BLE001 - executor-level failure
                        outcome = dict(status="failed", error=_message(exc),
                                       traceback=_traceback(exc), finished=_now())
                    finish(plan, p, outcome)
        if broken:
            n_done = sum(r is not None for plan in plans for r in plan.records)
            why = _pool_death(procs or runner.processes())
            where = ", ".join(sorted({str(plan.out) for plan in plans if plan.out})) or \
                "memory (no out= directory)"
            msg = (f"the process pool broke: {why}; {len(broken)} of {total} cases were not "
                   f"computed, the {n_done} finished ones are kept in {where}; run the "
                   "sweep again to compute the rest")
            if needs_main(spec):
                msg += f" (if this is a script: {GUARD_HINT})"
            for plan in plans:
                plan.status, plan.error = "failed", msg
            raise SweepError(msg)
        for plan in plans:
            plan.status = "complete"
    except BaseException as exc:
        guard.stopping = True
        interrupted = isinstance(exc, (KeyboardInterrupt, Interrupted))
        for plan in plans:
            if plan.status != "failed":
                plan.status = "interrupted" if interrupted else "failed"
                plan.error = str(exc) if not interrupted else \
                    ("interrupted by SIGINT" if isinstance(exc, KeyboardInterrupt) else str(exc))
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
            with contextlib.suppress(Exception), guard.critical():
                plan.write_manifest(runner.label)


def _plot(res: "SweepResult", out: Path) -> list:
    from . import plot

    logs = getattr(plot, "LOG_PARAMS", LOG_PARAMS)
    return plot.plot_sweep(res.table(), out / f"sweep_{res.param}", res.param,
                           log=res.param in logs)


def _write_outputs(plan: _Plan, plot, guard) -> None:
    """``table.csv`` (and the plot) rewritten from the case files of ``plan.out``."""
    if plan.out is None:
        return
    try:
        res = SweepResult.from_dir(plan.out)
    except (ValueError, KeyError, TypeError) as exc:   # pragma: no cover - a manifest we wrote
        log.warning("%s: cannot read the sweep back: %s", plan.out, exc)
        return
    with guard.critical():
        res.to_csv(plan.out / TABLE)
    exists = (plan.out / f"sweep_{plan.param}.png").exists()
    if plan.status == "complete" and (plot is True or (plot is None and exists)):
        _plot(res, plan.out)


def _result(plan: _Plan) -> SweepResult:
    return SweepResult(plan.param, plan.values, plan.records, plan.task_name, plan.out,
                       sorted(plan.resumed), plan.status)


def _check_not_in_worker() -> None:
    if in_worker_bootstrap():
        raise SweepSetupError("shellfriction.sweep was called while a worker process was "
                              f"importing the main module: {GUARD_HINT}")


#: the models a registered task solves (for the memory check)
_TASK_MODELS = {"compare": ("shell", "two-body"), "shell": ("shell",),
                "two-body": ("two-body",)}


def _check_memory(plans: list[_Plan], task_name: str, concurrent: int) -> None:
    """Refuse (ResourceError, before anything is written) a sweep whose largest case, times
    the cases run at once on this machine, needs more memory than it has. Only for the
    registered tasks (what a callable allocates is unknown)."""
    models = _TASK_MODELS.get(task_name)
    if not models:
        return
    try:
        from .resources import check_memory
    except ImportError:                       # pragma: no cover - an older installation
        return
    seen = set()
    for plan in plans:
        for p in plan.points:
            if p.case is None:
                continue
            key = json.dumps(p.case, sort_keys=True)
            if key in seen:
                continue
            seen.add(key)
            case = Case.from_dict(p.case)
            for model in models:
                check_memory(case, model, concurrent=concurrent)


def _run(plans: list[_Plan], spec, *, executor, scheduler, workers, progress, resume,
         plot, desc: str, check_memory: bool) -> None:
    """Lock and check the directories, run, write the tables, unlock (whatever happens)."""
    check_runner_args(executor, scheduler, workers)
    pool = _uses_pool(executor, scheduler, workers)
    _check_spec(spec, pool)
    if check_memory and isinstance(spec, str) and (executor is None or pool):
        n = len([p for plan in plans for p in plan.points if p.case is not None])
        k = 1 if not pool else min(n, workers or os.cpu_count() or 1) if executor is None \
            else getattr(executor, "_max_workers", 1)
        _check_memory(plans, plans[0].task_name, max(k, 1))
    if plot not in (None, True, False):
        raise ParameterError("plot", plot, "True, False or None (rewrite an existing plot)")
    with interruptible() as guard:
        try:
            for plan in plans:
                _open_dir(plan, resume)
            try:
                _run_plans(plans, spec, guard, executor=executor, scheduler=scheduler,
                           workers=workers, progress=progress, desc=desc,
                           check_memory=check_memory)
            finally:
                for plan in plans:
                    with contextlib.suppress(Exception):
                        _write_outputs(plan, plot, guard)
        finally:
            for plan in plans:
                _close_dir(plan)


def sweep(case: Case, param: str, values, *, task="compare", out=None, executor=None,
          scheduler=None, workers: int | None = None, progress: bool = True,
          resume: bool = True, plot: bool | None = None,
          check_memory: bool = True) -> SweepResult:
    """Run ``task`` on ``case.with_param(param, v)`` for each ``v`` in ``values``.

    Parameters
    ----------
    case : Case, the base case.
    param : a case key (e.g. ``"nu_F"``) or a δ key (``delta_tau, delta_b, delta_h, delta_E,
        delta_nu``).
    values : sequence of numbers.
    task : ``"compare"`` (default), ``"shell"``, ``"two-body"``, ``"module:function"`` or a
        picklable callable ``f(case) -> dict | Result``.
    out : directory for ``manifest.json``, one ``case_<i>_<param>=<v>.json`` per case and
        ``table.csv``, or None (no files). Locked while the sweep runs; a directory holding
        another sweep is refused (:class:`SweepConflictError`).
    executor : None (a local process pool), ``"serial"`` or an object with ``submit`` (a
        ``concurrent.futures.Executor``, a ``distributed.Client``).
    scheduler : address of a Dask scheduler, e.g. ``"tcp://host:8786"``.
    workers : size of the default process pool (default ``os.cpu_count()``); 1 = serial.
    progress : show a progress bar on stderr.
    resume : load the cases already computed in ``out`` (status "ok", same case and task).
    plot : write ``sweep_<param>.png/.pdf`` in ``out`` (True), never (False), or rewrite it only
        if it is there already (None, the default), so that it never disagrees with the files.
    check_memory : before anything runs, refuse (:class:`~shellfriction.errors.ResourceError`)
        a sweep of a registered task whose largest case, times the cases run at once here
        (the pool's workers), needs more memory than this machine has
        (:func:`shellfriction.resources.check_memory`); False skips that and is passed on as
        ``check_memory=False`` to a task that takes the keyword.

    Returns
    -------
    SweepResult. Failed cases are recorded, not raised. Raises :class:`~shellfriction.dirlock.
    LockedError` (another writer), :class:`SweepConflictError` (another sweep in ``out``),
    :class:`SweepError` (the process pool broke; the finished cases are kept),
    KeyboardInterrupt or :class:`~shellfriction.workers.Interrupted` (SIGTERM / SIGHUP) after
    stopping the workers and marking the manifest "interrupted".
    """
    _check_not_in_worker()
    name, spec = resolve_task(task)
    plan = _make_plan(case, param, values, name, out)
    _run([plan], spec, executor=executor, scheduler=scheduler, workers=workers,
         progress=progress, resume=resume, plot=plot, desc=f"sweep {param}",
         check_memory=check_memory)
    return _result(plan)


def sweep_many(case: Case, sweeps: Mapping[str, Iterable], *, task="compare", out=None,
               executor=None, scheduler=None, workers: int | None = None,
               progress: bool = True, resume: bool = True, plot: bool | None = None,
               check_memory: bool = True) -> dict[str, SweepResult]:
    """Several sweeps of the same base case, e.g. ``sweep_many(case, paper_sweeps(case))``,
    sharing one executor: all cases are submitted at once (no idle workers between sweeps).
    Files go to ``out/<param>/`` (each directory locked and checked as by :func:`sweep`).
    Returns ``{param: SweepResult}`` in the order of ``sweeps``. The other arguments are those
    of :func:`sweep`."""
    _check_not_in_worker()
    if not isinstance(sweeps, Mapping) or not sweeps:
        raise TypeError("sweeps must be a non-empty mapping {param: values}")
    name, spec = resolve_task(task)
    root = None if out is None else Path(out)
    if root is not None and root.exists() and not root.is_dir():
        raise ParameterError("out", str(root), "a directory", "it is an existing file")
    plans = [_make_plan(case, param, values, name, None if root is None else root / param)
             for param, values in sweeps.items()]
    _run(plans, spec, executor=executor, scheduler=scheduler, workers=workers,
         progress=progress, resume=resume, plot=plot, desc=f"{len(plans)} sweeps",
         check_memory=check_memory)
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
