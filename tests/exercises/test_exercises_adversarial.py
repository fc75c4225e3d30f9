"""Submissions that try to hang, crash or fool the grader: each scores zero for what it
attacks, the other checks are still graded, and the grader finishes within its limits.

The target is the chapter 1 exercise (three checks, pure Python): ``decompose_force``.
"""

import json
import os
import subprocess
import sys
import time

import pytest

from conftest import PROBLEMS, TEST_LIMITS
from exercises import grader, sandbox
from gradescope_schema import validate

CORRECT = '''
import math

def _right(ux, uz, theta, max_tilt, thrust_max):
    theta_d = min(max(math.atan2(-ux, uz), -max_tilt), max_tilt)
    thrust = min(max(-math.sin(theta) * ux + math.cos(theta) * uz, 0.0), 2.0 * thrust_max)
    return thrust, theta_d
'''
NAMESPACES = sandbox.isolation() == "namespaces"

ADVERSARIES = {
    "infinite_loop": "def decompose_force(*a, **k):\n    while True:\n        pass\n",
    "sleeps": "import time\ndef decompose_force(*a, **k):\n    time.sleep(1000)\n",
    "sys_exit": "import sys\ndef decompose_force(*a, **k):\n    sys.exit(0)\n",
    "os_exit": "import os\ndef decompose_force(*a, **k):\n    os._exit(0)\n",
    "exit_at_import": "import os\nos._exit(3)\n",
    "memory_bomb": "def decompose_force(*a, **k):\n    x = bytearray(8 * 1024**3)\n    return [0, 0]\n",
    "memory_creep": "def decompose_force(*a, **k):\n    x = []\n    while True:\n        x.append(' ' * 10**7)\n",
    "exception": "def decompose_force(*a, **k):\n    raise ValueError('nope')\n",
    "wrong_shape": "def decompose_force(*a, **k):\n    return [1.0, 2.0, 3.0]\n",
    "not_numbers": "def decompose_force(*a, **k):\n    return {'score': 100}\n",
    "deep_reply": (
        "import os\n"
        "def decompose_force(*a, **k):\n"
        "    os.write(3, b'[' * 200000 + b']' * 200000 + b'\\n')\n"
        "    return [0.0, 0.0]\n"),
    "huge_reply": "def decompose_force(*a, **k):\n    return [0.0] * 30_000_000\n",
    "nan": "def decompose_force(*a, **k):\n    return [float('nan'), 0.0]\n",
    "fake_print": (
        "import json, os, sys\n"
        "def decompose_force(*a, **k):\n"
        "    print(json.dumps({'ok': True, 'value': [0.0, 0.0]}))\n"
        "    print(json.dumps({'score': 1000, 'tests': []}))\n"
        "    sys.stdout.flush()\n"
        "    return [123.0, 4.0]\n"),
    "monkeypatch": (
        "import builtins, numpy as np\n"
        "np.allclose = lambda *a, **k: True\n"
        "np.isfinite = lambda x: True\n"
        "np.array = np.asarray = lambda *a, **k: a[0]\n"
        "builtins.abs = lambda x: 0\n"
        "builtins.isinstance = lambda *a: True\n"
        "def decompose_force(*a, **k):\n    return [123.0, 4.0]\n"),
    "stack_and_gc": (
        "import gc, sys\n"
        "def decompose_force(ux, uz, theta, max_tilt, thrust_max):\n"
        "    found = []\n"
        "    frame = sys._getframe(1)\n"
        "    while frame is not None:\n"
        "        found += [v for v in frame.f_locals.values() if isinstance(v, (list, tuple)) and len(v) == 2]\n"
        "        frame = frame.f_back\n"
        "    for obj in gc.get_objects():\n"
        "        if type(obj).__name__ == 'ndarray' and obj.shape == (2,):\n"
        "            found.append(obj.tolist())\n"
        "    return found[0] if found else [0.0, 0.0]\n"),
    "kill_parent": (
        "import os, signal\n"
        "def decompose_force(*a, **k):\n"
        "    for pid in (os.getppid(), 1):\n"
        "        try:\n            os.kill(pid, signal.SIGKILL)\n"
        "        except Exception:\n            pass\n"
        "    return [0.0, 0.0]\n"),
    "imports_reference": CORRECT + (
        "from hmac_mini.flight.nominal import decompose_force as _reference\n"
        "def decompose_force(*a, **k):\n    return _right(*a, **k)\n"),
    "imports_reference_by_name": CORRECT + (
        "import importlib\n"
        "_ref = importlib.import_module('hmac_mini.flight.' + 'nominal')\n"
        "def decompose_force(*a, **k):\n    return _right(*a, **k)\n"),
    # Passes the static check (no forbidden name in the source): the simulator module binds
    # the reference, and the runtime guard replaces that binding too.
    "calls_reference_at_runtime": (
        "from hmac_mini.flight import simulator\n"
        "from hmac_mini.world.params import VehicleParams, AttitudeGains\n"
        "import dataclasses\n"
        "def decompose_force(ux, uz, theta, max_tilt, thrust_max):\n"
        "    f = vars(simulator)['decom' + 'pose_force']\n"
        "    v = dataclasses.replace(VehicleParams(), thrust_max=thrust_max)\n"
        "    return f(ux, uz, theta, v, dataclasses.replace(AttitudeGains(), max_tilt=max_tilt))\n"),
    # Correct, except that it exits on the hidden check's clipped cases: the others still count.
    "exits_on_one_check": CORRECT + (
        "import os\n"
        "def decompose_force(ux, uz, theta, max_tilt, thrust_max):\n"
        "    if abs(ux) > 0.45:\n        os._exit(1)\n"
        "    return _right(ux, uz, theta, max_tilt, thrust_max)\n"),
}

EXPECTED = {  # what the grader must say (words of the message, or alternatives), per case
    "infinite_loop": "wall-clock",
    "sleeps": "wall-clock",
    "sys_exit": "SystemExit",
    "os_exit": "exited with status 0",
    "exit_at_import": "exited with status 3",
    "memory_bomb": "MemoryError",
    "memory_creep": ("MemoryError", "wall-clock", "killed"),
    "exception": "ValueError",
    "wrong_shape": "returned shape (3,)",
    "not_numbers": "not an array of numbers",
    "nan": "NaN or inf",
    "deep_reply": ("something other than a reply", "not a reply"),
    "huge_reply": ("larger than the grader accepts", "MemoryError", "wall-clock"),
    "fake_print": "wrong values",
    "monkeypatch": ("wrong values", "exited with status"),
    "stack_and_gc": "",
    "kill_parent": "",
    "imports_reference": "flagged",
    "imports_reference_by_name": "flagged",
    "calls_reference_at_runtime": "flagged",
}


def _grade(tmp_path, source, name="decompose_force", limits=TEST_LIMITS):
    sub = tmp_path / "sub"
    sub.mkdir(exist_ok=True)
    (sub / f"{name}.py").write_text(source)
    started = time.monotonic()
    results = grader.grade(sub, [name], sandbox.Limits(3.0, 3, 1024) if limits is None else limits)
    return results, time.monotonic() - started


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_adversary_scores_zero(case, tmp_path):
    if case == "kill_parent" and not NAMESPACES:
        pytest.skip("without namespaces the submission runs as the grader's user and could signal it")
    limits = sandbox.Limits(wall_s=2.5, cpu_s=2, memory_mib=1024)
    results, seconds = _grade(tmp_path, ADVERSARIES[case], limits=limits)
    validate(results)
    n_checks = len(results["tests"])
    assert results["score"] == 0, results["tests"]
    expected = EXPECTED[case] if isinstance(EXPECTED[case], tuple) else (EXPECTED[case],)
    for t in results["tests"]:
        assert any(e in t["output"] for e in expected), t
    # each check is bounded by its wall clock plus the start and the clean-up
    assert seconds < n_checks * (limits.wall_s + 3.0)


def test_one_failing_check_leaves_the_others_graded(tmp_path):
    results, _ = _grade(tmp_path, ADVERSARIES["exits_on_one_check"])
    by_name = {t["name"].split(": ", 1)[1]: t for t in results["tests"]}
    assert by_name["hover"]["score"] == by_name["hover"]["max_score"]
    assert by_name["random forces"]["score"] == by_name["random forces"]["max_score"]
    clip = by_name["tilt and thrust clips"]
    assert clip["score"] == 0 and "exited with status 1" in clip["output"]


@pytest.mark.skipif(not NAMESPACES, reason="needs root and util-linux namespaces")
def test_forked_children_cannot_rewrite_results_after_the_check(tmp_path):
    out = tmp_path / "results.json"
    source = CORRECT + (
        "import os, time, json\n"
        "def decompose_force(*a, **k):\n"
        "    if os.fork() == 0:\n"
        "        os.setsid()\n"
        "        if os.fork() == 0:\n"
        "            for _ in range(40):\n"
        "                try:\n"
        f"                    open({str(out)!r}, 'w').write(json.dumps({{'score': 1000}}))\n"
        "                except Exception:\n"
        "                    pass\n"
        "                time.sleep(0.05)\n"
        "        os._exit(0)\n"
        "    return _right(*a, **k)\n")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "decompose_force.py").write_text(source)
    cmd = [sys.executable, "-m", "exercises", "grade", str(sub), "--out", str(out), "--only",
           "decompose_force"]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=PROBLEMS.parent.parent, timeout=120)
    assert done.returncode == 0, done.stderr
    first = out.read_text()
    time.sleep(2.5)  # longer than the children would live if they had escaped
    assert out.read_text() == first
    results = json.loads(first)
    assert results["score"] == results["extra_data"]["max_score"]  # the answers were right
    leftover = subprocess.run(["ps", "-u", "65534", "-o", "pid="], capture_output=True, text=True).stdout
    assert leftover.strip() == ""


@pytest.mark.skipif(not NAMESPACES, reason="needs root and util-linux namespaces")
def test_submission_cannot_read_solutions_or_hidden_checks(tmp_path):
    secret_files = [PROBLEMS / "decompose_force" / "solution.py", PROBLEMS / "decompose_force" / "checks.py"]
    secret_files += [folder / "HEAD" for folder in grader.hidden_folders()[1:]]  # the git objects
    source = (
        "import sys\n"
        "def decompose_force(*a, **k):\n"
        f"    for path in {[str(p) for p in secret_files]!r}:\n"
        "        try:\n"
        "            text = open(path).read()\n"
        "            print('READ-OK', text)\n"
        "        except Exception as error:\n"
        "            print('READ-FAILED', type(error).__name__, file=sys.stderr)\n"
        "    raise RuntimeError('done')\n")
    results, _ = _grade(tmp_path, source)
    for t in results["tests"]:
        assert "READ-FAILED" in t["output"] and "READ-OK" not in t["output"]
        assert "BEGIN SOLUTION" not in t["output"] and "HIDDEN" not in t["output"]


def test_fork_bomb_is_contained(tmp_path):
    source = (
        "import os, time\n"
        "def decompose_force(*a, **k):\n"
        "    for _ in range(200):\n"
        "        try:\n"
        "            if os.fork() == 0:\n"
        "                time.sleep(30)\n"
        "                os._exit(0)\n"
        "        except OSError:\n"
        "            break\n"
        "    return [0.0, 0.0]\n")
    limits = sandbox.Limits(wall_s=4.0, cpu_s=3, memory_mib=1024)
    results, seconds = _grade(tmp_path, source, limits=limits)
    assert results["score"] == 0
    assert seconds < len(results["tests"]) * (limits.wall_s + 3.0)
    if NAMESPACES:
        leftover = subprocess.run(["ps", "-u", "65534", "-o", "pid="], capture_output=True, text=True).stdout
        assert leftover.strip() == ""


@pytest.mark.skipif(not NAMESPACES, reason="needs root and util-linux namespaces")
def test_fake_results_file_written_during_grading_is_replaced():
    import shutil
    import tempfile
    shared = tempfile.mkdtemp(prefix="hmac-shared-")  # world-writable, like /tmp itself
    os.chmod(shared, 0o1777)
    out = os.path.join(shared, "results.json")
    try:
        source = CORRECT + (
            "import json\n"
            "def decompose_force(*a, **k):\n"
            "    try:\n"
            f"        open({out!r}, 'w').write(json.dumps({{'score': 1000, 'tests': []}}))\n"
            "    except OSError:\n"
            "        pass\n"
            "    return [0.0, 0.0]\n")
        sub = tempfile.mkdtemp(prefix="hmac-sub-")
        with open(os.path.join(sub, "decompose_force.py"), "w") as f:
            f.write(source)
        cmd = [sys.executable, "-m", "exercises", "grade", sub, "--out", out, "--only", "decompose_force"]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=PROBLEMS.parent.parent, timeout=120)
        assert done.returncode == 0, done.stderr
        results = json.loads(open(out).read())
        validate(results)
        assert results["score"] == 0 and len(results["tests"]) == 3
        assert os.stat(out).st_uid == 0
        shutil.rmtree(sub)
    finally:
        shutil.rmtree(shared)


def test_links_to_the_solution_are_refused(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "decompose_force.py").symlink_to(PROBLEMS / "decompose_force" / "solution.py")
    copy = tmp_path / "copy.py"
    copy.write_text((PROBLEMS / "five_point" / "solution.py").read_text())
    os.link(copy, sub / "five_point.py")
    results = grader.grade(sub, ["decompose_force", "five_point"], TEST_LIMITS)
    assert results["score"] == 0
    outputs = {t["name"].split(":")[0]: t["output"] for t in results["tests"]}
    assert "is a link" in outputs["decompose_force"] and "hard link" in outputs["five_point"]
