"""A synthetic latent force of a chosen shape, size and time scale: the regime map's device.

Not physics: a study knob, like :class:`hmac_mini.world.environment.Scenario`'s
``constant_force``, for mapping where the hierarchy pays (chapter 7). The
force is

    f_r,extra = a(t) psi_beta(v, theta, tau),   psi_beta = (1 - beta) psi_in + beta psi_out,

counted as latent, with the shapes (both axes, in N per unit coefficient)

    psi_in  = (v_z, v_x)          inside the manageable features' span (phi_m* has v_x, v_z)
    psi_out = (v_x v_z, v_x v_z)  outside it: it varies at the sums and differences of the
                                  path's two frequencies, which no phi_m* feature holds

and the coefficient a(t) = size (u + spread * o(t)): u uniform in [1 - spread, 1 + spread]
per flight, o(t) a unit Ornstein-Uhlenbeck process with time constant ``time_scale``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hmac_mini.world.randomness import GaussianRows


@dataclass(frozen=True)
class ShapedForce:
    """The synthetic latent force's parameters (module docstring).

    Attributes:
        size: the coefficient's scale [N per unit shape].
        beta: how far outside phi_m*'s span the shape lies, 0 (inside) to 1 (outside).
        time_scale: the coefficient's wander time constant [s].
        spread: relative per-flight spread and wander of the coefficient.
    """

    size: float
    beta: float = 1.0
    time_scale: float = 1000.0
    spread: float = 0.5

    def __post_init__(self):
        if not (self.size >= 0 and 0 <= self.beta <= 1 and self.time_scale > 0 and 0 <= self.spread < 1):
            raise ValueError(f"need size >= 0, 0 <= beta <= 1, time_scale > 0, 0 <= spread < 1; got {self}")


def shape(beta, vx, vz):
    """psi_beta(v): the force per unit coefficient along (x, z), for floats or arrays."""
    out = vx * vz
    return (1.0 - beta) * vz + beta * out, (1.0 - beta) * vx + beta * out


class ShapedForceProcess:
    """The coefficients a(t) of a batch of flights' synthetic forces, each flight from its own
    generator; a flight given None has no synthetic force (its force is zero)."""

    def __init__(self, params: Sequence[ShapedForce | None], rngs: Sequence[np.random.Generator]):
        self.params = list(params)
        self.active = np.array([p is not None for p in self.params])
        shaped = [p if p is not None else ShapedForce(0.0) for p in self.params]
        self._size, self._beta = (np.array([getattr(p, k) for p in shaped]) for k in ("size", "beta"))
        self._spread, self._time_scale = (np.array([getattr(p, k) for p in shaped]) for k in ("spread", "time_scale"))
        draws = [(float(rng.uniform(1.0 - p.spread, 1.0 + p.spread)), float(rng.standard_normal()))
                 if p is not None else (0.0, 0.0) for p, rng in zip(self.params, rngs)]
        self.offset = np.array([d[0] for d in draws])
        self._wander = np.array([d[1] for d in draws])
        self._noise = GaussianRows(rngs, 1, draws=list(self.active))

    @property
    def coefficient(self) -> np.ndarray:
        return self._size * (self.offset + self._spread * self._wander)

    def force(self, vx: np.ndarray, vz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.coefficient
        fx, fz = shape(self._beta, vx, vz)
        return a * fx, a * fz

    def advance(self, dt: float) -> None:
        decay = np.exp(-dt / self._time_scale)
        self._wander = decay * self._wander + np.sqrt(1.0 - decay * decay) * self._noise.next_rows()[:, 0]
