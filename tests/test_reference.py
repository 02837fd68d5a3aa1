"""The readable reference of the paper's method (stereocal/reference.py) against the package's fast path.

The fast path (``fit_method("paper", ...)``) solves the same equations through normal matrices, one QR
for every order, batched closed-form triangulation; the reference writes eqs. (5)-(9) out with
``lstsq`` and ``svd``. Same data, same choices (central points, exponent order, scaling, sign), so
they must agree to round-off, which is what is checked here, per camera and per step.

Why 1e-9 relative is achievable. Every system solved on either side is well conditioned once
normalised: the Hartley-normalised DLT has condition numbers of 3 to 70 on these sets, the
polynomial designs (pixels scaled to [-1, 1]) up to 2e4, the triangulations are of two rays well
apart, so round-off stays near 1e-12 (measured with the normalised DLT: M <= 1.2e-12, corrections
<= 1e-11 of delta, points <= 1.2e-12). The exception is the paper's own m34 = 1 solve, which the
reference does in raw units (mm and pixels), as eq. (5) is written, while the fast path solves
the same least squares in Hartley's coordinates: the raw 2N x 11 matrix has condition number
kappa = 6e5 to 1.3e6 here, so the reference's solution carries a relative error of order
eps * kappa = 1.4e-10 to 2.9e-10. Measured against the exact least-squares solution of step 1
(its normal equations in rational arithmetic, outside this file): the reference is off by 4e-11
to 6e-11, the fast path by 1e-13. Fast vs reference with m34: M <= 1.5e-10, points <= 1.4e-10,
within 1e-9. The corrections delta = ideal - observed are where that error shows most: the
ideal pixels carry it at their own size (up to 2.4e3 px) while delta is only 110-180 px, so
relative to delta it can reach eps * kappa * max|u| / max|delta| = 6e-9 (measured 5.3e-10):
1e-9 of delta is not guaranteed by the conditioning. With m34 the corrections are therefore
compared at 1e-9 of the pixel coordinates (bound 2.9e-10, measured 2.5e-11), the round-off of
the ideal pixels themselves; with the normalised DLT at 1e-9 of delta. The coefficients of
eq. (7) are checked against the values through the design's condition number
(:func:`coefficients_agree`; measured <= 8e-10 relative with m34, <= 2e-11 normalised).
"""

from __future__ import annotations

import numpy as np
import pytest

from stereocal import reference as ref
from stereocal.correction import central_points
from stereocal.methods import fit_method
from stereocal.polynomial import design_matrix, monomial_exponents
from stereocal.real import REAL_DATA_SETS

RTOL = 1e-9
FORMULATIONS = ("m34", "normalized")


def relative(a, b) -> float:
    """Largest difference, relative to the largest entry of ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.abs(a - b).max() / np.abs(b).max())


def matrix_discrepancy(A, B) -> float:
    """Both matrices scaled to ``|m3| = 1`` (a positive factor: the sign is compared too, both sides put
    the points in front of the camera), then the left 3x3 block and the last column each compared
    relative to their own largest entry (the translation column is ~1e3 times larger than the rest:
    one relative error over the whole matrix would hide the block's)."""
    A, B = (np.asarray(M, dtype=float) / np.linalg.norm(np.asarray(M, dtype=float)[2, :3]) for M in (A, B))
    return max(relative(A[:, :3], B[:, :3]), relative(A[:, 3], B[:, 3]))


@pytest.fixture(scope="module")
def bailus():
    """26 hand-labelled corners seen by both cameras of a strongly distorting wide-angle stereo pair."""
    ds = REAL_DATA_SETS["bailus"]
    return ds.points(), ds.image_size


def _case(name, default_data, bailus):
    """(calibration points, points to reconstruct, image size) of a scenario."""
    if name == "synthetic":
        return default_data.calibration, default_data.test, default_data.scenario.image_size
    points, size = bailus
    return points, points, size  # no separate test set: reconstruct the calibration points


def coefficients_agree(coef_ref, values_ref, poly, image) -> bool:
    """The reference's coefficients are the package's polynomial's, in the same basis: they differ no
    more than the two sides' values at the points allow, amplified by at most the condition number
    of the package's design matrix A (``|dc| <= |A dc| / sigma_min``, ``|c| >= |A c| / sigma_max``,
    in 2-norms, with slack for round-off), where ``A c_ref`` is the reference's own values if, and
    only if, both use the same variables and exponents. The values alone cannot tell: a polynomial
    fitted in shifted or rescaled variables takes the same values at the points."""
    A = design_matrix(image, poly.order, poly.basis, poly.scaling)
    values_fast = A @ poly.coef
    rel_values = np.linalg.norm(values_ref - values_fast) / np.linalg.norm(values_fast)
    rel_coef = np.linalg.norm(coef_ref - poly.coef) / np.linalg.norm(poly.coef)
    return bool(rel_coef <= np.linalg.cond(A) * (rel_values + 100 * np.finfo(float).eps))


#: Two orders per data set; bailus (26 points) only up to order 3, 16 coefficients per axis.
CASES = ([("synthetic", form, orders, "tensor") for form in FORMULATIONS for orders in ((3, 2, 3, 3), (4, 4, 2, 2))]
         + [("bailus", form, orders, "tensor") for form in FORMULATIONS for orders in ((3, 2, 3, 3), (2, 2, 2, 2))]
         + [("synthetic", "normalized", (3, 2, 3, 3), "total")])


@pytest.mark.parametrize("data, formulation, orders, basis", CASES)
def test_fast_path_equals_reference(data, formulation, orders, basis, default_data, bailus):
    calibration, test, size = _case(data, default_data, bailus)
    fast = fit_method("paper", calibration, image_size=size, orders=orders, formulation=formulation, basis=basis)
    cameras = [ref.calibrate_camera(*calibration.view(c), size, orders[2 * c:2 * c + 2], formulation=formulation,
                                    basis=basis) for c in range(calibration.n_cameras)]
    for c, (f, r) in enumerate(zip(fast.cameras, cameras)):
        image = calibration.view(c)[1]
        assert np.array_equal(f.central, r.central)  # step 1: the same points (the synthetic set grows 21 -> 30, 23)
        assert matrix_discrepancy(r.M_initial, f.M_initial) <= RTOL  # step 1's linear model (eq. 5)
        assert matrix_discrepancy(r.M, f.M) <= RTOL  # the refit of eq. (8)
        delta_fast, delta_ref = f.error_model(image), r.correct(image) - image  # eq. (7) at the points
        scale = np.abs(image).max() if formulation == "m34" else np.abs(delta_fast).max()  # see the module docstring
        assert np.abs(delta_ref - delta_fast).max() <= RTOL * scale
        for axis, (coef_ref, poly) in enumerate(((r.a, f.error_model.du), (r.b, f.error_model.dv))):
            assert coefficients_agree(coef_ref, delta_ref[:, axis], poly, image)
    X_fast, X_ref = fast.reconstruct_points(test), ref.reconstruct(cameras, test.pixels)  # eq. (9)
    assert np.isfinite(X_ref).all()
    assert relative(X_ref, X_fast) <= RTOL


#: Where the package's bisection does not return the smallest passing count (a test below):
#: camera 0 of the synthetic rig, centre at (0.83, 1.0) of the pixels' bounding box, default thresholds.
SEARCH_DIVERGENCE = (0, 0.83, 1.0)


def test_central_points_are_the_package_s(default_data, bailus):
    """Step 1's rule, written out one count at a time in the reference, picks the package's points:
    from centres all over the image (off-centre ones land on one face of the block, where the
    own-scale test grows the set, or in a corner of the rig, where the rig-scale test does) and
    for counts from the small-set minimum to the paper's 21."""
    d = default_data
    for c in range(2):
        world, image = d.calibration.view(c)
        lo, hi = image.min(axis=0), image.max(axis=0)
        for fx in (0.0, 0.17, 0.5, 0.83, 1.0):
            for fy in (0.0, 0.33, 0.5, 0.67, 1.0):
                if (c, fx, fy) == SEARCH_DIVERGENCE:
                    continue
                centre = lo + (hi - lo) * np.array([fx, fy])
                assert np.array_equal(ref.central_points(world, image, 21, centre),
                                      central_points(image, 21, centre, world))
    points, size = bailus
    for c in range(2):
        world, image = points.view(c)
        for n in (8, 13, 21):
            assert np.array_equal(ref.central_points(world, image, n, np.array(size) / 2.0),
                                  central_points(image, n, np.array(size) / 2.0, world))


def test_a_doubling_to_every_point_that_fails_still_tries_the_counts_below(bailus):
    """Bailus with a stricter own-scale test: 13 points fail, 15 pass, all 26 fail. The search
    doubles 13 to 26 and, with 13 counts between, tries each: the smallest passing count, 15, as the
    reference finds it by trying every count (before the fix, every point was returned)."""
    points, size = bailus
    world, image = points.view(0)
    centre = np.array(size) / 2.0
    smallest = ref.central_points(world, image, 13, centre, min_own=0.1)
    assert len(smallest) == 15
    assert np.array_equal(central_points(image, 13, centre, world, min_conditioning=0.1), smallest)


def test_bisection_returns_a_passing_count_whose_predecessor_fails(default_data):
    """Camera 0 of the synthetic rig, centre at (0.83, 1.0) of the pixels' bounding box: counts 209
    and 211 pass, 210 fails (own-scale 0.0099). Over that long a range the package bisects, which
    promises a passing count with a failing one below it (211), not the smallest (209), which the
    reference's scan of every count finds; its docstring says so."""
    world, image = default_data.calibration.view(SEARCH_DIVERGENCE[0])
    lo, hi = image.min(axis=0), image.max(axis=0)
    centre = lo + (hi - lo) * np.array(SEARCH_DIVERGENCE[1:])
    fast = len(central_points(image, 21, centre, world))
    smallest = len(ref.central_points(world, image, 21, centre))
    assert (smallest, fast) == (209, 211)

    def passes(k):  # the reference's own test of one count
        return len(ref.central_points(world, image, k, centre)) == k

    assert passes(fast) and not passes(fast - 1)


def test_exponents_line_up_with_the_package():
    """The coefficient vectors of both are in the same order: total degree, then decreasing power of u."""
    for basis in ("tensor", "total"):
        for order in range(7):
            assert ref.monomials(order, basis) == [tuple(e) for e in monomial_exponents(order, basis).tolist()]


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_reference_recovers_a_pinhole_rig_exactly(formulation, pinhole_data):
    """Zero noise, no lens distortion: the central fit already is the true camera, every error of
    eq. (6) is zero, so is the polynomial, the refit is the true camera again and the test points
    come back where they are (round-off only: eps * kappa of the raw m34 system is 3e-10)."""
    d = pinhole_data
    size = d.scenario.image_size
    cameras = [ref.calibrate_camera(*d.calibration.view(c), size, (3, 3), formulation=formulation) for c in range(2)]
    for camera, truth, (world, image) in zip(cameras, (d.left, d.right), (d.calibration.view(0), d.calibration.view(1))):
        assert matrix_discrepancy(camera.M_initial, truth.M) <= RTOL
        assert matrix_discrepancy(camera.M, truth.M) <= RTOL
        assert np.abs(ref.imaging_error(camera.M_initial, world, image)).max() <= RTOL * np.abs(image).max()
        assert np.abs(camera.correct(image) - image).max() <= RTOL * np.abs(image).max()
    X = ref.reconstruct(cameras, d.test.pixels)
    assert relative(X, d.test.world) <= RTOL


@pytest.mark.parametrize("homogeneous", [True, False])
def test_both_forms_of_eq_9_recover_exact_rays_and_match_independent_solvers(homogeneous, pinhole_data, default_data):
    """Exact pixels of the true cameras give the true points in either form (round-off only). On
    noisy pixels the homogeneous form is OpenCV's ``triangulatePoints`` (the same SVD of the same
    rows, once both M are scaled to |m3| = 1) and the inhomogeneous form the package's
    ``method="inhomogeneous"``; the two forms then differ by far more than round-off (noise makes
    them different estimators), which the last check makes sure the test can see."""
    import cv2
    from stereocal.triangulation import triangulate

    Ms = [pinhole_data.left.M * 7.0, pinhole_data.right.M / 3.0]   # any scale: the function rescales
    X = ref.triangulate(Ms, pinhole_data.test.pixels, homogeneous=homogeneous)
    assert relative(X, pinhole_data.test.world) <= RTOL
    d = default_data
    Ms = [cam.M / np.linalg.norm(cam.M[2, :3]) for cam in (d.left, d.right)]
    X = ref.triangulate(Ms, [d.test.left, d.test.right], homogeneous=homogeneous)
    if homogeneous:
        Xh = cv2.triangulatePoints(Ms[0], Ms[1], d.test.left.T.copy(), d.test.right.T.copy())
        expected = (Xh[:3] / Xh[3]).T
    else:
        expected = triangulate(Ms, [d.test.left, d.test.right], method="inhomogeneous")
    assert relative(X, expected) <= RTOL
    other = ref.triangulate(Ms, [d.test.left, d.test.right], homogeneous=not homogeneous)
    assert relative(X, other) > 1e3 * RTOL
