"""DAIML (eq. 3): the adversarial term, determinism, targets and input checks."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from seeded_weights import assert_seed_decides_weights

from hmac_mini.data.synthetic import TwoSourceSpec, two_source_flights
from hmac_mini.learning.daiml import DAIMLConfig, train_daiml

pytestmark = pytest.mark.usefixtures("one_thread")  # see conftest.py


@pytest.fixture(scope="module")
def separable_flights():
    """Three conditions whose inputs sit at different offsets: x alone tells them apart."""
    spec = TwoSourceSpec(
        duration_s=10.0, flights_per_condition=1, condition_input_shift=3.0, latent_scale=0.0
    )
    return two_source_flights(spec, seed=0)


def test_adversarial_term_lowers_discriminator_accuracy(separable_flights):
    # Neural-Fly's h learns slowly (Adam 5e-4, half of the steps); a 10x faster h makes the
    # unopposed discriminator (alpha = 0) clearly beat chance, which the comparison needs.
    config = DAIMLConfig(epochs=300, lr_h=5e-3)
    accuracy = {}
    for alpha in (0.0, 0.1):
        run = train_daiml(separable_flights, replace(config, alpha=alpha), seed=0, progress=False)
        accuracy[alpha] = np.mean(run.history.discriminator_accuracy[-100:])
        assert np.mean(run.history.loss_f[-20:]) < 0.05  # both still fit the force
    chance = 1 / 3
    assert accuracy[0.0] > chance + 0.1, "without the adversary h must learn the condition"
    assert accuracy[0.1] < accuracy[0.0] - 0.1, accuracy


def test_training_reduces_the_force_loss_and_records_history(separable_flights):
    run = train_daiml(separable_flights, DAIMLConfig(epochs=60), seed=1, progress=False)
    h = run.history
    assert len(h.loss_f) == len(h.discriminator_ce) == len(h.discriminator_accuracy) == 60
    assert np.mean(h.loss_f[-10:]) < 0.5 * np.mean(h.loss_f[:5])
    assert all(0.0 <= a <= 1.0 for a in h.discriminator_accuracy)
    assert run.condition_indices == [0, 1, 2]


def test_same_seed_gives_identical_weights(separable_flights):
    config = DAIMLConfig(epochs=15)
    a = train_daiml(separable_flights, config, seed=3, progress=False)
    b = train_daiml(separable_flights, config, seed=3, progress=False)
    c = train_daiml(separable_flights, config, seed=4, progress=False)
    assert_seed_decides_weights(a.phi, b.phi, c.phi)
    assert a.history.loss_f == b.history.loss_f


def test_targets_replace_labels_and_units_do_not_matter(separable_flights):
    """With normalised targets, labels in other units (x 7) train the very same network."""
    config = DAIMLConfig(epochs=10)
    plain = train_daiml(separable_flights, config, seed=0, progress=False)
    scaled = train_daiml(
        separable_flights,
        config,
        targets=[7.0 * f.y for f in separable_flights],
        seed=0,
        progress=False,
    )
    assert scaled.target_scale == pytest.approx(7.0 * plain.target_scale)
    for p, q in zip(plain.phi.parameters(), scaled.phi.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-7, atol=1e-9)
    other = train_daiml(
        separable_flights,
        config,
        targets=[f.y[:, ::-1].copy() for f in separable_flights],
        seed=0,
        progress=False,
    )
    assert not torch.equal(next(other.phi.parameters()), next(plain.phi.parameters()))


def test_flights_of_one_condition_are_pooled():
    spec = TwoSourceSpec(duration_s=6.0, n_conditions=2, flights_per_condition=3)
    run = train_daiml(two_source_flights(spec), DAIMLConfig(epochs=2), progress=False)
    assert run.discriminator.dim_a == 2  # two classes, not six flights


def test_bad_input_is_explained(separable_flights):
    with pytest.raises(ValueError, match="lower the batch sizes"):
        train_daiml(separable_flights, DAIMLConfig(epochs=1, train_batch=10_000), progress=False)
    with pytest.raises(ValueError, match="one array per sub-dataset"):
        train_daiml(separable_flights, targets=[separable_flights[0].y], progress=False)
    with pytest.raises(ValueError, match="non-empty"):
        train_daiml([], progress=False)
    with pytest.raises(ValueError, match="probability"):
        DAIMLConfig(h_update_probability=2.0)


# --- The loop's defining properties (Neural-Fly's), pinned ----------------------------


def test_pools_are_disjoint_one_step_per_flight_and_the_solve_sees_the_adaptation_batch(
    monkeypatch,
):
    import hmac_mini.learning.daiml as daiml
    from hmac_mini.learning.daiml_data import split_pools

    flights = two_source_flights(
        TwoSourceSpec(duration_s=6.0, n_conditions=2, flights_per_condition=2)
    )
    config = DAIMLConfig(epochs=4)
    # The pools the run will draw: the first thing its seeded generator does.
    rng = np.random.default_rng(7)
    pools = [split_pools(len(f), config, rng) for f in flights]
    for (adapt, train), f in zip(pools, flights):
        assert not set(adapt) & set(train) and len(adapt) + len(train) == len(f)
    solves = []
    real_fit = daiml.fit_coefficients_torch

    def spy(phi, y, ridge, gamma):
        solves.append((y.detach().numpy().copy(), ridge, gamma))
        return real_fit(phi, y, ridge, gamma)

    monkeypatch.setattr(daiml, "fit_coefficients_torch", spy)
    run = train_daiml(flights, config, seed=7, progress=False)
    assert len(solves) == config.epochs * len(flights)  # one phi update per flight per epoch
    adapt_rows = {
        k: {tuple(r) for r in flights[k].y[adapt] / run.target_scale}
        for k, (adapt, _) in enumerate(pools)
    }
    train_rows = {
        k: {tuple(r) for r in flights[k].y[train] / run.target_scale}
        for k, (_, train) in enumerate(pools)
    }
    for y, ridge, gamma in solves:
        assert (
            y.shape == (config.adapt_batch, 2) and ridge == config.ridge and gamma == config.gamma
        )
        owner = [k for k in adapt_rows if {tuple(r) for r in y} <= adapt_rows[k]]
        assert len(owner) == 1  # every adaptation batch comes from one flight's adaptation pool ...
        assert not {tuple(r) for r in y} & train_rows[owner[0]]  # ... never from its training pool


def test_classes_are_conditions_or_flights_and_the_constant_column_is_one():
    flights = two_source_flights(
        TwoSourceSpec(duration_s=6.0, n_conditions=2, flights_per_condition=3)
    )
    by_condition = train_daiml(flights, DAIMLConfig(epochs=1), progress=False)
    by_flight = train_daiml(flights, DAIMLConfig(epochs=1, classes="flight"), progress=False)
    assert by_condition.discriminator.dim_a == 2 and by_flight.discriminator.dim_a == 6
    features = by_condition.phi.features(flights[0].x)
    assert features.shape[1] == 3 and np.all(features[:, -1] == 1.0)
    assert by_condition.phi.n_learned == 2


def test_the_constant_feature_trains_stably_on_every_seed(separable_flights):
    """With the per-feature ridge, no seed collapses a learned feature (the trace ridge did):
    each seed ends near the plain solve's loss (Neural-Fly's inverse), every learned feature alive.
    The five seeds train in lockstep, each exactly as train_daiml alone
    (test_training_in_lockstep)."""
    from hmac_mini.learning.lockstep import DAIMLTask, train_daiml_lockstep

    config = DAIMLConfig(epochs=150)
    seeds = range(5)
    ridged = train_daiml_lockstep([DAIMLTask(separable_flights, seed=s) for s in seeds], config)
    plains = train_daiml_lockstep(
        [DAIMLTask(separable_flights, seed=s) for s in seeds], replace(config, ridge=0.0)
    )
    for seed, ridge, plain in zip(seeds, ridged, plains):
        final, final_plain = (
            np.mean(ridge.history.loss_f[-20:]),
            np.mean(plain.history.loss_f[-20:]),
        )
        assert final < 1.25 * final_plain + 0.005, (seed, final, final_plain)
        learned = ridge.phi.features(np.concatenate([f.x for f in separable_flights]))[:, :-1]
        spread = learned.std(axis=0)
        assert spread.min() > 0.05 * spread.max(), (seed, spread)


def test_validation_checks_choose_the_kept_epoch(separable_flights):
    train, validation = separable_flights[:2], separable_flights[2:]
    config = DAIMLConfig(epochs=40, validate_every=5, patience=None)
    run = train_daiml(train, config, validation=validation, seed=0, progress=False)
    h = run.history
    assert h.check_epochs == list(range(5, 41, 5))
    assert len(h.validation_loss) == len(h.train_check_loss) == 8
    assert h.best_epoch == h.check_epochs[int(np.argmin(h.validation_loss))]
    # the kept weights are the best check's: re-measuring gives that check's loss
    from hmac_mini.learning.daiml import meta_loss
    from hmac_mini.learning.daiml_data import fixed_draws

    draws = fixed_draws(validation, [f.y for f in validation], run.target_scale, config, seed=0)
    assert len(draws) == len(validation) * config.validation_draws
    assert meta_loss(run.phi, draws, config) == pytest.approx(min(h.validation_loss), rel=1e-12)
    stopped = train_daiml(
        train,
        replace(config, epochs=400, patience=2),
        validation=validation,
        seed=0,
        progress=False,
    )
    assert len(stopped.history.loss_f) < 400  # patience ends the run ...
    assert stopped.history.check_epochs[-1] - stopped.history.best_epoch == 2 * 5  # ... 2 checks on


def test_the_discriminator_alone_learns_separable_conditions(separable_flights):
    from hmac_mini.learning.discriminator_probe import discriminator_on_frozen_features

    run = train_daiml(separable_flights, DAIMLConfig(epochs=20, alpha=0.0), seed=0, progress=False)
    accuracy = discriminator_on_frozen_features(
        run.phi, separable_flights, DAIMLConfig(lr_h=5e-3), epochs=200, seed=0
    )
    # Every batch holds one class, so h learns slowly (its bias chases the last class seen),
    # but on conditions that x separates it does rise above chance: the instrument works.
    assert len(accuracy) == 200 and accuracy[0] == pytest.approx(1 / 3, abs=0.05)
    assert np.mean(accuracy[-50:]) > 1 / 3 + 0.03
