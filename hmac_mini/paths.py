"""Where the book writes its outputs, and which mode it runs in.

* ``HMAC_OUT``: folder for recordings (``.rrd``), datasets and models; default ``build/``
  at the repository root. Nothing is written anywhere else.
* ``HMAC_QUICK=1``: quick mode, in which every chapter shrinks its work to seconds (for the
  tests); without it, full mode computes the book's numbers.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def output_dir(*parts: str) -> Path:
    """The output folder (created if missing), or a sub-folder of it."""
    root = Path(os.environ.get("HMAC_OUT", REPO_ROOT / "build"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


def quick_mode() -> bool:
    """True when ``HMAC_QUICK=1`` is set (the tests' mode)."""
    value = os.environ.get("HMAC_QUICK", "0").strip()
    if value not in ("0", "1", ""):
        raise ValueError(f"HMAC_QUICK must be 0 or 1, got {value!r}; unset it for full mode.")
    return value == "1"
