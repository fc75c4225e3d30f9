"""Grade a submission folder: every check of every exercise, in isolated student processes.

A submission folder holds ``<exercise>.py`` files (a missing file scores zero for its
exercise). For each exercise: the static check (:mod:`exercises.static`), then for each check
one fresh student process (:class:`exercises.sandbox.StudentProcess`), the check's judge in
this process, and one :class:`CheckResult`. The results are written in Gradescope's format
(``score``, ``tests`` with ``name``/``score``/``max_score``/``output``/``visibility``) plus a
readable report. Grading is deterministic: inputs come from each check's fixed seed, and
nothing depends on time except the wall-clock limit.
"""

from __future__ import annotations

from collections.abc import Sequence
import importlib.util
import json
import math
import os
from pathlib import Path
import tempfile
import time

import numpy as np

from exercises import references, sandbox, static
from exercises.framework import Calls, Check, CheckResult, Exercise, Wrong

PROBLEMS = Path(__file__).with_name("problems")
NOT_IMPLEMENTED = "not implemented yet (the function still raises NotImplementedError)"


def exercise_names() -> list[str]:
    """Every exercise, in the order of the chapters."""
    names = [p.name for p in PROBLEMS.iterdir() if (p / "checks.py").exists()]
    exercises = {n: load(n)[0] for n in names}
    return sorted(names, key=lambda n: (exercises[n].chapter, exercises[n].open, exercises[n].order, n))


def load(name: str) -> tuple[Exercise, list[Check]]:
    path = PROBLEMS / name / "checks.py"
    spec = importlib.util.spec_from_file_location(f"_checks_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.EXERCISE, list(module.CHECKS)


def hidden_folders() -> list[Path]:
    """What the student process must not see: the instructor's problems, and the repository's
    git objects (which hold every committed solution)."""
    folders = [PROBLEMS]
    dot_git = PROBLEMS.parent.parent / ".git"
    if dot_git.is_dir():
        folders.append(dot_git)
    elif dot_git.is_file():  # a worktree: "gitdir: <common>/.git/worktrees/<name>"
        text = dot_git.read_text().strip()
        if text.startswith("gitdir:"):
            gitdir = Path(text.split(":", 1)[1].strip())
            folders.append(gitdir.parent.parent if gitdir.parent.name == "worktrees" else gitdir)
    return [f for f in folders if f.is_dir()]


def _failure_message(failure: sandbox.Failure) -> str:
    if failure.kind == "NotImplementedError":
        return NOT_IMPLEMENTED
    if failure.kind == "ReferenceUsed":
        return "called the reference implementation of this exercise (flagged; the exercise scores zero)"
    return f"the submission failed: {failure}"


def run_check(exercise: Exercise, check: Check, student_file: Path, limits: sandbox.Limits,
              quick: bool = False) -> CheckResult:
    limits = sandbox.Limits(max(limits.wall_s, check.wall_s), max(limits.cpu_s, check.cpu_s),
                            limits.memory_mib)
    result = CheckResult(check.name, 0.0, check.points, "", check.hidden)
    forbidden = references.FORBIDDEN.get(exercise.name, exercise.forbidden)
    started = time.monotonic()
    try:
        with sandbox.StudentProcess(student_file, forbidden, limits, hide=hidden_folders()) as process:
            try:
                rng = np.random.default_rng(check.seed)
                outcome = (check.run(Calls(process), rng, quick) if check.needs_quick
                           else check.run(Calls(process), rng))
                fraction, message = outcome if isinstance(outcome, tuple) else (1.0, outcome)
                result.score = round(check.points * min(max(float(fraction), 0.0), 1.0), 6)
                result.output = message
            except Wrong as wrong:
                result.output = str(wrong)
            except sandbox.Failure as failure:
                result.kind = failure.kind
                result.output = _failure_message(failure)
            except Exception as error:  # noqa: BLE001 (a check's own bug never stops the grading)
                result.kind = "judge"
                result.output = (f"the check could not judge the returned data ({type(error).__name__}: "
                                 f"{str(error)[:200]}); it scores zero, tell the instructor")
        # read after close(): by then everything the process wrote to stderr has been drained
        log = process.log().strip()
        if log and result.kind not in ("", "NotImplementedError"):
            result.extra["log"] = log[-600:]
    except OSError as error:  # the grader could not start the process: never the student's score
        result.output = f"the grader could not run this check: {error}"
        result.kind = "grader"
    result.extra["seconds"] = round(time.monotonic() - started, 3)
    return result


def _not_a_plain_file(path: Path) -> str:
    """Why ``path`` cannot be graded, or '' (a link could point at the instructor's solution)."""
    if path.is_symlink():
        return f"{path.name} is a link; submit the file itself"
    if not path.is_file():
        return f"no file {path.name} in the submission"
    if path.stat().st_nlink > 1:
        return f"{path.name} is a hard link to another file; submit a copy of your own file"
    return ""


def grade_exercise(name: str, folder: Path, limits: sandbox.Limits, include_hidden: bool = True,
                   quick: bool = False):
    exercise, checks = load(name)
    checks = [c for c in checks if include_hidden or not c.hidden]
    student_file = folder / f"{name}.py"
    problem = _not_a_plain_file(student_file)
    if problem:
        return exercise, [CheckResult(c.name, 0.0, c.points, problem, c.hidden, "missing")
                          for c in checks], []
    try:
        source = student_file.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        source, flags = "", [f"the file cannot be read: {error}"]
    else:
        forbidden = references.FORBIDDEN.get(name, exercise.forbidden)
        flags = static.problems(source, forbidden)
    results = [run_check(exercise, c, student_file, limits, quick) for c in checks]
    if flags or any(r.kind == "ReferenceUsed" for r in results):
        why = "; ".join(flags) or "the submission called the reference implementation"
        for r in results:
            r.score = 0.0
            r.output = f"flagged, the exercise scores zero: {why}. ({r.output})"
            r.kind = r.kind or "flagged"
    return exercise, results, flags


def grade(folder: Path, names: Sequence[str] | None = None, limits: sandbox.Limits = sandbox.Limits(),
          include_hidden: bool = True, quick: bool = False) -> dict:
    """All checks of ``names`` (default: every exercise) on the files in ``folder``.

    ``quick``: the open exercise flies its short protocol (tests, HMAC_QUICK=1)."""
    started = time.monotonic()
    tests, per_exercise = [], []
    for name in names or exercise_names():
        exercise, results, flags = grade_exercise(name, folder, limits, include_hidden, quick)
        per_exercise.append({"name": name, "chapter": exercise.chapter, "title": exercise.title,
                             "score": sum(r.score for r in results),
                             "max_score": sum(r.max_score for r in results), "flags": flags})
        for r in results:
            test = {"name": f"{name}: {r.name}", "score": r.score, "max_score": r.max_score,
                    "output": r.output + (f"\n--- what the submission printed (end) ---\n{r.extra['log']}"
                                          if "log" in r.extra else ""),
                    "visibility": "after_published" if r.hidden else "visible"}
            if r.hidden:
                test["tags"] = ["hidden"]
            tests.append(test)
    score = round(sum(t["score"] for t in tests), 6)
    return {"score": score, "output": f"isolation of the student processes: {sandbox.isolation()}",
            "visibility": "visible", "stdout_visibility": "hidden", "tests": tests,
            "extra_data": {"isolation": sandbox.isolation(), "exercises": per_exercise,
                           "max_score": sum(t["max_score"] for t in tests),
                           "seconds": round(time.monotonic() - started, 2)}}


def report(results: dict) -> str:
    """The readable report: one line per check, a total per exercise and overall."""
    lines = [f"isolation: {results['extra_data']['isolation']}"]
    by_name: dict[str, list[dict]] = {}
    for t in results["tests"]:
        by_name.setdefault(t["name"].split(":", 1)[0], []).append(t)
    for ex in results["extra_data"]["exercises"]:
        lines.append(f"\n{ex['name']} (chapter {ex['chapter']}): {ex['title']}  "
                     f"[{_points(ex['score'])}/{_points(ex['max_score'])}]")
        for t in by_name.get(ex["name"], []):
            mark = "ok " if math.isclose(t["score"], t["max_score"]) else ("~  " if t["score"] > 0 else "X  ")
            hidden = " (hidden)" if "hidden" in t.get("tags", []) else ""
            first = t["output"].splitlines()[0] if t["output"] else ""
            lines.append(f"  {mark}{_points(t['score'])}/{_points(t['max_score'])}  "
                         f"{t['name'].split(': ', 1)[1]}{hidden}: {first}")
    lines.append(f"\ntotal: {_points(results['score'])}/{_points(results['extra_data']['max_score'])}")
    return "\n".join(lines)


def _points(x: float) -> str:
    return f"{x:g}"


def write(results: dict, out: Path) -> None:
    """Write ``results`` to ``out`` atomically (a temporary file renamed over it): whatever a
    submission may have put at that path before is replaced, never appended to."""
    with tempfile.NamedTemporaryFile("w", dir=out.parent, prefix=".results-", delete=False) as f:
        f.write(json.dumps(results, indent=1) + "\n")
    os.chmod(f.name, 0o644)
    os.replace(f.name, out)
