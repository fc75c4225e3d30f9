"""The headroom command: runs in quick mode, writes JSON, refuses bad input."""

import json

import pytest

from hmac_mini.studies.headroom import fingerprint, headroom
from hmac_mini.studies.headroom import results as headroom_results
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
        mse = {
            (r["controller"], r["seed"]): r["mse_m2"]
            for r in results["records"]
            if r["scenario"] == path
        }
        per_seed = [mse[("HMAC-ideal", s)] / mse[(better, s)] for s in results["seeds"]]
        assert results["summary"][path]["ratios"][f"HMAC-ideal/{better}"][
            "per_seed"
        ] == pytest.approx(per_seed)


def test_unknown_world_gets_the_valid_list(tmp_path, capsys):
    assert headroom.main(["--world", "windy", "--quick", "--out", str(tmp_path)]) == 2
    message = capsys.readouterr().err
    assert "windy" in message and all(name in message for name in WORLDS)
    assert headroom.main(["--world", "benign", "--seeds", "1", "--out", str(tmp_path)]) == 2
    assert not list(tmp_path.iterdir())


def test_frozen_headroom_files_belong_to_todays_worlds():
    # The design's numbers were committed with the worlds, frozen: a world
    # or gain changed afterwards no longer matches the fingerprint its numbers were flown with.
    from hmac_mini.world.worlds import world_names

    files = sorted(headroom_results.FROZEN.glob("headroom_*.json"))
    assert (
        {f.stem.removeprefix("headroom_") for f in files}
        == set(world_names())
        == set(headroom_results.frozen_worlds())
    )
    for file in files:
        name = file.stem.removeprefix("headroom_")
        # the one reader: it checks the fingerprint itself
        results = headroom_results.frozen_results(name)
        assert results == json.loads(file.read_text()) and results["world"] == name
        assert results["world_fingerprint"] == fingerprint.world_fingerprint(results["world"])
        assert (
            len(results["seeds"]) >= 10
            and results["duration_s"] == 60.0
            and results["transient_s"] == 5.0
        )
        assert results["summary"] == headroom_results.summarise(results["records"])


def test_a_frozen_file_of_another_world_is_refused_with_what_to_do(tmp_path):
    frozen = json.loads((headroom_results.FROZEN / "headroom_benign.json").read_text())
    (tmp_path / "headroom_benign.json").write_text(
        json.dumps({**frozen, "world_fingerprint": "0123456789abcdef"})
    )
    with pytest.raises(headroom_results.FrozenHeadroomError) as refused:
        headroom_results.frozen_results("benign", tmp_path)
    message = str(refused.value)
    assert "0123456789abcdef" in message and fingerprint.world_fingerprint("benign") in message
    assert "python -m hmac_mini.studies.headroom --world benign" in message and "README" in message
    with pytest.raises(
        headroom_results.FrozenHeadroomError, match="no frozen headroom for world 'crooked-plate'"
    ):
        headroom_results.frozen_results("crooked-plate", tmp_path)


def test_the_study_flies_lockstep_batches_whose_records_do_not_depend_on_jobs():
    # One flight alone (fly_ideal) and the same flight among the study's others, in one process
    # or over two workers, give the same record, bit for bit.
    config = headroom.HeadroomConfig(seeds=(0, 1), duration=3.0, transient=1.0)
    plans = headroom.headroom_plans("crooked-plate", config)
    assert len(plans) == len(headroom.PATHS) * len(headroom.STRUCTURES) * 2
    here, spread = (
        headroom.fly_records(plans, config, jobs=1),
        headroom.fly_records(plans, config, jobs=2),
    )
    assert here == spread
    from hmac_mini.world.worlds import world

    alone = headroom.fly_ideal("NF5-ideal", world("crooked-plate"), "wave", 1, config)
    assert alone in here and alone["mse_m2"] is not None


def _copy_force_laws(root):
    """A copy of the sources :func:`fingerprint.force_law_digest` reads, under ``root``."""
    import shutil

    for entry in fingerprint.FORCE_LAW_SOURCES:
        source, target = fingerprint.PACKAGE / entry, root / entry
        if source.is_dir():
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(source, target)
    return root


def _edited(path, old, new):
    text = path.read_text()
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new))


def test_the_fingerprint_sees_the_force_laws_and_not_their_wording(tmp_path):
    # The frozen numbers belong to the force laws they were flown under: raising the air's
    # density, a drag constant or a plate's area, or editing the ideal features, changes every
    # world's fingerprint; rewording a comment or a docstring, laying the code out differently
    # (line breaks, brackets, quotes, trailing commas) or sorting the imports does not.
    from hmac_mini.world.worlds import world_names

    names = world_names()
    today = {name: fingerprint.world_fingerprint(name) for name in names}
    package = _copy_force_laws(tmp_path / "hmac_mini")
    assert {name: fingerprint.world_fingerprint(name, package) for name in names} == today
    params = package / "world" / "params.py"
    _edited(
        params,
        "AIR_DENSITY = 1.2  # [kg/m^3], sea level",
        "AIR_DENSITY = 1.2  # [kg/m^3] at sea level",
    )
    _edited(
        params, '"""The numbers that define the vehicle', '"""The values that define the vehicle'
    )
    assert {name: fingerprint.world_fingerprint(name, package) for name in names} == today
    _edited(params, "AIR_DENSITY = 1.2  #", "AIR_DENSITY = (\n    1.2\n)  #")
    latent = package / "world" / "latent.py"
    _edited(
        latent,
        "import math\nfrom collections.abc import Sequence\nfrom dataclasses import dataclass\n",
        "from dataclasses import dataclass\nimport math\nfrom collections.abc import Sequence\n",
    )
    _edited(
        latent,
        'AirPlate("type1", area=0.0064, normal_cd=1.2,',
        "AirPlate('type1',\n                area=0.0064, normal_cd=1.2,",
    )
    assert {name: fingerprint.world_fingerprint(name, package) for name in names} == today
    for module, old, new in (
        ("world/params.py", "AIR_DENSITY = 1.2 ", "AIR_DENSITY = 1.3 "),
        ("world/aerodynamics.py", "BODY_AREA = 0.003 ", "BODY_AREA = 0.004 "),
        ("world/latent.py", 'AirPlate("type1", area=0.0064', 'AirPlate("type1", area=0.0065'),
        ("studies/headroom/ideal_features.py", "q = vn * np.abs(vn)", "q = vn * vn"),
    ):
        changed = _copy_force_laws(tmp_path / module.replace("/", "_") / "hmac_mini")
        _edited(changed / module, old, new)
        for name in names:
            assert fingerprint.world_fingerprint(name, changed) != today[name], (module, name)
    (package / "world" / "new_effect.py").write_text("GUST_FACTOR = 1.1\n")  # a module added later
    assert fingerprint.world_fingerprint("benign", package) != today["benign"]
