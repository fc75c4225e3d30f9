"""Gaussian noise drawn in blocks, for processes that need a few numbers every tick.

Asking numpy's generator for two numbers costs about a microsecond, as much as the
physics of a whole millisecond; drawing 512 rows at once and handing them out one by one
costs almost nothing per tick. The numbers are the same as drawing them one row at a
time: numpy fills the block in order from the same stream.
"""

from __future__ import annotations

import numpy as np


class GaussianRows:
    """Rows of ``width`` independent standard normals, one row per call to ``next_row``."""

    def __init__(self, rng: np.random.Generator, width: int, block: int = 512):
        self._rng = rng
        self._width = width
        self._block = block
        self._rows: list[list[float]] = []
        self._index = 0

    def next_row(self) -> list[float]:
        if self._index == len(self._rows):
            self._rows = self._rng.standard_normal((self._block, self._width)).tolist()
            self._index = 0
        row = self._rows[self._index]
        self._index += 1
        return row
