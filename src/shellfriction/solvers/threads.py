"""The BLAS threads of a solve: every model's solve runs inside :func:`blas_limit`, so that the
Python API and the command line run alike, also while other processes load the cores (on small
machines oversubscribed BLAS threads made the dense contact-face work 5-40x slower; see
benchmarks/). The limit is threadpoolctl's and is lifted again when the solve returns.

The number is ``SHELLFRICTION_BLAS_THREADS``: an integer, or ``auto`` (the default). ``auto``
gives one thread to a solve whose largest dense block has fewer than :data:`AUTO_MIN_DENSE`
unknowns (there one thread is as fast, and every small solve of a sweep or a test stays
single-threaded), and to a larger one the cores that are idle as it starts: the CPUs this
process may run on less the threads of other processes running at that moment (the
instantaneous count of ``/proc/loadavg`` less this process's own running threads, which may
include BLAS threads still spinning after a previous call; not the load average, which lags
by a minute and would count this process's own previous solve); one thread where that cannot
be read. A sweep's workers are pinned to one (:data:`~shellfriction.studies.tasks.PIN_ENV`).
"""

from __future__ import annotations

import contextlib
import os
import time

from ..errors import ParameterError

__all__ = ["BLAS_THREADS_ENV", "MAX_BLAS_THREADS", "AUTO_MIN_DENSE", "blas_threads",
           "idle_cpus", "blas_limit"]

#: the environment variable that sets the BLAS threads of a solve
BLAS_THREADS_ENV = "SHELLFRICTION_BLAS_THREADS"
#: the most BLAS threads it may ask for
MAX_BLAS_THREADS = 4096
#: the unknowns of a solve's largest dense block (Model A's contact face, Model B's interface)
#: from which ``auto`` may use more than one thread: 3D grids from about 21 x 81 (the README's
#: Performance section measures both sides of it)
AUTO_MIN_DENSE = 4096
#: how many looks at the running threads :func:`idle_cpus` takes (the least count counts)
SAMPLES = 5


def _running_here() -> int:
    """The threads of this process that are running now (state R in /proc/self/task, the
    caller among them; the BLAS threads of a previous call may still be spinning), at least 1."""
    n = 0
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:                                         # pragma: no cover - not Linux
        return 1
    for t in tasks:
        try:
            with open(f"/proc/self/task/{t}/stat") as f:
                n += f.read().rsplit(")", 1)[1].split()[0] == "R"
        except (OSError, IndexError):                       # the thread has ended
            continue
    return max(n, 1)


def idle_cpus() -> int:
    """The CPUs this process may run on (its affinity) less the threads of other processes
    running on the machine now (``/proc/loadavg``'s running count less this process's own
    running threads, the least of :data:`SAMPLES` looks 2 ms apart), at least 1; 1 where the
    count cannot be read."""
    try:
        ncpu = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):                       # pragma: no cover - not Linux
        ncpu = os.cpu_count() or 1
    others = []                                 # the least of a few looks counts: a process
    for k in range(SAMPLES):                    # that runs for a moment (a command) is not load
        if k:
            time.sleep(0.002)
        try:
            with open("/proc/loadavg") as f:
                running = int(f.read().split()[3].split("/")[0])
        except (OSError, ValueError, IndexError):           # pragma: no cover - not Linux
            return 1
        others.append(max(0, running - _running_here()))
    return max(1, min(ncpu, ncpu - min(others)))


def blas_threads(dense_size: int = 0) -> int:
    """The BLAS threads a solve may use.

    Parameters
    ----------
    dense_size : int
        The unknowns of the solve's largest dense block (for ``auto``).

    Returns
    -------
    int
        ``SHELLFRICTION_BLAS_THREADS`` as an integer, or for ``auto`` (the default) 1 below
        :data:`AUTO_MIN_DENSE` and :func:`idle_cpus` from it; ParameterError naming the
        variable for a value that is neither ``auto`` nor an integer in
        [1, :data:`MAX_BLAS_THREADS`].
    """
    text = os.environ.get(BLAS_THREADS_ENV, "auto")
    if text.strip().lower() == "auto":
        return 1 if dense_size < AUTO_MIN_DENSE else idle_cpus()
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_BLAS_THREADS:
        raise ParameterError(BLAS_THREADS_ENV, text, f"'auto' or an integer in [1, "
                             f"{MAX_BLAS_THREADS}] (environment variable)")
    return n


@contextlib.contextmanager
def blas_limit(dense_size: int = 0):
    """Run the block with at most :func:`blas_threads` (``dense_size``) BLAS threads (and the
    previous limits restored afterwards).

    Yields
    ------
    int
        The number of threads.
    """
    n = blas_threads(dense_size)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a declared dependency
        yield n
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield n
