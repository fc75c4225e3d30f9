"""The latent disturbance w_r: what nobody labels or measures, and what keeps drifting.

Paper Sec. II: besides the wind the experimenter sets, "latent disturbances persistently
fluctuate in the background" (nominal-model mismatch, air-plate effects, unpredictable
wind). Three such effects are simulated; every flight draws its own realisation.

1. **Battery sag** (nominal-model mismatch). The controller's model says a command T
   gives thrust T; the real thrust is kappa(t) T, where kappa starts at a per-flight
   value (battery charge, propeller wear: +-3 %) and falls linearly as the battery
   drains (0.05 to 0.2 % per second, i.e. 3 to 12 % over a one-minute flight, the range
   a Crazyflie's thrust at fixed PWM loses over a pack). The force error
   (kappa - 1) T b is *exactly* of the paper's form: a state-dependent shape (the
   commanded thrust along the body axis, both in the network input) times a slowly
   drifting coefficient.
2. **Background draft** (unpredictable wind). A slowly wandering, spatially uniform
   air current (thermal drafts and the room's circulation): an Ornstein-Uhlenbeck
   process per axis, time constant 20 s, standard deviation 0.3 m/s horizontally and
   0.15 m/s vertically. It adds to the fans' wind inside the drag law, so its force is
   the drag change it causes, which depends on the state and on the fans: mostly, but
   not exactly, a shape times a slow coefficient.
3. **Air plate** (paper Fig. 6b-c). A flat plate fixed above the rotors. Its effects:
   the rotor wash hitting it costs a fraction eta of the thrust (a force -eta T b), and
   eta flutters slowly (+-25 %, time constant 10 s: the plate and its mount flex with
   rotor speed and temperature); air crossing the plate's normal gives flat-plate drag
   -rho C_n A (v_n |v_n|)/2 along the normal; type 2 is mounted tilted, so its
   deflected wash pushes sideways along the body x axis (a force eta_side T e).
   Training uses type 1; the transfer experiment flies type 2 with models not retrained.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from hmac_mini.world.params import AIR_DENSITY
from hmac_mini.world.randomness import GaussianRows


@dataclass(frozen=True)
class AirPlate:
    """An air-plate configuration (paper Fig. 6b type 1, Fig. 6c type 2).

    Attributes:
        name: "type1" or "type2".
        area: plate area [m^2].
        normal_cd: flat-plate drag coefficient normal to the plate (1.2 for a square plate).
        download: mean fraction of the thrust lost to the wash hitting the plate.
        side: fraction of the thrust deflected along the body x axis (tilted mount).
    """

    name: str
    area: float
    normal_cd: float
    download: float
    side: float


AIR_PLATES: dict[str, AirPlate] = {
    p.name: p
    for p in (
        AirPlate("none", 0.0, 0.0, 0.0, 0.0),
        AirPlate("type1", area=0.0064, normal_cd=1.2, download=0.04, side=0.0),
        AirPlate("type2", area=0.0100, normal_cd=1.2, download=0.06, side=0.02),
    )
}


def air_plate(name: str) -> AirPlate:
    """Look a plate up by name, with an error that lists the valid names."""
    try:
        return AIR_PLATES[name]
    except KeyError:
        raise ValueError(f"unknown air plate {name!r}; valid: {', '.join(AIR_PLATES)}") from None


@dataclass(frozen=True)
class LatentParams:
    """Distributions of the per-flight latent realisation (see the module docstring)."""

    kappa0_range: tuple[float, float] = (0.97, 1.03)
    sag_rate_range: tuple[float, float] = (0.0005, 0.002)  # [1/s]
    draft_sigma: tuple[float, float] = (0.3, 0.15)  # [m/s], (x, z)
    draft_time: float = 20.0  # [s]
    flutter_sigma: float = 0.25  # relative
    flutter_time: float = 10.0  # [s]
    enabled: bool = True


class LatentDisturbance:
    """One flight's latent realisation: battery sag, background draft and air plate.

    ``reset`` draws the flight's constants and the draft's initial state from its
    stationary distribution; ``advance(dt)`` moves the slow processes forward.
    """

    def __init__(self, plate: AirPlate | str, params: LatentParams, rng: np.random.Generator):
        self.plate = air_plate(plate) if isinstance(plate, str) else plate
        self.params = params
        self._noise = GaussianRows(rng, 3)
        self.time = 0.0
        p = params
        self.kappa0 = rng.uniform(*p.kappa0_range) if p.enabled else 1.0
        self.sag_rate = rng.uniform(*p.sag_rate_range) if p.enabled else 0.0
        # Stationary start: the draft and flutter have been going on before take-off.
        self._draft = list(rng.standard_normal(2)) if p.enabled else [0.0, 0.0]
        self._flutter = float(rng.standard_normal()) if p.enabled else 0.0

    @property
    def kappa(self) -> float:
        """Thrust efficiency now: real thrust / commanded thrust (battery sag)."""
        return self.kappa0 - self.sag_rate * self.time

    def draft(self) -> tuple[float, float]:
        """Background draft velocity (dx, dz) [m/s]."""
        sx, sz = self.params.draft_sigma
        return sx * self._draft[0], sz * self._draft[1]

    @property
    def plate_download(self) -> float:
        """Fraction of thrust lost to the plate now (with the slow flutter)."""
        flutter = self.params.flutter_sigma * self._flutter
        return self.plate.download * max(0.0, 1.0 + flutter)

    def thrust_gains(self) -> tuple[float, float]:
        """How the real rotor force differs from the commanded thrust T.

        Returns (along, side): the real force is ``along * T`` on the thrust axis b and
        ``side * T`` on the body x axis e. ``along = kappa - eta`` (battery sag times the
        plate's download loss, to first order), ``side = eta_side``.
        """
        return self.kappa - self.plate_download, self.plate.side

    def plate_drag(self, rel_x: float, rel_z: float, cos_th: float, sin_th: float) -> tuple[float, float]:
        """Flat-plate drag [N] from the air crossing the plate's normal b = (-sin, cos)."""
        if self.plate.area == 0.0:
            return 0.0, 0.0
        v_normal = -sin_th * rel_x + cos_th * rel_z
        coef = -0.5 * AIR_DENSITY * self.plate.normal_cd * self.plate.area * v_normal * abs(v_normal)
        return -sin_th * coef, cos_th * coef

    def advance(self, dt: float) -> None:
        """Move the draft and the plate flutter forward by dt (exact OU steps)."""
        self.time += dt
        if not self.params.enabled:
            return
        p = self.params
        d = math.exp(-dt / p.draft_time)
        k = math.sqrt(1.0 - d * d)
        f = math.exp(-dt / p.flutter_time)
        kf = math.sqrt(1.0 - f * f)
        noise = self._noise.next_row()
        self._draft[0] = d * self._draft[0] + k * noise[0]
        self._draft[1] = d * self._draft[1] + k * noise[1]
        self._flutter = f * self._flutter + kf * noise[2]
