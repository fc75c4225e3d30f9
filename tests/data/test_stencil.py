"""The five-point stencil is fourth order, and its noise gain is what the docs say."""

import numpy as np
import pytest

from hmac_mini.data.stencil import NOISE_GAIN, five_point_derivative


def stencil_error(dt):
    t = np.arange(0.0, 3.0, dt)
    est = five_point_derivative(np.sin(3 * t), dt)
    ok = np.isfinite(est) & (t > 0.5) & (t < 2.5)
    return np.max(np.abs(est[ok] - 3 * np.cos(3 * t[ok])))


def test_error_falls_16_times_when_dt_halves():
    ratio = stencil_error(0.02) / stencil_error(0.01)
    assert 14.0 < ratio < 18.0, ratio


def test_noise_gain():
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((200_000, 1))
    est = five_point_derivative(noise, 0.01)
    assert np.nanstd(est) == pytest.approx(NOISE_GAIN / 0.01, rel=0.01)


def test_ends_are_nan_and_short_input_rejected():
    est = five_point_derivative(np.arange(10.0), 0.1)
    assert np.isnan(est[:2]).all() and np.isnan(est[-2:]).all()
    assert np.allclose(est[2:-2], 10.0)
    with pytest.raises(ValueError, match="at least 5"):
        five_point_derivative(np.arange(4.0), 0.1)
