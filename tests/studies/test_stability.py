"""Chapter 6's stability argument: the Kalman filter inside eqs. 7-8, the bounds along flights,
the python-control certificate, and the quick-mode chapter with its recording."""

from __future__ import annotations

import math

import numpy as np
import pytest
from chapter_runner import run_chapter

from hmac_mini.control.composite import CompositeAdaptation
from hmac_mini.control.factory import make_controller
from hmac_mini.control.gains import ADAPTIVE_GAINS, LATENT, MANAGEABLE
from hmac_mini.flight.simulator import Simulator
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.studies.stability import bounds, discrete
from hmac_mini.studies.stability import lyapunov as st
from hmac_mini.studies.stability.analysis import analyse_flight, analyse_flights, stated_assumptions
from hmac_mini.views import entity_paths, read_scalars
from hmac_mini.world.environment import Scenario

DT = 0.01


def smooth_features():
    """Fixed, bounded feature functions of the network input (the analysis must not care
    which features fly): phi_m = (1, tanh v_x, tanh v_z), phi_r = the mean normalised thrust
    along the body axis b(theta) = (-sin, cos)."""

    def phi_m(x):
        return np.array([1.0, math.tanh(x[0]), math.tanh(x[1])])

    def phi_r(x):
        t = 0.5 * (x[4] + x[5])
        return np.array([-t * x[3], t * x[2]])

    return {"phi_m": phi_m, "phi_r": phi_r}


def book_filter(tracking: bool) -> CompositeAdaptation:
    blocks = (MANAGEABLE, LATENT)
    return CompositeAdaptation(
        (3, 2),
        [b.forgetting for b in blocks],
        [b.process_noise for b in blocks],
        [b.prior_variance for b in blocks],
        ADAPTIVE_GAINS.label_variance(),
        DT,
        tracking=tracking,
    )


# --- the Kalman filter ---------------------------------------------------------------------
def test_filterpy_and_hmac_mini_agree_step_for_step_over_a_long_random_sequence():
    rng = np.random.default_rng(11)
    ad = book_filter(tracking=False)
    kf = bounds.kalman_filter_like(ad)
    worst_a, worst_p = 0.0, 0.0
    for k in range(10_000):
        # features of varying size, a block sometimes silent; labels of the book's size
        rows = [rng.choice([0.0, 0.1, 1.0, 3.0]) * rng.standard_normal(3), rng.standard_normal(2)]
        phi = ad.regressor(rows)
        y = 0.05 * rng.standard_normal(2)
        ad.step(phi, y)
        kf.predict()
        kf.update(y, H=phi)
        worst_a = max(worst_a, float(np.max(np.abs(ad.a[0] - kf.x))))  # the filter's one flight
        worst_p = max(worst_p, float(np.max(np.abs(ad.P[0] - kf.P)) / np.max(np.abs(ad.P[0]))))
    assert worst_a < 1e-13  # |a^| is of order 0.05: agreement to ~1e-12 relative or better
    assert worst_p < 1e-11


def test_the_tracking_term_is_filterpys_step_plus_dt_P_phi_transpose_s():
    rng = np.random.default_rng(12)
    ad = book_filter(tracking=True)
    kf = bounds.kalman_filter_like(ad)
    for _ in range(2_000):
        phi_f = ad.regressor([rng.standard_normal(3), rng.standard_normal(2)])
        phi = ad.regressor([rng.standard_normal(3), rng.standard_normal(2)])
        y, s = 0.05 * rng.standard_normal(2), 0.05 * rng.standard_normal(2)
        ad.step(phi_f, y, phi, s)
        kf.predict()
        kf.update(y, H=phi_f)
        kf.x = kf.x + DT * kf.P @ phi.T @ s  # eq. 7's last term
    np.testing.assert_allclose(ad.a[0], kf.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ad.P[0], kf.P, rtol=1e-10, atol=0)


# --- the bounds along flights ------------------------------------------------------------------
@pytest.fixture(scope="module")
def quick_flights():
    """HMAC (fixed smooth features) and NF-C, 6 s figure-8s in wind3, three seeds, both plates."""
    out = []
    for plate, seed in (("type1", 1), ("type2", 2), ("type1", 3)):
        sim = Simulator(Scenario("wind3", plate))
        for name in ("HMAC", "NF-C"):
            ctrl = make_controller(
                name, features=smooth_features() if name == "HMAC" else None, record=True
            )
            log = sim.fly(ctrl, make_trajectory("figure8"), 6.0, seed=seed)
            out.append((name, plate, seed, ctrl, log, analyse_flight(ctrl, log)))
    return out


def test_the_replay_reproduces_the_flown_estimate_bit_for_bit(quick_flights):
    for name, plate, seed, ctrl, log, analysis in quick_flights:
        assert not log.status.crashed, (name, plate, seed)
        np.testing.assert_array_equal(analysis.replay.a_hat, ctrl.history()["a"])


def test_flights_flown_and_replayed_as_one_batch_are_each_what_it_is_alone(quick_flights):
    # One HMAC object flies the fixture's flights in lockstep (one row each; the second one
    # shorter, as a crash would leave it); analyse_flights replays them together.
    from hmac_mini.flight.simulator import Flight

    alone = [
        (plate, seed, log, an) for name, plate, seed, _, log, an in quick_flights if name == "HMAC"
    ]
    ctrl = make_controller("HMAC", features=smooth_features(), record=True)
    durations = [6.0, 3.0] + [6.0] * (len(alone) - 2)
    flights = [
        Flight(ctrl, make_trajectory("figure8"), d, seed, Scenario("wind3", plate), keep_log=True)
        for (plate, seed, *_), d in zip(alone, durations)
    ]
    logs = [r.log for r in Simulator().fly_batch(flights)]
    analyses = analyse_flights(ctrl, logs)
    for i, ((plate, seed, log, an), batch_log, batch_an) in enumerate(zip(alone, logs, analyses)):
        n = len(batch_log)
        assert n == int(round(durations[i] / DT))
        np.testing.assert_array_equal(batch_log.data, log.data[:n])
        np.testing.assert_array_equal(batch_an.replay.a_hat, ctrl.history(i)["a"][:n])
        for field in (
            "a_hat",
            "P",
            "P_prior",
            "gain",
            "phi",
            "phi_f",
            "label",
            "s_meas",
            "labelled",
        ):
            np.testing.assert_array_equal(
                getattr(batch_an.replay, field), getattr(an.replay, field)[:n], field
            )
        if n == len(log):
            for field in ("a", "s", "V_s", "V_a", "envelope"):
                np.testing.assert_array_equal(getattr(batch_an, field), getattr(an, field), field)


def test_eq_6_13_is_exact_and_V_stays_under_both_envelopes(quick_flights):
    for name, plate, seed, ctrl, log, an in quick_flights:
        label = (name, plate, seed)
        assert an.maps.identity_error() < 1e-12, label
        np.testing.assert_allclose(an.V, an.maps.V, rtol=1e-10)
        assert np.all(np.sqrt(an.V) <= an.envelope * (1 + 1e-12)), label  # eq. 6.14
        assert np.all(np.linalg.norm(an.s, axis=1) <= an.cascade_bound() * (1 + 1e-12)), label


def test_eq_6_13_is_an_algebra_check_it_fails_for_a_wrong_map_not_for_wrong_physics(quick_flights):
    import dataclasses

    for name, plate, seed, ctrl, log, an in quick_flights[:2]:
        # K of the wrong sign in the map: d_bar is a remainder and absorbs it, the identity holds
        flipped = dataclasses.replace(an.gains, K=-an.gains.K)
        assert st.step_maps(log, an.replay, an.a, flipped).identity_error() < 1e-12, name
        # the map written without the tracking term the filter ran: the identity fails
        untracked = dataclasses.replace(an.gains, tracking=False)
        assert st.step_maps(log, an.replay, an.a, untracked).identity_error() > 1e-9, name


def test_the_a_priori_envelope_from_other_flights_bounds_each_flight_and_can_fail(quick_flights):
    for name in ("HMAC", "NF-C"):
        own = [an for n, *_, an in quick_flights if n == name]
        for i, an in enumerate(own):
            assumed = stated_assumptions(own[:i] + own[i + 1 :])  # never this flight's suprema
            envelope = discrete.a_priori_envelope(an.gains, assumed)
            z0_s, z0_a = np.linalg.norm(an.maps.z[0, :2]), np.linalg.norm(an.maps.z[0, 2:])
            bound = envelope.run(z0_s, z0_a, len(an.V) - 1)
            assert np.all(np.sqrt(an.V) <= bound), (name, i)
            loose = envelope.looseness(np.sqrt(an.V), z0_s, z0_a)
            assert 1.0 < loose < math.inf
            # the assumption broken (bounds below what the flight meets): the check fails
            broken = discrete.a_priori_envelope(an.gains, assumed.scaled(0.9 / loose))
            assert np.any(np.sqrt(an.V) > broken.run(z0_s, z0_a, len(an.V) - 1)), (name, i)


# --- the discrete-time theorem (eqs. 6.18-6.19) -------------------------------------------------
@pytest.mark.parametrize("name", ["NF-C", "HMAC"])
def test_the_contraction_bound_of_eq_6_18_on_random_steps_and_where_it_fails(name):
    ctrl = make_controller(name, features=smooth_features() if name == "HMAC" else None)
    g = bounds.loop_gains(ctrl)
    rho2 = discrete.contraction_bound(g)
    # with the book's gains (P0 = Q / (2 lambda)) the bound is exp(-2 lambda_min dt)
    assert rho2 == pytest.approx(math.exp(-2 * g.forgetting.min() * g.dt), rel=1e-12)
    steps = discrete.random_steps(
        st.clone_adaptation(ctrl.adaptation), g, 1000, np.random.default_rng(3)
    )
    assert steps.information_form_error < 1e-9  # I - G Phi = P+ (P-)^-1
    assert np.all(steps.contraction <= rho2 * (1 + 1e-12))
    assert steps.contraction.max() > rho2 * (1 - 1e-9)  # reached (P = P_bar, no excitation)
    beyond = discrete.random_steps(
        st.clone_adaptation(ctrl.adaptation), g, 1000, np.random.default_rng(4), scale=4.0
    )  # P = 4 P_bar breaks the assumption P <= P_bar
    assert np.mean(beyond.contraction > rho2 * (1 + 1e-9)) > 0.2


def test_the_filter_contraction_along_flights_is_under_its_bound(quick_flights):
    for name, plate, seed, ctrl, log, an in quick_flights:
        rho2 = discrete.contraction_bound(an.gains)
        measured = an.filter_contraction()
        assert np.all(measured <= rho2 * (1 + 1e-12)), (name, plate, seed)
        if name == "NF-C":  # the constant feature excites every direction at every tick
            assert measured.max() < 0.5
        else:  # the latent directions, unexcited at the start, reach the bound
            assert measured.max() > rho2 * (1 - 1e-9)


@pytest.mark.parametrize("name", ["NF-C", "HMAC"])
def test_without_the_tracking_term_V_gamma_decreases_above_the_weight_of_eq_6_19(name):
    ctrl = make_controller(name, features=smooth_features() if name == "HMAC" else None)
    g, ad = bounds.loop_gains(ctrl), ctrl.adaptation
    rate = bounds.rate_from_gains(g)
    rng = np.random.default_rng(5)
    for _ in range(200):
        q, _ = np.linalg.qr(rng.standard_normal((ad.n, ad.n)))
        P = (
            np.sqrt(rate.p_bar)[:, None]
            * (q * rng.uniform(0.01, 1.0, ad.n))
            @ q.T
            * np.sqrt(rate.p_bar)
        )
        Phi = ad.regressor([rng.standard_normal(d) for d in ad.block_dims])
        Phi_f = rng.choice([0.0, 1.0]) * ad.regressor(
            [rng.standard_normal(d) for d in ad.block_dims]
        )
        weight = 1.01 * float(discrete.cascade_weight(P, Phi, g))
        assert np.linalg.eigvalsh(discrete.no_tracking_form(P, Phi, Phi_f, g, weight)).min() > 0
    # the counterexample: P = P_bar, no data, Phi along a coefficient of the slowest block
    slowest = int(np.argmin(g.process_noise / rate.p_bar))
    P, Phi = np.diag(rate.p_bar), np.zeros((2, ad.n))
    Phi[0, slowest] = 1.0
    star = float(discrete.cascade_weight(P, Phi, g))
    below = discrete.no_tracking_form(P, Phi, 0 * Phi, g, 0.99 * star)
    above = discrete.no_tracking_form(P, Phi, 0 * Phi, g, 1.01 * star)
    assert np.linalg.eigvalsh(below).min() < 0 < np.linalg.eigvalsh(above).min()
    # at the largest P_bar with a unit feature the weight is 1 / eq. 6.15's margin: equal
    # weights (gamma = 1) fail exactly where that margin is below 1
    widest = np.zeros((2, ad.n))
    widest[0, int(np.argmax(rate.p_bar))] = 1.0
    assert float(discrete.cascade_weight(P, widest, g)) == pytest.approx(
        1 / bounds.small_gain_margin(g, 1.0)
    )


@pytest.mark.parametrize("name", ["NF-C", "HMAC"])
def test_the_mean_square_statement_where_the_model_holds_and_where_R_is_misstated(name):
    ctrl = make_controller(name, features=smooth_features() if name == "HMAC" else None)
    ad = st.clone_adaptation(ctrl.adaptation, tracking=False)
    nees = discrete.model_matched_nees(ad, 200, 100, np.random.default_rng(6))
    # 100 runs x 200 steps of a chi-square with n degrees of freedom: the mean is n within a few %
    assert nees.mean() == pytest.approx(ad.n, rel=0.1)
    wrong = discrete.model_matched_nees(
        ad, 200, 100, np.random.default_rng(6), told_label_variance=0.01
    )
    assert wrong.mean() > 5 * ad.n


def test_the_rate_from_the_gains_is_never_faster_than_the_realized_one(quick_flights):
    for name, plate, seed, ctrl, log, an in quick_flights:
        rate = bounds.rate_from_gains(an.gains)
        assert rate.holds
        realized = an.maps.realized_rate()[-1]
        assert realized >= rate.alpha, (name, plate, seed, realized, rate.alpha)
        if (
            name == "NF-C"
        ):  # the constant feature is always excited: the feedback K/m is the slowest part
            assert realized == pytest.approx(rate.alpha_s, rel=0.05)


def test_P_stays_between_the_bounds_of_eq_6_9(quick_flights):
    for name, plate, seed, ctrl, log, an in quick_flights:
        rate = bounds.rate_from_gains(an.gains)
        P = an.replay.P
        assert np.max(np.linalg.eigvalsh(P - np.diag(rate.p_bar))) < 1e-15
        p_min = bounds.p_min_bound(an.gains, an.disturbance_bounds()["phi_max"])
        assert np.min(np.linalg.eigvalsh(P)) >= p_min
    # the continuous-time bound does not hold for the discrete filter's P (the chapter says so)
    nfc = next(an for name, *_, an in quick_flights if name == "NF-C")
    continuous = bounds.p_min_bound(nfc.gains, 1.0, discrete=False)
    assert np.min(np.linalg.eigvalsh(nfc.replay.P)) < continuous


def test_the_rate_formula_of_eq_6_10():
    nfc, hmac = (
        bounds.loop_gains(make_controller(n, features=smooth_features() if n == "HMAC" else None))
        for n in ("NF-C", "HMAC")
    )
    # gains.py sets P0 = Q / (2 lambda) in every block, so alpha = min(K/m, lambda_min)
    assert bounds.rate_from_gains(nfc).alpha == pytest.approx(MANAGEABLE.forgetting)
    assert bounds.rate_from_gains(hmac).alpha == pytest.approx(LATENT.forgetting)
    # a prior larger than the stationary variance sets P_bar = P0 and alpha = Q / (2 P0)
    wide = bounds.LoopGains(**{**vars(nfc), "prior_variance": 4.0 * nfc.prior_variance})
    expected = MANAGEABLE.process_noise / (2 * 4.0 * MANAGEABLE.prior_variance)
    assert bounds.rate_from_gains(wide).alpha == pytest.approx(expected)
    # feedback slower than the estimator
    slow = bounds.LoopGains(**{**vars(nfc), "K": 0.05 * nfc.mass})
    assert bounds.rate_from_gains(slow).alpha == pytest.approx(0.05)


def test_a_flipped_feedback_gain_fails_the_condition_and_V_grows(quick_flights):
    good = next(
        an
        for name, plate, seed, *_, an in quick_flights
        if (name, plate, seed) == ("HMAC", "type1", 1)
    )
    ctrl = make_controller("HMAC", features=smooth_features(), record=True)
    ctrl.K = -ctrl.K
    log = Simulator(Scenario("wind3", "type1")).fly(ctrl, make_trajectory("figure8"), 6.0, seed=1)
    an = analyse_flight(ctrl, log)
    rate = bounds.rate_from_gains(an.gains)
    assert not rate.conditions["K > 0"] and rate.alpha < 0
    with pytest.raises(ValueError, match="no ultimate bound"):
        bounds.ultimate_bound(an.gains, 1.0, 1.0, 1.0, 1.0)
    assert log.status.crashed
    assert (
        an.maps.realized_rate()[-1] < -0.5 * abs(ctrl.K) / ctrl.mass
    )  # the loop diverges at about |K|/m
    assert an.V_s.max() > 100 * good.V_s.max()
    assert an.maps.identity_error() < 1e-12  # eq. 6.13 still describes it exactly


def test_the_papers_printed_reference_velocity_breaks_only_the_lambda_condition():
    ctrl = make_controller("HMAC", features=smooth_features(), record=True)
    ctrl.Lambda = -ctrl.Lambda
    rate = bounds.rate_from_gains(bounds.loop_gains(ctrl))
    failed = [k for k, v in rate.conditions.items() if not v]
    assert failed == ["Lambda > 0 (s bounded => q~ bounded)"] and rate.alpha > 0
    log = Simulator(Scenario("wind3", "type1")).fly(ctrl, make_trajectory("figure8"), 6.0, seed=1)
    assert log.status.crashed


def test_small_gain_margin_of_eq_6_15_is_the_definiteness_of_the_quadratic_form():
    """Without the tracking term, V' <= -[|sqrt(m) s|, |P^-1/2 a~|] S [.,.]^T with
    S = [[2K/m, -b], [-b, c]], b = phi_max sqrt(p_max) / sqrt(m): S > 0 exactly when the margin
    > 1."""
    nfc = bounds.loop_gains(make_controller("NF-C"))
    rate = bounds.rate_from_gains(nfc)
    assert bounds.small_gain_margin(nfc, 1.0) > 1.0  # the book's NF-C gains
    for phi_max in (1.0, 5.0, 8.0, 12.0):
        margin = bounds.small_gain_margin(nfc, phi_max)
        b = phi_max * math.sqrt(rate.p_max) / math.sqrt(nfc.mass)
        S = np.array([[2 * nfc.K / nfc.mass, -b], [-b, 2 * rate.alpha_a]])
        assert (np.linalg.eigvalsh(S).min() > 0) == (margin > 1.0), phi_max
    assert (
        bounds.small_gain_margin(nfc, 12.0) < 1.0 < bounds.small_gain_margin(nfc, 5.0)
    )  # the sweep crosses the line


def test_tracking_off_replay_is_filterpy_on_a_flights_own_data(quick_flights):
    name, plate, seed, ctrl, log, an = next(f for f in quick_flights if f[0] == "HMAC")
    off = st.replay_adaptation(ctrl, log, tracking=False)
    kf = bounds.kalman_filter_like(st.clone_adaptation(ctrl.adaptation, tracking=False))
    for k in range(1, len(log)):
        kf.predict()
        kf.update(off.label[k], H=off.phi_f[k])
        np.testing.assert_allclose(kf.x, off.a_hat[k], rtol=0, atol=1e-14)
    np.testing.assert_allclose(kf.P, off.P[-1], rtol=1e-11, atol=0)


# --- the linear part with python-control ---------------------------------------------------------
@pytest.mark.parametrize("k_over_m, lam", [(4.5, 4.5), (2.0, 6.0), (9.0, 3.0)])
def test_the_lyap_certificate_exists_exactly_up_to_the_eigenvalue_rate(k_over_m, lam):
    import control

    mass = 0.041
    system = bounds.frozen_estimate_system(k_over_m * mass, lam, mass)
    poles = np.sort(control.poles(system).real)
    np.testing.assert_allclose(poles, np.sort([-lam, -k_over_m]), rtol=1e-12)
    rate = min(lam, k_over_m)
    below = bounds.decay_certificate(system.A, 0.98 * rate)
    above = bounds.decay_certificate(system.A, 1.02 * rate)
    assert np.all(np.linalg.eigvalsh(0.5 * (below + below.T)) > 0)
    assert np.any(np.linalg.eigvalsh(0.5 * (above + above.T)) < 0)
    # the certificate's promise: |x(t)| <= sqrt(cond X) exp(-sigma t) |x0| along x' = A x
    sigma = 0.98 * rate
    t = np.linspace(0.0, 3.0, 601)
    for x0 in ([0.01, 0.0], [0.0, 0.05], [0.01, -0.05]):
        states = control.initial_response(system, T=t, X0=x0).states
        eig = np.linalg.eigvalsh(below)
        bound = math.sqrt(eig[-1] / eig[0]) * np.exp(-sigma * t) * np.linalg.norm(x0)
        assert np.all(np.linalg.norm(states, axis=0) <= bound * (1 + 1e-6))


def test_nfc_adaptive_loop_at_a_settled_gain_is_certified_exactly_up_to_its_rate():
    g = bounds.loop_gains(make_controller("NF-C"))
    for p in (1e-6, 1.4e-5, 1e-4):
        A = bounds.adaptive_loop_at_settled_gain(g, p)
        rate = float(-np.max(np.linalg.eigvals(A).real))
        assert rate > 0  # stable at every settled gain
        below, above = (bounds.decay_certificate(A, f * rate) for f in (0.98, 1.02))
        assert np.all(np.linalg.eigvalsh(0.5 * (below + below.T)) > 0)
        assert np.any(np.linalg.eigvalsh(0.5 * (above + above.T)) < 0)


# --- the chapter ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def chapter6(quick_output):
    from hmac_mini.views.prose import claims_made

    before = len(claims_made())
    chapter = run_chapter("06_stability", quick_output("ch6"))
    return {**chapter, "claims_of_this_run": claims_made()[before:]}


def test_chapter6_shows_the_functions_its_check_runs(chapter6):
    from hmac_mini.views.source import source_of

    shown = chapter6["check_sources"]
    assert shown == [source_of(st.lyapunov_parts), source_of(st.StepMaps.realized_rate)]
    assert all(max(len(line) for line in text.splitlines()) <= 100 for text in shown)


def test_chapter6_derivation_claims(chapter6):
    r = chapter6["RESULTS"]
    assert r["symbolic_residual"] == "0"
    m = r["matrix_check"]
    assert m["residual"] < 1e-10 and m["paper_vdot_difference"] < 1e-10  # same V', ...
    assert m["paper_asymmetry"] > 0.1  # ... but the printed -2 lambda P is not symmetric
    cl = r["closed_loop_rms_mN"]
    for i in range(2):
        assert cl["rest"][i] < 0.2 * cl["d_bar"][i]  # d + e_u + n_u account for d_bar
        assert cl["n_u"][i] == pytest.approx(r["n_u_predicted_mN"], rel=0.2)
    assert cl["e_u"][0] > cl["d"][0]  # "on the horizontal axis the inner loop's error is larger"
    windows = sorted(r["window_table"], key=float)
    d_rms = [r["window_table"][w]["d_rms_mN"] for w in windows]
    drift = [r["window_table"][w]["drift_rms"] for w in windows]
    assert d_rms == sorted(d_rms) and drift == sorted(
        drift, reverse=True
    )  # the trade of the window
    assert r["gain_rates"]["HMAC"]["alpha"] == pytest.approx(LATENT.forgetting)
    assert r["gain_rates"]["NF-C"]["alpha"] == pytest.approx(MANAGEABLE.forgetting)


def test_chapter6_flight_claims(chapter6):
    r = chapter6["RESULTS"]
    assert len({(f["plate"], f["seed"]) for f in r["flights"]}) >= 4  # several seeds, both plates
    for name, s in r["summaries"].items():
        assert s["crashed"] == 0
        assert s["identity_error_max"] < 1e-12  # the algebra check
        assert s["envelope_holds"] and s["a_priori_holds"] and s["cascade_holds"]
        assert s["realized_rate"][0] >= s["alpha"]
        assert s["contraction_max"][1] <= s["rho2"] * (1 + 1e-12)  # eq. 6.18 along the flights
        assert s["P_below_P_bar_max"] < 1e-15 and s["P_min_eig_min"] >= s["p_min_bound"]
        assert (
            0.5 < s["nees_per_parameter"][0] and s["nees_per_parameter"][1] < 4.5
        )  # "of the order of 1"
        assert 1.0 <= s["cascade_over_s_after_ramp"][0] and s["cascade_over_s_after_ramp"][1] < 2.5
        assert s["a_priori_over_V_max"][0] > 1e3  # "loose later"
        assert 1.0 < s["a_priori_looseness"][0] < math.inf  # ... yet it could fail
    nfc, hmac = r["summaries"]["NF-C"], r["summaries"]["HMAC"]
    assert nfc["V_max_over_envelope_max"][0] > 0.85  # the measured-w envelope is tight for NF-C
    assert hmac["V_max_over_envelope_max"][1] < 3e-4  # and loose by orders of magnitude for HMAC
    # "NF-C's worst step is far below rho^2 ... HMAC's worst step equals rho^2"
    assert nfc["contraction_max"][1] < 0.5 * nfc["rho2"]
    assert hmac["contraction_max"][1] > hmac["rho2"] * (1 - 1e-9)
    # "only NF-C has an a priori ball in discrete time" (the prose says which, from the run)
    assert nfc["a_priori_radius"][1] < 1.0
    # the realized rate for HMAC: a small multiple of lambda_r (quick models about 2.2, the
    # book's full models about 1.6)
    assert (
        1.2 * hmac["alpha"] < hmac["realized_rate"][0]
        and hmac["realized_rate"][1] < 3.0 * hmac["alpha"]
    )
    assert nfc["realized_rate"][0] == pytest.approx(4.5, rel=0.05)  # "at about K/m"
    assert nfc["P_min_eig_min"] < nfc["p_min_continuous"]  # the continuous p_min fails for the code
    # the random steps of eq. 6.18: the bound holds, is reached, and fails for P = 4 P_bar
    for name, c in r["random_check"].items():
        assert c["rho2"] == pytest.approx(c["exp_2_lambda_dt"], rel=1e-12)
        assert c["rho2"] * (1 - 1e-9) < c["worst"] <= c["rho2"] * (1 + 1e-12)
        assert c["information_form_error"] < 1e-9 and c["beyond_fails"] > 0.2
    # the algebra check: blind to a wrong K (d_bar absorbs it), not to a wrong map
    alg = r["algebra"]
    assert (
        alg["identity_error"] < 1e-12
        and alg["K_flipped"] < 1e-12
        and alg["tracking_dropped"] > 1e-9
    )
    # every counterexample breaks its check
    c = r["counter"]
    assert not c["a_priori_noisy_holds"] and c["noisy_label_error_over_stated"] > 1.0
    assert (
        c["nees_model_matched"] == pytest.approx(1.0, rel=0.1) and c["nees_R_told_100x_small"] > 5
    )
    for name, w in r["weights"].items():
        assert w["random_lowest"] > 0 and w["worst_below"] < 0 < w["worst_above"]
    for name, s in r["start"].items():  # the confident wrong start
        assert not s["crashed"] and s["envelope_holds"]
        assert s["V0_over_normal_median"] > 20  # "tens (HMAC) to hundreds (NF-C) of times above"
        assert s["q_max_mm"] <= r["summaries"][name]["q_max_mm"]  # no larger than a normal start-up
    nfc, hmac = r["start"]["NF-C"], r["start"]["HMAC"]
    assert nfc["V0_over_normal_median"] > 100
    assert nfc["V_half_s"] < 0.01 * nfc["V0"]  # "NF-C's by a factor of hundreds"
    # "within half a second [HMAC's V] has dropped by more than an order of magnitude in the
    # book's full-mode run (about 15-fold) ... with quick mode's models, trained in seconds,
    # its V falls only a few-fold": the drop depends on the features (quick models give about
    # four-fold with 6 s and with 30 s flights, the full models about 15-fold with the book's
    # 30 s flights), so in quick mode the test can check only "a few-fold".
    assert hmac["V_half_s"] < (0.1 if not r["quick"] else 0.35) * hmac["V0"]
    assert nfc["excess_1_2s"] < 2.0 < hmac["excess_1_2s"]  # NF-C back at normal, HMAC not
    # "NF-C is back at the normal level and HMAC's excess fades more slowly"
    assert nfc["excess_last_s"] < 2.0 < hmac["excess_1_2s"]
    assert hmac["excess_last_s"] > nfc["excess_last_s"]
    # whether HMAC's is still above twice the normal level at the end depends on the models (the
    # full models can bring it under): quick mode's still are, and the prose says which it is
    if r["quick"]:
        assert 2.0 < hmac["excess_last_s"]
    said = "keeps an excess" if hmac["excess_last_s"] >= 2.0 else "fades far more slowly"
    assert said in chapter6["hmac_excess"]
    assert nfc["envelope_half_s"] < 0.01 * nfc["V0"]  # NF-C's envelope comes down with V
    assert hmac["envelope_half_s"] > hmac["V0"]  # HMAC's rises


def test_chapter6_bad_gains_kalman_and_linear_claims(chapter6):
    r = chapter6["RESULTS"]
    k_neg, paper = r["bad"]["K<0"], r["bad"]["paper q_r"]
    assert not k_neg["conditions"]["K > 0"] and k_neg["alpha"] < 0 and k_neg["crashed"]
    assert k_neg["realized_rate"] < 0 and k_neg["V_s_at_10cm_over_good_max"] > 10
    assert [k for k, v in paper["conditions"].items() if not v] == [
        "Lambda > 0 (s bounded => q~ bounded)"
    ]
    assert paper["crashed"] and paper["V_s_at_10cm_over_good_max"] < 1.0  # V blind to it
    assert k_neg["crash_time"] < 2.0 and paper["crash_time"] < 2.0
    assert r["bad_same_flight_mm"] < 1.0  # the same flight
    kal = r["kalman"]
    assert (
        kal["a_max_abs_difference"] < 1e-12 * max(1.0, kal["a_max_abs"])
        and kal["P_max_relative_difference"] < 1e-10
    )
    assert kal["tracking_effect_max_N"] < 1e-6  # "micronewtons" at most
    assert kal["rmse_off_mm"] == pytest.approx(kal["rmse_on_mm"], rel=0.01)
    assert (
        kal["small_gain_margin"]["NF-C"] > 1.0 > kal["small_gain_margin"]["HMAC"]
    )  # said from the run
    lin = r["linear"]
    assert lin["certified_rate"] == pytest.approx(lin["eigen_rate"], rel=1e-6)
    assert min(lin["certificate_eigs"]) > 0 and max(lin["above_rate_eigs"]) < 0
    assert lin["certificate_envelope_holds"]
    # NF-C's adaptive loop at its settled P: certified up to its eigen rate, not beyond, and that
    # rate is the one the flights realized (about K/m)
    assert lin["adaptive_certified_below"] and not lin["adaptive_certified_above"]
    assert lin["adaptive_rate"] == pytest.approx(
        r["summaries"]["NF-C"]["realized_rate"][0], rel=0.05
    )
    assert lin["step_final_mm"] == pytest.approx(lin["step_predicted_mm"], rel=1e-3)
    assert min(lin["frozen_correlation"]) > 0.99
    assert all(e < 0.1 * q for e, q in zip(lin["frozen_prediction_error_mm"], lin["frozen_rms_mm"]))


def test_chapter6_recording(chapter6):
    r = chapter6["RESULTS"]
    path = r["recording"]
    entities = entity_paths(path)
    seeds = r["seeds"]
    needed = [
        "/world/reference/figure8",
        "/world/flights/bad_K_negative/path",
        "/world/flights/bad_paper_q_r/path",
        "/plots/parts/V_s",
        "/plots/parts/V_a",
        "/plots/closed_loop/d_bar",
        "/plots/closed_loop/e_u",
        "/plots/bad/K_negative/V_s",
        "/plots/bad/paper_q_r/q_err",
        "/plots/kalman/a_difference",
        "/plots/kalman/tracking_effect",
        "/plots/linear/step",
        "/plots/linear/free",
        "/plots/linear/frozen",
        "/plots/rate/HMAC/realized",
        "/plots/start/HMAC/V",
        "/plots/start/NF-C/envelope",
    ]
    for plate in ("type1", "type2"):
        needed += [f"/plots/V/{plate}/seed{s}" for s in seeds]
        needed += [
            f"/plots/V/{plate}/envelope",
            f"/plots/V/{plate}/a_priori",
            f"/plots/V_nfc/{plate}/V",
        ]
    needed += [f"/world/flights/HMAC_type1_s{s}/path" for s in seeds]
    for entity in needed:
        assert entity in entities, entity
    # The recorded V is the one the table reports, and it lies under the recorded envelope.
    flight = next(
        f
        for f in r["flights"]
        if (f["controller"], f["plate"], f["seed"]) == ("HMAC", "type1", seeds[0])
    )
    _, log_v = read_scalars(path, f"/plots/V/type1/seed{seeds[0]}")
    _, log_e = read_scalars(path, "/plots/V/type1/envelope")
    assert 10 ** log_v[:, 0].max() == pytest.approx(flight["V_max"], rel=1e-9)
    assert np.all(log_v[:, 0] <= log_e[:, 0] + 1e-12)
    _, diff = read_scalars(path, "/plots/kalman/a_difference")
    assert diff.max() == pytest.approx(r["kalman"]["a_max_abs_difference"], rel=1e-9)


def test_chapter6_claims_its_prose_rests_on_hold(chapter6):
    made = chapter6["claims_of_this_run"]  # the claims its run recorded, in order
    assert len(made) >= 6
    assert [c["claim"] for c in made if not c["holds"]] == []
