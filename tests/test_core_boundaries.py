"""Every public entry of the four core modules refuses a malformed argument with the message that
names it, word for word.

The messages are the ones ``stereocal.validation`` composes (``"<name>: expected an array of shape
(N, <dim>), got shape <shape>"``, ``"<name>: needs at least <k> points, got <n>"``, ...), written
out here from its docstrings, not read back from the code: a call that checks the wrong argument,
with the wrong name, the wrong number of columns or the wrong minimum count says something else.
"""

from __future__ import annotations

import numpy as np
import pytest

from stereocal import reference
from stereocal.correction import PaperCamera, PaperOptions, fit_order_family, fit_paper_camera
from stereocal.errors import DegenerateConfigurationError, IllConditionedError, InputError
from stereocal.linear import (decompose_projection, dlt_condition_numbers, fit_dlt, normalize_projection,
                              skew_angle_deg)
from stereocal.polynomial import Scaling, design_condition, fit_axis_polynomial
from stereocal.triangulation import triangulate


@pytest.fixture(scope="module")
def camera_points(default_data):
    """The left camera's calibration points of the default rig."""
    cal = default_data.calibration
    return cal.world, cal.left, default_data.scenario.image_size


def _fits(camera_points):
    """Every one-camera fit, as ``f(world, image)``."""
    size = camera_points[2]
    return {
        "fit_dlt": fit_dlt,
        "dlt_condition_numbers": dlt_condition_numbers,
        "fit_order_family": lambda w, i: fit_order_family(w, i, [2], [2], image_size=size),
        "fit_paper_camera": lambda w, i: fit_paper_camera(w, i, image_size=size),
        "reference.calibrate_camera": lambda w, i: reference.calibrate_camera(w, i, size),
    }


def _message(call) -> str:
    with pytest.raises((InputError, DegenerateConfigurationError)) as info:
        call()
    return str(info.value)


@pytest.mark.parametrize("fit", ["fit_dlt", "dlt_condition_numbers", "fit_order_family", "fit_paper_camera",
                                 "reference.calibrate_camera"])
def test_every_fit_names_the_argument_its_shape_and_its_minimum(fit, camera_points):
    world, image, _ = camera_points
    f = _fits(camera_points)[fit]
    assert _message(lambda: f(world[:, :2], image)) == f"world: expected an array of shape (N, 3), got shape {(len(world), 2)}"
    assert _message(lambda: f(world, world)) == f"image: expected an array of shape (N, 2), got shape {world.shape}"
    # the DLT's 11 unknowns need 6 points; each array is counted on its own, before their lengths
    assert _message(lambda: f(world[:5], image)) == "world: needs at least 6 points, got 5"
    assert _message(lambda: f(world, image[:5])) == "image: needs at least 6 points, got 5"
    assert _message(lambda: f(world[:40], image[:39])) == \
        "point arrays must have the same number of rows: world has 40, image has 39"
    nan = image.copy()
    nan[7, 1] = np.nan
    assert _message(lambda: f(world, nan)) == "image: 1 row(s) contain NaN or infinite values (first at row 7, column 1)"


@pytest.mark.parametrize("fit", ["fit_dlt", "fit_order_family", "fit_paper_camera", "reference.calibrate_camera"])
def test_every_fit_checks_its_calibration_points(fit, camera_points):
    """A duplicated world point and a flat target, refused before any fit is attempted."""
    world, image, _ = camera_points
    f = _fits(camera_points)[fit]
    dup = world.copy()
    dup[9] = dup[3]
    assert _message(lambda: f(dup, image)).startswith("world: 1 duplicated point(s), e.g. rows 3 and 9 (0-based)")
    same = np.tile(image[:1], (len(image), 1))
    assert _message(lambda: f(world, same)).startswith("image: the pixels are ")
    normal = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])  # generic: no two points collapse
    flat = world - np.outer(world @ normal, normal)
    assert _message(lambda: f(flat, image)).startswith("world: the points are coplanar")


def test_a_fold_may_skip_the_checks_made_at_its_entry(camera_points):
    """``checked=False`` leaves the point checks to the caller: a duplicated point then passes."""
    world, image, size = camera_points
    dup = world.copy()
    dup[200] = dup[100]
    with pytest.raises(DegenerateConfigurationError):
        fit_order_family(dup, image, [2], [2], image_size=size)
    fam = fit_order_family(dup, image, [2], [2], image_size=size, checked=False)
    assert (2, 2) in fam.M_by_orders


def test_an_order_that_cannot_be_fitted_raises_unless_told_not_to(camera_points):
    """Order 4 (25 coefficients) on 24 points: refused by default, recorded with ``strict=False``,
    while order 2 (9 coefficients) of the same call is fitted."""
    world, image, size = camera_points
    idx = np.linspace(0, len(world) - 1, 24).astype(int)
    msg = "delta_u/delta_v: order 4 (tensor basis) has 25 coefficients but only 24 points to fit them"
    with pytest.raises(IllConditionedError) as info:
        fit_order_family(world[idx], image[idx], [2, 4], [2], image_size=size)
    assert str(info.value).startswith(msg)
    fam = fit_order_family(world[idx], image[idx], [2, 4], [2], image_size=size, strict=False)
    assert set(fam.M_by_orders) == {(2, 2)}
    assert set(fam.failures) == {("u", 4)} and fam.failures[("u", 4)].startswith(msg)
    fam = fit_order_family(world[idx], image[idx], [2], [2, 4], image_size=size, strict=False)
    assert set(fam.M_by_orders) == {(2, 2)} and set(fam.failures) == {("v", 4)}


def test_matrices_are_named_with_their_shape():
    M = np.arange(12.0).reshape(3, 4)
    assert _message(lambda: normalize_projection(M[:, :3])) == "M: expected shape (3, 4), got (3, 3)"
    assert _message(lambda: decompose_projection(M.T)) == "M: expected shape (3, 4), got (4, 3)"
    assert _message(lambda: skew_angle_deg(M)) == "K: expected shape (3, 3), got (3, 4)"
    bad = np.eye(3, 4)
    bad[1, 1] = np.inf
    assert _message(lambda: normalize_projection(bad)) == "M: contains NaN or infinite values"


def test_polynomials_name_their_pixels(default_data):
    cam = fit_paper_camera(default_data.calibration.world, default_data.calibration.left,
                           image_size=default_data.scenario.image_size)
    model = cam.error_model
    three = np.ones((4, 3))
    expected = "pixels: expected an array of shape (N, 2), got shape (4, 3)"
    for call in (model.du, model.du.gradient, model, model.correct, model.jacobian):
        assert _message(lambda: call(three)) == expected
    assert _message(lambda: model.invert(three)) == "ideal: expected an array of shape (N, 2), got shape (4, 3)"
    assert _message(lambda: design_condition(three, 2)) == "uv: expected an array of shape (N, 2), got shape (4, 3)"
    assert _message(lambda: fit_axis_polynomial(three, np.ones(4), 1)) == \
        "uv: expected an array of shape (N, 2), got shape (4, 3)"
    uv = np.random.default_rng(0).uniform(0, 100, (20, 2))
    assert _message(lambda: fit_axis_polynomial(uv, np.ones(19), 1)) == \
        "target: expected shape (20,), one value per pixel, got (19,)"
    assert _message(lambda: fit_axis_polynomial(uv, np.full(20, np.nan), 1)) == "target: contains NaN or infinite values"
    assert _message(lambda: cam.outside(three)) == expected
    assert _message(lambda: cam.project(np.ones((4, 2)))) == "world: expected an array of shape (N, 3), got shape (4, 2)"
    # no pixel at all is a question with an empty answer, not an error
    assert cam.outside(np.empty((0, 2))).shape == (0,)


def test_triangulation_names_the_camera_and_the_view(default_data):
    d = default_data
    Ms, px = [d.left.M, d.right.M], [d.calibration.left, d.calibration.right]
    assert _message(lambda: triangulate([Ms[0], Ms[1][:2]], px)) == "Ms[1]: expected shape (3, 4), got (2, 4)"
    n = len(px[0])
    assert _message(lambda: triangulate(Ms, [px[0], px[1][:-1]])) == \
        f"pixels[1]: expected shape ({n}, 2), got ({n - 1}, 2)"
    inf = px[1].copy()
    inf[3, 0] = np.inf
    assert _message(lambda: triangulate(Ms, [px[0], inf])) == "pixels[1]: contains infinite values"
    assert _message(lambda: triangulate(Ms[:1], px[:1])) == "Ms: triangulation needs at least two cameras, got 1"
    assert _message(lambda: triangulate(Ms, px[:1])) == "pixels: 1 pixel arrays for 2 projection matrices"
    assert _message(lambda: triangulate(Ms, px, degenerate="skip")) == \
        "degenerate: expected 'raise' or 'nan', got 'skip'"
    assert _message(lambda: triangulate(Ms, px, method="svd")).startswith("method: expected one of ")


def test_a_singular_camera_block_is_refused_on_both_sides_of_its_threshold():
    """decompose_projection refuses M when |det M[:, :3]| < 1e-12 |M[:, :3]|_F^3 (scale-free: both
    sides grow as the cube of M's scale). Here the block is diag(1, 1, e) of norm ~sqrt(2): refused
    at e = 0.5 x threshold, decomposed at 2 x, whatever the overall scale."""
    thr = 1e-12 * np.sqrt(2.0) ** 3
    for scale in (1e-3, 1.0, 1e3):
        for e, ok in ((0.5 * thr, False), (2.0 * thr, True)):
            M = scale * np.hstack([np.diag([1.0, 1.0, e]), np.ones((3, 1))])
            if ok:
                d = decompose_projection(M, method="rq")
                assert np.allclose(d.scale * d.K @ np.hstack([d.R, d.t[:, None]]), M, rtol=1e-9, atol=0)
            else:
                assert _message(lambda: decompose_projection(M)) == \
                    "M: its left 3x3 block is singular; not a finite camera"


def test_decomposition_fixes_the_sign_and_keeps_the_scale(default_data):
    """M and -M, scaled by 1e-4 so that det M[:, :3] is well below 1 (a sign test at 0 or at 1 differs
    there): the same K and R (positive focal lengths, a proper rotation), scale carrying the sign, and
    scale K [R | t] = M. The default method is the closed form."""
    M = 1e-4 * default_data.left.M
    assert 0 < abs(np.linalg.det(M[:, :3])) < 1
    for method in ("closed_form", "rq"):
        a, b = decompose_projection(M, method=method), decompose_projection(-M, method=method)
        assert np.allclose(a.K, b.K, rtol=1e-12) and np.allclose(a.R, b.R, rtol=1e-12, atol=1e-15)
        assert a.K[0, 0] > 0 and a.K[1, 1] > 0 and abs(np.linalg.det(a.R) - 1) < 1e-6
        assert np.sign(a.scale) == -np.sign(b.scale)
        for d, target in ((a, M), (b, -M)):
            assert np.allclose(d.scale * d.K @ np.hstack([d.R, d.t[:, None]]), target, rtol=1e-6,
                               atol=1e-9 * np.abs(M).max())
    default = decompose_projection(M)
    closed = decompose_projection(M, method="closed_form")
    assert np.array_equal(default.K, closed.K) and np.array_equal(default.R, closed.R)


def test_the_normalized_dlt_refuses_a_null_space_of_dimension_above_one():
    """Points on one plane (bypassing fit_dlt's coplanarity check, which would refuse them first):
    the homogeneous system then has a 4-dimensional null space, its second-smallest singular value
    is round-off, and the refusal prints a condition far beyond the 1e10 limit."""
    import re

    from stereocal.linear import _normalized_dlt

    g = np.arange(5.0) * 20.0
    world = np.array([[x, y, 0.0] for x in g for y in g])
    image = world[:, :2] * 3.0 + np.array([500.0, 400.0]) + 0.01 * world[:, :1] * world[:, 1:2] / 80.0
    msg = _message(lambda: _normalized_dlt(world, image))
    m = re.fullmatch(r"world/image: the DLT system has a null space of dimension > 1 \(condition ([0-9.e+]+)\); "
                     r"the points do not determine M", msg)
    assert m and float(m.group(1)) > 1e10


def test_coincident_cameras_are_refused_in_words(default_data):
    d = default_data
    assert _message(lambda: triangulate([d.left.M, d.left.M], [d.calibration.left, d.calibration.left])) == \
        ("Ms/pixels: the cameras see a point along the same ray (coincident cameras or a point on the "
         "baseline); it cannot be triangulated")


@pytest.mark.parametrize("formulation", ["m34", "normalized"])
def test_with_every_point_central_step_1_is_the_dlt_of_them_all(camera_points, formulation):
    """n_central=None (every point): no central set is searched, step 1 fits them all,
    as fit_dlt does with the same formulation, and every point is central."""
    world, image, size = camera_points
    world, image = world[::20], image[::20]
    cam = fit_paper_camera(world, image, image_size=size, orders=(1, 1),
                           options=PaperOptions(n_central=None, formulation=formulation))
    assert np.array_equal(cam.central, np.arange(len(world)))
    want = fit_dlt(world, image, formulation=formulation)
    assert np.allclose(cam.M_initial / cam.M_initial[2, 3], want / want[2, 3], rtol=1e-9, atol=1e-12)


def test_the_reference_s_defaults_are_the_paper_s(camera_points):
    """calibrate_camera's defaults: orders (3, 2), m34, tensor basis, 21 central points."""
    world, image, size = camera_points
    a = reference.calibrate_camera(world, image, size)
    b = reference.calibrate_camera(world, image, size, (3, 2), formulation="m34", basis="tensor", n_central=21)
    assert np.array_equal(a.M, b.M) and np.array_equal(a.central, b.central)
    assert np.array_equal(a.a, b.a) and np.array_equal(a.b, b.b) and len(a.a) == 16 and len(a.b) == 9


def test_how_many_central_points_small_sets_use():
    """The paper's 21 on a set of at least 42 points; on fewer, half the points (never below 8, nor
    above the set); None: every point; the DLT's 6 points are the least of either."""
    from stereocal.correction import effective_n_central

    assert [effective_n_central(n, 21) for n in (42, 41, 26, 16, 9, 7, 6)] == [21, 20, 13, 8, 8, 7, 6]
    assert effective_n_central(100, None) == 100 and effective_n_central(12, 6) == 6
    assert _message(lambda: effective_n_central(5, 21)) == "world: needs at least 6 points, got 5"
    assert _message(lambda: effective_n_central(50, 5)) == \
        "n_central: the linear fit needs an integer of at least 6 points, got 5"


def test_without_an_image_size_the_centre_is_the_pixels_bounding_box_s(camera_points):
    """Step 1's central points are then those nearest the centre of the pixels' bounding box,
    (min + max) / 2 per axis, written out here."""
    from stereocal.correction import central_points

    world, image, size = camera_points
    shifted = image + np.array([700.0, -300.0])  # a bounding box whose centre is not the image's
    centre = (shifted.min(axis=0) + shifted.max(axis=0)) / 2
    cam = fit_paper_camera(world, shifted, orders=(2, 2), options=PaperOptions(scaling="bbox"))
    assert np.array_equal(cam.central, central_points(shifted, 21, centre, world))
    assert not np.array_equal(cam.central, central_points(shifted, 21, np.array(size) / 2.0, world))


def test_an_order_beyond_round_off_is_fitted_by_svd_as_lstsq_does():
    """Raw pixels (no scaling) at order 4: a design of condition ~3e28, accepted only because
    max_condition is lifted. Its columns are then not independent in floating point, and the fit is
    the pseudo-inverse solution NumPy's lstsq gives on the same (Vandermonde) columns: the same fitted
    values, to the precision a truncated SVD determines them (1e-6 of the target)."""
    from stereocal.polynomial import fit_axis_polynomials

    uv = np.random.default_rng(15).uniform([0, 0], [3000, 2000], size=(200, 2))
    target = 1e-3 * uv[:, 0] - 2e-7 * uv[:, 0] * uv[:, 1] + 5.0
    fit = fit_axis_polynomial(uv, target, 4, scaling=Scaling(), max_condition=np.inf)
    assert fit.condition * len(uv) * np.finfo(float).eps > 1  # beyond the direct (triangular) solve's reach
    V = np.polynomial.polynomial.polyvander2d(uv[:, 0], uv[:, 1], [4, 4])
    want = V @ np.linalg.lstsq(V, target, rcond=None)[0]
    assert np.abs(fit(uv) - want).max() < 1e-6 * np.abs(target).max()
    _, _, values = fit_axis_polynomials(uv, target[:, None], [4], max_condition=np.inf)
    assert np.abs(values[4][:, 0] - fit(uv)).max() < 1e-9 * np.abs(target).max()


def test_normalize_projection_scales_m3_to_one_and_fixes_the_sign():
    """|m3| = 1 and det M[:, :3] > 0, for one matrix and a stack: a camera of tiny focal length
    (det 1e-6, well below 1) keeps its sign, a mirrored one (det < 0) is negated; a stack is normalised
    matrix by matrix. A zero third row, a wrong shape or a NaN is refused by name."""
    M = np.array([[1e-3, 0, 0, 2.0], [0, 1e-3, 0, 3.0], [0, 0, 2.0, 10.0]])
    half = M / 2.0
    assert np.allclose(normalize_projection(M), half, rtol=1e-15, atol=0)
    mirrored = half * np.array([[-1.0], [1.0], [1.0]])
    assert np.linalg.det(mirrored[:, :3]) < 0
    assert np.allclose(normalize_projection(4.0 * mirrored), -mirrored, rtol=1e-15, atol=0)
    stack = np.stack([M, 4.0 * mirrored])
    assert np.allclose(normalize_projection(stack), np.stack([half, -mirrored]), rtol=1e-15, atol=0)
    flat = M.copy()
    flat[2, :3] = 0.0
    assert _message(lambda: normalize_projection(flat)) == "M: the first three entries of its third row are zero"
    msg = _message(lambda: normalize_projection(np.ones((2, 4, 4))))
    assert msg.startswith("M: expected finite matrices of shape (3, 4) or (S, 3, 4)")
    nan = np.stack([M, M])
    nan[1, 0, 0] = np.nan
    assert _message(lambda: normalize_projection(nan)).startswith("M: expected finite matrices of shape (3, 4)")


def test_the_reference_functions_default_to_the_paper_s_choices(camera_points):
    """monomials, polynomial_design, fit_polynomial and correct default to the tensor basis of eq. (7),
    fit_linear to the paper's m34 = 1."""
    world, image, size = camera_points
    assert reference.monomials(3) == reference.monomials(3, "tensor") != reference.monomials(3, "total")
    assert np.array_equal(reference.polynomial_design(image, 2, size), reference.polynomial_design(image, 2, size, "tensor"))
    target = image[:, 0] / 1000.0
    assert np.array_equal(reference.fit_polynomial(image, target, 2, size),
                          reference.fit_polynomial(image, target, 2, size, "tensor"))
    a, b = np.ones(9) * 1e-3, np.ones(16) * 1e-3
    assert np.array_equal(reference.correct(image, a, b, (2, 3), size),
                          reference.correct(image, a, b, (2, 3), size, "tensor"))
    assert np.array_equal(reference.fit_linear(world, image), reference.dlt_m34(world, image))


def test_unknown_method_names_are_refused_by_name(default_data):
    from stereocal.triangulation import solve_normal_terms

    with pytest.raises(InputError) as info:
        decompose_projection(default_data.left.M, method="qr")
    assert str(info.value) == "method: expected 'closed_form' or 'rq', got 'qr'"
    with pytest.raises(InputError) as info:
        solve_normal_terms(np.zeros((10, 1)), method="svd")
    assert str(info.value).startswith("method: expected one of ")


def test_scalings_are_the_documented_affine_maps():
    """"bbox": the points' bounding-box centre and half-ranges (a zero range becomes 1e-12, not a
    division by zero); "raw": the identity; anything else is refused by name."""
    uv = np.array([[100.0, 50.0], [700.0, 450.0], [300.0, 250.0]])
    assert Scaling.make("bbox", uv=uv) == Scaling(400.0, 250.0, 300.0, 200.0)
    assert Scaling.make("bbox", uv=np.array([[5.0, 1.0], [5.0, 3.0]])) == Scaling(5.0, 2.0, 1e-12, 1.0)
    assert Scaling.make("raw") == Scaling(0.0, 0.0, 1.0, 1.0)
    assert Scaling.make("image", (3026, 2166)) == Scaling(1513.0, 1083.0, 1513.0, 1083.0)
    assert _message(lambda: Scaling.make("unit")) == "scaling: expected 'image', 'bbox' or 'raw', got 'unit'"


def test_an_order_pair_that_could_not_be_fitted_says_which_axis_failed(camera_points):
    """OrderFamily.camera of a failed pair names the pair and repeats the failing axis's reason,
    u's or v's."""
    world, image, size = camera_points
    idx = np.linspace(0, len(world) - 1, 24).astype(int)
    fam = fit_order_family(world[idx], image[idx], [2, 4], [2, 4], image_size=size, strict=False)
    reason = "delta_u/delta_v: order 4 (tensor basis) has 25 coefficients but only 24 points to fit them"
    for P, Q in ((4, 2), (2, 4)):
        msg = str(pytest.raises(IllConditionedError, fam.camera, P, Q).value)
        assert msg.startswith(f"orders: (P, Q) = ({P}, {Q}) could not be fitted: {reason}")
    assert fam.camera(2, 2).iterations == 1


def test_a_saved_polynomial_keeps_its_condition_and_accepts_any_positive_scale():
    """to_dict writes every field under its name (the condition included); from_dict accepts a
    scale below 1 (any positive su, sv) and refuses zero."""
    from stereocal.polynomial import AxisPolynomial

    poly = AxisPolynomial(1, "tensor", np.array([1.0, 2.0, 3.0, 4.0]), Scaling(0.0, 0.0, 0.5, 0.25), 12.5)
    saved = poly.to_dict()
    assert set(saved) == {"order", "basis", "exponents", "coef", "scaling", "condition"}
    assert saved["condition"] == 12.5 and saved["exponents"] == [[0, 0], [1, 0], [0, 1], [1, 1]]
    back = AxisPolynomial.from_dict(saved)
    assert back.scaling == Scaling(0.0, 0.0, 0.5, 0.25) and np.array_equal(back.coef, poly.coef)
    saved["scaling"]["sv"] = 0.0
    assert "scaling: expected finite cu, cv and positive su, sv" in _message(lambda: AxisPolynomial.from_dict(saved))


def test_the_normal_equations_solve_both_formulations_scaled_to_unit_m3(camera_points):
    """DLTNormalEquations.solve: by default the normalised DLT, scaled to |m3| = 1; with m34, the
    paper's scale m34 = 1 and fit_dlt's m34 solution."""
    from stereocal.linear import dlt_normal_equations

    world, image, _ = camera_points
    eq = dlt_normal_equations(world, image[None])
    default, normalized, m34 = eq.solve()[0], eq.solve("normalized")[0], eq.solve("m34")[0]
    assert np.array_equal(default, normalized)
    assert abs(np.linalg.norm(normalized[2, :3]) - 1) < 1e-12 and abs(abs(m34[2, 3]) - 1) < 1e-12
    want = fit_dlt(world, image, formulation="m34")
    assert np.abs(m34 - want).max() < 1e-6 * np.abs(want).max()


def test_the_inverse_with_two_scalings_round_trips():
    """delta_u and delta_v in different scalings take the per-polynomial path of the correction and
    its Jacobian; the inverse still returns the observed pixels."""
    from stereocal.polynomial import AxisPolynomial, ErrorModel

    du = AxisPolynomial(1, "tensor", np.array([3.0, 20.0, -10.0, 5.0]), Scaling(1500.0, 1000.0, 1500.0, 1000.0), 1.0)
    dv = AxisPolynomial(1, "tensor", np.array([-2.0, 8.0, 15.0, -4.0]), Scaling(0.0, 0.0, 3000.0, 2000.0), 1.0)
    model = ErrorModel(du, dv)
    u0 = np.random.default_rng(16).uniform([0, 0], [3000, 2000], size=(40, 2))
    back, ok = model.invert(model.correct(u0))
    assert ok.all() and np.abs(back - u0).max() < 1e-8
