"""The bench's per-controller flights: every controller flies, with the book's network sizes.

Structure and sanity only: no test asserts a time (the machines are shared and noisy)."""

import numpy as np
import pytest

from hmac_mini.bench import flights
from hmac_mini.control.factory import CONTROLLER_NAMES
from hmac_mini.data.residual import D_IN
from hmac_mini.studies.book.models import FULL
from hmac_mini.studies.headroom.headroom import STRUCTURES


def test_the_untrained_networks_have_the_book_models_sizes():
    features = flights.untrained_features(seed=0)
    x = np.linspace(-1.0, 1.0, D_IN)
    assert len(features["NF"]["phi_m"](x)) == FULL.hierarchical.daiml.dim_a
    assert len(features["NF5"]["phi_m"](x)) == FULL.wide_dim
    assert len(features["HMAC"]["phi_m"](x)) == FULL.hierarchical.daiml.dim_a
    assert len(features["HMAC"]["phi_r"](x)) == FULL.hierarchical.ssml.dim_a


def test_every_controller_flies_and_is_compared_with_pid():
    speeds = flights.controller_speeds(duration=1.0, repeats=1)
    assert set(CONTROLLER_NAMES) | {"NF5"} | set(STRUCTURES) == set(speeds)
    for name, s in speeds.items():
        assert s["completed"], f"{name}'s flight crashed: its time would be too short"
        assert s["x_realtime"] > 0 and s["wall_s"] > 0
        assert s["time_over_pid"] == pytest.approx(s["wall_s"] / speeds["PID"]["wall_s"])
    assert speeds["PID"]["time_over_pid"] == 1.0


def test_the_section_figures_give_a_cost_per_simulated_second_for_every_controller():
    figures = flights.run(quick=True)
    assert figures["all_completed"] is True
    cost = flights.seconds_per_simulated_second(figures)
    assert set(cost) == set(flights.CONTROLLERS)
    assert all(v > 0 for v in cost.values())


def test_the_ratios_need_pid():
    with pytest.raises(ValueError, match="PID"):
        flights.controller_speeds(duration=1.0, repeats=1, controllers=("NF", "HMAC"))
