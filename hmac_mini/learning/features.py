"""The feature networks phi_m and phi_r (paper Sec. IV-C) and their use in eq. (14).

A feature network maps one input x (d_in,) to a feature row phi(x) (dim_a,). The force model
of eq. (14) applies the *same* phi to every axis, with separate coefficients per axis:

    f ≈ blockdiag(phi_m, ..., phi_m) [a_m,x; a_m,y; ...] + blockdiag(phi_r, ...) [a_r,x; ...]

which is the same as ``f ≈ phi_m(x) @ a_m + phi_r(x) @ a_r`` with ``a`` stored as a
(dim_a, n_axes) matrix, column j for axis j (Neural-Fly's layout, used by the learners).

Three things live here:

* :class:`FeatureNet`: the torch MLP (ReLU between layers, none after the last), in float64
  like Neural-Fly. Paper sizes: phi_m d_in -> 30 -> 40 -> 30 -> 3, phi_r d_in -> 20 -> 10 -> 2
  (:func:`make_phi_m`, :func:`make_phi_r`). Neural-Fly itself uses 50-60-50 and appends a
  constant feature; we keep the paper's sizes, and the last layer's bias can make a constant.
  (Sec. IV-C calls these "four" and "three fully-connected hidden layers"; the sizes it lists
  are four and three *linear layers*, i.e. three and two hidden layers. We follow the sizes.)
* the spectral-norm constraint, kept by projection after every optimiser step
  (:func:`project_spectral_norm_`): each weight matrix whose largest singular value exceeds
  the bound (2, Neural-Fly's ``SN``) is rescaled onto it. With 1-Lipschitz ReLUs the whole
  net is then at most bound**layers Lipschitz, which keeps phi tame on inputs it never saw.
* the control-loop path: :class:`NumpyFeatures`, a plain-numpy forward pass exported from
  the weights, for one input vector per control tick without torch's per-call overhead.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

SPECTRAL_BOUND = 2.0
"""Largest singular value allowed per weight matrix (Neural-Fly's ``options['SN'] = 2``)."""

PHI_M_HIDDEN = (30, 40, 30)
PHI_M_DIM = 3
PHI_R_HIDDEN = (20, 10)
PHI_R_DIM = 2


class FeatureNet(nn.Module):
    """A ReLU multilayer perceptron d_in -> hidden... -> dim_a, float64.

    Args:
        d_in: input size (6 for the planar simulator, 11 for the paper's 3-D vehicle).
        hidden: hidden layer widths, e.g. (30, 40, 30).
        dim_a: number of output features.
        seed: seed of the initial weights (PyTorch's default uniform init, drawn from a
            private generator so that building a net never disturbs torch's global RNG).
    """

    def __init__(self, d_in: int, hidden: Sequence[int], dim_a: int, seed: int = 0) -> None:
        super().__init__()
        sizes = [int(d_in), *[int(h) for h in hidden], int(dim_a)]
        if any(s < 1 for s in sizes):
            raise ValueError(f"every layer size must be >= 1; got {sizes}.")
        self.d_in, self.hidden, self.dim_a = sizes[0], tuple(sizes[1:-1]), sizes[-1]
        # skip_init: nn.Linear's own initialisation would draw from torch's global RNG.
        self.layers = nn.ModuleList(
            torch.nn.utils.skip_init(nn.Linear, n_in, n_out, dtype=torch.float64)
            for n_in, n_out in zip(sizes, sizes[1:])
        )
        generator = torch.Generator().manual_seed(int(seed))
        with torch.no_grad():
            for layer in self.layers:
                # U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases: nn.Linear's default.
                bound = 1.0 / np.sqrt(layer.in_features)
                nn.init.uniform_(layer.weight, -bound, bound, generator=generator)
                nn.init.uniform_(layer.bias, -bound, bound, generator=generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] != self.d_in:
            raise ValueError(
                f"FeatureNet expects inputs with {self.d_in} columns; got shape {tuple(x.shape)}."
            )
        for layer in self.layers[:-1]:
            x = torch.relu(layer(x))
        return self.layers[-1](x)

    def architecture(self) -> dict:
        """The constructor arguments, JSON-serialisable (stored beside saved weights)."""
        return {"d_in": self.d_in, "hidden": list(self.hidden), "dim_a": self.dim_a}

    @classmethod
    def from_architecture(cls, architecture: dict) -> FeatureNet:
        return cls(architecture["d_in"], architecture["hidden"], architecture["dim_a"])

    def features(self, x: np.ndarray) -> np.ndarray:
        """phi(x) for a numpy batch (N, d_in) -> (N, dim_a), without gradients."""
        with torch.no_grad():
            return self(torch.as_tensor(np.asarray(x, dtype=float))).numpy()


def make_phi_m(d_in: int, seed: int = 0) -> FeatureNet:
    """phi_m with the paper's sizes: d_in -> 30 -> 40 -> 30 -> 3 (Sec. IV-C)."""
    return FeatureNet(d_in, PHI_M_HIDDEN, PHI_M_DIM, seed)


def make_phi_r(d_in: int, seed: int = 0) -> FeatureNet:
    """phi_r with the paper's sizes: d_in -> 20 -> 10 -> 2 (Sec. IV-C)."""
    return FeatureNet(d_in, PHI_R_HIDDEN, PHI_R_DIM, seed)


def spectral_norms(net: nn.Module) -> list[float]:
    """Largest singular value of every weight matrix of ``net`` (biases are not constrained)."""
    return [
        torch.linalg.matrix_norm(p.detach(), ord=2).item() for p in net.parameters() if p.ndim > 1
    ]


@torch.no_grad()
def project_spectral_norm_(net: nn.Module, bound: float = SPECTRAL_BOUND) -> None:
    """Rescale, in place, every weight matrix with spectral norm > bound onto the bound.

    This is Neural-Fly's projection (``param / s * SN`` with s the largest singular value),
    run after every optimiser step so the constraint holds for every iterate.
    """
    for p in net.parameters():
        if p.ndim > 1:
            s = torch.linalg.matrix_norm(p, ord=2)
            if s > bound:
                p.mul_(bound / s)


def stack_coefficients(a: np.ndarray) -> np.ndarray:
    """(dim_a, n_axes) matrix -> the vector [a_x; a_y; ...] of eq. (14) (columns stacked)."""
    return np.asarray(a).T.reshape(-1)


def unstack_coefficients(a_vec: np.ndarray, dim_a: int) -> np.ndarray:
    """Inverse of :func:`stack_coefficients`: vector (n_axes * dim_a,) -> (dim_a, n_axes)."""
    return np.asarray(a_vec).reshape(-1, dim_a).T


def block_diagonal(phi_row: np.ndarray, n_axes: int) -> np.ndarray:
    """blockdiag(phi, ..., phi) of eq. (14): shape (n_axes, n_axes * dim_a).

    Row j holds phi in columns j*dim_a ... (j+1)*dim_a - 1, so that
    ``block_diagonal(phi, n) @ stack_coefficients(a) == phi @ a``.
    """
    phi_row = np.asarray(phi_row, dtype=float).reshape(-1)
    return np.kron(np.eye(n_axes), phi_row)


def eq14_regressor(phi_m_row: np.ndarray, phi_r_row: np.ndarray, n_axes: int) -> np.ndarray:
    """The full regressor of eq. (14): [blockdiag(phi_m) | blockdiag(phi_r)].

    Multiply by [stack_coefficients(a_m); stack_coefficients(a_r)] to get the force f.
    """
    return np.hstack([block_diagonal(phi_m_row, n_axes), block_diagonal(phi_r_row, n_axes)])


class NumpyFeatures:
    """A plain-numpy float64 copy of a trained :class:`FeatureNet` for the control loop.

    The weights are copied (later training does not change this object). Each layer's bias
    is folded into its weight matrix as an extra column, and every layer's output buffer is
    preallocated with a trailing 1, so one layer costs one ``np.dot`` into a buffer and one
    in-place ReLU: a single call allocates only its returned copy.

    Use :meth:`evaluate_into` inside a control step (no allocation at all; the result is
    written into ``out``), ``__call__`` for one vector elsewhere, :meth:`batch` for arrays.
    """

    def __init__(self, net: FeatureNet) -> None:
        self.d_in, self.dim_a = net.d_in, net.dim_a
        self.architecture = net.architecture()
        # One augmented matrix [W | b] per layer, C-contiguous for np.dot.
        self._weights = [
            np.ascontiguousarray(
                np.hstack([layer.weight.detach().numpy(), layer.bias.detach().numpy()[:, None]]),
                dtype=np.float64,
            )
            for layer in net.layers
        ]
        # Buffer k holds the input of layer k followed by a constant 1 (for the bias column).
        sizes = [self.d_in, *net.hidden]
        self._buffers = [np.ones(n + 1) for n in sizes]
        self._heads = [buf[:-1] for buf in self._buffers]  # views, created once
        self._relu_steps = list(zip(self._weights[:-1], self._buffers[:-1], self._heads[1:]))
        self._last_weight = self._weights[-1]
        self._last_input = self._buffers[-1]
        self._out = np.empty(self.dim_a)

    def evaluate_into(self, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """phi(x) for one input (d_in,) written into ``out`` (dim_a,), float64; returns out."""
        if np.shape(x) != self._heads[0].shape:
            raise ValueError(f"phi expects one input of shape ({self.d_in},); got {np.shape(x)}.")
        self._heads[0][:] = x
        for weight, source, target in self._relu_steps:
            np.dot(weight, source, out=target)
            np.maximum(target, 0.0, out=target)
        np.dot(self._last_weight, self._last_input, out=out)
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """phi(x) for one input (d_in,) -> a new array (dim_a,)."""
        return self.evaluate_into(x, self._out).copy()

    def batch(self, x: np.ndarray) -> np.ndarray:
        """phi(x) for a batch (N, d_in) -> (N, dim_a)."""
        h = np.asarray(x, dtype=float)
        if h.ndim != 2 or h.shape[1] != self.d_in:
            raise ValueError(f"expected inputs of shape (N, {self.d_in}); got {h.shape}.")
        for k, weight in enumerate(self._weights):
            h = h @ weight[:, :-1].T + weight[:, -1]
            if k < len(self._weights) - 1:
                np.maximum(h, 0.0, out=h)
        return h
