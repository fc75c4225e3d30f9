"""One way to spread work over processes, for every study, command and training.

:func:`run_tasks` calls a module-level function on every task and returns the results in the
tasks' order. With ``jobs`` above 1 the tasks go to a pool of *fresh* interpreters (the
standard library's spawn context): nothing is inherited from the caller, so a worker never
starts inside a half-held OpenMP thread pool (a process forked after torch has run a parallel
region can deadlock in its first matrix product), and it works the same on Linux and macOS.
The results never depend on ``jobs``: each task carries everything it needs (seeds
included) and the results come back in order. The workers are kept from one call to the next
while nothing they inherit (environment, import path, folder, command line) has changed and
the calls come less than :data:`IDLE_S` apart, so a chapter that calls the runner a dozen
times starts its interpreters about once, and idle ones give their memory back.

A spawned worker would also run the caller's ``__main__`` *script* again, top to bottom, before
its first task (that is how spawn finds functions defined in it): a chapter run as
``python chapters/NN.py``, or in-process by the tests, would start over in every worker. When
the function lives in an importable module, the workers are started with that script hidden
from them, so they import only what the tasks need.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
import types
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

Task = TypeVar("Task")
Result = TypeVar("Result")


def default_jobs() -> int:
    """The machine's cores: the default number of worker processes of every command."""
    return max(1, os.cpu_count() or 1)


def check_jobs(jobs) -> int:
    """``jobs`` as a positive int, or a ValueError that names it."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer (worker processes), got {jobs!r}")
    return jobs


def run_tasks(
    function: Callable[[Task], Result], tasks: Sequence[Task], jobs: int | None = None
) -> list[Result]:
    """``[function(task) for task in tasks]``, over ``jobs`` spawned processes (default: the cores).

    ``function`` must be importable by name (defined at a module's top level) and the tasks and
    results picklable. One job, or a single task, runs here, in this process. A task that raises
    ends the run with its exception.
    """
    tasks = list(tasks)
    jobs = default_jobs() if jobs is None else check_jobs(jobs)
    if min(jobs, len(tasks)) <= 1:
        return [function(task) for task in tasks]
    if getattr(function, "__module__", None) == "__main__":  # workers must run the script
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=_SPAWN) as pool:
            return list(pool.map(function, tasks))
    with _LOCK:  # one call at a time uses the kept pool
        pool = _workers(jobs)
        try:
            with _main_script_hidden(function):
                results = pool.map(function, tasks)  # submits every task: workers start here
            return list(results)
        except BaseException:  # a task that raised, a worker died, an interrupt: start afresh
            _close_workers(wait=False)
            raise
        finally:
            _release_when_idle()


IDLE_S = 30.0
"""Kept workers that no call has used for this long exit, giving their memory back: a chapter's
study calls come seconds apart, while between chapters, or while a chapter draws its figures,
idle interpreters would only hold memory."""

_SPAWN = multiprocessing.get_context("spawn")
_LOCK = threading.RLock()
_WORKERS: tuple[tuple, ProcessPoolExecutor] | None = None
"""The pool the last call used, with what its workers were started from (:func:`_birth`)."""
_LAST_USE = 0
"""Counts the calls that used the kept pool: an idle timer only closes the pool it was set for."""
_IDLE_TIMER: threading.Timer | None = None
"""The timer set after the last call (:func:`_release_when_idle`)."""


def _birth(jobs: int) -> tuple:
    """What a spawned worker inherits from this process when it starts: the pool's size, the
    environment, the import path, the working folder and the command line. A pool is reused
    only while all of them are unchanged, so a reused worker is the one a new pool would start."""
    return (jobs, tuple(sorted(os.environ.items())), tuple(sys.path), os.getcwd(), tuple(sys.argv))


def _workers(jobs: int) -> ProcessPoolExecutor:
    """A pool of up to ``jobs`` spawned workers (each started when a task first needs it), kept
    from one call to the next while calls come less than :data:`IDLE_S` apart: starting a fresh
    interpreter and importing the package costs more than many a study's flights (a chapter
    calls the runner a dozen times). Changing the environment, the path, the folder or the
    number of jobs starts new ones."""
    global _WORKERS, _LAST_USE
    _LAST_USE += 1
    birth = _birth(jobs)
    if _WORKERS is not None and _WORKERS[0] != birth:
        _close_workers(wait=True)
    if _WORKERS is None:
        _WORKERS = (birth, ProcessPoolExecutor(max_workers=jobs, mp_context=_SPAWN))
    return _WORKERS[1]


def _release_when_idle() -> None:
    """Close the kept pool if no call uses it within :data:`IDLE_S` (a daemon timer, which
    replaces the previous call's)."""
    global _IDLE_TIMER
    use = _LAST_USE

    def close_if_unused() -> None:
        with _LOCK:
            if _LAST_USE == use:  # a call that came meanwhile keeps the pool
                _close_workers(wait=True)

    if _IDLE_TIMER is not None:
        _IDLE_TIMER.cancel()
    _IDLE_TIMER = threading.Timer(IDLE_S, close_if_unused)
    _IDLE_TIMER.daemon = True
    _IDLE_TIMER.start()


def release_idle_workers() -> None:
    """Let the kept workers exit now (waiting for a call in progress to end): for a caller
    about to need its memory for something else, such as rerun's viewer drawing a figure."""
    with _LOCK:
        _close_workers(wait=True)


def _close_workers(wait: bool) -> None:
    global _WORKERS
    if _WORKERS is not None:
        _WORKERS[1].shutdown(wait=wait, cancel_futures=True)
        _WORKERS = None


@contextlib.contextmanager
def _main_script_hidden(function: Callable) -> Iterator[None]:
    """While workers start: a ``__main__`` without a file, if the caller's is a script and
    ``function`` is not defined in it (module docstring)."""
    main = sys.modules.get("__main__")
    script = (
        main is not None
        and getattr(main, "__spec__", None) is None
        and getattr(main, "__file__", None)
    )
    if not script or getattr(function, "__module__", None) == "__main__":
        yield
        return
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        sys.modules["__main__"] = main
