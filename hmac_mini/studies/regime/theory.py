"""The regime map's points as points of the linear-Gaussian theory (chapter 8).

:mod:`hmac_mini.studies.regime.regime_map` flies a planar vehicle with phi_m* and the synthetic
latent force a(t) psi_beta(v) of :mod:`hmac_mini.world.shaped_force`;
:mod:`hmac_mini.studies.regime.kalman_theory` is one axis with phi_m = 1 and a latent shape of
unit RMS. :func:`theory_point` maps one regime point onto one
:class:`~hmac_mini.studies.regime.kalman_theory.TheoryPoint`, axis by axis (what is exact and
what approximate is said there); :func:`theory_beside` puts the theory beside the map's points,
:func:`omega_sweep` and :func:`dimension_sweep` vary what the map has no axis for. The theory's
ratios (:func:`ratios`) are the regime's headroom in its terms: HMAC's mean-square error over
that of the better one-block filter (NF or NF5), of the position (what the flights measure) and
of the force estimate (what the Kalman filter minimises). Used in chapter 8, 'Where the
hierarchy pays: the regime map'.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.parallel import run_tasks
from hmac_mini.studies.headroom.results import PATHS
from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.regime.kalman_theory import TheoryPoint, filter_errors
from hmac_mini.world.shaped_force import ShapedForce, shape


def shape_rms(beta: float, paths=PATHS, samples: int = 2400) -> float:
    """RMS of psi_beta(v) along the reference paths over one common period (24 s), both axes
    and both paths pooled [m^2/s^2 or m/s, per unit coefficient]."""
    t = np.linspace(0.0, 24.0, samples, endpoint=False)  # 4 figure-8 periods, 3 wave periods
    squares = []
    for path in paths:
        states = make_trajectory(path, ramp=0.0).sample(t)  # no start-up ramp: the steady path
        fx, fz = shape(beta, states[:, 2], states[:, 3])
        squares += [np.mean(np.square(fx)), np.mean(np.square(fz))]
    return float(math.sqrt(np.mean(squares)))


def theory_point(point: dict, spread: float = ShapedForce(0.0).spread) -> TheoryPoint:
    """The theory's point for one regime point, axis by axis:

    * ``size`` -> ``sigma_r``: the RMS latent force per axis, size (1 + spread^2)^(1/2) (the
      level :func:`hmac_mini.studies.regime.regime_map.latent_gains` gives the coefficient)
      times the RMS of psi_beta along the figure-8 and the wave, both axes pooled
      (:func:`shape_rms`). *Approximate*: the theory's coefficient is a zero-mean
      Ornstein-Uhlenbeck process of that RMS; the regime's is a per-flight offset plus a
      wander of half its size.
    * ``beta`` -> ``beta``: the same meaning (0 in the manageable span, 1 outside it),
      *approximate* in kind: the theory's span is one constant feature, phi_m*'s a few state
      features, and its outside shape a sinusoid, the regime's v_x v_z.
    * ``time_scale`` -> ``time_scale_r``: the wander's time constant; *approximate*, since the
      regime's per-flight offset does not wander at all.
    * ``noise`` -> ``noise``: exact: the label noise's standard deviation on z is proportional
      to the velocity noise (:func:`hmac_mini.control.gains.label_noise_std`).
    * ``omega`` stays at the theory's 2.4 rad/s (the wave's vertical frequency): v_x v_z varies
      at 1.0 and 3.1 rad/s on the figure-8, 1.6 and 3.1 rad/s on the wave. The map has no axis
      for it (the paths set it); :func:`omega_sweep` varies it in the theory alone.
    """
    sigma_r = point["size"] * math.sqrt(1.0 + spread**2) * shape_rms(point["beta"])
    return TheoryPoint(
        sigma_r=sigma_r, time_scale_r=point["time_scale"], beta=point["beta"], noise=point["noise"]
    )


def ratios(errors: dict) -> dict:
    """HMAC over the better one-block filter: position and force mean-square errors."""
    position = {k: errors[k]["position_ms_m2"] for k in ("HMAC", "NF", "NF5")}
    force = {k: errors[k]["force_rms_N"] ** 2 for k in ("HMAC", "NF", "NF5")}
    return {
        "position": position["HMAC"] / min(position["NF"], position["NF5"]),
        "force": force["HMAC"] / min(force["NF"], force["NF5"]),
        "better_position": min(("NF", "NF5"), key=position.get),
        "better_force": min(("NF", "NF5"), key=force.get),
    }


@dataclass(frozen=True)
class TheoryRow:
    """One row of the theory (:func:`theory_beside`, :func:`omega_sweep`,
    :func:`dimension_sweep`), read by name: its :class:`TheoryPoint`, the filters' errors and
    HMAC's ratios over the better one-block filter (:func:`ratios`). ``record``: the JSON."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> TheoryRow:
        """A theory row as the functions here return it (and the chapter writes it)."""
        return cls(record)

    def _get(self, key: str):
        return read_field(self.record, key, "a theory row")

    @property
    def theory_point(self) -> TheoryPoint:
        """The theory's point (sigma_r, omega, latent_dim, ...)."""
        return TheoryPoint(**self._get("theory_point"))

    @property
    def position(self) -> float:
        """HMAC's position mean-square error over the better one-block filter's."""
        return self._get("position")

    @property
    def force(self) -> float:
        """HMAC's force-estimate mean-square error over the better one-block filter's."""
        return self._get("force")

    def force_rms(self, filter_name: str) -> float:
        """A filter's ("HMAC", "NF", "NF5") RMS force-estimate error [N]."""
        errors = read_field(self._get("errors"), filter_name, "a theory row's errors")
        return read_field(errors, "force_rms_N", f"the errors of {filter_name}")

    @property
    def filters(self) -> list[str]:
        """The filters whose errors it holds."""
        return list(self._get("errors"))


OMEGAS = (1.0, 7.0, 15.0)
"""The shape's frequencies [rad/s] of :func:`omega_sweep`, besides the theory's 2.4."""


def _row(point: dict, omega: float | None = None) -> dict:
    theory = theory_point(point)
    if omega is not None:
        theory = replace(theory, omega=float(omega))
    errors = filter_errors(theory)
    return {"point": point, "theory_point": asdict(theory), "errors": errors, **ratios(errors)}


def _omega_row(args) -> dict:
    return _row(*args)


def theory_beside(points: list[dict], jobs: int = 1) -> list[dict]:
    """Per regime point (same order): its theory point, the filters' errors and the ratios, over
    ``jobs`` worker processes (:func:`hmac_mini.parallel.run_tasks`)."""
    return run_tasks(_row, points, jobs)


def omega_sweep(point: dict, omegas=OMEGAS, jobs: int = 1) -> list[dict]:
    """The theory at one regime point with the latent shape's frequency omega [rad/s] varied
    (how fast the shape varies along the path, which the map's paths fix), one row per omega."""
    return run_tasks(_omega_row, [(point, omega) for omega in omegas], jobs)


def dimension_row(point: TheoryPoint) -> dict:
    errors = filter_errors(point)
    return {"theory_point": asdict(point), "errors": errors, **ratios(errors)}


def dimension_sweep(dims=range(1, 9), sizes=(0.05,), jobs: int = 1, **point) -> list[dict]:
    """The theory along the latent dimension: per number of latent shapes and total latent size
    sigma_r [N] (each shape sigma_r / sqrt(dim), :class:`TheoryPoint`), the filters' errors and
    HMAC's ratios over the better one-block filter; ``point``: the other fields of the
    :class:`TheoryPoint` (time scale, noise, omega). Rows size by size, dimension by dimension."""
    grid = [
        TheoryPoint(sigma_r=float(size), latent_dim=int(dim), **point)
        for size in sizes
        for dim in dims
    ]
    return run_tasks(dimension_row, grid, jobs)
