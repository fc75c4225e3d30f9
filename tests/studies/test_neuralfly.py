"""The Neural-Fly log loader and command, on synthetic files written in the published format."""

import csv

import numpy as np
import pytest
import torch

from hmac_mini.studies import neuralfly
from hmac_mini.studies.neuralfly import (
    COLUMNS,
    NeuralFlyDataError,
    available_conditions,
    load_flights,
    main,
    write_synthetic_csv,
)


pytestmark = pytest.mark.usefixtures("one_thread")  # see conftest.py


@pytest.fixture
def data_dir(tmp_path):
    folder = tmp_path / "nf"
    for seed, condition in enumerate(["35wind", "nowind", "20wind"]):
        write_synthetic_csv(folder, condition, n_samples=400, seed=seed)
    write_synthetic_csv(folder, "nowind", n_samples=300, seed=9, name_prefix="custom_figure8_NF")
    return folder


def test_written_file_has_the_published_layout(data_dir):
    path = data_dir / "synthetic_random_baseline_35wind.csv"
    with path.open(newline="") as f:
        header, first = next(csv.reader(f)), next(csv.reader(f))
    assert header == ["", *COLUMNS]  # pandas' unnamed index column, then the 13 fields
    row = dict(zip(header, first))
    assert row[""] == "0" and float(row["t"]) == 0.0
    assert row["v"].startswith("[") and len(row["v"].split(",")) == 3
    assert row["R"].startswith("[[") and len(row["R"].split(",")) == 9
    assert row["T_sp"].startswith("[") and "," not in row["T_sp"]
    assert len(row["pwm"].split(",")) == 4


def test_loader_builds_3d_subdatasets(data_dir):
    assert available_conditions(data_dir) == ["nowind", "20wind", "35wind"]  # calm to strong
    flights = load_flights(data_dir)
    assert sorted(f.condition for f in flights) == ["20wind", "35wind", "nowind", "nowind"]
    for f in flights:
        assert f.x.shape == (len(f), 11) and f.y.shape == (len(f), 3) and f.n_axes == 3
        assert f.condition_index == ["nowind", "20wind", "35wind"].index(f.condition)
        np.testing.assert_allclose(np.diff(f.t), 0.02)
        assert 0.5 < f.x[:, 7:].mean() < 1.5  # pwm / 1000, as Neural-Fly's format_data
        np.testing.assert_allclose(np.linalg.norm(f.x[:, 3:7], axis=1), 1.0)  # quaternion
    assert len(load_flights(data_dir, ["20wind"])) == 1
    with pytest.raises(NeuralFlyDataError, match=r"\['nowind', '20wind', '35wind'\]"):
        load_flights(data_dir, ["15wind"])


def test_broken_files_are_named(tmp_path):
    folder = tmp_path / "bad"
    path = write_synthetic_csv(folder, "nowind", n_samples=50)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1] + [lines[-1][: len(lines[-1]) // 2]]))
    with pytest.raises(NeuralFlyDataError, match="nowind.csv"):
        load_flights(folder)
    path.write_text(lines[0].replace(",fa,", ",force,") + "\n" + "\n".join(lines[1:]))
    with pytest.raises(NeuralFlyDataError, match=r"missing column\(s\) \['fa'\]"):
        load_flights(folder)


def test_command_trains_and_prints_the_table(data_dir, capsys):
    code = main(["--data", str(data_dir), "--test", "35wind", "--quick", "--epochs", "5",
                 "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "training on ['nowind', '20wind']" in out and "testing on ['35wind']" in out
    held_out = out.split("Held-out conditions")[1].split("Training conditions")[0]
    for method in ("zero", "constant, fixed", "linear x, fixed", "DAIML, streaming", "HMAC, fixed"):
        assert method in held_out
    assert "35wind" in held_out and "nowind" not in held_out


def test_command_reads_the_environment_variable(data_dir, capsys, monkeypatch):
    monkeypatch.setenv(neuralfly.ENV_VAR, str(data_dir))
    assert main(["--train", "nowind", "--test", "20wind", "--quick", "--epochs", "2", "--no-progress"]) == 0
    assert "testing on ['20wind']" in capsys.readouterr().out


def test_command_explains_wrong_conditions_and_missing_data(data_dir, tmp_path, capsys, monkeypatch):
    assert main(["--data", str(data_dir), "--test", "99wind", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "unknown test condition(s) ['99wind']" in err and "'nowind', '20wind', '35wind'" in err
    assert main(["--data", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "git clone https://github.com/aerorobotics/neural-fly" in err
    assert "educational use only" in err
    monkeypatch.delenv(neuralfly.ENV_VAR, raising=False)
    assert main([]) == 2
    assert "--data DIR" in capsys.readouterr().err
