"""The study-level loops, and the study's headline numbers on the default scenario."""

import numpy as np
import pandas as pd
import pytest

from stereocal.experiments import (evaluate_methods, extrapolation_split, off_surface_split,
                                   scan, scenario_with, selection_bias, summarise_scan)
from stereocal.scene import Scenario, generate

from stereocal import reference


@pytest.fixture(scope="module")
def all_test_points():
    return generate(Scenario(n_test=0))


def test_scenario_with_scales_the_lens():
    base = Scenario()
    half = scenario_with(base, "lens", 0.5)
    assert np.allclose(half.distortion_left.as_opencv(), 0.5 * base.distortion_left.as_opencv())
    assert scenario_with(base, "noise_sigma", 1.0).noise_sigma == 1.0


def test_scan_is_seeded_and_complete():
    a = scan("noise_sigma", [0.0, 0.5], ["linear", "oracle"], seeds=range(2))
    b = scan("noise_sigma", [0.0, 0.5], ["linear", "oracle"], seeds=range(2))
    assert len(a) == 2 * 2 * 2 and a.equals(b)
    s = summarise_scan(a)
    assert set(s["n_seeds"]) == {2}
    zero = s.query("value == 0.0 and method == 'oracle'")["mean"].iloc[0]
    assert zero < 1e-9  # no noise, true cameras: exact


def test_extrapolation_split(all_test_points):
    d = extrapolation_split(all_test_points, 120.0)
    assert (d.calibration.world <= 120.0 + 1e-9).all()
    assert (d.test.world > 120.0).any(axis=1).all()


def test_off_surface_split_moves_points_in_front_of_the_faces(all_test_points):
    d = off_surface_split(all_test_points, 15.0)
    on_a_face_plane = np.isclose(d.test.world, -15.0).sum(axis=1)
    assert (on_a_face_plane == 1).all() and len(d.test) > 100
    # pixels are the true cameras' projections plus noise of the scenario's sigma
    resid = d.test.left - d.left.project(d.test.world)
    assert 0.2 < resid.std() < 0.4


def test_the_paper_rule_is_optimistic_on_small_sets():
    """Choosing and judging on the same 90 points under-estimates the error on fresh points."""
    out = selection_bias([0, 1], base=Scenario(n_test=0, spacing=40.0))
    paper = out[out["rule"] == "in-sample"]
    assert (paper["n_points"] == 90).all()
    assert paper["gap"].mean() > 0.02  # mm; measured about 0.07 (notebook 06)


def test_headline_numbers_of_the_default_scenario(all_test_points):
    """What the study reports, as tests that fail if the method or the scenario break.

    Paper's method (orders by cross-validation) clearly below the linear model;
    improved variant within 1.15x and OpenCV within 1.05x of the noise floor;
    the linear model near the paper's 1.87 mm (the lens is chosen for that).
    """
    t = evaluate_methods(all_test_points, ["linear", "paper", "improved", "opencv", "oracle"]).set_index("method")
    err = t["mean_dist"]
    assert 1.7 < err["linear"] < 2.05
    assert err["paper"] < 0.5 * err["linear"]
    assert err["improved"] < 1.15 * err["oracle"]
    assert err["opencv"] < 1.05 * err["oracle"]
    assert err["oracle"] <= err.min() + 1e-12


def test_held_out_errors_do_not_leak(default_data):
    """Moving a point's true 3-D position changes its held-out error by exactly that amount:
    the calibrations that reconstructed it never saw it (nested CV included)."""
    from stereocal.evaluation import held_out_errors
    from stereocal.methods import method_fitter
    from stereocal.points import MultiViewPoints

    pts = default_data.calibration.subset(np.arange(0, len(default_data.calibration), 4))
    size = default_data.scenario.image_size
    moved_world = pts.world.copy()
    moved_world[5] += [3.0, -2.0, 1.0]
    moved = MultiViewPoints(moved_world, pts.left, pts.right)
    for name, opts in (("linear", {}), ("paper", {"candidate_orders": (2, 3)})):
        fit = method_fitter(name, image_size=size, **opts)
        a, b = (held_out_errors(fit, p, folds=5).errors for p in (pts, moved))
        assert np.allclose(b[5], a[5] - [3.0, -2.0, 1.0], atol=1e-9)
        assert not np.allclose(a, b)  # the moved point does calibrate the other folds


def test_fig4_readings_are_exact_without_lens_or_noise_and_agree_with_a_plain_numpy_rederivation():
    """Both readings vanish for a perfect pinhole without noise; with them, reading A is the mean
    3-D distance of the m34 DLT and reading B the signed mean error of the central-point DLT.

    The expected values are computed here without the package's fitting or triangulation: eq. (5)
    by numpy.linalg.lstsq (:func:`stereocal.reference.dlt_m34`), the central points one count at a
    time (:func:`stereocal.reference.central_points`) and eq. (9) by one SVD per point
    (:func:`stereocal.reference.triangulate`).
    """
    from stereocal.correction import MIN_CENTRAL_CONDITIONING, MIN_CENTRAL_RIG_CONDITIONING
    from stereocal.experiments import fig4_readings, scenario_with
    from stereocal.scene import Scenario, generate

    clean = fig4_readings([0.0], base=Scenario(n_test=0, noise_sigma=0.0))
    assert clean.abs().drop(columns="B: share too large").to_numpy().max() < 1e-6
    base = Scenario(n_test=0, seed=3)
    row = fig4_readings([0.5], base=base, seeds=[3]).loc[0.5]
    data = generate(scenario_with(base, "lens", 0.5))
    cal, test = data.calibration, data.test
    centre = np.array(data.scenario.image_size) / 2.0
    all_points = [reference.dlt_m34(cal.world, uv) for uv in (cal.left, cal.right)]
    central = []
    for uv in (cal.left, cal.right):
        idx = reference.central_points(cal.world, uv, 21, centre, min_own=MIN_CENTRAL_CONDITIONING,
                                       min_rig=MIN_CENTRAL_RIG_CONDITIONING)
        central.append(reference.dlt_m34(cal.world[idx], uv[idx]))
    error_a = reference.triangulate(all_points, [test.left, test.right]) - test.world
    error_b = reference.triangulate(central, [test.left, test.right]) - test.world
    # the m34 systems have condition numbers ~1e6 and the triangulation ~1e3: the package and the
    # plain solvers agree to ~1e-9 relative (measured 2e-13); the readings are means, as accurate
    assert row["A: mean 3-D distance, m34 DLT (mm)"] == pytest.approx(np.linalg.norm(error_a, axis=1).mean(), rel=1e-9)
    assert row["B: signed mean, central DLT (mm)"] == pytest.approx(error_b.mean(), rel=1e-9)
    assert row["B: share too large"] == pytest.approx((error_b > 0).mean(), abs=1e-12)
    assert row["B: 5th percentile (mm)"] == pytest.approx(np.percentile(error_b, 5), rel=1e-9)


def test_the_lens_match_inverts_reading_a_and_filters_reading_b_by_its_definition():
    """Reading A linear in the factor (2 mm per unit) is inverted exactly: mean 1.3 mm at 0.65;
    reading B keeps only the factors within 0.5 mm of the mean and of both ends of the range."""
    from stereocal.errors import InputError
    from stereocal.experiments import fig4_lens_match

    factors = [-0.3, 0.0, 0.2, 0.6, 1.0]
    table = pd.DataFrame({
        "lens factor": factors,
        "A: mean 3-D distance, m34 DLT (mm)": [9.0] + [2.0 * f + 0.01 for f in factors[1:]],
        "A: normalised DLT (mm)": [0.0, 0.0, 0.0, 0.0, 1.9],
        "B: signed mean, central DLT (mm)": [1.3, 1.0, 1.7, 1.81, 1.8],     # |b - 1.3| < 0.5: all but 0.6 and 1.0
        "B: share too large": [0.5, 0.4, 0.6, 0.7, 0.8],
        "B: 5th percentile (mm)": [-0.4, -0.6, -0.4, -0.4, -0.3],          # > -0.5: all but 0.0
        "B: 95th percentile (mm)": [3.4, 3.0, 3.6, 3.0, 3.0],              # < 3.5: all but 0.2
    }).set_index("lens factor")
    m = fig4_lens_match(table, mean=1.3, low=0.0, high=3.0)
    assert m["factor_a"] == pytest.approx((1.3 - 0.01) / 2.0, abs=1e-12)   # the -0.3 row is not used
    assert m["match_b"] == "the lens strengths -0.3"
    assert (m["a_default"], m["a_normalised_default"], m["a_typical"]) == (2.01, 1.9, pytest.approx(0.41))
    assert (m["low_default"], m["high_default"], m["low_perfect"], m["high_perfect"]) == (-0.3, 3.0, -0.6, 3.0)
    assert m["narrowest"] == 1.0 and m["narrowest_width"] == pytest.approx(3.3)
    assert fig4_lens_match(table, mean=1.3, low=0.0, high=3.0, tolerance=0.01)["match_b"] == "no lens strength"
    table.loc[0.6, "A: mean 3-D distance, m34 DLT (mm)"] = 0.0   # not growing: no inverse
    with pytest.raises(InputError, match="must grow with the lens"):
        fig4_lens_match(table, mean=1.3, low=0.0, high=3.0)
