"""Chapters 1 and 2 run in quick mode, say what they claim, and record what they say."""

import numpy as np
import pytest

from chapter_runner import run_chapter
from hmac_mini.views import entity_paths, read_scalars


@pytest.fixture(scope="module")
def chapter1(tmp_path_factory):
    return run_chapter("01_planar_quadrotor", tmp_path_factory.mktemp("ch1"))


@pytest.fixture(scope="module")
def chapter2(tmp_path_factory):
    return run_chapter("02_residual_forces", tmp_path_factory.mktemp("ch2"))


def test_chapter1_claims(chapter1):
    results = chapter1["RESULTS"]
    for label in ("hover, still air", "figure-8, still air", "hover, wind3", "figure-8, wind3"):
        assert not results[label]["crashed"], label
    # "several times worse in the fans' wind"
    assert results["wind_over_still"] > 2.0
    # "its error follows the unmodelled force"
    assert min(results["force_error_correlation"]) > 0.5
    assert results["figure-8, still air"]["rmse_cm"] < 1.0  # "to millimetres"


def test_chapter1_recording(chapter1):
    path = chapter1["RESULTS"]["recording"]
    entities = entity_paths(path)
    for needed in ("/world", "/world/fans", "/world/wind", "/world/reference/figure8",
                   "/world/flights/still/path", "/world/flights/wind3/path", "/world/flights/wind3/vehicle",
                   "/world/flights/wind3/vehicle/thrust", "/plots/error/still", "/plots/error/wind3",
                   "/plots/force/wind3", "/plots/theta/wind3"):
        assert needed in entities, needed
    # The recorded error series is the one the chapter's table reports.
    t, err_cm = read_scalars(path, "/plots/error/wind3")
    rmse = np.sqrt(np.mean(err_cm[t >= 3.0, 0] ** 2))
    assert rmse == pytest.approx(chapter1["RESULTS"]["figure-8, wind3"]["rmse_cm"], rel=1e-6)


def test_chapter2_claims(chapter2):
    r = chapter2["RESULTS"]
    # "noise within a few per cent of what the velocity noise predicts"
    assert all(0.95 < x < 1.2 for x in r["label_noise_ratio"])
    # "on the vertical axis it carries most of the variance"
    assert r["latent_share"][1] > 0.5
    # "hidden states behind the latent part are slow, the wind met changes within seconds"
    s = r["state_time_scales"]
    assert s["draft (x)"] > 3 * s["wind met by the vehicle"]
    assert s["battery efficiency kappa"] > 3 * s["wind met by the vehicle"]
    # "a global fit removes most of the force", "what is left is correlated with the latent force"
    fits = r["fit_rmse"]
    assert fits["global a"] < 0.6 * fits["no model"]
    assert fits["a per condition"] <= fits["global a"] * 1.02
    # "in quick mode's short flights [the window refit] only ties" (full mode: it does best)
    assert fits["a per 5 s window"] <= fits["a per condition"] * 1.05
    assert min(r["latent_corr"]) > 0.2


def test_chapter2_recording_and_datasets(chapter2, tmp_path_factory):
    path = chapter2["RESULTS"]["recording"]
    entities = entity_paths(path)
    for needed in ("/plots/label/y_x", "/plots/label/true_x", "/plots/split/manageable", "/plots/split/latent",
                   "/plots/latent/kappa", "/plots/latent/draft", "/plots/fit/per_condition"):
        assert needed in entities, needed
    assert sum(e.startswith("/world/flights/") and e.endswith("/path") for e in entities) == len(chapter2["training"])
    t, kappa = read_scalars(path, "/plots/latent/kappa")
    assert np.all(np.diff(kappa[:, 0]) < 0)  # the battery only sags
