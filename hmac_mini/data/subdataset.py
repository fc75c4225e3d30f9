"""One sub-dataset D_wk of the paper (Sec. IV-B): one flight in one labelled condition.

This record is the hand-off between the simulator side of the package (which makes
flights and labels them) and the learning side (which only ever sees ``x``, ``y``,
``t`` and the condition label). The learning code must not look at the ``truth_*``
fields; they exist so that chapters and tests can check the labels against the
simulator's own force and picture the manageable/latent split.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SubDataset:
    """A labelled flight, resampled at the logging rate.

    Attributes:
        condition: the wind condition's name, e.g. ``"wind1"`` (the manageable label).
        condition_index: its index k among the training conditions (DAIML's class label).
        t: sample times [s], shape (N,), strictly increasing, uniform spacing.
        x: network inputs, shape (N, d_in) (see :func:`hmac_mini.data.residual.network_input`).
        y: residual-force labels, shape (N, n_axes) [N] (eq. 1/11 with the stencil).
        truth_m: the simulator's manageable force at the same samples, (N, n_axes).
        truth_r: the simulator's latent force at the same samples, (N, n_axes).
        meta: free-form JSON-serialisable facts (trajectory, seed, air plate ...).
    """

    condition: str
    condition_index: int
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    truth_m: np.ndarray | None = None
    truth_r: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.x.ndim != 2 or self.y.ndim != 2:
            raise ValueError(
                f"SubDataset {self.condition!r}: x and y must be 2-D arrays "
                f"(got x{self.x.shape}, y{self.y.shape}); reshape to (N, d)."
            )
        if len(self.x) != n or len(self.y) != n:
            raise ValueError(
                f"SubDataset {self.condition!r}: t, x and y need the same length "
                f"(got {n}, {len(self.x)}, {len(self.y)})."
            )

    def __len__(self) -> int:
        return len(self.t)

    @property
    def n_axes(self) -> int:
        return self.y.shape[1]

    @property
    def d_in(self) -> int:
        return self.x.shape[1]
