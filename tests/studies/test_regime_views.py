"""The regime map's picture, its theory beside it and its learned points (chapter 7), on a
made-up map: what is drawn is what was given, axis by axis."""

import math

import numpy as np
import pytest

from hmac_mini import views
from hmac_mini.studies.regime import picture as regime_views
from hmac_mini.studies.regime import regime_map as regime
from hmac_mini.studies.regime import theory as regime_theory
from hmac_mini.studies.regime.kalman_theory import TheoryPoint
from hmac_mini.views import study_blueprints
from hmac_mini.world.shaped_force import shape


def _made_up_map():
    grid = regime.points(True)
    entries = []
    for k, point in enumerate(grid):
        summary = {
            path: {
                "headroom": {
                    "geometric_mean": 0.9 + 0.01 * k + 0.001 * j,
                    "low": 0.8 + 0.01 * k,
                    "high": 1.1 + 0.01 * k,
                    "n": 2,
                    "wins": 1,
                },
                "better_one_block": "NF5-ideal",
            }
            for j, path in enumerate(("figure8", "wave"))
        }
        entries.append({"point": point, "summary": summary})
    results = {"base": regime.BASE, "points": entries}
    theory = [
        {"point": p, "position": 1.05 + 0.01 * k, "force": 0.99 - 0.01 * k}
        for k, p in enumerate(grid)
    ]
    return results, theory


def test_axes_hold_the_points_that_differ_from_the_base_in_that_axis_only():
    results, _ = _made_up_map()
    axes = regime.axes_of(results)
    assert set(axes) == set(regime.BASE)
    for axis, idx in axes.items():
        values = [results["points"][i]["point"][axis] for i in idx]
        assert values == sorted(values)
        # quick mode's axes, with the base point wherever it lies on the axis
        assert set(values) == set(regime.QUICK_AXES[axis]) | {regime.BASE[axis]}
    assert regime_views.axis_values(results)["size"] == [0.0, 0.05, 0.1]


def test_the_drawn_map_is_the_given_map(tmp_path):
    results, theory = _made_up_map()
    learned = {
        w: {
            "ideal": regime.frozen_headroom(w),
            "learned": {
                p: {"geometric_mean": 1.1, "low": 1.0, "high": 1.2} for p in ("figure8", "wave")
            },
        }
        for w in ("benign", "crooked-plate")
    }
    with views.open_recording("regime", tmp_path) as rec:
        drawn = regime_views.log_regime_map(rec, results, theory, learned)
        layout = study_blueprints.regime_map(
            regime_views.axis_values(results),
            study_blueprints.legend_room(drawn.values(), 7),
            learned=True,
        )
        rec.blueprint(layout, timeline=regime_views.TIMELINE)
    paths = views.entity_paths(rec.path)
    for axis, idx in regime.axes_of(results).items():
        assert {f"/plots/regime/{axis}/{e}" for e in ("figure8", "wave", "theory", "one")} <= paths
        steps, wave = views.read_scalars(
            rec.path, f"/plots/regime/{axis}/wave", timeline=regime_views.TIMELINE
        )
        assert steps.tolist() == list(range(len(idx)))
        expected = [
            [
                results["points"][i]["summary"]["wave"]["headroom"][k]
                for k in ("geometric_mean", "low", "high")
            ]
            for i in idx
        ]
        np.testing.assert_allclose(wave, expected)
        _, ratios = views.read_scalars(
            rec.path, f"/plots/regime/{axis}/theory", timeline=regime_views.TIMELINE
        )
        np.testing.assert_allclose(
            ratios, [[theory[i]["position"], theory[i]["force"]] for i in idx]
        )
        _, one = views.read_scalars(
            rec.path, f"/plots/regime/{axis}/one", timeline=regime_views.TIMELINE
        )
        assert one[:, 0].tolist() == [1.0] * len(idx)
        assert 1.0 in drawn[axis]
    # the learned points as per-cent changes, labelled per world and path
    ideal = views.read_text(rec.path, "/plots/regime/learned/ideal/labels").splitlines()[2:]
    benign = regime.frozen_headroom("benign")["figure8"]["geometric_mean"]
    assert ideal[0] == f"| 0 | benign, figure8: ideal | {100 * (benign - 1):+.1f} % |"
    assert (
        views.read_text(rec.path, "/plots/regime/learned/learned/labels").splitlines()[-1]
        == "| 3 | crooked-plate, wave: learned | +10.0 % |"
    )


def test_a_theory_row_per_map_point_is_required(tmp_path):
    results, theory = _made_up_map()
    with views.open_recording("bad", tmp_path) as rec:
        with pytest.raises(ValueError, match="theory rows for"):
            regime_views.log_regime_map(rec, results, theory[:-1])


def test_a_crashed_point_is_a_gap_not_an_error(tmp_path):
    results, theory = _made_up_map()
    results["points"][0]["summary"]["figure8"]["headroom"] = None
    with views.open_recording("gap", tmp_path) as rec:
        drawn = regime_views.log_regime_map(rec, results, theory)
    axis = next(a for a, idx in regime.axes_of(results).items() if 0 in idx)
    _, values = views.read_scalars(
        rec.path, f"/plots/regime/{axis}/figure8", timeline=regime_views.TIMELINE
    )
    assert np.isnan(values).any()
    assert all(np.isfinite(v).all() for v in drawn.values())


def test_the_learned_point_is_hmac_over_the_better_learned_one_block_network():
    def r(g):
        return {"training_seeds": {"geometric_mean": g, "low": g - 0.1, "high": g + 0.1, "n": 2}}

    nf5_better = {
        p: {"NF5/NF": r(0.9), "HMAC/NF": r(0.95), "HMAC/NF5": r(1.05), "HMAC/HMAC-ideal": r(1.3)}
        for p in ("figure8", "wave")
    }
    out = regime.learned_headroom(nf5_better)
    assert out["wave"]["better"] == "NF5" and out["wave"]["geometric_mean"] == 1.05
    assert out["wave"]["hmac_over_ideal"]["geometric_mean"] == 1.3
    nf_better = {p: {**nf5_better[p], "NF5/NF": r(1.1)} for p in nf5_better}
    assert regime.learned_headroom(nf_better)["figure8"]["geometric_mean"] == 0.95


def test_the_frozen_headroom_is_the_readme_table():
    assert regime.frozen_headroom("benign")["figure8"]["geometric_mean"] == pytest.approx(
        1.011, abs=5e-4
    )
    crooked = regime.frozen_headroom("crooked-plate")
    assert crooked["wave"]["geometric_mean"] == pytest.approx(0.994, abs=5e-4)
    assert crooked["wave"]["better"] == "NF5-ideal" and crooked["wave"]["n"] == 10


def test_the_theory_point_of_a_regime_point():
    base = dict(regime.BASE)
    t = regime_theory.theory_point(base)
    assert (t.beta, t.time_scale_r, t.noise, t.omega) == (1.0, 1000.0, 1.0, TheoryPoint().omega)
    assert regime_theory.theory_point({**base, "size": 0.0}).sigma_r == 0.0
    # sigma_r is linear in the size, at the coefficient's level (1 + 0.5^2)^(1/2)
    assert regime_theory.theory_point({**base, "size": 0.1}).sigma_r == pytest.approx(
        2 * t.sigma_r, rel=1e-12
    )
    assert t.sigma_r == pytest.approx(
        0.05 * math.sqrt(1.25) * regime_theory.shape_rms(1.0), rel=1e-12
    )
    # psi_out = v_x v_z is smaller along the paths than psi_in = (v_z, v_x): under 1 m/s
    assert 0.05 < regime_theory.shape_rms(1.0) < regime_theory.shape_rms(0.0) < 1.0
    assert shape(0.0, 0.3, 0.4) == (0.4, 0.3)


def test_the_theory_ratios_pick_the_better_one_block_filter():
    errors = {
        "HMAC": {"position_ms_m2": 2.0, "force_rms_N": 1.0},
        "NF": {"position_ms_m2": 4.0, "force_rms_N": 1.0},
        "NF5": {"position_ms_m2": 1.0, "force_rms_N": 2.0},
    }
    r = regime_theory.ratios(errors)
    assert r["position"] == 2.0 and r["better_position"] == "NF5"
    assert r["force"] == 1.0 and r["better_force"] == "NF"


def test_a_theory_only_axis_gets_the_theory_and_the_line_at_one(tmp_path):
    results, theory = _made_up_map()
    omega = [{"position": 1.1, "force": 0.99}, {"position": 0.95, "force": 0.9}]
    with views.open_recording("omega", tmp_path) as rec:
        drawn = regime_views.log_regime_map(rec, results, theory, theory_only={"omega": omega})
    paths = views.entity_paths(rec.path)
    assert {"/plots/regime/omega/theory", "/plots/regime/omega/one"} <= paths
    assert "/plots/regime/omega/wave" not in paths
    steps, ratios = views.read_scalars(
        rec.path, "/plots/regime/omega/theory", timeline=regime_views.TIMELINE
    )
    assert steps.tolist() == [0, 1] and ratios.tolist() == [[1.1, 0.99], [0.95, 0.9]]
    assert sorted(drawn["omega"]) == [0.9, 0.95, 0.99, 1.0, 1.1]


def test_the_omega_sweep_varies_only_omega():
    rows = regime_theory.omega_sweep(regime.BASE, omegas=(7.0,))
    base = regime_theory.theory_point(regime.BASE)
    assert rows[0]["theory_point"] == {**base.__dict__, "omega": 7.0}
    assert rows[0]["point"] == regime.BASE and math.isfinite(rows[0]["position"])
