"""Root mean square, the one error measure of the book's chapters."""

from __future__ import annotations

import numpy as np


def rms(values, axis: int | None = None):
    """sqrt(mean(values^2)) over all entries (``axis=None``, a numpy float) or along ``axis``."""
    return np.sqrt(np.mean(np.asarray(values, dtype=float) ** 2, axis=axis))
