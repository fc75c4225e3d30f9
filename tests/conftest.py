"""Shared test set-up: every test writes into its own temporary output folder."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def out_dir(tmp_path, monkeypatch):
    """HMAC_OUT pointed at a fresh folder, so tests never touch build/."""
    monkeypatch.setenv("HMAC_OUT", str(tmp_path))
    return tmp_path


@pytest.fixture
def one_thread():
    """Small networks train fastest on one torch thread; restore the caller's setting afterwards."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)
