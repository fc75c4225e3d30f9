"""A synthetic latent force of a chosen shape, size and time scale: the regime map's device.

Not physics: a study knob, like :class:`hmac_mini.world.environment.Scenario`'s
``constant_force``, for mapping where the hierarchy pays (issue 10, step 3; chapter 7). The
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

from dataclasses import dataclass
import math

import numpy as np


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


def shape(beta: float, vx: float, vz: float) -> tuple[float, float]:
    """psi_beta(v): the force per unit coefficient along (x, z)."""
    out = vx * vz
    return (1.0 - beta) * vz + beta * out, (1.0 - beta) * vx + beta * out


class ShapedForceProcess:
    """One flight's coefficient a(t) of a :class:`ShapedForce`, drawn from its own generator."""

    def __init__(self, params: ShapedForce, rng: np.random.Generator):
        self.params = params
        self._rng = rng
        self.offset = float(rng.uniform(1.0 - params.spread, 1.0 + params.spread))
        self._wander = float(rng.standard_normal())

    @property
    def coefficient(self) -> float:
        p = self.params
        return p.size * (self.offset + p.spread * self._wander)

    def force(self, vx: float, vz: float) -> tuple[float, float]:
        a = self.coefficient
        fx, fz = shape(self.params.beta, vx, vz)
        return a * fx, a * fz

    def advance(self, dt: float) -> None:
        decay = math.exp(-dt / self.params.time_scale)
        self._wander = decay * self._wander + math.sqrt(1.0 - decay * decay) * float(self._rng.standard_normal())
