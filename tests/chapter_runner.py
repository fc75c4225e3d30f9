"""Run a chapter in quick mode, in-process, and hand back its globals (for the tests)."""

import os
import runpy
from pathlib import Path

CHAPTERS = Path(__file__).resolve().parent.parent / "chapters"


def run_chapter(stem: str, out_dir: Path, env: dict[str, str] | None = None) -> dict:
    """Execute chapters/<stem>.py top to bottom with HMAC_QUICK=1, HMAC_OUT=out_dir and ``env``.

    Its figures keep their captions but render no still: the chapter tests check what a chapter
    computes and records; the stills are the book build's, which the browser test checks
    (tests/book)."""
    from hmac_mini.views import stills

    settings = {"HMAC_QUICK": "1", "HMAC_OUT": str(out_dir), **(env or {})}
    old = {k: os.environ.get(k) for k in settings}
    os.environ.update(settings)
    stills.render_no_stills("the chapter tests check numbers and recordings; the book build renders the stills")
    try:
        return runpy.run_path(str(CHAPTERS / f"{stem}.py"), run_name="__main__")
    finally:
        stills.allow_stills()
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
