"""The composite adaptation law (paper eqs. 7-8, chapter 5), discretised exactly at the control period.

    a^' = -lambda a^ - P Phi^T R^-1 (Phi a^ - y) + P Phi^T s                  (eq. 7)
    P'  = -lambda P - P lambda^T + Q - P Phi^T R^-1 Phi P                     (eq. 8, symmetric form)

lambda is the forgetting of eqs. 7-8, Lambda the feedback gain of eq. 6. Without the tracking
term these are the Kalman-Bucy filter for a' = -lambda a + w, y = Phi a + v; one
:meth:`CompositeAdaptation.step` is the exact discrete Kalman filter of that model
(:meth:`CompositeAdaptation.discrete_model`: F = exp(-lambda dt), Q_d, R_d = R / dt),
predict then correct, with the subtracted covariance term symmetrised so that P stays
exactly symmetric, then the tracking term dt P Phi_s^T s (explicit Euler). Chapter 5 derives
the symmetric eq. 8, the discretisation and why P stays positive definite; chapter 6 derives
the tracking term from the Lyapunov function and checks a step against filterpy. The
parameter vector is [a_m,x; a_m,z; a_r,x; a_r,z] for HMAC (the regressor of eq. 14).
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np


def _positive_list(name: str, values, count: int, allow_zero: bool = False) -> list[float]:
    values = [float(v) for v in (values if np.ndim(values) else [values] * count)]
    if len(values) != count:
        raise ValueError(f"{name} needs one value per block ({count}), got {len(values)}")
    for v in values:
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(f"every {name} must be finite and {bound}; got {values}")
    return values


def discretisation(forgetting: np.ndarray, process_noise: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact discretisation of a' = -lambda a + w (w of intensity Q) over dt, per parameter
    (chapter 5): the decay F = exp(-lambda dt) and the process-noise variance
    Q_d = Q (1 - exp(-2 lambda dt)) / (2 lambda), Q dt where lambda = 0."""
    forgetting, process_noise = np.asarray(forgetting, dtype=float), np.asarray(process_noise, dtype=float)
    decay = np.exp(-forgetting * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        qd = process_noise * -np.expm1(-2.0 * forgetting * dt) / (2.0 * forgetting)
    return decay, np.where(forgetting > 0, qd, process_noise * dt)


class CompositeAdaptation:
    """State a^ (n,) and P (n, n) of eqs. 7-8, with n = n_axes * sum(block_dims).

    Args:
        block_dims: the feature dimension of each block, e.g. (3, 2) for HMAC's phi_m, phi_r.
        forgetting: lambda of each block [1/s] (>= 0).
        process_noise: Q of each block [coefficient^2 / s] (>= 0).
        prior_variance: the initial P of each block's diagonal (> 0).
        label_variance: R_d, the per-sample label variance per axis [N^2] (> 0); a
            scalar serves every axis. The continuous-time R of eqs. 7-8 is R_d * dt.
        dt: the integration step, equal to the control period [s].
        n_axes: number of force axes (2 for the planar vehicle).
        tracking: keep eq. 7's tracking term P Phi^T s (False: a pure Kalman filter).
    """

    def __init__(self, block_dims: Sequence[int], forgetting, process_noise, prior_variance,
                 label_variance, dt: float, n_axes: int = 2, tracking: bool = True):
        dims = [int(d) for d in block_dims]
        if not dims or any(d < 1 for d in dims) or list(block_dims) != dims:
            raise ValueError(f"block_dims must be positive integers, one per feature block; got {block_dims}")
        if not (isinstance(n_axes, int) and n_axes >= 1):
            raise ValueError(f"n_axes must be a positive integer, got {n_axes}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be the (positive) control period, got {dt}")
        lam = _positive_list("forgetting", forgetting, len(dims), allow_zero=True)
        q = _positive_list("process_noise", process_noise, len(dims), allow_zero=True)
        p0 = _positive_list("prior_variance", prior_variance, len(dims))
        r = np.asarray(label_variance, dtype=float)
        r = np.full(n_axes, float(r)) if r.ndim == 0 else r
        if r.shape != (n_axes,) or not np.all(np.isfinite(r) & (r > 0)):
            raise ValueError(f"label_variance must be positive, a scalar or one per axis ({n_axes}); "
                             f"got {label_variance}")
        self.block_dims, self.n_axes, self.dt, self.tracking = tuple(dims), n_axes, float(dt), bool(tracking)
        self.offsets = tuple(int(o) for o in np.cumsum([0] + [n_axes * d for d in dims])[:-1])
        n = n_axes * sum(dims)
        self.n = n

        # Per-parameter lambda, Q and P0 (each block's value repeated over its n_axes * dim).
        def per_parameter(values):
            return np.concatenate([np.full(n_axes * d, v) for d, v in zip(dims, values)])

        self.forgetting, self.process_noise = per_parameter(lam), per_parameter(q)
        self.prior_variance = per_parameter(p0)
        self.label_variance = r
        self._r = r.tolist()  # plain floats for the closed-form inverse
        self._decay, self._qd = discretisation(self.forgetting, self.process_noise, dt)

        # Preallocated work arrays: the step allocates nothing.
        self.a = np.zeros(n)
        self.P = np.zeros((n, n))
        self._decay_outer = np.outer(self._decay, self._decay)
        self._Qd = np.diag(self._qd)
        self._Rd = np.diag(r)
        self._PHt = np.empty((n, n_axes))
        self._S = np.empty((n_axes, n_axes))
        self._Sinv = np.empty((n_axes, n_axes))
        self._Sinv_flat = self._Sinv.reshape(-1)  # a view, for writing the closed-form inverse
        self._G = np.empty((n, n_axes))
        self._T1 = np.empty((n, n))
        self._T2 = np.empty((n, n))
        self._pred = np.empty(n_axes)
        self._innov = np.empty(n_axes)
        self._da = np.empty(n)
        self._Hts = np.empty(n)
        self.reset()

    # --- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """a^ = 0 and P = P0 (the prior: the coefficients are unknown, of their stated size)."""
        self.a[:] = 0.0
        self.P[:] = np.diag(self.prior_variance)

    def discrete_model(self) -> dict[str, np.ndarray]:
        """F, Q_d and R_d of the exact discrete model this filter is optimal for (module docstring)."""
        return {"F": np.diag(self._decay), "Q": self._Qd.copy(), "R": self._Rd.copy()}

    def block_slices(self) -> list[slice]:
        """Where each block's n_axes * dim_b coefficients lie in a^ (and in P's rows and columns)."""
        return [slice(o, o + self.n_axes * d) for o, d in zip(self.offsets, self.block_dims)]

    def blocks(self, a: np.ndarray | None = None) -> list[np.ndarray]:
        """a^ now, or any coefficients (..., n) such as a recorded history, per block as
        (..., n_axes, dim_b) arrays (row j: the coefficients of axis j)."""
        a = self.a if a is None else np.asarray(a, dtype=float)
        return [a[..., sl].reshape(a.shape[:-1] + (self.n_axes, d)).copy()
                for sl, d in zip(self.block_slices(), self.block_dims)]

    def block_forces(self, rows: Sequence[np.ndarray], a: np.ndarray | None = None) -> list[np.ndarray]:
        """Each block's part phi_b(x) a^_b (..., n_axes) [N] of Phi a^ (eq. 14), from one feature
        row (..., dim_b) per block and the coefficients (..., n) (default: a^ now)."""
        return [(np.asarray(r, dtype=float)[..., None, :] * block).sum(axis=-1)
                for r, block in zip(rows, self.blocks(a))]

    # --- the regressor of eq. 14 ------------------------------------------------------------------
    def new_regressor(self) -> np.ndarray:
        """A zero (n_axes, n) regressor to fill with :meth:`fill_regressor`."""
        return np.zeros((self.n_axes, self.n))

    def regressor_slots(self, out: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """(block, view) pairs: the places in ``out`` (n_axes, n) where block b's feature row
        goes, one per axis. Filling them gives [blockdiag(phi_1) ... blockdiag(phi_B)]; the
        rest of ``out`` must stay zero. Made once, so the control step only copies rows."""
        slots = []
        for b, (offset, d) in enumerate(zip(self.offsets, self.block_dims)):
            for j in range(self.n_axes):
                start = offset + j * d
                slots.append((b, out[j, start:start + d]))
        return slots

    def fill_regressor(self, rows: Sequence[np.ndarray], out: np.ndarray) -> np.ndarray:
        """Write [blockdiag(phi_1) ... blockdiag(phi_B)] into ``out`` (zero elsewhere already)."""
        for b, view in self.regressor_slots(out):
            view[:] = rows[b]
        return out

    def regressor(self, rows: Sequence[np.ndarray]) -> np.ndarray:
        """The eq.-14 regressor (n_axes, n) from one feature row per block."""
        rows = [np.asarray(r, dtype=float).reshape(-1) for r in rows]
        if [len(r) for r in rows] != list(self.block_dims):
            raise ValueError(f"expected feature rows of sizes {self.block_dims}, got {[len(r) for r in rows]}")
        return self.fill_regressor(rows, self.new_regressor())

    def force(self, phi: np.ndarray) -> np.ndarray:
        """The predicted disturbance Phi a^ (n_axes,) [N]."""
        return phi @ self.a

    # --- one step -----------------------------------------------------------------------------
    def predict(self) -> None:
        """a^- = F a^, P^- = F P F^T + Q_d (F diagonal: an element-wise product)."""
        self.a *= self._decay
        self.P *= self._decay_outer
        self.P += self._Qd

    def correct(self, phi: np.ndarray, y: np.ndarray) -> None:
        """The Kalman correction with label y (n_axes,) and regressor phi (n_axes, n)."""
        P, PHt, G = self.P, self._PHt, self._G
        np.dot(P, phi.T, out=PHt)
        np.dot(phi, PHt, out=self._S)  # S = phi P phi^T; R_d is added inside the inverse
        _invert_plus_diagonal(self._S, self._r, self._Sinv, self._Sinv_flat)
        np.dot(PHt, self._Sinv, out=G)
        np.dot(phi, self.a, out=self._pred)
        np.subtract(y, self._pred, out=self._innov)
        np.dot(G, self._innov, out=self._da)
        self.a += self._da
        # P = P^- - G S G^T = P^- - G (P^- phi^T)^T, with the subtracted matrix symmetrised so
        # that P stays exactly symmetric (chapter 5).
        np.dot(G, PHt.T, out=self._T1)
        np.add(self._T1, self._T1.T, out=self._T2)
        self._T2 *= 0.5
        P -= self._T2

    def track(self, phi: np.ndarray, s: np.ndarray) -> None:
        """Eq. 7's tracking term, explicit Euler: a^ += dt P phi^T s (skipped if tracking is off)."""
        if self.tracking:
            np.dot(s, phi, out=self._Hts)
            np.dot(self.P, self._Hts, out=self._da)
            self._da *= self.dt
            self.a += self._da

    def step(self, phi: np.ndarray, y: np.ndarray, phi_s: np.ndarray | None = None,
             s: np.ndarray | None = None) -> None:
        """One control period: predict, correct with (phi, y), then track with (phi_s, s).

        ``phi`` must be the regressor that belongs to the label ``y`` (the same samples,
        equally filtered); ``phi_s`` the one of the current state, which multiplies a^ in
        the control law (defaults to ``phi``). Without ``s`` the tracking term is skipped.
        """
        self.predict()
        self.correct(phi, y)
        if s is not None:
            self.track(phi if phi_s is None else phi_s, s)


def _invert_plus_diagonal(S: np.ndarray, r: np.ndarray, out: np.ndarray, out_flat: np.ndarray) -> None:
    """out = (S + diag(r))^-1 for the small innovation covariance: closed form for 1x1 and
    2x2 (np.linalg.inv costs more than the whole rest of the correction at this size)."""
    n = S.shape[0]
    if n == 1:
        out_flat[0] = 1.0 / (S[0, 0] + r[0])
    elif n == 2:
        (a, b), (c, d) = S.tolist()
        a, d = a + r[0], d + r[1]
        det = a * d - b * c
        out_flat[:] = (d / det, -b / det, -c / det, a / det)
    else:
        out[:] = np.linalg.inv(S + np.diag(r))
