"""The Gradescope autograder bundle: ``setup.sh`` and ``run_autograder`` at the zip's root.

Gradescope unpacks the zip into ``/autograder/source``, runs ``setup.sh`` once to build the
image, and for every submission runs ``run_autograder``, which must leave
``/autograder/results/results.json``. The bundle holds the grader with the instructor's files
(solutions and hidden checks, made readable by root only before any submission runs),
hmac_mini (the references) and environment.txt (the pins). ``HMAC_AUTOGRADER_ROOT`` (default
``/autograder``) and ``HMAC_AUTOGRADER_PYTHON`` let the tests run it in a temporary folder.
"""

from __future__ import annotations

from pathlib import Path
import zipfile

PACKAGE = Path(__file__).parent
REPO = PACKAGE.parent

SETUP = """#!/usr/bin/env bash
# Gradescope: build the grading image once (Ubuntu base image, run as root).
set -euo pipefail
apt-get update
apt-get install -y --no-install-recommends python3.11 python3.11-venv util-linux
python3.11 -m venv /autograder/venv
/autograder/venv/bin/pip install --no-cache-dir --extra-index-url https://download.pytorch.org/whl/cpu \\
    -r /autograder/source/environment.txt
# hmac_mini and the grader import from the source folder
echo /autograder/source > "$(/autograder/venv/bin/python -c 'import site; print(site.getsitepackages()[0])')/hmac_source.pth"
"""

RUN = """#!/usr/bin/env bash
# Gradescope: grade one submission (/autograder/submission) into /autograder/results/results.json.
set -uo pipefail
ROOT="${HMAC_AUTOGRADER_ROOT:-/autograder}"
PY="${HMAC_AUTOGRADER_PYTHON:-$ROOT/venv/bin/python}"
# the instructor's files: readable by root only (the student code runs as nobody)
chmod -R go-rwx "$ROOT/source/exercises/problems"
mkdir -p "$ROOT/results"
cd "$ROOT/source"
if ! "$PY" -m exercises grade "$ROOT/submission" --out "$ROOT/results/results.json" --overwrite; then
    printf '{"score": 0, "output": "the autograder failed before grading; tell the instructor"}\\n' \\
        > "$ROOT/results/results.json"
fi
"""


def _files():
    for path in sorted(PACKAGE.rglob("*")) + sorted((REPO / "hmac_mini").rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            yield path, path.relative_to(REPO)


def bundle(out_zip: Path) -> None:
    with zipfile.ZipFile(out_zip, "w", zipfile.ZIP_DEFLATED) as z:
        for name, text in (("setup.sh", SETUP), ("run_autograder", RUN)):
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o755 << 16
            z.writestr(info, text)
        z.write(REPO / "environment.txt", "environment.txt")
        for path, rel in _files():
            z.write(path, str(rel))
