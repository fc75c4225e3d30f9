"""The lecture demos (hmac_mini.demo): the listing, the refusals, and each demo's recording."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from hmac_mini import demo
from hmac_mini.views import entity_paths, read_scalars

DURATION = 4.0


@pytest.fixture(scope="module")
def saved(tmp_path_factory, quick_output):
    """Each demo run once with --save and a short flight: {name: path of its recording}. Their
    quick models come from the run's shared cache (HMAC_OUT, as a lecturer's build folder)."""
    folder = tmp_path_factory.mktemp("demos")
    paths = {}
    before = os.environ.get("HMAC_OUT")
    os.environ["HMAC_OUT"] = str(quick_output("demo_out"))
    try:
        for name in demo.DEMOS:
            path = folder / f"{name}.rrd"
            assert demo.main([name, "--save", str(path), "--duration", str(DURATION)]) == 0
            assert path.is_file()
            paths[name] = path
    finally:
        if before is None:
            os.environ.pop("HMAC_OUT")
        else:
            os.environ["HMAC_OUT"] = before
    return paths


def test_without_a_name_it_lists_the_demos(capsys):
    assert demo.main([]) == 0
    out = capsys.readouterr().out
    for name in ("wind-gust", "figure8", "transfer", "latent"):
        assert name in out


def test_an_unknown_demo_exits_2_with_the_list():
    result = subprocess.run([sys.executable, "-m", "hmac_mini.demo", "no-such-demo"],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert "unknown demo 'no-such-demo'" in result.stderr and "wind-gust" in result.stderr
    assert "Traceback" not in result.stderr


def test_save_never_overwrites(tmp_path, capsys):
    target = tmp_path / "taken.rrd"
    target.write_bytes(b"keep me")
    assert demo.main(["figure8", "--save", str(target), "--duration", "1"]) == 2
    assert target.read_bytes() == b"keep me"
    assert "exists already" in capsys.readouterr().err
    assert demo.main(["figure8", "--save", str(tmp_path / "x.txt")]) == 2


def test_every_demo_flies_its_controllers_for_the_whole_duration(saved):
    for name, path in saved.items():
        paths = entity_paths(path)
        for controller in demo.DEMOS[name].controllers:
            assert f"/world/flights/{controller}/path" in paths, (name, controller)
            t, error = read_scalars(path, f"/plots/error/{controller}")
            assert t[-1] == pytest.approx(DURATION, abs=0.05), (name, controller)
            assert np.all(np.isfinite(error)) and error.max() > 0


def test_wind_gust_shows_nf_and_hmac_adapting_in_the_same_wind(saved):
    path = saved["wind-gust"]
    _, a_nf = read_scalars(path, "/plots/a_hat/NF")
    _, a_hmac = read_scalars(path, "/plots/a_hat/HMAC")
    assert a_hmac.shape[1] > a_nf.shape[1]  # HMAC adapts a^_m and a^_r
    assert np.ptp(a_nf, axis=0).max() > 0 and np.ptp(a_hmac, axis=0).max() > 0  # a^ moves
    t, truth = read_scalars(path, "/plots/force/true")
    assert np.std(truth) > 0


def test_figure8_flies_every_controller(saved):
    assert demo.DEMOS["figure8"].controllers == ("PID", "INDI", "NF-C", "NF", "HMAC", "oracle")


def test_transfer_flies_the_other_air_plate(saved):
    # Same wind, seed and path as figure8, but plate type 2: the true force differs.
    _, f8 = read_scalars(saved["figure8"], "/plots/force/true")
    _, transfer = read_scalars(saved["transfer"], "/plots/force/true")
    assert demo.DEMOS["transfer"].plate == "type2" and demo.DEMOS["figure8"].plate == "type1"
    assert f8.shape == transfer.shape and not np.allclose(f8, transfer)


def test_latent_shows_the_latent_force_and_state_drifting(saved):
    path = saved["latent"]
    _, f_r = read_scalars(path, "/plots/latent/f_r")
    _, f_m = read_scalars(path, "/plots/latent/f_m")
    _, kappa = read_scalars(path, "/plots/latent_state/kappa")
    assert f_r.shape[1] == 2 and f_m.shape[1] == 2
    assert np.std(f_r[:, 1]) > 0 and np.std(kappa) > 0


def test_latent_steps_the_manageable_wind(saved):
    # The fans step within the demo's own duration, and the recording shows their speeds.
    latent = demo.DEMOS["latent"]
    condition = demo.condition_of(latent)
    assert 0 < len(condition.steps) and condition.steps[-1][0] < latent.duration
    assert len({condition.speeds_at(t) for t in np.arange(0.0, latent.duration, 0.5)}) == len(condition.steps) + 1
    t, fans = read_scalars(saved["latent"], "/plots/fans")
    assert fans.shape == (len(t), 3)
    assert np.array_equal(fans, np.array([condition.speeds_at(ti) for ti in t]))
