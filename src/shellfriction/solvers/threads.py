"""The BLAS threads of a solve: every model's solve runs inside :func:`blas_limit`, so that the
Python API and the command line run alike, also while other processes load the cores (on small
machines oversubscribed BLAS threads made the dense contact-face work 5-40x slower; see
benchmarks/). The number is ``SHELLFRICTION_BLAS_THREADS`` (default 1); the limit is
threadpoolctl's and is lifted again when the solve returns."""

from __future__ import annotations

import contextlib
import os

from ..errors import ParameterError

__all__ = ["BLAS_THREADS_ENV", "MAX_BLAS_THREADS", "blas_threads", "blas_limit"]

#: the environment variable that sets the BLAS threads of a solve
BLAS_THREADS_ENV = "SHELLFRICTION_BLAS_THREADS"
#: the most BLAS threads it may ask for
MAX_BLAS_THREADS = 4096


def blas_threads() -> int:
    """The BLAS threads a solve may use.

    Returns
    -------
    int
        ``SHELLFRICTION_BLAS_THREADS`` (default 1); ParameterError naming the variable for a
        value that is not an integer in [1, :data:`MAX_BLAS_THREADS`].
    """
    text = os.environ.get(BLAS_THREADS_ENV, "1")
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_BLAS_THREADS:
        raise ParameterError(BLAS_THREADS_ENV, text, f"an integer in [1, {MAX_BLAS_THREADS}] "
                             "(environment variable)")
    return n


@contextlib.contextmanager
def blas_limit():
    """Run the block with at most :func:`blas_threads` BLAS threads (and the previous limits
    restored afterwards).

    Yields
    ------
    int
        The number of threads.
    """
    n = blas_threads()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a declared dependency
        yield n
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield n
