import numpy as np
import pytest

from stereocal.correction import (PaperCamera, PaperOptions, central_outlier, central_points, effective_n_central,
                                  fit_paper_camera)
from stereocal.polynomial import (Scaling, design_condition, fit_axis_polynomial, monomial_exponents,
                                  n_terms)
from stereocal.errors import IllConditionedError, InputError
from stereocal.linear import dlt_conditioning, dlt_design_matrix, fit_dlt, hartley_transforms, normalize_projection
from stereocal.camera import project
from stereocal.methods import fit_method
from stereocal.scene import Scenario, generate
from stereocal.sweep import error_statistics


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4, 5])
def test_basis_sizes(order):
    assert n_terms(order, "tensor") == (order + 1) ** 2
    assert n_terms(order, "total") == (order + 1) * (order + 2) // 2
    assert n_terms(3, "total") == 10  # the abstract's "10 correction parameters"
    ex = monomial_exponents(order, "total")
    assert ex.sum(axis=1).max() == order


def test_polynomial_fit_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [3000, 2000], size=(200, 2))
    sc = Scaling.make("image", (3000, 2000))
    # the target from NumPy's own 2-D polynomial: C[i, k] multiplies s^i t^k, with s, t the pixels
    # mapped to [-1, 1] by the image's centre and half-size, written out here
    C = rng.normal(size=(4, 4))
    target = np.polynomial.polynomial.polyval2d((uv[:, 0] - 1500) / 1500, (uv[:, 1] - 1000) / 1000, C)
    fit = fit_axis_polynomial(uv, target, 3, scaling=sc)
    # coefficients of order one, a design of condition < 1e3: errors of about 1e3 x eps, 1e-10 is safe
    assert np.allclose(fit.coef, [C[i, k] for i, k in fit.exponents], rtol=0, atol=1e-10)
    assert fit.condition < 1e3


def test_scaling_fixes_the_conditioning():
    rng = np.random.default_rng(0)
    uv = rng.uniform([0, 0], [3026, 2166], size=(500, 2))
    raw = design_condition(uv, 4, "tensor", Scaling())
    scaled = design_condition(uv, 4, "tensor", Scaling.make("image", (3026, 2166)))
    assert raw > 1e20 and scaled < 1e4
    with pytest.raises(IllConditionedError, match="condition number"):
        fit_axis_polynomial(uv, uv[:, 0], 4, scaling=Scaling())


def test_more_coefficients_than_points_is_refused():
    uv = np.random.default_rng(0).uniform(0, 100, size=(20, 2))
    with pytest.raises(IllConditionedError, match="25 coefficients but only 20 points"):
        fit_axis_polynomial(uv, uv[:, 0], 4, scaling=Scaling.make("bbox", uv=uv))


def test_corrected_equals_linear_without_noise_or_distortion(pinhole_data):
    d = pinhole_data
    cal = d.calibration
    for orders in [(3, 2, 3, 3), (4, 4, 2, 2)]:
        paper = fit_method("paper", cal, image_size=d.scenario.image_size, orders=orders)
        linear = fit_method("linear", cal, image_size=d.scenario.image_size)
        for a, b in ((paper.left.M, linear.left.M), (paper.right.M, linear.right.M)):
            assert np.abs(normalize_projection(a) - normalize_projection(b)).max() / np.abs(b).max() < 1e-9
        Xp, Xl = paper.reconstruct_points(d.test), linear.reconstruct_points(d.test)
        assert np.abs(Xp - Xl).max() / np.abs(Xl).max() < 1e-9
        assert np.abs(Xp - d.test.world).max() < 1e-7


def test_paper_camera_exposes_its_model(default_data):
    d = default_data
    cam = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                           orders=(3, 2))
    assert cam.orders == (3, 2) and cam.basis == "tensor"
    assert cam.error_model.du.coef.shape == (16,) and cam.error_model.dv.coef.shape == (9,)
    assert cam.scaling == Scaling(1513.0, 1083.0, 1513.0, 1083.0)
    info = cam.to_dict()
    assert info["orders"] == {"P": 3, "Q": 2} and len(info["delta_u"]["coef"]) == 16
    # correct() is eq. (6): observed + fitted error
    uv = d.test.left
    assert np.allclose(cam.correct(uv), uv + np.column_stack([cam.error_model.du(uv), cam.error_model.dv(uv)]))
    # the initial fit used the central points, as in step 1
    assert len(cam.central) >= 21
    centre = np.array(d.scenario.image_size) / 2
    r_central = np.linalg.norm(d.calibration.left[cam.central] - centre, axis=1).max()
    others = np.setdiff1d(np.arange(len(d.calibration)), cam.central)
    assert np.linalg.norm(d.calibration.left[others] - centre, axis=1).min() >= r_central - 1e-9


def test_central_points_grow_until_the_linear_fit_is_well_posed(default_data):
    d = default_data
    centre = np.array(d.scenario.image_size) / 2
    plain = central_points(d.calibration.left, 21, centre)
    # in the paper-like rig the 21 points nearest the centre of the left image
    # lie on one face of the block; a linear fit needs more
    w = d.calibration.world[plain]
    assert np.linalg.svd(w - w.mean(0), compute_uv=False)[-1] < 1e-9
    grown = central_points(d.calibration.left, 21, centre, d.calibration.world)
    assert len(grown) > 21
    assert dlt_conditioning(d.calibration.world[grown], d.calibration.left[grown]) >= 1e-2
    fit_dlt(d.calibration.world[grown], d.calibration.left[grown])


def test_small_sets_reduce_the_central_points():
    assert effective_n_central(790, 21) == 21
    assert effective_n_central(26, 21) == 13
    assert effective_n_central(12, 21) == 8
    assert effective_n_central(100, None) == 100
    with pytest.raises(InputError, match="n_central"):
        effective_n_central(100, 4)


def test_iterations_one_is_the_paper(default_data):
    d = default_data
    a = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size)
    b = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                         options=PaperOptions(iterations=1))
    assert np.array_equal(a.M, b.M)
    c = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                         options=PaperOptions(iterations=5))
    assert 1 < c.iterations <= 5 and not np.array_equal(a.M, c.M)


def test_paper_method_beats_linear_on_the_default_scenario(default_data):
    """The study's headline on held-out points, with orders chosen by cross-validation."""
    d = default_data
    sz = d.scenario.image_size
    lin = error_statistics(fit_method("linear", d.calibration, image_size=sz).reconstruct_points(d.test), d.test.world)
    pap = error_statistics(fit_method("paper", d.calibration, image_size=sz).reconstruct_points(d.test), d.test.world)
    assert pap["mean_dist"] < 0.5 * lin["mean_dist"]


def test_bad_arguments(default_data):
    d = default_data
    for field, bad in (("basis", "spline"), ("scaling", "log"), ("formulation", "paper"), ("n_central", 4),
                       ("iterations", 0), ("max_condition", 0.5)):
        with pytest.raises(InputError, match=field):
            PaperOptions(**{field: bad})
    with pytest.raises(InputError, match="image_size: needed"):
        fit_paper_camera(d.calibration.world, d.calibration.left)
    with pytest.raises(InputError, match="expected 4 orders"):
        fit_method("paper", d.calibration, image_size=(3026, 2166), orders=(3, 2))
    for order in (13, -1, 2.5, 10**9, float("inf")):  # bounded before anything is allocated
        with pytest.raises(InputError, match="from 0 to 12"):
            fit_method("paper", d.calibration, image_size=(3026, 2166), orders=(order, 2, 3, 3))
    with pytest.raises(InputError, match="unknown option"):
        fit_method("paper", d.calibration, image_size=(3026, 2166), order_u=3)
    with pytest.raises(InputError, match="orders: expected a pair"):
        fit_paper_camera(d.calibration.world, d.calibration.left, image_size=(3026, 2166), orders=(3, 2, 1))
    with pytest.raises(InputError, match="same number of rows"):
        fit_paper_camera(d.calibration.world, d.calibration.left[:-1])
    for bad in ((3026,), "3026x2166", (0, 0)):
        with pytest.raises(InputError, match="image_size"):
            fit_paper_camera(d.calibration.world, d.calibration.left, image_size=bad)


def test_central_points_on_a_dense_grid_cover_the_same_patch():
    """On a dense grid (2.5 mm instead of 12.5 mm) the 21 nearest points are one face's tiny patch;
    the central set grows until the DLT is well-posed at the scale of the whole rig."""
    def block_rms(data):
        cal, centre = data.calibration, np.array(data.scenario.image_size) / 2
        out = []
        for uv in (cal.left, cal.right):
            idx = central_points(uv, 21, centre, cal.world)
            M = fit_dlt(cal.world[idx], uv[idx], formulation="m34")
            out.append((len(idx), np.sqrt(((project(M, cal.world) - uv) ** 2).sum(1).mean())))
        return out

    d = generate(Scenario(spacing=2.5, n_test=0))
    cal, centre = d.calibration, np.array(d.scenario.image_size) / 2
    assert len(cal) > 15000
    for uv in (cal.left, cal.right):
        idx = central_points(uv, 21, centre, cal.world)
        assert dlt_conditioning(cal.world[idx], uv[idx], normalize_like=hartley_transforms(cal.world, uv)) >= 1e-3
    # the central fit predicts the whole block about as well as the sparse grid's 21 to 30 points
    # do (measured: dense 33 and 38 px, sparse 40 and 60 px; the lens bias, not the noise, sets
    # both); the 21 nearest points alone lie on one face (a 15 x 10 mm patch) and fit no camera
    sparse = block_rms(generate(Scenario(n_test=0)))
    for (n, rms), (_, rms_sparse) in zip(block_rms(d), sparse):
        assert 21 < n < len(cal) // 10
        assert rms < 1.25 * rms_sparse


def test_central_points_of_repeated_measurements_span_many_targets():
    """50,000 jittered copies of the 808 points: the 21 nearest the centre are copies of one target,
    well spread at their own scale (jitter), but useless for the rig; the paper's method still works."""
    d = generate(Scenario(n_test=0))
    rng = np.random.default_rng(0)
    reps = np.repeat(np.arange(len(d.calibration)), 62)[:50000]
    world = d.calibration.world[reps] + rng.normal(0, 0.05, (len(reps), 3))
    uv = d.calibration.left[reps] + rng.normal(0, 0.3, (len(reps), 2))
    centre = np.array(d.scenario.image_size) / 2
    plain = central_points(uv, 21, centre)
    assert len(np.unique(reps[plain])) <= 2 and dlt_conditioning(world[plain], uv[plain]) > 1e-2
    idx = central_points(uv, 21, centre, world)
    assert len(np.unique(reps[idx])) >= 21
    cam = fit_paper_camera(world, uv, image_size=d.scenario.image_size, orders=(4, 4))
    test = d.test.left
    reference = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size,
                                 orders=(4, 4))
    gap = np.abs(project(cam.M, d.test.world) - cam.correct(test)).mean()
    assert gap < 2 * np.abs(project(reference.M, d.test.world) - reference.correct(test)).mean()


def test_outside_flags_pixels_beyond_the_calibrated_region(default_data):
    d = default_data
    cam = fit_paper_camera(d.calibration.world, d.calibration.left, image_size=d.scenario.image_size)
    assert not cam.outside(d.calibration.left).any() and not cam.outside(d.test.left).any()
    lo, hi = d.calibration.left.min(axis=0), d.calibration.left.max(axis=0)
    probes = np.array([lo - 5.0, hi + 5.0, (lo + hi) / 2])
    assert cam.outside(probes).tolist() == [True, True, False]
    vertex = cam.hull[0]
    step = vertex - cam.hull.mean(axis=0)
    just_out = vertex + 5.0 * step / np.linalg.norm(step)  # 5 px beyond a vertex of the hull
    assert cam.outside(just_out[None]).all() and not cam.outside(just_out[None], margin=10.0).any()
    again = PaperCamera.from_dict(cam.to_dict())
    assert np.array_equal(again.outside(probes), cam.outside(probes))


@pytest.mark.parametrize("formulation", ["m34", "normalized"])
@pytest.mark.parametrize("orders", [(3, 2), (4, 4), (2, 3)])
def test_paper_camera_equals_the_steps_done_one_by_one(default_data, formulation, orders):
    """The shared-work pipeline (normal equations, one QR, kept corrections) returns what the
    paper's steps return done independently, with the plain DLT and numpy's least squares, to 1e-9."""
    d = default_data
    world, uv, size = d.calibration.world, d.calibration.left, d.scenario.image_size
    cam = fit_paper_camera(world, uv, image_size=size, orders=orders, options=PaperOptions(formulation=formulation))
    central = central_points(uv, 21, np.array(size) / 2.0, world)
    assert np.array_equal(cam.central, central)
    dlt_fit = fit_dlt if formulation == "normalized" else _m34_by_elimination
    M0 = dlt_fit(world[central], uv[central], formulation=formulation)  # step 1
    error = project(M0, world) - uv  # eq. (6)
    # eq. (7) with NumPy's tensor Vandermonde matrix in (u, v) mapped to [-1, 1] by the image
    st = (uv - np.array(size) / 2.0) / (np.array(size) / 2.0)
    designs = [np.polynomial.polynomial.polyvander2d(st[:, 0], st[:, 1], [p, p]) for p in orders]
    grids = [np.linalg.lstsq(V, error[:, k], rcond=None)[0] for k, V in enumerate(designs)]
    corrected = uv + np.column_stack([V @ g for V, g in zip(designs, grids)])
    coefs = [g.reshape(p + 1, p + 1) for g, p in zip(grids, orders)]  # [i, k] multiplies s^i t^k
    M = dlt_fit(world, corrected, formulation=formulation)  # eq. (8)
    for got, want in ((cam.M_initial, M0), (cam.M, M)):
        assert np.abs(normalize_projection(got) - normalize_projection(want)).max() / np.abs(want).max() < 1e-9
    for poly, grid in zip((cam.error_model.du, cam.error_model.dv), coefs):
        want = np.array([grid[i, k] for i, k in poly.exponents])
        assert np.abs(poly.coef - want).max() <= 1e-9 * np.abs(want).max()


def _m34_by_elimination(world, image, formulation="m34"):
    """Eq. (5) with m34 = 1, by numpy's least squares in Hartley's coordinates, m34 eliminated.

    The same problem as ``fit_dlt(formulation="m34")``, whose least squares in raw
    millimetres and pixels is only accurate to its condition number times eps
    (about 1e-8 here); normalised, every residual is scaled by the same factor
    and the constraint m34 = 1 becomes ``c . m = 1``."""
    Tw, Ti = hartley_transforms(world, image)
    A = dlt_design_matrix(world @ Tw[:3, :3].T + Tw[:3, 3], image @ Ti[:2, :2].T + Ti[:2, 2])
    c = np.zeros(12)
    c[8:12] = Tw[:, 3]
    j = int(np.argmax(np.abs(c)))
    rest = np.arange(12) != j
    B = A[:, rest] - np.outer(A[:, j], c[rest]) / c[j]  # m_j = (1 - c_rest . m_rest) / c_j
    m_rest = np.linalg.lstsq(B, -A[:, j] / c[j], rcond=None)[0]
    m = np.empty(12)
    m[rest], m[j] = m_rest, (1.0 - c[rest] @ m_rest) / c[j]
    M = np.linalg.inv(Ti) @ m.reshape(3, 4) @ Tw
    assert M[2, 3] == pytest.approx(1.0, rel=1e-12)
    return M


def test_central_outlier_names_the_grossly_wrong_central_point(default_data):
    """One central pixel moved by 200 px is the point whose removal cleans the central fit; no point is
    named on the clean data, nor when the wrong pixel is not a central one."""
    world, image = default_data.calibration.view(0)
    central = central_points(image, 21, np.array([1513.0, 1083.0]), world)
    assert central_outlier(world, image, central) is None
    for k in (0, 7, len(central) - 1):
        wrong = image.copy()
        wrong[central[k]] += [200.0, 0.0]
        found = central_outlier(world, wrong, central)
        assert found is not None and found[0] == k and found[1] > 10 * found[2]
    far = np.setdiff1d(np.arange(len(world)), central)[0]
    wrong = image.copy()
    wrong[far] += [200.0, 0.0]
    assert central_outlier(world, wrong, central) is None
    assert central_outlier(world, image, central[:6]) is None  # no point can be left out of six


def test_the_forward_projection_inverts_the_correction(default_data):
    """project() solves u + delta(u) = M X: correcting its pixels gives M X back to 1e-9 px on every
    calibration point, and on the true lens's own pixels it lands where the camera would observe them."""
    d = default_data
    model = fit_method("paper", d.calibration, image_size=d.scenario.image_size, orders=(4, 4, 4, 4))
    for cam, truth, observed in zip(model.cameras, (d.left, d.right), d.calibration.pixels):
        observed_model = cam.project(d.calibration.world)
        assert np.isfinite(observed_model).all()
        ideal = project(cam.M, d.calibration.world)
        assert np.abs(cam.correct(observed_model) - ideal).max() < 1e-9
        # first order: the observed-image residual is the corrected-image one through the correction's Jacobian
        corrected_residual = cam.correct(observed) - ideal
        J = cam.error_model.jacobian(observed_model)
        predicted = np.linalg.solve(J, corrected_residual[:, :, None])[:, :, 0]
        assert np.abs((observed - observed_model) - predicted).max() < 0.05 * np.abs(predicted).max()


def test_the_forward_projection_refuses_where_the_correction_folds():
    """A correction that folds the image (its Jacobian's determinant changes sign) has two observed
    pixels for one ideal pixel there: project() gives NaN, not one of them."""
    from stereocal.polynomial import AxisPolynomial, ErrorModel

    sc = Scaling(0.0, 0.0, 1.0, 1.0)
    exps = monomial_exponents(3, "tensor").tolist()
    coef_u = np.zeros(16)
    coef_u[exps.index([3, 0])] = -1.0  # delta_u = -u^3: u - u^3 folds at |u| = 1/sqrt(3)
    model = ErrorModel(AxisPolynomial(3, "tensor", coef_u, sc, 1.0), AxisPolynomial(3, "tensor", np.zeros(16), sc, 1.0))
    inside = np.array([[0.1, 0.0], [0.3, 0.2]])
    u, ok = model.invert(model.correct(inside))
    assert ok.all() and np.abs(u - inside).max() < 1e-12
    beyond = np.array([[0.5, 0.0]])  # u - u^3 peaks at 0.385 for u = 0.577: 0.5 has no preimage
    u, ok = model.invert(beyond)
    assert not ok.any() and np.isnan(u).all()


def test_the_outlier_test_needs_twice_as_many_equations_as_unknowns(default_data):
    """With 11 central points, 10 remain when one is left out: 20 equations for the DLT's 11
    unknowns, too few to tell one bad point from a poor fit (a clean file named a point with 9)."""
    d = default_data
    world, image = d.calibration.world, d.calibration.left
    rng = np.random.default_rng(3)
    for n, expect_test in ((11, False), (12, True)):
        central = np.sort(rng.choice(len(world), n, replace=False))  # well spread: a camera without any one
        wrong = image.copy()
        wrong[central[0]] += [500.0, 0.0]
        found = central_outlier(world, wrong, central)
        assert (found is not None) == expect_test
        if expect_test:
            assert found[0] == 0


def test_a_gross_central_error_is_found_when_the_others_are_nearly_a_plane(default_data):
    """The points nearest the image centre of the block are nearly a face and a line: without the
    wrong point they do not determine a camera, so the test completes them as step 1 would."""
    d = default_data
    world, image = d.calibration.world, d.calibration.left.copy()
    centre = np.array(d.scenario.image_size) / 2
    k = int(np.argmin(np.hypot(*(image + [500.0, 0.0] - centre).T)))
    image[k] += [500.0, 0.0]
    camera = fit_paper_camera(world, image, image_size=d.scenario.image_size, orders=(3, 2))
    assert k in camera.central
    others = np.setdiff1d(camera.central, [k])
    assert dlt_conditioning(world[others], image[others]) < 1e-2  # ill-posed on their own
    found = central_outlier(world, image, camera.central, center=centre)
    assert found is not None and camera.central[found[0]] == k and found[2] < found[1] / 3


def test_the_outlier_test_skips_a_left_out_fit_that_puts_a_point_on_its_focal_plane(monkeypatch, default_data):
    """A leave-one-out DLT that cannot project one of the others (Zc = 0) is no evidence either way:
    the test goes on with the other points instead of failing the whole report."""
    import stereocal.correction as correction
    from stereocal.errors import InputError as Refused

    d = default_data
    world, image = d.calibration.world, d.calibration.left
    rng = np.random.default_rng(3)
    central = np.sort(rng.choice(len(world), 14, replace=False))
    wrong = image.copy()
    wrong[central[0]] += [500.0, 0.0]
    calls = {"n": 0}
    real_project = correction.project

    def failing_once(M, W):
        calls["n"] += 1
        if calls["n"] == 3:  # the second left-out fit
            raise Refused("world: a point lies in the focal plane of the camera (Zc = 0)")
        return real_project(M, W)

    monkeypatch.setattr(correction, "project", failing_once)
    found = central_outlier(world, wrong, central)
    assert found is not None and found[0] == 0


def test_the_calibrated_region_test_agrees_with_every_edge(default_data):
    """outside() on a large hull (a binary search over the fan of triangles) says what testing the pixel
    against every edge says, inside, outside and near the border; with a margin it uses every edge."""
    import cv2
    from stereocal.correction import _inside_convex

    rng = np.random.default_rng(5)
    pts = rng.normal(0, 100, (3000, 2)) * [3, 1] + [1500, 1000]
    hull = pts[cv2.convexHull(pts.astype(np.float32), clockwise=False, returnPoints=False).ravel()]
    assert len(hull) > 8
    queries = np.vstack([rng.normal(0, 150, (20000, 2)) * [3, 1] + [1500, 1000],
                         hull + rng.normal(0, 1e-3, hull.shape)])  # on the border, within round-off
    edges = np.roll(hull, -1, axis=0) - hull
    rel = queries[:, None, :] - hull[None]
    distance = (edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]) / np.linalg.norm(edges, axis=1)
    far = np.abs(distance).min(axis=1) > 1e-2  # leave out the pixels on the border itself
    every_edge = distance.min(axis=1) >= 0
    assert np.array_equal(_inside_convex(hull, queries)[far], every_edge[far])
    cam = fit_paper_camera(default_data.calibration.world, default_data.calibration.left,
                           image_size=default_data.scenario.image_size, orders=(3, 2))
    cam = PaperCamera(cam.M, cam.M_initial, cam.error_model, cam.central, 1, hull)
    assert np.array_equal(cam.outside(queries)[far], ~every_edge[far])
    assert np.array_equal(cam.outside(queries, margin=5.0), distance.min(axis=1) < -5.0)
