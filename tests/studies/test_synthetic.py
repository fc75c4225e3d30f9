"""The synthetic two-source generator: the decomposition it promises, and held-out sets."""

import numpy as np

from hmac_mini.data.synthetic import TwoSourceSpec, two_source_flights


def test_labels_are_the_two_parts_plus_small_noise():
    spec = TwoSourceSpec(duration_s=10.0)
    flights = two_source_flights(spec, seed=0)
    assert len(flights) == spec.n_conditions * spec.flights_per_condition
    for f in flights:
        assert f.x.shape == (500, 6) and f.y.shape == (500, 2)
        noise = f.y - f.truth_m - f.truth_r
        assert abs(np.std(noise) - spec.noise_std) < 0.01
        assert np.std(f.truth_r) > 0.2 and np.std(f.truth_m) > 0.2
    assert 0.7 < np.mean([np.std(f.x) for f in flights]) < 1.3  # unit-variance inputs


def test_same_world_new_flights_and_held_out_conditions():
    spec = TwoSourceSpec(duration_s=10.0, flights_per_condition=1)
    train = two_source_flights(spec, seed=0)
    again = two_source_flights(spec, seed=0)
    new = two_source_flights(spec, seed=0, flight_seed=1)
    held_out = two_source_flights(spec, seed=0, conditions=[3])
    np.testing.assert_array_equal(train[1].y, again[1].y)
    assert not np.allclose(train[1].x, new[1].x)
    assert held_out[0].condition == "cond3" and held_out[0].condition_index == 3
    # The world does not depend on the flight length: a longer recording of the same first
    # flight starts with exactly the same inputs and forces.
    longer = two_source_flights(TwoSourceSpec(duration_s=20.0, flights_per_condition=1), seed=0)
    np.testing.assert_array_equal(longer[0].x[:500], train[0].x)
    np.testing.assert_array_equal(longer[0].truth_m[:500], train[0].truth_m)


def test_input_shift_separates_the_conditions():
    spec = TwoSourceSpec(duration_s=10.0, flights_per_condition=1, condition_input_shift=3.0)
    means = np.array([f.x.mean(axis=0) for f in two_source_flights(spec)])
    gaps = [np.linalg.norm(means[i] - means[j]) for i in range(3) for j in range(i + 1, 3)]
    assert min(gaps) > 2.0
