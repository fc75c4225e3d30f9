"""The typed readers of the studies' JSON records: each reads the record as written (a file of an
earlier run loads unchanged), and a missing key is an error that names it."""

import json

import pytest

from hmac_mini.studies.headroom import headroom
from hmac_mini.studies.headroom import results as headroom_results
from hmac_mini.studies.record_fields import RecordKeyError, read_field
from hmac_mini.studies.regime import latent_dimension, regime_map, theory
from hmac_mini.studies.regime.kalman_theory import TheoryPoint


def _flights(path_mse):
    """Made-up flight records: per path and structure one MSE per seed (3 seeds)."""
    return [
        {"controller": s, "scenario": path, "seed": seed, "mse_m2": mse * (1.0 + 0.1 * seed)}
        for path, by_structure in path_mse.items()
        for s, mse in by_structure.items()
        for seed in range(3)
    ]


MSE = {
    "figure8": {"NF-ideal": 2e-6, "NF5-ideal": 3e-6, "HMAC-ideal": 1e-6},
    "wave": {"NF-ideal": 4e-6, "NF5-ideal": 2e-6, "HMAC-ideal": 3e-6},
}


def test_read_field_names_the_missing_key_and_what_the_record_has():
    assert read_field({"a": 1}, "a", "a record") == 1
    with pytest.raises(RecordKeyError, match=r"the regime map has no 'points' \(it has: 'base'\)"):
        read_field({"base": {}}, "points", "the regime map")
    with pytest.raises(KeyError):  # still a KeyError for code that catches those
        read_field({}, "x", "a record")
    with pytest.raises(RecordKeyError, match="should be a mapping with 'x', got list"):
        read_field([1, 2], "x", "a record")


def test_headroom_summary_reads_what_summarise_wrote():
    record = json.loads(json.dumps(headroom_results.summarise(_flights(MSE))))  # as a file holds it
    s = headroom_results.HeadroomSummary.from_record(record)
    assert s.paths == ["figure8", "wave"]
    assert s.better_one_block("figure8") == "NF-ideal" and s.better_one_block("wave") == "NF5-ideal"
    assert s.headroom("figure8") == record["figure8"]["headroom"]
    assert s.headroom("figure8")["geometric_mean"] == pytest.approx(0.5)
    assert s.headroom("wave")["geometric_mean"] == pytest.approx(1.5)
    assert s.mse("wave", "NF5-ideal") == record["wave"]["geometric_mean_mse_m2"]["NF5-ideal"]
    assert s.mses("figure8") is record["figure8"]["geometric_mean_mse_m2"]
    assert s.ratio("wave", "NF5-ideal/NF-ideal")["geometric_mean"] == pytest.approx(0.5)
    with pytest.raises(RecordKeyError, match="'random'"):
        s.headroom("random")
    with pytest.raises(RecordKeyError, match="'HMAC'"):
        s.mse("wave", "HMAC")
    del record["wave"]["better_one_block"]
    with pytest.raises(RecordKeyError, match="'better_one_block'"):
        s.better_one_block("wave")


def test_every_frozen_headroom_file_loads_as_it_was_written():
    for name in headroom_results.frozen_worlds():
        path = headroom_results.FROZEN / f"headroom_{name}.json"
        results = headroom_results.HeadroomResults.frozen(name)
        assert results.record == json.loads(path.read_text())  # the file, untouched
        assert results.records and results.duration_s > results.transient_s
        for p in headroom.PATHS:
            h = results.summary.headroom(p)
            assert h["low"] <= h["geometric_mean"] <= h["high"]
            assert results.summary.better_one_block(p) in ("NF-ideal", "NF5-ideal")
    with pytest.raises(RecordKeyError, match="'summary'"):
        _ = headroom_results.HeadroomResults.from_record({"records": []}).summary


def _regime_record():
    base = dict(regime_map.BASE)
    grid = [base, dict(base, size=0.1), dict(base, noise=3.0)]
    entries = [
        {
            "point": p,
            "latent_gains": {},
            "records": [],
            "summary": headroom_results.summarise(_flights(MSE)),
        }
        for p in grid
    ]
    return {"format": "hmac_mini.regime", "base": base, "seeds": [0, 1, 2], "points": entries}


def test_the_regime_map_reads_its_points_by_name():
    record = json.loads(json.dumps(_regime_record()))
    m = regime_map.RegimeMap.from_record(record)
    assert m.base == regime_map.BASE and len(m.points) == 3
    assert [p.coordinate("size") for p in m.points] == [0.05, 0.1, 0.05]
    assert m.points[2].point == record["points"][2]["point"]
    assert m.points[1].headroom("wave") == record["points"][1]["summary"]["wave"]["headroom"]
    assert m.points[0].summary.better_one_block("figure8") == "NF-ideal"
    assert m.axes() == regime_map.axes_of(record)
    assert m.axes()["size"] == [0, 1]
    with pytest.raises(RecordKeyError, match="'omega'"):
        m.points[0].coordinate("omega")
    del record["points"][0]["summary"]
    with pytest.raises(RecordKeyError, match="'summary'"):
        m.points[0].headroom("wave")


def test_a_theory_row_reads_the_theory_point_and_ratios():
    row = json.loads(json.dumps(theory.dimension_row(TheoryPoint(latent_dim=2, duration=5.0))))
    r = theory.TheoryRow.from_record(row)
    assert r.theory_point == TheoryPoint(latent_dim=2, duration=5.0)
    assert r.position == row["position"] and r.force == row["force"]
    assert r.filters == list(row["errors"])
    assert r.force_rms("NF5") == row["errors"]["NF5"]["force_rms_N"]
    with pytest.raises(RecordKeyError, match="'NF7'"):
        r.force_rms("NF7")
    with pytest.raises(RecordKeyError, match="'position'"):
        _ = theory.TheoryRow({"theory_point": {}}).position


def test_a_latent_dimension_point_reads_its_coordinates_headroom_and_theory():
    point = {"dim": 4, "drift": "jumps", "noise": 1.0, "size": 0.02}
    records = [dict(r, scenario=latent_dimension.PATH) for r in _flights({"x": MSE["wave"]})]
    summary = latent_dimension.summarise(records)
    row = theory.dimension_row(TheoryPoint(latent_dim=4, duration=5.0))
    record = json.loads(
        json.dumps(
            {"points": [{"point": point, "records": records, "summary": summary, "theory": row}]}
        )
    )
    (e,) = latent_dimension.LatentDimensionMap.from_record(record).points
    assert (e.dim, e.drift, e.noise, e.size) == (4, "jumps", 1.0, 0.02)
    assert e.point == point and e.records == record["points"][0]["records"]
    assert e.better_one_block == "NF5-ideal"
    assert e.headroom["geometric_mean"] == pytest.approx(1.5)
    assert e.theory.position == row["position"]
    del record["points"][0]["point"]["drift"]
    with pytest.raises(RecordKeyError, match="'drift'"):
        _ = e.drift


def _seed_flights():
    """Made-up training-seed flights in one world: the learned controllers per training seed
    (0, 1) and the ideal ones, 3 flight seeds, both paths."""
    from hmac_mini.studies.experiment import training_seed_results as ts

    scale = {"NF": 2.0, "NF5": 1.5, "HMAC": 1.0}
    rows = []
    for path in ts.PATHS:
        for trained in (0, 1, ts.IDEAL):
            for c, k in scale.items():
                for seed in range(3):
                    mse = 1e-6 * k * (1.0 + 0.1 * seed) * (1.2 if trained == 1 else 1.0)
                    rows.append(
                        {
                            "world": "benign",
                            "scenario": path,
                            "seed": seed,
                            "mse_m2": mse,
                            "controller": c,
                            "training_seed": trained,
                        }
                    )
    return rows


def _table(value):
    return {"flight": {"manageable": value, "latent": value / 2}}


def test_the_training_seed_study_reads_its_summary_and_representation_by_name():
    from hmac_mini.studies.experiment import training_seed_results as ts

    record = json.loads(
        json.dumps(
            {
                "worlds": ["benign"],
                "training_seeds": [0, 1],
                "flight_seeds": [0, 1, 2],
                "duration_s": 12.0,
                "machine": {"cpu": "made up"},
                "summary": {"benign": ts.summarise(_seed_flights(), [0, 1])},
                "representation": {
                    "benign": {
                        "ideal": {"phi_m*": _table(0.9), "phi_r*": _table(0.5)},
                        "per_training_seed": {
                            "0": {"NF phi_m": _table(0.8)},
                            "1": {"NF phi_m": _table(0.6)},
                        },
                    }
                },
            }
        )
    )
    study = ts.TrainingSeedStudy.from_record(record)
    assert study.worlds == ["benign"] and study.training_seeds == [0, 1]
    assert study.flight_seeds == [0, 1, 2] and study.duration_s == 12.0
    assert study.machine == {"cpu": "made up"}
    s = study.summary("benign")
    assert s.paths == ["figure8", "wave"] and s.record is record["summary"]["benign"]
    over = s.over_training_seeds("wave", "HMAC/NF")
    assert over == record["summary"]["benign"]["wave"]["HMAC/NF"]["training_seeds"]
    assert over["per_training_seed"] == pytest.approx([0.5, 0.5]) and over["n"] == 2
    book = s.book_model("figure8", "NF5/NF")
    assert book["geometric_mean"] == pytest.approx(0.75) and book["n"] == 3
    assert s.over_training_seeds("figure8", "HMAC/HMAC-ideal")["per_training_seed"] == (
        pytest.approx([1.0, 1.2])
    )
    assert s.ideal("figure8", "HMAC-ideal/NF5-ideal")["geometric_mean"] == pytest.approx(2 / 3)
    rep = study.representation("benign")
    assert rep.learned_names == ["NF phi_m"] and rep.ideal_names == ["phi_m*", "phi_r*"]
    assert rep.learned_r2("NF phi_m", "manageable") == [0.8, 0.6]
    assert rep.ideal_r2("phi_r*", "latent") == 0.25
    with pytest.raises(RecordKeyError, match="'crooked-plate'"):
        study.summary("crooked-plate")
    with pytest.raises(RecordKeyError, match="'HMAC/NF7'"):
        s.over_training_seeds("wave", "HMAC/NF7")
    with pytest.raises(RecordKeyError, match="'flight_seeds_book_model'"):
        s.book_model("wave", "HMAC/HMAC-ideal")  # learned over ideal has no book-model interval
    with pytest.raises(RecordKeyError, match="'latent_force'"):
        rep.ideal_r2("phi_m*", "latent_force")


def _stability_record():
    from hmac_mini.studies.stability.analysis import StabilitySummary

    spreads = {f for f, t in StabilitySummary.__annotations__.items() if t == "Spread"}
    return {
        name: [0.1 * i, 0.1 * i + 1.0] if name in spreads else 0.5 * i
        for i, name in enumerate(StabilitySummary.__annotations__)
    }


def test_a_stability_summary_reads_its_spreads_and_round_trips():
    from hmac_mini.studies.stability.analysis import Spread, StabilitySummary

    record = _stability_record()
    s = StabilitySummary.from_record(record)
    assert s.to_record() == record
    assert json.loads(json.dumps(s.to_record())) == record
    assert s.contraction_max == Spread(record["contraction_max"][0], record["contraction_max"][1])
    assert s.realized_rate.low == record["realized_rate"][0]
    assert s.realized_rate.high == record["realized_rate"][1]
    assert s.rho2 == record["rho2"] and s.q_max_mm == record["q_max_mm"]
    assert min(s.cascade_over_s_after_ramp + s.a_priori_radius) == min(
        record["cascade_over_s_after_ramp"] + record["a_priori_radius"]
    )
    del record["rho2"], record["realized_rate"]
    with pytest.raises(RecordKeyError, match="no 'realized_rate', 'rho2'"):
        StabilitySummary.from_record(record)
