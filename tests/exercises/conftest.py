"""Shared fixtures of the exercises tests: the instructor's solutions as a submission, graded once."""

import shutil

import pytest

from exercises import grader
from exercises.sandbox import Limits

PROBLEMS = grader.PROBLEMS
# Short limits keep the adversarial cases quick; the reference solutions need far less.
TEST_LIMITS = Limits(wall_s=8.0, cpu_s=6, memory_mib=1536)


@pytest.fixture(scope="session")
def instructor_submission(tmp_path_factory):
    folder = tmp_path_factory.mktemp("instructor_submission")
    for name in grader.exercise_names():
        shutil.copyfile(PROBLEMS / name / "solution.py", folder / f"{name}.py")
    return folder


@pytest.fixture(scope="session")
def full_results(instructor_submission):
    return grader.grade(instructor_submission, limits=TEST_LIMITS, quick=True)
