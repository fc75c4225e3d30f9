"""One flight analysed end to end for chapter 6: the replay of eqs. 7-8, the true coefficients
(6.2), the closed loop (6.3), V (6.7) and the step maps (6.13), with the bounds they are
checked against (:mod:`hmac_mini.studies.stability.lyapunov` holds each equation's function).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from hmac_mini.control.adaptive_controller import CompositeAdaptiveController
from hmac_mini.control.gains import ADAPTIVE_GAINS, AdaptiveGains
from hmac_mini.flight.records import FlightLog
from hmac_mini.studies.record_fields import read_fields
from hmac_mini.studies.stability.bounds import LoopGains, loop_gains
from hmac_mini.studies.stability.discrete import Assumptions, filter_contraction
from hmac_mini.studies.stability.lyapunov import (
    AdaptationReplay,
    StepMaps,
    closed_loop_residual,
    lyapunov_parts,
    replay_adaptations,
    representation_error,
    step_maps,
    tracking_errors,
    true_coefficients,
)

TRUE_A_WINDOW = 1.0
"""[s] the window of eq. 6.2's true a: short enough to follow the wind the vehicle meets as
the paths cross the jets, long enough to leave the fans' turbulence in d (chapter 6 gives the
reason and shows shorter and longer windows)."""


@dataclass(frozen=True)
class FlightAnalysis:
    """Everything chapter 6 computes along one flight (rows: control ticks).

    q_err, s: eq. 6.1 (true state); a: eq. 6.2's true a; a_tilde = a^ - a; d: the
    representation error f - Phi a; d_bar: eq. 6.3's residual; V_s, V_a: the two terms of
    eq. 6.7; maps: eq. 6.13; envelope: sqrt V's bound from eq. 6.14 (block form).
    """

    gains: LoopGains
    replay: AdaptationReplay
    q_err: np.ndarray
    s: np.ndarray
    a: np.ndarray
    a_tilde: np.ndarray
    d: np.ndarray
    d_bar: np.ndarray
    V_s: np.ndarray
    V_a: np.ndarray
    maps: StepMaps
    envelope: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.replay.t

    @property
    def V(self) -> np.ndarray:
        return self.V_s + self.V_a

    def disturbance_bounds(self) -> dict[str, float]:
        """This flight's suprema of what the theorem bounds: |d_bar| (the d of eq. 6.3),
        |a' + lambda a| (as delta / dt), |eps|, |Phi| and |Phi_f| (largest singular value) and
        |s_meas - s|. They may serve as stated bounds for *other* flights, never for this one."""
        g, r = self.gains, self.replay
        delta = self.a[1:] - np.exp(-g.forgetting * g.dt) * self.a[:-1]
        eps = r.label[1:] - np.einsum("kij,kj->ki", r.phi_f[1:], self.a[1:])
        phi_max = max(
            np.linalg.norm(r.phi, 2, axis=(1, 2)).max(),
            np.linalg.norm(r.phi_f[1:], 2, axis=(1, 2)).max(),
        )
        return {
            "phi_max": float(phi_max),
            "d_max": float(np.linalg.norm(self.d_bar, axis=1).max()),
            "drift_max": float(np.linalg.norm(delta, axis=1).max() / g.dt),
            "label_error_max": float(np.linalg.norm(eps, axis=1).max()),
            "s_noise_max": float(np.linalg.norm(r.s_meas - self.s, axis=1).max()),
        }

    def filter_contraction(self) -> np.ndarray:
        """|P_{k+1}^-1/2 (I - G Phi_f) F P_k^1/2|^2 per tick (N-1,): eq. 6.18's left side as
        the flight's filter ran it (compare with its bound from the gains)."""
        r = self.replay
        return filter_contraction(r.P[:-1], r.P[1:], r.gain[1:], r.phi_f[1:], self.gains)

    def force_error(self) -> np.ndarray:
        """d_bar - Phi a~ per interval (N-1, 2) [N]: everything that drives s in eq. 6.3."""
        return self.d_bar - np.einsum("kij,kj->ki", self.replay.phi[:-1], self.a_tilde[:-1])

    def cascade_bound(self) -> np.ndarray:
        """|s_k| <= b_k (N,) [m/s] from eq. 6.3 alone, driven by the measured force error: an
        algebra check of eq. 6.3's recursion, not a bound from assumptions.
        s_{k+1} = (1 - dt K/m) s_k + (dt/m) u_k with u = d_bar - Phi a~, so
        b_{k+1} = (1 - dt K/m) b_k + (dt/m) |u_k|, b_0 = |s_0|; the ultimate value is sup |u| / K,
        and |q~| follows with 1/Lambda (s = q~' + Lambda q~)."""
        g = self.gains
        keep = abs(1.0 - g.dt * g.K / g.mass)
        u = np.linalg.norm(self.force_error(), axis=1)
        out = np.empty(len(self.s))
        out[0] = np.linalg.norm(self.s[0])
        for k in range(len(u)):
            out[k + 1] = keep * out[k] + g.dt / g.mass * u[k]
        return out


def stated_assumptions(others: Sequence[FlightAnalysis]) -> Assumptions:
    """The theorem's bounds stated from other flights (the largest of their suprema): what a
    check of one flight may assume without looking at it (chapter 6)."""
    bounds = [other.disturbance_bounds() for other in others]
    if not bounds:
        raise ValueError("stated_assumptions needs at least one other flight")
    return Assumptions(**{key: max(b[key] for b in bounds) for key in bounds[0]})


def analyse_flight(
    controller: CompositeAdaptiveController,
    log: FlightLog,
    window: float = TRUE_A_WINDOW,
    a0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
    gains: AdaptiveGains = ADAPTIVE_GAINS,
) -> FlightAnalysis:
    """Replay the flight's adaptation, define the true a (eq. 6.2), and compute V (eq. 6.7),
    the closed loop's residual (eq. 6.3), the step maps (eq. 6.13) and the envelope (eq. 6.14).
    ``controller`` is the one that flew (its K and Lambda as flown); ``a0``, ``P0`` its initial
    a^ and P if it did not start from (0, the prior). A batch of one of :func:`analyse_flights`."""
    return analyse_flights(controller, [log], window, a0, P0, gains)[0]


def analyse_flights(
    controller: CompositeAdaptiveController,
    logs: Sequence[FlightLog],
    window: float = TRUE_A_WINDOW,
    a0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
    gains: AdaptiveGains = ADAPTIVE_GAINS,
) -> list[FlightAnalysis]:
    """:func:`analyse_flight` for every flight ``controller`` flew (one object may have flown
    them all, in one batch), their adaptations replayed together (:func:`replay_adaptations`);
    one :class:`FlightAnalysis` per log, each what that flight gives alone."""
    g = loop_gains(controller)
    replays = replay_adaptations(controller, logs, gains=gains, a0=a0, P0=P0)
    return [_analysis(g, replay, log, window) for replay, log in zip(replays, logs)]


def _analysis(
    g: LoopGains, replay: AdaptationReplay, log: FlightLog, window: float
) -> FlightAnalysis:
    a = true_coefficients(replay.phi, log.f_true, window, g.dt, g.prior_variance, g.label_variance)
    q_err, s = tracking_errors(log, g.Lambda)
    a_tilde = replay.a_hat - a
    v_s, v_a = lyapunov_parts(s, a_tilde, replay.P, g.mass)
    maps = step_maps(log, replay, a, g)
    blocks = maps.block_envelope()
    return FlightAnalysis(
        g,
        replay,
        q_err,
        s,
        a,
        a_tilde,
        representation_error(replay.phi, log.f_true, a),
        closed_loop_residual(s, a_tilde, replay.phi, g.K, g.mass, g.dt),
        v_s,
        v_a,
        maps,
        np.linalg.norm(blocks, axis=1),
    )


class Spread(NamedTuple):
    """The smallest and the largest value of one number over a set of flights (not an
    interval over seeds: every flight is checked, and the spread is what they gave)."""

    low: float
    high: float


@dataclass(frozen=True)
class StabilitySummary:
    """One controller's checks over all its analysed flights (chapter 6's ``summary``), read by
    name. Made from the record the chapter keeps (:meth:`from_record`), whose spreads are
    [smallest, largest] lists; the names are those of the per-flight checks."""

    flights: int
    crashed: int
    envelope_holds: bool  # V <= E^2 on every flight
    a_priori_holds: bool
    cascade_holds: bool
    assumptions_held: bool
    V_max_over_envelope_max: Spread
    nees_per_parameter: Spread
    cascade_over_s_after_ramp: Spread
    a_priori_looseness: Spread
    a_priori_over_V_max: Spread
    realized_rate: Spread  # [1/s]
    contraction_max: Spread  # the worst filter step (eq. 6.18's left side)
    contraction_max_after_1s: Spread
    a_priori_radius: Spread  # spectral radius of the a-priori recursion's matrix N
    identity_error_max: float
    V_max: float
    alpha: float  # [1/s] the rate from the gains
    rho2: float  # eq. 6.18's bound on a filter step
    P_below_P_bar_max: float
    P_min_eig_min: float
    p_min_bound: float
    p_min_continuous: float
    s_max: float  # [m/s]
    q_max_mm: float  # [mm]

    @classmethod
    def from_record(cls, record: dict) -> StabilitySummary:
        """The summary from its record; a :class:`RecordKeyError` names every missing key."""
        values = read_fields(record, [f.name for f in fields(cls)], "the stability summary")
        return cls(
            **{
                f.name: Spread(*values[f.name]) if f.type == "Spread" else values[f.name]
                for f in fields(cls)
            }
        )

    def to_record(self) -> dict:
        """The record it was made from: spreads as [smallest, largest] lists."""
        return {
            f.name: list(v) if isinstance(v := getattr(self, f.name), Spread) else v
            for f in fields(self)
        }
