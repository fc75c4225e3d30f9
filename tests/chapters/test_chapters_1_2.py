"""Chapters 1 and 2 run in quick mode, say what they claim, and record what they say."""

import numpy as np
import pytest
from chapter_runner import run_chapter

from hmac_mini.views import entity_paths, read_scalars


@pytest.fixture(scope="module")
def chapter1(quick_output):
    return run_chapter("01_planar_quadrotor", quick_output("ch1"))


@pytest.fixture(scope="module")
def chapter2(quick_output):
    return run_chapter("02_residual_forces", quick_output("ch2"))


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
    for needed in (
        "/world",
        "/world/fans",
        "/world/wind",
        "/world/reference/figure8",
        "/world/flights/still/path",
        "/world/flights/wind3/path",
        "/world/flights/wind3/vehicle",
        "/world/flights/wind3/vehicle/thrust",
        "/plots/error/still",
        "/plots/error/wind3",
        "/plots/force/wind3",
        "/plots/theta/wind3",
    ):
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
    for needed in (
        "/plots/label/y_x",
        "/plots/label/true_x",
        "/plots/split/manageable",
        "/plots/split/latent",
        "/plots/latent/kappa",
        "/plots/latent/draft",
        "/plots/fit/per_condition",
    ):
        assert needed in entities, needed
    assert sum(e.startswith("/world/flights/") and e.endswith("/path") for e in entities) == len(
        chapter2["training"]
    )
    t, kappa = read_scalars(path, "/plots/latent/kappa")
    assert np.all(np.diff(kappa[:, 0]) < 0)  # the battery only sags


def test_chapter2_second_world_claims(chapter2):
    r = chapter2["RESULTS"]
    benign, crooked = r["world_character"]["benign"], r["world_character"]["crooked-plate"]
    # "a slowly drifting, mostly vertical offset" in the benign world
    assert benign["horizontal share"] < 0.1
    # the crooked plate makes it "larger (its RMS on x more than doubles)", "more horizontal"
    # and "less of an offset"
    assert crooked["rms f_r (x, z) [mN]"][0] > 2 * benign["rms f_r (x, z) [mN]"][0]
    assert crooked["rms f_r (x, z) [mN]"][1] > benign["rms f_r (x, z) [mN]"][1]
    assert crooked["horizontal share"] > 2 * benign["horizontal share"]
    assert crooked["missed by a 2 s constant"] > 1.3 * benign["missed by a 2 s constant"]
    # "per 2 s window the manageable shapes still hold [most] of it (quick: 91 % against 96 %)"
    assert benign["missed by phi_m* per 2 s"] < crooked["missed by phi_m* per 2 s"] < 0.15
    # "each flight draws its own [angle], uniform in +-20 deg"
    angles = np.array(r["mount_angles_deg"])
    assert np.all(np.abs(angles) <= 20.0) and angles.max() - angles.min() > 20.0
    assert len(set(np.round(angles, 6))) == len(angles)
    # the side push at 20 deg and hover, eta W sin(alpha)
    assert r["side_push_N"] == pytest.approx(
        0.06 * 0.041 * 9.81 * np.sin(np.radians(20.0)), rel=1e-3
    )
    # the crooked-plate datasets: "the same flights and seeds as above"
    assert r["crooked_datasets"] == {
        "training": len(chapter2["training"]),
        "heldout": len(chapter2["heldout"]),
    }
    assert [d.meta["flight_seed"] for d in chapter2["crooked_training"]] == [
        d.meta["flight_seed"] for d in chapter2["training"]
    ]
    assert {
        d.meta["plate"] for d in chapter2["crooked_training"] + chapter2["crooked_heldout"]
    } == {"type2-refitted"}
    # the claims the chapter's computed sentences make hold (no training is involved: the
    # simulator's flights are the same on every machine up to rounding)
    claims = {c["claim"]: c["holds"] for c in r["claims"]}
    assert len(claims) == 2 and all(claims.values()), claims


def test_chapter2_mount_angle_is_the_simulators(chapter2, monkeypatch):
    """The chapter reads each flight's angle off the flight seed; the simulator flies that angle."""
    from hmac_mini.control.pid import PID
    from hmac_mini.flight import lockstep, simulator
    from hmac_mini.flight.trajectories import make_trajectory

    environments = []  # every environment the simulator builds for its flights

    class Kept(lockstep.Environment):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            environments.append(self)

    monkeypatch.setattr(lockstep, "Environment", Kept)
    crooked = chapter2["crooked"]
    for d, angle in list(
        zip(chapter2["crooked_training"], chapter2["RESULTS"]["mount_angles_deg"])
    )[:3]:
        seed = d.meta["flight_seed"]
        sim = simulator.Simulator(crooked.scenario(d.condition, d.meta["plate"]))
        seen = []

        class Probe(PID):
            def force(self, meas, ref):
                seen.append(
                    environments[-1].latent.mount_angle[0]
                )  # the simulator's own draw, mid-flight
                return super().force(meas, ref)

        sim.fly(Probe(), make_trajectory(d.meta["trajectory"], seed=seed), 0.05, seed=seed)
        assert np.degrees(seen[0]) == pytest.approx(angle, rel=1e-12)


def test_chapter2_second_world_recording(chapter2):
    path = chapter2["RESULTS"]["worlds_recording"]
    entities = entity_paths(path)
    flights = {"benign": chapter2["benign_flight"], "crooked_plate": chapter2["crooked_flight"]}
    for column, axis in enumerate("xz"):
        for label, d in flights.items():
            t, values = read_scalars(path, f"/plots/worlds/{axis}/{label}")
            assert np.array_equal(values[:, 0], d.truth_r[:, column]), (axis, label)
    # the captions: the crooked plate adds "a side push of its own and more variation" on x,
    # and "the larger plate's download is the larger offset" on z
    benign, crooked = (flights[k].truth_r for k in ("benign", "crooked_plate"))
    assert abs(crooked[:, 0].mean()) > abs(benign[:, 0].mean()) + 0.005
    assert crooked[:, 0].std() > 1.5 * benign[:, 0].std()
    assert crooked[:, 1].mean() < benign[:, 1].mean() - 0.005
    assert "/plots/worlds/x/benign" in entities
