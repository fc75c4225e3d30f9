"""hmac_mini.parallel.run_tasks: results in order, and a calling script is never run again."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hmac_mini.parallel import check_jobs, run_tasks

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
print("top level ran")  # a chapter's cells: must run once, not once more per worker
import math
from hmac_mini.parallel import run_tasks
print(run_tasks(math.sqrt, [1.0, 4.0, 9.0, 16.0], jobs=2))
"""


@pytest.mark.parametrize("how", ["script", "runpy"])
def test_spawned_workers_do_not_run_the_calling_script_again(tmp_path, how):
    script = tmp_path / "chapter.py"
    script.write_text(SCRIPT)
    command = (
        [sys.executable, str(script)]
        if how == "script"
        else [
            sys.executable,
            "-c",
            f"import runpy; runpy.run_path({str(script)!r}, run_name='__main__')",
        ]
    )
    done = subprocess.run(
        command,
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["top level ran", "[1.0, 2.0, 3.0, 4.0]"]


def test_one_job_runs_here_in_order_and_jobs_are_checked():
    assert run_tasks(abs, [-3, 2, -1], jobs=1) == [3, 2, 1]
    assert run_tasks(abs, [], jobs=4) == []
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="jobs"):
            check_jobs(bad)


def _pid_after(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def _variable(name: str) -> str | None:
    return os.environ.get(name)


def _fails(message: str) -> None:
    raise ValueError(message)


def test_workers_are_kept_between_calls_until_what_they_inherit_changes(monkeypatch):
    first = set(run_tasks(_pid_after, [0.3] * 4, jobs=2))
    assert len(first) == 2 and os.getpid() not in first  # two spawned workers did the work
    again = set(run_tasks(_pid_after, [0.3] * 4, jobs=2))
    assert again <= first  # the same workers: no interpreter started again
    monkeypatch.setenv("HMAC_TEST_PARALLEL", "changed")
    assert run_tasks(_variable, ["HMAC_TEST_PARALLEL"] * 2, jobs=2) == ["changed"] * 2
    assert not set(run_tasks(_pid_after, [0.3] * 4, jobs=2)) & first  # new workers saw it


def test_a_task_that_raises_ends_the_call_and_the_next_call_works():
    with pytest.raises(ValueError, match="on purpose"):
        run_tasks(_fails, ["on purpose", "on purpose"], jobs=2)
    assert run_tasks(abs, [-1, -2, -3], jobs=2) == [1, 2, 3]


def test_idle_workers_exit_and_give_their_memory_back(monkeypatch):
    import hmac_mini.parallel as parallel

    monkeypatch.setattr(parallel, "IDLE_S", 0.5)
    first = set(run_tasks(_pid_after, [0.3] * 4, jobs=2))
    time.sleep(2.0)  # idle for longer than IDLE_S: the workers have exited
    assert not any(_alive(pid) for pid in first)
    assert not set(run_tasks(_pid_after, [0.3] * 4, jobs=2)) & first


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)  # the pool joins its workers as it closes: an exited one is gone
    except ProcessLookupError:
        return False
    return True


def test_released_workers_exit_at_once():
    from hmac_mini.parallel import release_idle_workers

    first = set(run_tasks(_pid_after, [0.3] * 4, jobs=2))
    release_idle_workers()  # what the stills call before rerun's viewer draws
    assert not any(_alive(pid) for pid in first)
    assert not set(run_tasks(_pid_after, [0.3] * 4, jobs=2)) & first
