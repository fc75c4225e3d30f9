"""DAIML (eq. 3): the adversarial term, determinism, targets and input checks."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from seeded_weights import assert_seed_decides_weights

from hmac_mini.learning.daiml import DAIMLConfig, train_daiml
from hmac_mini.studies.synthetic import TwoSourceSpec, two_source_flights


pytestmark = pytest.mark.usefixtures("one_thread")  # see conftest.py


@pytest.fixture(scope="module")
def separable_flights():
    """Three conditions whose inputs sit at different offsets: x alone tells them apart."""
    spec = TwoSourceSpec(duration_s=10.0, flights_per_condition=1, condition_input_shift=3.0,
                         latent_scale=0.0)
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
    scaled = train_daiml(separable_flights, config, targets=[7.0 * f.y for f in separable_flights],
                         seed=0, progress=False)
    assert scaled.target_scale == pytest.approx(7.0 * plain.target_scale)
    for p, q in zip(plain.phi.parameters(), scaled.phi.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-7, atol=1e-9)
    other = train_daiml(separable_flights, config, targets=[f.y[:, ::-1].copy() for f in separable_flights],
                        seed=0, progress=False)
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
