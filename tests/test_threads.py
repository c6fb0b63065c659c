"""The BLAS threads of a solve (:mod:`shellfriction.solvers.threads`): ``auto`` by the size of
the dense block and the cores idle at the start, an integer as given, a bad value refused."""

from __future__ import annotations

import io

import pytest

from shellfriction import Case
from shellfriction.errors import ParameterError
from shellfriction.models.runtime import dense_size
from shellfriction.solvers import threads


def _machine(monkeypatch, cpus: int, running: int, here: int = 1):
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: set(range(cpus)))
    line = f"0.50 0.40 0.30 {running}/321 4242\n"
    monkeypatch.setattr(threads, "open", lambda *a, **k: io.StringIO(line), raising=False)
    monkeypatch.setattr(threads, "_running_here", lambda: here)


@pytest.mark.parametrize("cpus, running, here, idle",
                         [(2, 1, 1, 2), (2, 2, 1, 1), (2, 5, 1, 1), (8, 3, 1, 6), (1, 1, 1, 1),
                          # this process's own BLAS threads still spinning are not "others"
                          (2, 2, 2, 2), (4, 4, 3, 3)])
def test_idle_cpus_are_the_cpus_less_the_other_processes_running_threads(monkeypatch, cpus,
                                                                         running, here, idle):
    _machine(monkeypatch, cpus, running, here)
    assert threads.idle_cpus() == idle


def test_idle_cpus_on_this_machine_are_within_its_cpus():
    import os
    assert threads._running_here() >= 1
    assert 1 <= threads.idle_cpus() <= len(os.sched_getaffinity(0))


def test_auto_gives_small_solves_one_thread_and_large_ones_the_idle_cores(monkeypatch):
    _machine(monkeypatch, 4, 2)
    monkeypatch.delenv(threads.BLAS_THREADS_ENV, raising=False)
    assert threads.blas_threads() == 1
    assert threads.blas_threads(threads.AUTO_MIN_DENSE - 1) == 1
    assert threads.blas_threads(threads.AUTO_MIN_DENSE) == 3
    monkeypatch.setenv(threads.BLAS_THREADS_ENV, " Auto ")
    assert threads.blas_threads(10 ** 6) == 3
    monkeypatch.setenv(threads.BLAS_THREADS_ENV, "3")
    assert threads.blas_threads() == 3 and threads.blas_threads(10 ** 6) == 3
    with threads.blas_limit(10 ** 6) as n:
        assert n == 3


@pytest.mark.parametrize("text", ["abc", "0", "-2", "", "1.5", "4097"])
def test_a_bad_thread_count_is_refused_by_name(monkeypatch, text):
    monkeypatch.setenv(threads.BLAS_THREADS_ENV, text)
    with pytest.raises(ParameterError, match=threads.BLAS_THREADS_ENV):
        threads.blas_threads(10 ** 6)


def test_the_dense_size_is_the_contact_face_unknowns():
    assert dense_size(Case(N2=201, N3=41)) == 2 * 201
    assert dense_size(Case(dim=3, N1=21, N2=81, N3=21)) == 3 * 21 * 81
    # the README's 17 x 65 x 17 benchmark stays on one thread, 21 x 81 x 21 and larger may not
    assert dense_size(Case(dim=3, N1=17, N2=65, N3=17)) < threads.AUTO_MIN_DENSE
    assert dense_size(Case(dim=3, N1=21, N2=81, N3=21)) >= threads.AUTO_MIN_DENSE


@pytest.mark.parametrize("model", ["shell", "two-body"])
def test_a_solve_records_the_threads_it_ran_with(monkeypatch, model):
    from shellfriction import solve
    monkeypatch.setenv(threads.BLAS_THREADS_ENV, "2")
    assert solve(Case(N2=21, N3=7), model=model).extra["blas_threads"] == 2
    monkeypatch.delenv(threads.BLAS_THREADS_ENV)
    assert solve(Case(N2=21, N3=7), model=model).extra["blas_threads"] == 1     # auto, small


def test_a_process_running_for_a_moment_is_not_load(monkeypatch):
    """The least of the looks counts: one look that sees another process running leaves the
    second core to the solve."""
    monkeypatch.setattr(threads.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(threads, "_running_here", lambda: 1)
    looks = iter(["0 0 0 2/99 1\n"] + ["0 0 0 1/99 1\n"] * 10)
    monkeypatch.setattr(threads, "open", lambda *a, **k: io.StringIO(next(looks)), raising=False)
    assert threads.idle_cpus() == 2
