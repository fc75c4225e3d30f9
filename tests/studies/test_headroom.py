"""The headroom command (issue 10, step 1): runs in quick mode, writes JSON, refuses bad input."""

import json

import pytest

from hmac_mini.studies.headroom import headroom
from hmac_mini.world.worlds import WORLDS


def test_quick_headroom_writes_json(tmp_path, capsys):
    assert headroom.main(["--world", "benign", "--quick", "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "headroom_benign.json").read_text())
    assert results["world"] == "benign" and results["condition"] == "wind3"
    assert len(results["records"]) == len(headroom.STRUCTURES) * len(headroom.PATHS) * 2
    for path in headroom.PATHS:
        summary = results["summary"][path]
        better = summary["better_one_block"]
        assert better in ("NF-ideal", "NF5-ideal")
        means = summary["geometric_mean_mse_m2"]
        assert means[better] == min(means["NF-ideal"], means["NF5-ideal"])
        head = summary["headroom"]
        ratio = summary["ratios"][f"HMAC-ideal/{better}"]
        assert head["geometric_mean"] == ratio["geometric_mean"] and head["n"] == 2
        assert head["low"] < head["geometric_mean"] < head["high"]
    assert "headroom" in capsys.readouterr().out
    # A second run does not overwrite silently.
    assert headroom.main(["--world", "benign", "--quick", "--out", str(tmp_path)]) == 2


def test_headroom_is_the_paired_ratio_of_the_flights(tmp_path):
    headroom.main(["--world", "benign", "--quick", "--out", str(tmp_path)])
    results = json.loads((tmp_path / "headroom_benign.json").read_text())
    for path in headroom.PATHS:
        better = results["summary"][path]["better_one_block"]
        mse = {(r["controller"], r["seed"]): r["mse_m2"] for r in results["records"] if r["scenario"] == path}
        per_seed = [mse[("HMAC-ideal", s)] / mse[(better, s)] for s in results["seeds"]]
        assert results["summary"][path]["ratios"][f"HMAC-ideal/{better}"]["per_seed"] == pytest.approx(per_seed)


def test_unknown_world_gets_the_valid_list(tmp_path, capsys):
    assert headroom.main(["--world", "windy", "--quick", "--out", str(tmp_path)]) == 2
    message = capsys.readouterr().err
    assert "windy" in message and all(name in message for name in WORLDS)
    assert headroom.main(["--world", "benign", "--seeds", "1", "--out", str(tmp_path)]) == 2
    assert not list(tmp_path.iterdir())


def test_frozen_headroom_files_belong_to_todays_worlds():
    # The design's numbers were committed with the worlds, frozen (issue 10, step 2): a world
    # or gain changed afterwards no longer matches the fingerprint its numbers were flown with.
    from pathlib import Path

    from hmac_mini.world.worlds import world_names

    folder = Path(headroom.__file__).parent / "frozen_headroom"
    files = sorted(folder.glob("headroom_*.json"))
    assert {f.stem.removeprefix("headroom_") for f in files} == set(world_names())
    for file in files:
        results = json.loads(file.read_text())
        assert results["world_fingerprint"] == headroom.world_fingerprint(results["world"])
        assert len(results["seeds"]) >= 10 and results["duration_s"] == 60.0 and results["transient_s"] == 5.0
        assert results["summary"] == headroom.summarise(results["records"])
