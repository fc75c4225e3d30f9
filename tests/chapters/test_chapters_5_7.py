"""Chapters 5 and 7 run in quick mode, say what they claim, and record what they say.

Both chapters run in one output folder, so the quick models are trained once."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from chapter_runner import run_chapter

from hmac_mini.control.gains import LATENT, MANAGEABLE
from hmac_mini.studies.experiment import protocol as experiment
from hmac_mini.views import entity_paths, read_scalars


@pytest.fixture(scope="module")
def out(quick_output):
    return quick_output("ch5_7")


SOLUTIONS = Path(__file__).resolve().parents[2] / "exercises" / "problems"


@pytest.fixture(scope="module")
def chapter5_globals(out, tmp_path_factory):
    """Chapter 5 run with HMAC_YOUR_CODE: the exercises' reference composite_step and
    control_law as "your" code."""
    yours = tmp_path_factory.mktemp("your_code")
    for exercise in ("composite_step", "control_law"):
        (yours / f"{exercise}.py").write_text((SOLUTIONS / exercise / "solution.py").read_text())
    from hmac_mini.views.prose import claims_made

    before = len(claims_made())
    chapter = run_chapter("05_online_adaptation", out, env={"HMAC_YOUR_CODE": str(yours)})
    return {**chapter, "claims_of_this_run": claims_made()[before:]}


@pytest.fixture(scope="module")
def chapter5(chapter5_globals):
    return chapter5_globals["RESULTS"]


@pytest.fixture(scope="module")
def chapter7(out):
    return run_chapter("07_experiments", out)["RESULTS"]


def test_chapter5_shows_the_step_it_flies(chapter5_globals):
    """The page shows the library's predict, correct, track and step (one source), each short
    and within the page's width; and a reader's composite_step flies the same flight."""
    from hmac_mini.control.composite import CompositeAdaptation
    from hmac_mini.views.source import source_of

    g = chapter5_globals
    methods = (
        CompositeAdaptation.predict,
        CompositeAdaptation.correct,
        CompositeAdaptation.track,
        CompositeAdaptation.step,
    )
    assert g["step_sources"] == [source_of(f) for f in methods]
    for text in g["step_sources"]:
        lines = text.splitlines()
        assert len(lines) <= 30 and max(len(line) for line in lines) <= 100
    assert any("self.a += np.matvec(G, y - np.matvec(phi, self.a))" in t for t in g["step_sources"])
    assert g["your_log"] is not None and not g["your_log"].status.crashed
    assert g["your_a_difference"] < 1e-9  # the reference solution is the library's step, per flight
    assert abs(g["your_rmse_mm"] - g["tracking_rmse_mm"]) < 1e-6
    # the reference control_law flies the same flight: eq. 6 on the same inputs, to rounding
    assert g["your_law"].agrees and g["law_flight"]["controller"].largest_difference < 1e-12
    assert not g["law_log"].status.crashed and abs(g["law_rmse_mm"] - g["tracking_rmse_mm"]) < 1e-6


def test_chapter5_law_and_covariance_claims(chapter5):
    r = chapter5
    derived, printed = (r["poles"][k] for k in sorted(r["poles"]))  # "derived..." < "printed..."
    assert max(derived) < 0 and derived == pytest.approx([-4.5, -4.5], abs=1e-6)  # -Lambda, -K/m
    assert max(printed) == pytest.approx(4.5, abs=1e-6)  # "one pole sits at +Lambda"
    assert r["derived_rate_asymmetry"] == 0.0 and r["printed_rate_asymmetry"] > 0.1
    assert r["cross_block_rate"] == pytest.approx(
        MANAGEABLE.forgetting + LATENT.forgetting, rel=1e-6
    )
    assert r["prediction_error"] < 1e-14  # "the exact solution"
    # "the steps tend to eqs. 7-8 as dt -> 0", about tenfold per tenfold; "at the book's dt it
    # is not small"
    errors = [r["limit_error"][k] for k in sorted(r["limit_error"], key=float, reverse=True)]
    for book, fine in zip(errors[0], errors[-1]):
        assert fine < 0.05 * book
    assert max(errors[0]) > 0.1


def test_chapter5_gain_tuning_claims(chapter5):
    n = chapter5["nfc"]
    assert n["settle_s"] < 0.5 and n["p_end"] < n["p0"] / 100  # "within a fraction of a second"
    assert 45 < n["bandwidth_continuous"] < 55  # "about 50 rad/s, 8 Hz"
    assert n["bandwidth_discrete"] == pytest.approx(
        n["bandwidth_continuous"], rel=0.05
    )  # "the bandwidths agree"
    assert 0.15 < abs(n["p_end"] / n["p_inf_continuous"] - 1) < 0.3  # "differ by about a fifth"
    assert n["bandwidth_noisy"] == pytest.approx(n["bandwidth_continuous"] / 4, rel=0.1)


def test_chapter5_flight_and_spectra_claims(chapter5):
    f = chapter5["hmac_flight"]
    assert not f["crashed"]
    # "the estimate follows the force to a few millinewtons"
    assert max(f["estimate_error_rms_N"]) < 0.008
    assert all(e < 0.5 * s for e, s in zip(f["estimate_error_rms_N"], f["force_std_N"]))
    # P couples the blocks though it started block-diagonal: "of the order of 0.3"
    assert 0.2 < f["max_block_coupling"] < 0.5
    # "Its ten eigenvalues come in pairs, one per axis. The smallest pair, the direction of the
    # force the flight keeps measuring, lies [far] below the prior and [the] next pair. Along
    # the directions the flight hardly excites P stays within an order of magnitude of its prior"
    eig = np.sort(f["P_end_eigenvalues"])
    assert eig[0::2] == pytest.approx(eig[1::2], rel=0.05)
    assert eig[1] < MANAGEABLE.prior_variance / 100
    assert eig[2] / eig[1] > 5
    assert eig[-1] > 0.1 * MANAGEABLE.prior_variance
    assert chapter5["q_ratio"] == pytest.approx(360.0)  # "we *set* Q_r 360 times smaller than Q_m"
    # "With the book's gains a^_r is the slower of the two, as in the paper's Fig. 8"
    assert chapter5["f50"]["a_r"] < chapter5["f50"]["a_m"]
    # "With equal gains a^_r speeds up ... most of the gap between the blocks in Fig. 8 is what
    # the gains were told to produce" (the verdict's 0.8 threshold lies within a bin of the
    # measured pace: the test checks that the verdict follows the numbers, not which side)
    eq = chapter5["f50_equal_gains"]
    pace = chapter5["a_r_pace_equal_gains"]
    assert pace == pytest.approx(eq["a_r"] / eq["a_m"])
    assert chapter5["a_r_speedup_equal_gains"] >= 1.5 and pace >= 0.5
    # "the equal gains lower the horizontal correlation and raise the vertical one": by margins
    # well beyond the spread of one flight's correlation across machines (the horizontal one
    # with equal gains was 0.03 on one CPU and -0.12 on another, from a book value near 0.6)
    book, equal = (
        chapter5["hmac_flight"]["split_corr"]["latent"],
        chapter5["latent_corr_equal_gains"],
    )
    assert equal[0] < book[0] - 0.2
    assert equal[1] > book[1] + 0.3
    # "The simulator's latent states do change more slowly than the wind met"
    t = chapter5["truth_f50"]
    assert t["draft (x)"] < t["wind met (x)"] and t["battery kappa"] < t["wind met (x)"]
    # "the equal gains track better on every seed" (by a few per cent: the run says how much)
    assert all(0.9 < x < 1.0 for x in chapter5["equal_over_book_per_seed"])
    assert 0.9 < chapter5["equal_over_book_mse"] < 1.0


def test_chapter5_recording(chapter5):
    path = chapter5["recording"]
    entities = entity_paths(path)
    for needed in (
        "/world/reference/figure8",
        "/world/flights/HMAC/path",
        "/world/flights/HMAC/vehicle",
        "/plots/force/true",
        "/plots/force/estimate",
        "/plots/force/manageable_part",
        "/plots/force/latent_part",
        "/plots/a_m/book_gains",
        "/plots/a_r/book_gains",
        "/plots/a_m/equal_gains",
        "/plots/a_r/equal_gains",
        "/plots/psd/a_m_book",
        "/plots/psd/a_r_book",
        "/plots/psd/a_m_equal",
        "/plots/psd/a_r_equal",
        "/plots/gain/trace_P_m",
        "/plots/gain/trace_P_r",
        "/plots/gain/nfc_p",
    ):
        assert needed in entities, needed
    # The recorded spectra are the ones the chapter's median frequencies come from.
    for block in ("a_m", "a_r"):
        freq, log_psd = read_scalars(path, f"/plots/psd/{block}_book")
        power = np.cumsum(10 ** log_psd[:, 0])
        f50 = freq[np.searchsorted(power, 0.5 * power[-1])]
        assert f50 == pytest.approx(chapter5["f50"][block], abs=1e-9)
    # NF-C's P falls from its prior to its steady state: the gain tuning itself.
    t, p = read_scalars(path, "/plots/gain/nfc_p")
    assert p[0, 0] == pytest.approx(MANAGEABLE.prior_variance, rel=0.5) and p[-1, 0] < p[0, 0] / 100
    assert p[-1, 0] == pytest.approx(chapter5["nfc"]["p_end"], rel=1e-12)


# Chapter 7's claims that hold on any machine: they involve no comparison that one draw of HMAC's
# networks decides (NF's and NF5's networks are the same on another CPU to about 1e-10; HMAC's
# move by a few per cent, as another training seed moves them: hmac_mini.studies.book.sensitivity),
# or they hold with a margin far wider than the spread over training seeds.
CHAPTER7_CLAIMS_ANYWHERE = (
    "nothing crashes in the crooked-plate world",
    "the crooked-plate world's frozen ideal headroom is within 5 % of 1 on both paths",
    "the oracle is best and PID worst in every scenario of the crooked-plate world",
    "NF and HMAC beat NF-C in every scenario (learning pays)",
    "PID is worst in every scenario, by more than an order of magnitude in MSE",
    "the oracle is best in every scenario",
    "nothing crashes in the benign world",
    "INDI beats NF-C in every scenario",
    "INDI beats NF in every scenario",
    "with more velocity noise INDI falls behind less than the adaptive controllers",
    "on each wave every controller's z/x error ratio is larger than on its figure-8",
    "every controller, the oracle included, does worse with the new plate",
)
"""The rest are a training draw's: the chapter checks them and its page says when one fails."""

HMAC_OVER_NF_SPREAD = 0.076
"""How far a quick-mode HMAC/NF ratio moves with the training draw: the standard deviation of
log(HMAC/NF) over training seeds in quick mode's training-seed study (`python -m
hmac_mini.studies.experiment.training_seeds --quick --training-seeds 6`: 6 training seeds, 2
flight seeds, both worlds and paths, pooled within cells; one seed's ratio ran from 0.88 to 1.19).
A ratio of one draw is asserted within three of these of 1."""


def test_chapter7_claims(chapter7):
    claims = {c["claim"]: c["holds"] for c in chapter7["claims"]}
    assert set(CHAPTER7_CLAIMS_ANYWHERE) <= set(claims), set(CHAPTER7_CLAIMS_ANYWHERE) - set(claims)
    failed = [c for c in CHAPTER7_CLAIMS_ANYWHERE if not claims[c]]
    assert not failed, failed


def test_chapter7_table_claims(chapter7):
    r = chapter7
    assert r["config"]["quick"] and len(r["config"]["seeds"]) == experiment.QUICK_SEEDS
    assert r["crashes"] == 0  # "nothing crashes"
    assert r["oracle_best"] and r["pid_worst"]
    assert r["pid_factor"] > 10  # "more than an order of magnitude in MSE"
    assert r["learned_beat_nfc"]  # "learning pays"
    assert r["indi_beats_nfc"]  # "INDI beats NF-C in every scenario, and NF too"
    for s, cells in (
        (s, {c: r["mse_m2"][c][s] for c in r["mse_m2"]}) for s in experiment.SCENARIO_NAMES
    ):
        assert cells["INDI"] < min(cells["NF-C"], cells["PID"], cells["NF"]), s
        assert r["indi_over_nf"][s] < 1.0 and r["indi_paired"]["NF"][s]["geometric_mean"] < 1.0, s
        assert r["indi_paired"]["NF-C"][s]["high"] < 1.0, s
    assert r["transfer_hurts_all"]  # "every controller, the oracle included, does worse"
    loss = r["transfer_loss"]
    # "the learned ones lose about as much as INDI, less than NF-C and PID, more than the
    # oracle": NF's network is the same on every CPU; HMAC's loss is a training draw, so for it
    # only the order, which has far more room than the draw moves it
    assert abs(loss["NF"] / loss["INDI"] - 1.0) < 0.03
    for c in ("NF", "HMAC"):
        assert loss["oracle"] < loss[c] < loss["NF-C"], c
        assert loss["PID"] - 1.0 > 1.5 * (loss[c] - 1.0), c


def test_chapter7_axis_claims(chapter7):
    axes = chapter7["axis_rmse_mm"]
    ratio = {c: {s: z / x for s, (x, z) in per.items()} for c, per in axes.items()}
    # "On the figure-8s every learned controller's vertical error is well under half its error
    # along the wind. On the waves every controller's vertical error is relatively larger"
    for c in ("NF", "HMAC", "NF5", "HMAC-phi_m"):
        for s in ("figure8", "figure8-transfer"):
            assert ratio[c][s] < 0.5, (c, s)
    for c in ratio:
        assert (
            ratio[c]["wave"] > ratio[c]["figure8"]
            and ratio[c]["wave-transfer"] > ratio[c]["figure8-transfer"]
        ), c
    # "On the waves ... 0.6 to 0.7 of its horizontal error (full mode)": a band wide enough for
    # quick mode, for the controllers no draw of HMAC's networks moves (for HMAC and HMAC-phi_m
    # the order above; the sentence quotes this run's range)
    for c in ("INDI", "NF-C", "NF", "NF5", "oracle"):
        for s in ("wave", "wave-transfer"):
            assert 0.45 < ratio[c][s] < 0.75, (c, s)
    # "NF's and HMAC's alike" on the waves only where their z/x are within 0.05 (a draw of the
    # networks can part them: the sentence then says which is relatively larger)
    alike = all(abs(ratio["NF"][s] - ratio["HMAC"][s]) < 0.05 for s in ("wave", "wave-transfer"))
    assert (chapter7["nf_vs_hmac"] == "NF's and HMAC's alike") == alike


def test_chapter7_noise_study_claims(chapter7):
    noise = chapter7["noise_mse_m2"]
    for c, values in noise.items():
        assert values[-1] > values[0], c  # more noise, larger error, for everyone
    growth = {c: v[-1] / v[0] for c, v in noise.items()}
    # "it falls behind less than the adaptive controllers"
    assert all(growth["INDI"] < growth[c] for c in ("NF-C", "NF", "HMAC"))
    assert chapter7["indi_best_at_high_noise"]


def test_chapter7_diagnostic_claims(chapter7):
    r = chapter7["ratios"]
    for s in experiment.SCENARIO_NAMES:
        # NF5 against NF: no draw of HMAC's decides it ("NF5 is better than NF")
        assert r["NF5/NF"][s] < 1.0, s
        # HMAC against NF, and its factors: a training draw. What holds on any machine is that
        # they stay within the spread over training seeds of 1 (the sentences pick their words)
        for pair in ("HMAC/NF", "HMAC-phi_m/NF", "HMAC/HMAC-phi_m"):
            assert abs(math.log(r[pair][s])) < 3 * HMAC_OVER_NF_SPREAD, (pair, s)
    # the force-estimate error's effect orders NF-C last, as the tracking does (NF-C is far
    # behind); which of NF5 and HMAC comes first is HMAC's draw
    effect, mse = chapter7["estimate_error_effect_mm"], chapter7["mse_m2"]
    for s in experiment.SCENARIO_NAMES:
        assert (
            max(effect, key=lambda c: effect[c][s])
            == max(effect, key=lambda c: mse[c][s])
            == "NF-C"
        ), s
        assert min(effect, key=lambda c: effect[c][s]) in ("NF5", "HMAC"), s
    # a claim of one draw is checked by the chapter itself: its record agrees with the numbers
    claims = {c["claim"]: c["holds"] for c in chapter7["claims"]}
    on_waves = all(
        r["HMAC/HMAC-phi_m"][w] < r["HMAC/HMAC-phi_m"][f]
        for w, f in (("wave", "figure8"), ("wave-transfer", "figure8-transfer"))
    )
    assert claims["the latent block does more on each wave than on its figure-8"] == on_waves


def test_chapter7_hmac_nf_numbers_are_the_records(chapter7):
    saved = json.loads(Path(chapter7["results_json"]).read_text())
    for s in experiment.SCENARIO_NAMES:
        recomputed = experiment.paired_ratio(saved["records"], "HMAC", "NF", s)
        assert chapter7["hmac_over_nf"][s]["geometric_mean"] == pytest.approx(
            recomputed["geometric_mean"], rel=1e-12
        )
        nf5 = experiment.paired_ratio(saved["records"], "NF5", "HMAC", s)
        assert chapter7["nf5_over_hmac"][s]["geometric_mean"] == pytest.approx(
            nf5["geometric_mean"], rel=1e-12
        )
        better = recomputed["high"] < 1.0
        assert (s in chapter7["hmac_better_in"]) == better
        assert (s in chapter7["nf_better_in"]) == (recomputed["low"] > 1.0)
        # the diagnostic factors multiply to the headline ratio, seed by seed (common seeds)
        product = chapter7["ratios"]["HMAC-phi_m/NF"][s] * chapter7["ratios"]["HMAC/HMAC-phi_m"][s]
        assert product == pytest.approx(chapter7["ratios"]["HMAC/NF"][s], rel=1e-9)


def test_chapter7_recordings(chapter7):
    figure_recordings, summary_recording = chapter7["recordings"][:4], chapter7["recordings"][4]
    controllers = chapter7["config"]["controllers"]
    assert len(controllers) == 8
    for path, s in zip(figure_recordings, experiment.SCENARIO_NAMES):
        assert Path(path).name == f"07_experiments_{s.replace('-', '_')}.rrd"
        entities = entity_paths(path)
        for c in controllers:
            assert f"/world/flights/{c}/path" in entities and f"/plots/error/{c}" in entities, (
                s,
                c,
            )
    entities = entity_paths(summary_recording)
    for s in experiment.SCENARIO_NAMES:
        assert f"/plots/ratio/{s}" in entities
        for c in controllers:
            assert f"/plots/mse/{s}/{c}" in entities
    seeds, ratio = read_scalars(summary_recording, "/plots/ratio/wave", timeline="seed")
    saved = json.loads(Path(chapter7["results_json"]).read_text())
    assert seeds.tolist() == saved["config"]["seeds"]
    assert ratio[:, 0] == pytest.approx(
        saved["summary"]["ratios"]["HMAC/NF"]["wave"]["per_seed"], rel=1e-12
    )
    t, mse = read_scalars(summary_recording, "/plots/mse/figure8/PID", timeline="seed")
    pid = [
        r["mse_m2"]
        for r in saved["records"]
        if r["controller"] == "PID" and r["scenario"] == "figure8"
    ]
    assert 10 ** mse[:, 0] == pytest.approx(1e6 * np.array(pid), rel=1e-9)
    assert not math.isnan(chapter7["wall_s"])


def test_chapter7_main_table_is_the_crooked_plate_world(chapter7):
    r = chapter7
    assert r["main_world"] == "crooked-plate" == r["main_config"]["world"]
    assert r["main_config"]["features"]["trained_in"] == "crooked-plate"
    assert r["config"]["world"] == "benign"  # the contrast
    assert r["main_crashes"] == 0 and r["main_oracle_best"] and r["main_pid_worst"]
    main = json.loads(Path(r["main_results_json"]).read_text())
    # a table of one training draw says that it is one draw
    table = (Path(r["main_results_json"]).parent / "table.md").read_text()
    assert "one training draw" in table and "training seed 0" in table
    for pair in ("HMAC/NF", "NF5/NF"):
        for s in experiment.SCENARIO_NAMES:
            assert (
                r["main_ratios"][pair][s]["geometric_mean"]
                == main["summary"]["ratios"][pair][s]["geometric_mean"]
            )


def test_chapter7_training_seed_study_is_consistent(chapter7):
    from hmac_mini.studies.experiment import training_seeds
    from hmac_mini.studies.seed_statistics import geometric_mean, paired_ratio

    r = chapter7
    settings = r["seed_settings"]
    assert (
        settings["worlds"] == ["benign", "crooked-plate"] and len(settings["training_seeds"]) == 2
    )
    from hmac_mini.machine import machine_record, same_machine

    assert same_machine(
        json.loads(Path(r["seed_results_json"]).read_text())["machine"], machine_record()
    )
    records = r["seed_records"]
    # Training seed 0 is the book's model: its flights are the Table I flights of the same seeds,
    # bit for bit (same models, world, gains, paths and flight seeds; Table I's quick flights
    # are as long as the study's).
    main = {
        (x["controller"], x["scenario"], x["seed"]): x["mse_m2"]
        for x in json.loads(Path(r["main_results_json"]).read_text())["records"]
    }
    book = [x for x in records if x["world"] == "crooked-plate" and x["training_seed"] == 0]
    assert len(book) == 3 * 2 * len(settings["flight_seeds"])
    for x in book:
        assert x["mse_m2"] == main[(x["controller"], x["scenario"], x["seed"])]
    for w in settings["worlds"]:
        for path in training_seeds.PATHS:
            entry = r["seed_summary"][w][path]
            mine = [x for x in records if x["world"] == w]
            # per training seed: the geometric mean over flight seeds of the paired ratio
            per_seed = [
                paired_ratio([x for x in mine if x["training_seed"] == k], "HMAC", "NF", path)[
                    "geometric_mean"
                ]
                for k in settings["training_seeds"]
            ]
            ts = entry["HMAC/NF"]["training_seeds"]
            assert ts["per_training_seed"] == pytest.approx(per_seed, rel=1e-12)
            assert ts["geometric_mean"] == pytest.approx(geometric_mean(per_seed), rel=1e-12)
            assert ts["low"] < ts["geometric_mean"] < ts["high"]
            assert entry["HMAC/NF"]["flight_seeds_book_model"]["geometric_mean"] == pytest.approx(
                paired_ratio([x for x in mine if x["training_seed"] == 0], "HMAC", "NF", path)[
                    "geometric_mean"
                ]
            )
            # learned over ideal pairs the same flight seeds with the ideal features' flights
            ideal = [x for x in mine if x["training_seed"] == training_seeds.IDEAL]
            for c in training_seeds.CONTROLLERS:
                ratios = []
                for k in settings["training_seeds"]:
                    rows = [
                        {**x, "controller": "a"}
                        for x in mine
                        if x["training_seed"] == k and x["controller"] == c
                    ]
                    rows += [{**x, "controller": "b"} for x in ideal if x["controller"] == c]
                    ratios.append(paired_ratio(rows, "a", "b", path)["geometric_mean"])
                assert entry[f"{c}/{c}-ideal"]["training_seeds"]["geometric_mean"] == pytest.approx(
                    geometric_mean(ratios), rel=1e-12
                )
        rep = r["seed_representation"][w]
        assert set(rep["per_training_seed"]) == {str(k) for k in settings["training_seeds"]}
        for table in [rep["ideal"], *rep["per_training_seed"].values()]:
            for name, windows in table.items():
                for target in ("manageable", "latent"):
                    # a window nested in the flight fits at least as well: R2 over 2 s >= over
                    # the flight
                    assert windows["flight"][target] <= windows["2 s"][target] + 1e-3, (
                        w,
                        name,
                        target,
                    )  # up to the ridge
                    assert windows["2 s"][target] <= 1.0
        # span inclusion: [phi_m*, phi_r*] spans at least what each of its parts spans
        for window in ("2 s", "flight"):
            for target in ("manageable", "latent"):
                both = rep["ideal"]["[phi_m*, phi_r*]"][window][target]
                assert (
                    both
                    >= max(
                        rep["ideal"]["phi_m*"][window][target],
                        rep["ideal"]["phi_r*"][window][target],
                    )
                    - 1e-3
                )


def test_chapter7_learned_points_at_the_worlds(chapter7):
    from hmac_mini.studies.regime import regime_map as regime

    r = chapter7["regime"]
    assert set(r["learned"]) == {"benign", "crooked-plate"}
    for world, point in r["learned"].items():
        assert point["ideal"] == regime.frozen_headroom(world)
        for path in ("figure8", "wave"):
            learned = point["learned"][path]
            assert learned["better"] in ("NF", "NF5") and learned["n"] == 2
            assert math.isfinite(learned["geometric_mean"]) and learned["low"] < learned["high"]
            assert math.isfinite(learned["hmac_over_ideal"]["geometric_mean"])
    # "in the frozen full-mode run their ideal headroom is 1.01 and 1.04 (benign) and 1.01 and 0.99"
    ideal = [
        round(r["learned"][w]["ideal"][p]["geometric_mean"], 2)
        for w in ("benign", "crooked-plate")
        for p in ("figure8", "wave")
    ]
    assert ideal == [1.01, 1.04, 1.01, 0.99]


def test_chapter7_training_seed_recording(chapter7):
    r = chapter7
    entities = entity_paths(r["seed_recording"])
    for w in r["seed_settings"]["worlds"]:
        for other in ("NF", "NF5"):
            assert (
                f"/plots/seeds/{w}/HMAC_{other}" in entities
                and f"/plots/seeds/{w}/HMAC_{other}/labels" in entities
            )


def test_chapter7_quotes_what_its_training_seed_tables_hold(chapter7):
    """The training-seed findings the chapter's text quotes are the study's own numbers."""
    from hmac_mini.studies.experiment import training_seed_results, training_seeds

    results = json.loads(Path(chapter7["seed_results_json"]).read_text())
    found = training_seed_results.findings(results)
    cells = [results["summary"][w][p] for w in results["worlds"] for p in training_seeds.PATHS]
    assert found["cells"] == len(cells) == 4 and found["training_seeds"] == len(
        results["training_seeds"]
    )
    for key in ("HMAC/NF", "NF5/NF", "HMAC/NF5", "HMAC/HMAC-ideal"):
        means = [c[key]["training_seeds"]["geometric_mean"] for c in cells]
        assert (found[key]["low"], found[key]["high"]) == (min(means), max(means))
        assert found[key]["wins"] == [c[key]["training_seeds"]["wins"] for c in cells]
        assert found[key]["above_1"] == sum(c[key]["training_seeds"]["low"] > 1 for c in cells)
    assert found["book_model_HMAC/NF"] == [
        c["HMAC/NF"]["training_seeds"]["per_training_seed"][0] for c in cells
    ]


def test_chapter5_claims_its_prose_rests_on_hold(chapter5_globals):
    made = chapter5_globals["claims_of_this_run"]  # the claims its run recorded, in order
    assert len(made) >= 4
    assert [c["claim"] for c in made if not c["holds"]] == []
