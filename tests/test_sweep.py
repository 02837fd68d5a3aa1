import numpy as np
import pytest

from stereocal.scene import Scenario, generate

from stereocal.correction import fit_paper_camera
from stereocal.errors import InputError
from stereocal.evaluation import error_statistics, kfold_indices
from stereocal.sweep import ORDER_COLUMNS, OrderSelection, choose, cross_validate_orders, select_orders, sweep_orders
from stereocal.triangulation import triangulate


@pytest.fixture(scope="module")
def coarse():
    """The paper rig on a 25 mm grid (214 points): the sweep's tests need its structure, not its size."""
    return generate(Scenario(spacing=25.0))


def test_sweep_equals_independent_calibrations(coarse):
    """The shared-work sweep returns what independent calibrations return, to 1e-9 relative,
    on a spread of its 81 combinations (every order of each axis of each camera at least once)."""
    d = coarse
    sz = d.scenario.image_size
    table = sweep_orders(d.calibration, d.test, image_size=sz).set_index(ORDER_COLUMNS)
    assert len(table) == 81
    for PL, QL, PR, QR in [(2, 2, 2, 2), (3, 4, 2, 3), (4, 2, 3, 4), (4, 4, 4, 4), (2, 3, 4, 2)]:
        left = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=sz, orders=(PL, QL))
        right = fit_paper_camera(d.calibration.world, d.calibration.right, image_size=sz, orders=(PR, QR))
        X = triangulate([left.M, right.M], [left.correct(d.test.left), right.correct(d.test.right)])
        naive = error_statistics(X, d.test.world)
        row = table.loc[(PL, QL, PR, QR)]
        for key in ("rms_dist", "mean_dist", "max_dist", "mean_X", "var_Z"):
            assert row[key] == pytest.approx(naive[key], rel=1e-9, abs=1e-12), (PL, QL, PR, QR, key)


def test_statistics_definitions():
    e = np.array([[1.0, 0, 0], [-1, 2, 0], [0, 0, 2]])
    s = error_statistics(e, np.zeros((3, 3)))
    assert s["mean_X"] == 0 and np.isclose(s["var_Y"], 8 / 9)
    # the paper's rule: sum(mean^2 + var) over the axes is the mean squared distance
    mse = sum(s[f"mean_{a}"] ** 2 + s[f"var_{a}"] for a in "XYZ")
    assert np.isclose(mse, s["rms_dist"] ** 2)
    assert np.isclose(s["max_dist"], np.sqrt(5))


def test_select_orders_takes_the_smallest_error(default_data):
    d = default_data
    table = sweep_orders(d.calibration, image_size=d.scenario.image_size)
    best = select_orders(table)
    assert table.set_index(ORDER_COLUMNS).loc[best, "rms_dist"] == table["rms_dist"].min()
    with pytest.raises(InputError, match="criterion"):
        select_orders(table, "nope")


def test_cross_validation_is_held_out_and_seeded(default_data):
    """Each combination's row is the statistics of every point reconstructed by cameras fitted
    without it: recomputed here fold by fold with independent calibrations (fit_paper_camera on
    the other folds' points, triangulate the held-out fold), to 1e-9 relative."""
    d = default_data
    sz = d.scenario.image_size
    cal = d.calibration
    a = cross_validate_orders(cal, image_size=sz, folds=4, seed=3, candidate_orders=(2, 3))
    b = cross_validate_orders(cal, image_size=sz, folds=4, seed=3, candidate_orders=(2, 3))
    assert len(a) == 2**4 and a.equals(b)
    folds = kfold_indices(len(cal), 4, seed=3)
    # the held-out folds partition the points: each is reconstructed once, by cameras that never saw it
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(cal)))
    table = a.set_index(ORDER_COLUMNS)
    for PL, QL, PR, QR in [(3, 2, 3, 3), (2, 3, 2, 2)]:
        X = np.full((len(cal), 3), np.nan)
        for held in folds:
            train = np.setdiff1d(np.arange(len(cal)), held)
            assert not set(train) & set(held)
            fit = cal.subset(train)
            left = fit_paper_camera(fit.world, fit.left, image_size=sz, orders=(PL, QL))
            right = fit_paper_camera(fit.world, fit.right, image_size=sz, orders=(PR, QR))
            X[held] = triangulate([left.M, right.M], [left.correct(cal.left[held]), right.correct(cal.right[held])])
        expected = error_statistics(X, cal.world)
        row = table.loc[(PL, QL, PR, QR)]
        for key in ("rms_dist", "mean_dist", "max_dist", "mean_X", "var_Z"):
            assert row[key] == pytest.approx(expected[key], rel=1e-9, abs=1e-12), (PL, QL, PR, QR, key)
    c = cross_validate_orders(cal, image_size=sz, folds=4, seed=4, candidate_orders=(2, 3))
    assert not a.equals(c)  # the folds, not only the points, determine the result


def test_small_sets_leave_out_unfittable_orders(default_data):
    d = default_data
    small = d.calibration.subset(np.random.default_rng(0).choice(len(d.calibration), 26, replace=False))
    with pytest.warns(UserWarning, match="cannot be fitted in every fold"):
        table = cross_validate_orders(small, image_size=d.scenario.image_size, folds=5)
    assert 0 < len(table) < 81
    assert table[ORDER_COLUMNS].max().max() <= 3  # 25 coefficients of order 4 > 20 training points


def test_kfold_indices_partition():
    folds = kfold_indices(23, 5, seed=1)
    assert sorted(np.concatenate(folds).tolist()) == list(range(23))
    with pytest.raises(InputError, match="folds"):
        kfold_indices(5, 6, seed=0)


def test_automatic_orders_are_lowered_with_a_warning(default_data):
    d = default_data
    small = d.calibration.subset(np.random.default_rng(0).choice(len(d.calibration), 26, replace=False))
    with pytest.warns(UserWarning, match="trying"):
        choice = choose(small, selection=OrderSelection(candidate_orders=(5, 6)), image_size=d.scenario.image_size)
    assert max(choice.orders) <= 3 and max(choice.summary["tried"]["21"]["candidate_orders"]) <= 4


def test_terms_curve_is_the_order_table_at_p_equal_q():
    """terms_curve's rows are camera_order_table's P = Q rows, for both rules, with the coefficients of the
    two tensor-basis polynomials, 2 (P + 1)^2, counted here by hand; the in-sample error of nested
    least-squares fits cannot rise by much with every added term, the held-out one turns up on 90 points."""
    from stereocal.sweep import camera_order_table, terms_curve

    data = generate(Scenario(n_test=0, spacing=40.0, seed=3))
    world, uv = data.calibration.view(0)
    curve = terms_curve({3: (world, uv)}, image_size=data.scenario.image_size, candidate_orders=(2, 3, 4, 5, 6))
    assert set(curve["rule"]) == {"in-sample", "cv"} and list(curve["view"].unique()) == [3]
    for rule in ("in-sample", "cv"):
        table = camera_order_table(world, uv, image_size=data.scenario.image_size, candidate_orders=(2, 3, 4, 5, 6),
                                   rule=rule)
        diagonal = table[table["P"] == table["Q"]].sort_values("P")
        rows = curve[curve["rule"] == rule].sort_values("order")
        assert rows["order"].tolist() == diagonal["P"].astype(int).tolist() == [2, 3, 4, 5, 6]
        assert rows["terms"].tolist() == [2 * (p + 1) ** 2 for p in (2, 3, 4, 5, 6)]
        assert np.allclose(rows["rms"], diagonal["rms_dist"], rtol=1e-12)
    inside = curve[curve["rule"] == "in-sample"].sort_values("order")["rms"].to_numpy()
    held = curve[curve["rule"] == "cv"].sort_values("order")["rms"].to_numpy()
    assert (np.diff(inside) < 0).all() and held.argmin() in (2, 3) and held[-1] > held.min()
