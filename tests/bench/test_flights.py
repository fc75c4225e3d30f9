"""The bench's per-controller flights: every controller flies, with the book's network sizes, one
flight at a time and in batches sharing one controller.

Structure and sanity only: no test asserts a time (the machines are shared and noisy)."""

import numpy as np
import pytest

from hmac_mini.bench import flights
from hmac_mini.control.factory import CONTROLLER_NAMES
from hmac_mini.data.residual import D_IN
from hmac_mini.studies.book.models import FULL
from hmac_mini.studies.headroom.results import STRUCTURES

TINY = (
    flights.Column(flights.PER_FLIGHT, 2, 0.3, True),
    flights.Column("1", 1, 0.3),
    flights.Column("3", 3, 0.2),
)


def test_the_untrained_networks_have_the_book_models_sizes():
    features = flights.untrained_features(seed=0)
    x = np.linspace(-1.0, 1.0, D_IN)
    assert len(features["NF"]["phi_m"](x)) == FULL.hierarchical.daiml.dim_a
    assert len(features["NF5"]["phi_m"](x)) == FULL.wide_dim
    assert len(features["HMAC"]["phi_m"](x)) == FULL.hierarchical.daiml.dim_a
    assert len(features["HMAC"]["phi_r"](x)) == FULL.hierarchical.ssml.dim_a


def test_the_layout_sets_per_flight_beside_batches_of_one_to_a_thousand():
    full, quick = flights.layout(), flights.layout(quick=True)
    assert [c.label for c in full] == [flights.PER_FLIGHT, "1", "10", "100", "1000"]
    assert [c.flights for c in full[1:]] == [1, 10, 100, 1000] and full[0].alone
    assert [c.label for c in quick] == [flights.PER_FLIGHT, "1", "10", "100"]
    assert (
        sum(c.flights * c.duration for c in quick) < sum(c.flights * c.duration for c in full) / 10
    )


def test_every_controller_flies_alone_and_in_a_batch():
    rates = flights.controller_rates(columns=TINY)
    assert set(CONTROLLER_NAMES) | {"NF5"} | set(STRUCTURES) == set(rates)
    for name, per_column in rates.items():
        assert set(per_column) == {c.label for c in TINY}
        for label, r in per_column.items():
            assert r["completed"], (
                f"{name}'s flights ({label}) crashed: the time would be too short"
            )
            assert r["sim_s_per_wall_s"] == pytest.approx(
                r["flights"] * r["duration_s"] / r["wall_s"]
            )
            assert r["peak_mib"] > 0


def test_a_batch_shares_one_controller_object():
    features = flights.untrained_features()
    for name in ("HMAC", "oracle", "HMAC-ideal"):
        plans = flights.plans(name, 4, 1.0, features)
        assert len({p.controller.group for p in plans}) == 1 and [p.seed for p in plans] == [
            0,
            1,
            2,
            3,
        ]


def test_the_section_figures_give_a_cost_per_simulated_second_for_every_controller(monkeypatch):
    monkeypatch.setattr(flights, "layout", lambda quick=False: TINY)
    figures = flights.run(quick=True)
    assert figures["all_completed"] is True and figures["budget_batch"] == 3
    cost = flights.seconds_per_simulated_second(figures)
    assert set(cost) == set(flights.CONTROLLERS)
    assert all(v > 0 for v in cost.values())
    assert cost["HMAC"] == pytest.approx(1.0 / figures["HMAC_3_sim_s_per_wall_s"])
    table = flights.describe(figures)
    for c in flights.CONTROLLERS:
        assert (
            sum(line.split()[0] == c for line in table.splitlines() if line.strip()) == 2
        )  # rates, memory
    assert "per flight" in table and "batch 3" in table


def test_bad_columns_or_controllers_are_named():
    with pytest.raises(ValueError, match="unknown controller.*'LQR'"):
        flights.controller_rates(("PID", "LQR"), TINY)
    with pytest.raises(ValueError, match="positive duration"):
        flights.controller_rates(("PID",), (flights.Column("1", 1, 0.0),))
