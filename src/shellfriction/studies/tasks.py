"""What runs in a worker (used by :mod:`shellfriction.studies.sweep`): the registered tasks,
how a task is named and loaded, and :func:`run_point`, the function every executor runs for one
case, which returns the case's outcome (it never raises, so one case cannot stop the others).

Every process that computes cases has one BLAS / OpenMP thread (:data:`PIN_ENV`,
:func:`pin_threads`): N single-threaded processes, not N processes times N BLAS threads (the
oversubscription slows the many small LAPACK calls down). The default process pool sets the
variables before its workers import anything (:mod:`shellfriction.studies.executors`); in any other
process (a pool of your own, a Dask worker) :func:`run_point` pins the threads on its first call.
"""

from __future__ import annotations

import datetime
import functools
import importlib
import inspect
import os
import socket
import time
import traceback
import warnings
from typing import Callable

from ..config.case import Case
from ..results.files import to_jsonable

__all__ = ["TASKS", "PIN_ENV", "resolve_task", "load_task", "accepts", "pin_threads",
           "utc_now", "error_message", "short_traceback", "run_point"]

#: registered tasks: name -> "module:function", imported lazily (in the worker, and once in the
#: parent to report a missing module early). A Result is turned into ``result.summary()``.
TASKS = {
    "compare": "shellfriction.models.compare:compare_summary",
    "shell": "shellfriction.models.model_a:solve",
    "two-body": "shellfriction.models.model_b.solver:solve",
}

#: environment of every worker process: one BLAS / OpenMP thread per process
PIN_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "SHELLFRICTION_BLAS_THREADS": "1"}

_TB_LINES = 30
_PINNED = False


# ================================================================================== tasks
def resolve_task(task) -> tuple[str, object]:
    """The name and the spec of a task; the function is imported here once, so that a missing
    module fails before any case runs.

    Parameters
    ----------
    task : str or callable
        A registered name (:data:`TASKS`), a ``"module:function"`` string or a callable.

    Returns
    -------
    (str, str or callable)
        The name that the manifest and the case files record, and what the worker gets: the
        import string, or the callable itself.
    """
    if isinstance(task, str):
        spec = TASKS.get(task, task)
        if ":" not in spec:
            raise ValueError(f"unknown task {task!r}: one of {', '.join(TASKS)} or "
                             "'module:function' or a callable")
        try:
            fn = load_task(spec)
        except (ImportError, AttributeError) as exc:
            raise ImportError(f"task {task!r} ({spec}) cannot be imported: {exc}") from exc
        if not callable(fn):
            raise TypeError(f"task {task!r} ({spec}) is not callable")
        return task, spec
    if callable(task):
        return _callable_name(task), task
    raise TypeError(f"task must be a name, 'module:function' or a callable, got {task!r}")


def _callable_name(fn) -> str:
    """``"module:qualified.name"`` of a callable; ``partial(name, args...)`` of a partial."""
    if isinstance(fn, functools.partial):
        args = ", ".join([repr(a) for a in fn.args] +
                         [f"{k}={v!r}" for k, v in sorted(fn.keywords.items())])
        return f"partial({_callable_name(fn.func)}, {args})"
    mod = getattr(fn, "__module__", None) or type(fn).__module__
    name = getattr(fn, "__qualname__", None) or type(fn).__qualname__
    return f"{mod}:{name}"


def load_task(spec: str) -> Callable:
    """The object named by ``spec`` = ``"package.module:qualified.name"`` (imported here).

    Parameters
    ----------
    spec : str
        Module and attribute path, separated by a colon.

    Returns
    -------
    object
        The attribute, usually a function.
    """
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"task {spec!r}: expected 'module:function'")
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


# ============================================================================= the worker
def pin_threads() -> None:
    """Pin this process to one BLAS / OpenMP thread: set :data:`PIN_ENV` in ``os.environ`` (for
    libraries loaded later and for child processes) and, when ``threadpoolctl`` is installed,
    limit the thread pools of the libraries already loaded.

    Returns
    -------
    None
    """
    global _PINNED
    os.environ.update(PIN_ENV)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        pass
    else:
        threadpool_limits(limits=1)
    _PINNED = True


def utc_now() -> str:
    """The current UTC time, the case files' time stamps.

    Returns
    -------
    str
        ISO 8601 to the millisecond, e.g. ``"2026-01-01T12:00:00.000+00:00"``.
    """
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def error_message(exc: BaseException) -> str:
    """The ``error`` of a failed case.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        ``"Type: message"``.
    """
    return f"{type(exc).__name__}: {exc}"


def short_traceback(exc: BaseException) -> str:
    """The ``traceback`` of a failed case.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        The last 30 lines of ``exc``'s formatted traceback.
    """
    lines = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).splitlines()
    return "\n".join(lines[-_TB_LINES:])


def accepts(fn, keyword: str) -> bool:
    """Whether ``fn`` takes the keyword argument ``keyword`` (or ``**kwargs``).

    Parameters
    ----------
    fn : callable
    keyword : str

    Returns
    -------
    bool
        False also when the signature cannot be inspected.
    """
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == keyword and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
               or p.kind == p.VAR_KEYWORD for p in params)


def run_point(spec, case_dict: dict, parent_pid: int, check_memory: bool = True) -> dict:
    """The worker function: rebuild the case, run the task, return the outcome.

    Never raises an Exception: a failure becomes ``status="failed"`` with its message and
    traceback, so that one case cannot stop the others. No warning is printed (a result keeps
    its own in its summary's "warnings").

    Parameters
    ----------
    spec : str or callable
        The task: ``"module:function"`` (imported here) or the callable itself.
    case_dict : dict
        ``Case.to_dict()`` of the case.
    parent_pid : int
        The pid of the sweep's process; in any other process the BLAS threads are pinned once.
    check_memory : bool
        ``False`` is passed on as ``check_memory=False`` to a task that takes that keyword.

    Returns
    -------
    dict
        ``status`` ("ok" or "failed"), ``result`` (JSON-able: a Result becomes its
        ``summary()``, NaN and infinities None), ``error``, ``traceback``, ``seconds``,
        ``started``, ``finished``, ``host``, ``pid``.
    """
    if os.getpid() != parent_pid and not _PINNED:
        pin_threads()                        # another process (e.g. a Dask worker)
    started, t0 = utc_now(), time.perf_counter()
    result = error = tb = None
    try:
        fn = load_task(spec) if isinstance(spec, str) else spec
        kw = {} if check_memory or not accepts(fn, "check_memory") else {"check_memory": False}
        with warnings.catch_warnings():      # a Result keeps its warnings (its "warnings"):
            warnings.simplefilter("ignore")  # none is printed by a worker
            out = fn(Case.from_dict(case_dict), **kw)
        summary = getattr(out, "summary", None)
        if callable(summary):
            out = summary()
        result = to_jsonable(out, nonfinite="null")
        status = "ok"
    except Exception as exc:                 # noqa: BLE001 - every failure is recorded
        status, error, tb = "failed", error_message(exc), short_traceback(exc)
    return dict(status=status, result=result, error=error, traceback=tb,
                seconds=time.perf_counter() - t0, started=started, finished=utc_now(),
                host=socket.gethostname(), pid=os.getpid())
