"""Module-level tasks for tests/test_sweep.py. They must be importable by spawned worker
processes (a pool's workers get the parent's sys.path, which conftest.py extends by tests/; the
Dask fixture also puts tests/ on PYTHONPATH)."""

import os
import uuid
from pathlib import Path

from shellfriction.errors import SolverError
from shellfriction.models.model_a import solve

FAIL_AT = 0.5      # failing_task raises for nu_F == FAIL_AT


def failing_task(case):
    """Model A's summary, but a SolverError for nu_F == FAIL_AT."""
    if case.nu_F == FAIL_AT:
        raise SolverError(f"synthetic failure at nu_F = {case.nu_F}")
    return solve(case).summary()


def counting_task(marker_dir, case):
    """Write one marker file per call (use with functools.partial); return fake errors."""
    Path(marker_dir, f"call_{case.nu_F!r}_{os.getpid()}_{uuid.uuid4().hex}").touch()
    return {"nu_F": case.nu_F, "relative_error": {"u2": 1e-3 * case.nu_F, "u3": 2e-3}}


def env_task(case):
    """The BLAS thread variables as the worker sees them."""
    return {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                           "MKL_NUM_THREADS", "SHELLFRICTION_BLAS_THREADS")} \
        | {"pid": os.getpid()}


def interrupt_task(case):
    """Ctrl-C while running the case nu_F == 3."""
    if case.nu_F == 3:
        raise KeyboardInterrupt
    return {"nu_F": case.nu_F}


def fake_result(case):
    """A result with relative errors, without solving anything."""
    return {"nu_F": case.nu_F, "relative_error": {"u2": 1e-3 * case.nu_F, "u3": 2e-3}}


def sleepy_task(marker_dir, case):
    """Write ``pid_<pid>`` in ``marker_dir``; sleep a minute for nu_F > 1 (a case to interrupt)."""
    import time

    Path(marker_dir, f"pid_{os.getpid()}").touch()
    if case.nu_F > 1:
        time.sleep(60)
    return fake_result(case)


def crashing_task(case):
    """The worker process is killed (as by the out-of-memory killer) for nu_F == 2."""
    import signal
    import time

    if case.nu_F == 2:
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_result(case)


def memory_task(case, check_memory=True):
    """Reports the check_memory keyword it was given."""
    return {"check_memory": check_memory}
