"""Expected values of the core math derived another way than the code computes them: written out
by hand, from a definition, or on both sides of a threshold. Each test names the deliberate mistake
(mutation) it exists to catch."""

from __future__ import annotations

import numpy as np
import pytest
from dataclasses import replace

from stereocal.camera import Distortion
from stereocal.correction import (MIN_CENTRAL_CONDITIONING, PaperOptions, fit_order_family, fit_paper_camera)
from stereocal.errors import DegenerateConfigurationError, IllConditionedError
from stereocal.linear import (check_origin_depth, dlt_conditioning, fit_dlt, hartley_transforms,
                              normalize_projection)
from stereocal.polynomial import AxisPolynomial, Scaling, fit_axis_polynomial
from stereocal.scene import Scenario, generate
from stereocal.triangulation import MIN_RAY_CONDITIONING, PACKED, camera_normal_terms, ray_conditioning_ok, triangulate

SIZE = (3026, 2166)


@pytest.fixture(scope="module")
def scene():
    d = generate(Scenario(n_test=0))
    return d, d.calibration.world, d.calibration.left


# --- eq. (7): the terms are u^i v^k, as the saved exponents say -----------------------------------

def _by_hand(s, t):
    """An order-2 tensor polynomial written out term by term, with unequal coefficients for the
    mirrored terms (s t^2 against s^2 t, s against t), so that swapping the exponents shows."""
    return (0.5 + 2.0 * s - 3.0 * t + 0.25 * s * s + 4.0 * s * t - 1.5 * t * t
            + 0.75 * s * s * t - 2.5 * s * t * t + 0.125 * s * s * t * t)


HAND = {(0, 0): 0.5, (1, 0): 2.0, (0, 1): -3.0, (2, 0): 0.25, (1, 1): 4.0, (0, 2): -1.5, (2, 1): 0.75,
        (1, 2): -2.5, (2, 2): 0.125}


def test_a_fitted_polynomial_has_the_coefficient_of_u_i_v_k_under_the_exponent_i_k():
    """Mistake caught: monomials u^k v^i in place of u^i v^k (design_from_exponents). The fit of an
    exact order-2 polynomial returns, under each exponent pair (i, k) it saves, the coefficient of
    s^i t^k written by hand; the polynomial read back from its saved form evaluates to the hand sum
    at new pixels (a saved calibration that disagrees with its camera would pass every other test)."""
    rng = np.random.default_rng(3)
    uv = rng.uniform([0, 0], SIZE, size=(200, 2))
    scaling = Scaling.make("image", SIZE)
    st = scaling.apply(uv)
    poly = fit_axis_polynomial(uv, _by_hand(st[:, 0], st[:, 1]), 2, scaling=scaling)
    saved = poly.to_dict()
    got = {tuple(e): c for e, c in zip(saved["exponents"], saved["coef"])}
    assert got.keys() == HAND.keys()
    assert all(abs(got[e] - HAND[e]) < 1e-9 for e in HAND)  # exact data: round-off only
    again = AxisPolynomial.from_dict(saved)
    new = rng.uniform([0, 0], SIZE, size=(50, 2))
    s2 = scaling.apply(new)
    assert np.allclose(again(new), _by_hand(s2[:, 0], s2[:, 1]), rtol=0, atol=1e-9)


# --- eq. (5): m34 = 1 in the paper's method, |m3| = 1 in Hartley's ---------------------------------

def test_the_paper_method_fixes_m34_and_the_normalised_dlt_m3(scene):
    """Mistakes caught: the paper's default formulation switched to the normalised DLT; fit_dlt without
    its |m3| = 1 scaling. The paper solves eq. (5) with m34 = 1 (the package may flip the sign to put
    the points in front), so |m34| is exactly 1 in step 1 and in the refit; the normalised DLT returns
    M with |m3| = 1, where m34 is some other number."""
    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    assert PaperOptions().formulation == "m34"
    assert abs(abs(cam.M[2, 3]) - 1.0) < 1e-12 and abs(abs(cam.M_initial[2, 3]) - 1.0) < 1e-12  # round-off of the refit
    assert abs(fit_dlt(world, uv, formulation="m34")[2, 3]) == 1.0
    M = fit_dlt(world, uv)
    assert abs(np.linalg.norm(M[2, :3]) - 1.0) < 1e-14
    assert abs(abs(M[2, 3]) - 1.0) > 0.1  # so that the two assertions above tell the formulations apart


def test_hartley_normalisation_is_its_definition(scene):
    """Mistake caught: mean distance 1 instead of sqrt(dim). Hartley & Zisserman (Sec. 4.4.4): after
    the similarity the centroid is the origin and the mean distance from it sqrt(2) in the image,
    sqrt(3) in the world."""
    _, world, uv = scene
    Tw, Ti = hartley_transforms(world, uv)
    for T, pts, dim in ((Tw, world, 3), (Ti, uv, 2)):
        mapped = pts @ T[:dim, :dim].T + T[:dim, dim]
        assert np.abs(mapped.mean(axis=0)).max() < 1e-12
        assert abs(np.linalg.norm(mapped, axis=1).mean() - np.sqrt(dim)) < 1e-12
        assert np.allclose(T[dim], np.eye(dim + 1)[dim])  # an affine map, no projective row


# --- the guards, on both sides of their thresholds ------------------------------------------------

def test_the_origin_depth_guard_refuses_just_below_its_threshold_and_accepts_just_above():
    """Mistake caught: MIN_ORIGIN_DEPTH 1e-2 -> 1e-9. A camera looking down Z with m34 = c: the origin's
    depth is c against point depths z + c of about 1000. The threshold c = t median(z + c), t = 1e-2, is
    c* = t median(z) / (1 - t); c = 0.995 and 1.005 c* lie on its two sides (a depth of z - c, or a
    threshold on median(z), would move the boundary by 2 %)."""
    rng = np.random.default_rng(0)
    world = np.column_stack([rng.uniform(-50, 50, 40), rng.uniform(-50, 50, 40), rng.uniform(900, 1100, 40)])
    t = 1e-2  # the documented threshold, written out (not read from the module under test)
    boundary = t * np.median(world[:, 2]) / (1 - t)
    for factor, refused in ((0.995, True), (1.005, False)):
        c = factor * boundary
        M = np.array([[1000.0, 0, 0, 0], [0, 1000.0, 0, 0], [0, 0, 1.0, c]])
        depth_ratio = c / np.median(np.abs(world[:, 2] + c))
        assert (depth_ratio < t) == refused  # the test's own arithmetic puts c on the intended side
        if refused:
            with pytest.raises(IllConditionedError, match="focal plane"):
                check_origin_depth(world, M)
        else:
            check_origin_depth(world, M)


def test_a_thin_target_is_calibrated_and_a_flat_one_refused(scene):
    """Mistake caught: the DLT's refusal at condition 1e10 lowered to 1e3. A target 1e-4 as thick as it
    is wide is not coplanar: the DLT fits it (exactly, on exact pixels), though its normalised system's
    smallest non-zero singular value is about 4e-5 of the largest; at 1e-7 the coplanarity check
    refuses it, naming the flatness."""
    d, _, _ = scene
    rng = np.random.default_rng(1)
    for thickness, ok in ((1e-4, True), (1e-7, False)):
        world = np.column_stack([rng.uniform(-100, 100, 60), rng.uniform(-100, 100, 60),
                                 thickness * rng.uniform(-100, 100, 60)])
        uv = replace(d.left, distortion=Distortion()).project(world)  # a pinhole: the DLT is exact
        if ok:
            M = fit_dlt(world, uv)
            Xh = np.column_stack([world, np.ones(len(world))]) @ M.T
            assert np.abs(Xh[:, :2] / Xh[:, 2:] - uv).max() < 1e-6
        else:
            with pytest.raises(DegenerateConfigurationError, match="coplanar"):
                fit_dlt(world, uv)


def _two_cameras(baseline):
    """Two cameras 1000 mm from the origin, ``baseline`` mm apart, looking at it."""
    K = np.array([[2000.0, 0, 1500], [0, 2000.0, 1000], [0, 0, 1]])
    Ms = []
    for x in (-baseline / 2, baseline / 2):
        C = np.array([x, 0.0, -1000.0])
        z = -C / np.linalg.norm(C)
        xa = np.cross([0.0, 1.0, 0.0], z)
        xa /= np.linalg.norm(xa)
        R = np.vstack([xa, np.cross(z, xa), z])
        Ms.append(K @ np.hstack([R, (-R @ C)[:, None]]))
    return Ms


def _ray_ratio(Ms, X):
    """det(N3) / (trace(N3) / 3)^3 of the point's normal matrix, with numpy's determinant."""
    terms = sum(camera_normal_terms(M, (M @ np.append(X, 1.0))[None, :2] / (M @ np.append(X, 1.0))[2])
                for M in Ms)
    N = np.zeros((4, 4))
    for k, (i, j) in enumerate(PACKED):
        N[i, j] = N[j, i] = terms[k, 0]
    N3 = N[:3, :3]
    return np.linalg.det(N3) / (np.trace(N3) / 3) ** 3, terms


def test_the_single_ray_guard_refuses_just_below_its_threshold_and_accepts_just_above():
    """Mistake caught: MIN_RAY_CONDITIONING 1e-12 -> 1e-30. Two rays meeting at a narrow angle: the
    ratio det(N3) / (tr(N3) / 3)^3 grows as the baseline squared, so baselines scaled to put it at
    0.8 and 1.25 times the threshold (checked with numpy's determinant) lie on its two sides."""
    X = np.array([10.0, 5.0, 0.0])
    r0, _ = _ray_ratio(_two_cameras(1.0), X)
    for target, ok in ((1.25, True), (0.8, False)):
        b = np.sqrt(target * MIN_RAY_CONDITIONING / r0)
        Ms = _two_cameras(b)
        ratio, terms = _ray_ratio(Ms, X)
        assert (ratio > MIN_RAY_CONDITIONING) == ok, (ratio, b)
        assert bool(ray_conditioning_ok(terms)[0]) == ok
        pix = [(M @ np.append(X, 1.0))[:2] / (M @ np.append(X, 1.0))[2] for M in Ms]
        got = triangulate(Ms, [p[None] for p in pix], degenerate="nan")
        assert np.isfinite(got).all() == ok


def test_step_1_grows_the_central_points_until_they_are_conditioned(scene):
    """On the default rig the paper's 21 points
    nearest the image centre are too clustered (their normalised DLT's inverse condition, computed here
    by dlt_conditioning on the 21 nearest by distance, is below 1e-2), so step 1 takes more; the set it
    takes reaches the threshold."""
    d, world, uv = scene
    t = 1e-2  # the documented threshold, written out (not read from the module under test)
    nearest = np.argsort(np.linalg.norm(uv - np.array(SIZE) / 2, axis=1), kind="stable")[:21]
    assert dlt_conditioning(world[nearest], uv[nearest]) < t
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    assert len(cam.central) > 21
    assert dlt_conditioning(world[cam.central], uv[cam.central]) >= t


# --- the iterated variant converges ---------------------------------------------------------------

def test_the_iterated_variant_runs_until_m_stops_changing(scene):
    """Mistake caught: the iteration's stop at a relative change of 1e-10 loosened to 1e-1. On the default
    rig each round of steps 1-3 still moves M by about 3e-3 (relative; the fixed point is approached by
    a factor of about 0.96 per round), so 5 rounds are all run; on an exact pinhole rig the second round
    reproduces the first (a change at round-off) and the variant stops there."""
    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(3, 3), options=PaperOptions(iterations=5))
    assert cam.iterations == 5
    first = fit_paper_camera(world, uv, image_size=SIZE, orders=(3, 3))
    again = fit_order_family(world, uv, [3], [3], image_size=SIZE, initial=(first.M, first.central)).M_by_orders[(3, 3)]
    A, B = normalize_projection(again), normalize_projection(first.M)
    assert 1e-3 < np.abs(A - B).max() / np.abs(B).max() < 1e-2
    exact = generate(Scenario(n_test=0, noise_sigma=0.0, distortion_left=Distortion(), distortion_right=Distortion()))
    pinhole = fit_paper_camera(exact.calibration.world, exact.calibration.left, image_size=SIZE, orders=(3, 3),
                               options=PaperOptions(iterations=5))
    assert pinhole.iterations == 2


# --- the calibrated region, at a known distance from its edge -------------------------------------

@pytest.mark.parametrize("margin", [0.0, 3.0])
def test_outside_is_decided_at_the_margin_from_the_hull(scene, margin):
    """Mistake caught: outside()'s margin doubled. Points placed on the outward normal of every hull
    edge at its midpoint, 0.5 px inside and outside the margin, are outside exactly when farther than
    the margin (both code paths: the binary search at margin 0, the edge distances otherwise)."""
    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    hull = cam.hull
    centre = hull.mean(axis=0)
    near, far = [], []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        if np.linalg.norm(b - a) < 20:  # short edges: a point near them is also near the next edge
            continue
        mid, edge = (a + b) / 2, (b - a) / np.linalg.norm(b - a)
        normal = np.array([edge[1], -edge[0]])
        normal *= np.sign(normal @ (mid - centre))  # pointing away from the region
        near.append(mid + (margin - 0.5) * normal if margin else mid - 0.5 * normal)
        far.append(mid + (margin + 0.5) * normal)
    assert len(near) >= 4
    assert not cam.outside(np.array(near), margin=margin).any()
    assert cam.outside(np.array(far), margin=margin).all()


# --- a saved camera reads back as it was, and a malformed one is refused by name ------------------

@pytest.fixture(scope="module")
def saved_camera(scene):
    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(3, 2), options=PaperOptions(iterations=2))
    return cam, cam.to_dict()


def test_a_saved_paper_camera_reads_back_field_for_field(saved_camera, scene):
    """Every field of the JSON form comes back exactly, and the camera read back corrects and projects
    as the one that was saved."""
    from stereocal.correction import PaperCamera

    cam, saved = saved_camera
    back = PaperCamera.from_dict(saved)
    assert saved["model"] == "paper" and saved["orders"] == {"P": 3, "Q": 2} and saved["basis"] == "tensor"
    assert saved["n_central"] == len(cam.central) and saved["iterations"] == 2
    assert saved["scaling"] == {"cu": SIZE[0] / 2, "cv": SIZE[1] / 2, "su": SIZE[0] / 2, "sv": SIZE[1] / 2}
    assert np.array_equal(back.M, cam.M) and np.array_equal(back.M_initial, cam.M_initial)
    assert np.array_equal(back.central, cam.central) and back.iterations == 2 and np.array_equal(back.hull, cam.hull)
    for a, b in ((back.error_model.du, cam.error_model.du), (back.error_model.dv, cam.error_model.dv)):
        assert (a.order, a.basis) == (b.order, b.basis) and np.array_equal(a.coef, b.coef)
        assert (a.scaling.cu, a.scaling.cv, a.scaling.su, a.scaling.sv) == (b.scaling.cu, b.scaling.cv, b.scaling.su,
                                                                             b.scaling.sv)
    d, world, uv = scene
    assert np.array_equal(back.correct(uv), cam.correct(uv))
    assert np.array_equal(back.project(world[:20]), cam.project(world[:20]), equal_nan=True)


def _edit(saved, path, value):
    import copy

    out = copy.deepcopy(saved)
    target = out
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return out


BAD_FIELDS = [
    (("hull",), [[0, 0], [1, 0]], "paper camera: hull: expected a list of 3 to 10000 vertices"),
    (("hull",), "square", "paper camera: hull: expected a list of 3 to 10000 vertices"),
    (("central",), 5, "paper camera: central: expected a list of at most 10000000 point indices"),
    (("central",), [0, -1], "paper camera: central: expected non-negative integer point indices"),
    (("central",), [0, True], "paper camera: central: expected non-negative integer point indices"),
    (("central",), [2**53], "paper camera: central: expected non-negative integer point indices"),
    (("iterations",), 0, "paper camera: iterations: expected an integer from 1 to 10000, got 0"),
    (("iterations",), 10_001, "paper camera: iterations: expected an integer from 1 to 10000, got 10001"),
    (("iterations",), True, "paper camera: iterations: expected an integer from 1 to 10000, got True"),
    (("iterations",), 2.0, "paper camera: iterations: expected an integer from 1 to 10000, got 2.0"),
    (("delta_u", "coef"), [1.0, 2.0], "paper camera: coef: expected a list of 16 coefficients for order 3 (tensor basis)"),
    (("delta_v", "coef"), "none", "paper camera: coef: expected a list of 9 coefficients for order 2 (tensor basis)"),
    (("delta_u", "scaling", "su"), 0.0, "paper camera: scaling: expected finite cu, cv and positive su, sv"),
    (("delta_u", "scaling", "sv"), -1.0, "paper camera: scaling: expected finite cu, cv and positive su, sv"),
    (("delta_u",), KeyError, "paper camera: missing or malformed field (KeyError: 'delta_u')"),
    (("delta_v",), "poly", "paper camera: polynomial: expected an object, got str"),
    (("M",), [[1, 0, 0, 0], [0, 1, 0, 0]], "paper camera: M: expected shape (3, 4), got (2, 4)"),
    (("M_initial",), [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "paper camera: M_initial: expected shape (3, 4), got (3, 3)"),
    (("hull",), [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "paper camera: hull: expected an array of shape (N, 2), got shape (3, 3)"),
]


@pytest.mark.parametrize("path, value, message", BAD_FIELDS, ids=lambda x: str(x)[:30])
def test_a_malformed_saved_camera_is_refused_naming_its_field(saved_camera, path, value, message):
    """The exact message: the field and what it must be (the hostile-input suite checks the same
    through the command line, in a subprocess that mutants cannot reach)."""
    from stereocal.correction import PaperCamera
    from stereocal.errors import InputError

    cam, saved = saved_camera
    with pytest.raises(InputError) as err:
        PaperCamera.from_dict(_edit(saved, path, value))
    assert str(err.value) == message


@pytest.mark.parametrize("path, value", [(("iterations",), 1), (("iterations",), 10_000), (("central",), [2**53 - 1]),
                                         (("central",), []), (("hull",), [[0, 0], [10, 0], [0, 10]]), (("hull",), None)])
def test_a_saved_camera_at_the_bounds_reads_back(saved_camera, path, value):
    """The bounds are inclusive where the messages say so."""
    from stereocal.correction import PaperCamera

    cam, saved = saved_camera
    back = PaperCamera.from_dict(_edit(saved, path, value))
    key = path[-1]
    if key == "iterations":
        assert back.iterations == value
    elif key == "central":
        assert back.central.tolist() == value
    else:
        assert (back.hull is None) if value is None else back.hull.tolist() == value


# --- eqs. (6)-(7) for one camera: values, corrections, derivatives and the inverse, by hand --------

def _hand_du(s, t):
    """d/ds and d/dt of :func:`_by_hand`, differentiated term by term."""
    return (2.0 + 0.5 * s + 4.0 * t + 1.5 * s * t - 2.5 * t * t + 0.25 * s * t * t,
            -3.0 + 4.0 * s - 3.0 * t + 0.75 * s * s - 5.0 * s * t + 0.25 * s * s * t)


def _hand_v(s, t):
    """An order-1 tensor polynomial for delta_v: 1 - s + 2 t + 0.5 s t, and its derivatives."""
    return 1.0 - s + 2.0 * t + 0.5 * s * t, -1.0 + 0.5 * t, 2.0 + 0.5 * s


def _hand_model(scale_u=1.0, scale_v=None):
    """The error model (delta_u, delta_v) = (_by_hand, _hand_v) times small factors (so that the
    correction stays invertible over the image), built from coefficients, not fitted."""
    from stereocal.polynomial import ErrorModel, monomial_exponents

    su = Scaling.make("image", SIZE)
    sv = su if scale_v is None else scale_v
    cu = np.array([HAND[tuple(e)] for e in monomial_exponents(2)]) * scale_u
    hv = {(0, 0): 1.0, (1, 0): -1.0, (0, 1): 2.0, (1, 1): 0.5}
    cv = np.array([hv[tuple(e)] for e in monomial_exponents(1)])
    return ErrorModel(AxisPolynomial(2, "tensor", cu, su, np.nan), AxisPolynomial(1, "tensor", cv, sv, np.nan)), su, sv


@pytest.mark.parametrize("same_scaling", [True, False])
def test_the_error_model_corrects_and_differentiates_as_written_by_hand(same_scaling):
    """delta, the correction u + delta (eq. 6) and its Jacobian I + d delta / du, against the hand-written
    polynomials and their hand derivatives (chain rule through the scaling: d s / du = 1 / su); both the
    shared-scaling path (one table of powers) and the per-polynomial one."""
    other = Scaling(100.0, 50.0, 900.0, 700.0)
    model, su, sv = _hand_model(1.0, None if same_scaling else other)
    uv = np.random.default_rng(4).uniform([0, 0], SIZE, size=(30, 2))
    s, t = su.apply(uv).T
    s2, t2 = sv.apply(uv).T
    du = _by_hand(s, t)
    dv, dv_s, dv_t = _hand_v(s2, t2)
    assert np.allclose(model(uv), np.column_stack([du, dv]), rtol=1e-12, atol=1e-9)
    assert np.allclose(model.correct(uv), uv + np.column_stack([du, dv]), rtol=1e-12, atol=1e-9)
    du_s, du_t = _hand_du(s, t)
    J = model.jacobian(uv)
    expected = np.stack([np.column_stack([1 + du_s / su.su, du_t / su.sv]),
                         np.column_stack([dv_s / sv.su, 1 + dv_t / sv.sv])], axis=1)
    assert np.allclose(J, expected, rtol=1e-12, atol=1e-12)
    assert np.allclose(model.du.gradient(uv), np.column_stack([du_s / su.su, du_t / su.sv]), rtol=1e-12, atol=1e-12)


def test_the_inverse_of_the_correction_returns_the_observed_pixels():
    """invert(correct(u)) = u to its tolerance for pixels over the image; a point where the correction
    folds the image (its Jacobian's determinant <= 0) is NaN and not converged; one Newton step is not
    enough for a strong correction; a looser tolerance stops earlier."""
    model, su, _ = _hand_model(30.0)  # delta_u of tens of pixels: Newton needs several steps
    rng = np.random.default_rng(5)
    u0 = rng.uniform([0, 0], SIZE, size=(200, 2))
    ideal = model.correct(u0)
    back, ok = model.invert(ideal)
    assert ok.all() and np.abs(back - u0).max() < 1e-8
    assert np.abs(model.correct(back) - ideal).max() <= 1e-10 + 8 * np.finfo(float).eps * np.abs(ideal).max()
    one, ok1 = model.invert(ideal, max_iterations=1)
    assert not ok1.all() and np.isnan(one[~ok1]).all()
    loose, okl = model.invert(ideal, tolerance=1.0)
    assert okl.all() and np.abs(model.correct(loose) - ideal).max() <= 1.0
    strong, _, _ = _hand_model(3000.0)  # folds the image somewhere
    J = strong.jacobian(u0)
    folded = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0] <= 0
    assert folded.any()
    target = strong.correct(u0[folded])
    got, okf = strong.invert(target)
    assert np.isnan(got[~okf]).all()
    Jg = strong.jacobian(got[okf])
    assert (Jg[:, 0, 0] * Jg[:, 1, 1] - Jg[:, 0, 1] * Jg[:, 1, 0] > 0).all()  # never the folded pre-image
    assert np.abs(strong.correct(got[okf]) - target[okf]).max() < 1e-6
    assert (np.linalg.norm(got[okf] - u0[folded][okf], axis=1) > 1.0).all()


AXIS_BAD = [
    (("order",), 13, "order"), (("basis",), "spline", "basis"), (("coef",), [1.0] * 5, "coef: expected a list of 9"),
    (("coef",), [1.0] * 8 + [np.inf], "coef: expected 9 finite coefficients"), (("scaling", "su"), 0.0, "scaling"),
    (("scaling", "cu"), np.nan, "scaling"), (("scaling",), KeyError, "scaling"),
]


@pytest.mark.parametrize("path, value, fragment", AXIS_BAD, ids=lambda x: str(x)[:20])
def test_a_malformed_saved_polynomial_is_refused_naming_its_field(path, value, fragment):
    from stereocal.errors import InputError

    model, _, _ = _hand_model()
    saved = model.dv.to_dict() if path[0] != "order" else model.du.to_dict()
    saved = _edit(_edit(saved, ("order",), 2), ("coef",), [1.0] * 9) if path[0] != "order" else saved
    with pytest.raises((InputError, KeyError)) as err:
        AxisPolynomial.from_dict(_edit(saved, path, value))
    assert fragment in str(err.value)


def test_a_saved_polynomial_keeps_its_condition_and_reads_a_missing_one_as_nan():
    model, _, _ = _hand_model()
    saved = model.du.to_dict()
    saved["condition"] = 12.5
    assert AxisPolynomial.from_dict(saved).condition == 12.5
    del saved["condition"]
    assert np.isnan(AxisPolynomial.from_dict(saved).condition)
    assert saved["exponents"] == [[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2], [2, 1], [1, 2], [2, 2]]


def test_the_design_condition_is_that_of_the_hand_built_design():
    """design_condition against numpy's condition number of the columns written out."""
    from stereocal.polynomial import design_condition

    uv = np.random.default_rng(6).uniform([0, 0], SIZE, size=(40, 2))
    sc = Scaling.make("image", SIZE)
    s, t = sc.apply(uv).T
    cols = np.column_stack([np.ones_like(s), s, t, s * t])
    assert abs(design_condition(uv, 1, "tensor", sc) / np.linalg.cond(cols) - 1) < 1e-12
    total = np.column_stack([np.ones_like(s), s, t, s * s, s * t, t * t])
    assert abs(design_condition(uv, 2, "total", sc) / np.linalg.cond(total) - 1) < 1e-12


# --- eq. (9) on many points, some unseen, against the SVD of each point's stacked system ----------

def test_triangulation_of_many_points_with_missing_views_is_each_points_svd():
    """9,000 points (more than one chunk of the solver), three cameras, pixel noise from 0 to 100 px (so
    the iteration stops at different steps for different points) and a third of the points unseen by
    the third camera (NaN pixels): every point is the smallest right singular vector of its own stacked
    system of eq. (9), the rows of the cameras that see it, with M scaled to |m3| = 1."""
    from helpers import random_camera, world_cloud

    rng = np.random.default_rng(8)
    cams = [random_camera(rng, distortion_scale=0) for _ in range(3)]
    n = 9000
    world = world_cloud(rng, cams[0], n)
    noise = rng.uniform(0, 100, n)[:, None]
    pixels = [c.project(world) + noise * rng.normal(size=(n, 2)) for c in cams]
    unseen = rng.random(n) < 1 / 3
    pixels[2][unseen] = np.nan
    X = triangulate([c.M for c in cams], pixels, method="homogeneous")
    X_default = triangulate([c.M for c in cams], pixels)  # inhomogeneous: eq. (9) with the fourth coordinate 1
    Ms = [normalize_projection(c.M) for c in cams]
    ref, ref_lstsq = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        rows = []
        for M, uv in zip(Ms, pixels):
            if np.isfinite(uv[i]).all():
                rows += [uv[i, 0] * M[2] - M[0], uv[i, 1] * M[2] - M[1]]
        rows = np.array(rows)
        v = np.linalg.svd(rows)[2][-1]
        ref[i] = v[:3] / v[3]
        ref_lstsq[i] = np.linalg.lstsq(rows[:, :3], -rows[:, 3], rcond=None)[0]
    assert np.abs(X - ref).max() <= 1e-9 * np.abs(ref).max()  # the SVD's own round-off at this conditioning
    assert np.abs(X_default - ref_lstsq).max() <= 1e-9 * np.abs(ref_lstsq).max()


# --- the calibrated region against OpenCV's signed distance to the hull ---------------------------

@pytest.mark.parametrize("margin", [0.0, 2.0, 25.0])
def test_outside_agrees_with_opencvs_distance_to_the_hull(scene, margin):
    """cv2.pointPolygonTest gives each pixel's signed distance to the hull polygon (positive inside):
    a pixel is outside exactly when that distance is below -margin (pixels within 1e-6 px of the
    boundary are left out: either answer is right there)."""
    import cv2

    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    pix = np.random.default_rng(9).uniform([-200, -200], [SIZE[0] + 200, SIZE[1] + 200], size=(4000, 2))
    contour = cam.hull.astype(np.float64).reshape(-1, 1, 2).astype(np.float32)
    dist = np.array([cv2.pointPolygonTest(contour, (float(x), float(y)), True) for x, y in pix])
    clear = np.abs(dist + margin) > 1e-3  # float32 contour: its vertices are rounded to about 1e-4 px
    got = cam.outside(pix, margin=margin)
    assert np.array_equal(got[clear], (dist < -margin)[clear])
    assert 0.2 < got.mean() < 0.8  # both answers are exercised


# --- step 1's outlier test, called directly -------------------------------------------------------

def test_a_gross_error_in_one_central_point_is_found_and_a_clean_set_passes(scene):
    """Moving one central pixel by 500 px makes the linear fit of the others at least three times
    better than the fit with it (median residual of the others): that point is named, with the two
    medians; on the clean points no point is named; below 12 central points the test says nothing."""
    from stereocal.correction import CENTRAL_OUTLIER_FACTOR, central_outlier

    d, world, uv = scene
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    central = cam.central
    assert central_outlier(world, uv, central) is None
    bad = uv.copy()
    k = 5
    bad[central[k], 0] += 500.0
    found = central_outlier(world, bad, central)
    assert found is not None and found[0] == k
    assert found[1] >= CENTRAL_OUTLIER_FACTOR * found[2] and found[2] < 1.0  # the others fit to noise
    assert central_outlier(world, bad, central[:11]) is None
    # a looser factor names the same point, a stricter one than the gain names none
    assert central_outlier(world, bad, central, factor=1.5)[0] == k
    assert central_outlier(world, bad, central, factor=1.01 * found[1] / found[2]) is None


# --- the linear diagnostics -----------------------------------------------------------------------

def test_dlt_condition_numbers_are_those_of_the_systems_written_out(scene):
    """The m34 system's condition number is numpy's of the 11 columns of eq. (5); the normalised one is
    sigma_1 / sigma_11 of Hartley's normalised 12-column system (its smallest singular value, the
    solution's, left out), both built here from the equations."""
    from stereocal.linear import dlt_condition_numbers

    _, world, uv = scene
    W, U = world[::13], uv[::13]  # spread over the three faces
    got = dlt_condition_numbers(W, U)

    def rows(W, U):
        A = []
        for (X, Y, Z), (u, v) in zip(W, U):
            A.append([X, Y, Z, 1, 0, 0, 0, 0, -u * X, -u * Y, -u * Z, -u])
            A.append([0, 0, 0, 0, X, Y, Z, 1, -v * X, -v * Y, -v * Z, -v])
        return np.array(A)

    assert abs(got["m34"] / np.linalg.cond(rows(W, U)[:, :11]) - 1) < 1e-9
    Wn = (W - W.mean(0)) * np.sqrt(3) / np.linalg.norm(W - W.mean(0), axis=1).mean()
    Un = (U - U.mean(0)) * np.sqrt(2) / np.linalg.norm(U - U.mean(0), axis=1).mean()
    s = np.linalg.svd(rows(Wn, Un), compute_uv=False)
    assert abs(got["normalized"] / (s[0] / s[-2]) - 1) < 1e-9
    assert set(got) == {"m34", "normalized"}


def test_the_skew_angle_is_that_of_the_axes():
    """K = [[a, -a cot(theta), u0], [0, b / sin(theta), v0], [0, 0, 1]] (H&Z eq. 6.10) has its axes at
    theta: the skew angle is theta - 90 degrees, signed (atan(-cot theta))."""
    from stereocal.linear import skew_angle_deg

    for theta in (90.0, 89.0, 91.5, 60.0):
        a, b, t = 2000.0, 1900.0, np.radians(theta)
        K = np.array([[a, -a / np.tan(t), 1500.0], [0, b / np.sin(t), 1000.0], [0, 0, 1.0]])
        assert abs(skew_angle_deg(K) - (theta - 90.0)) < 1e-9


@pytest.mark.parametrize("field, value, message", [
    ("basis", "spline", "basis: expected one of ('tensor', 'total'), got 'spline'"),
    ("scaling", "log", "scaling: expected one of ('image', 'bbox', 'raw'), got 'log'"),
    ("formulation", "paper", "formulation: expected one of ('normalized', 'm34'), got 'paper'"),
    ("n_central", 5, "n_central: the linear fit needs an integer of at least 6 points"),
    ("n_central", 6.5, "n_central: the linear fit needs an integer of at least 6 points"),
    ("n_central", True, "n_central: the linear fit needs an integer of at least 6 points"),
    ("iterations", 0, "iterations: must be an integer >= 1, got 0"),
    ("iterations", True, "iterations: must be an integer >= 1, got True"),
])
def test_paper_options_refuse_a_bad_choice_by_name(field, value, message):
    from stereocal.errors import InputError

    with pytest.raises(InputError) as err:
        PaperOptions(**{field: value})
    assert str(err.value).startswith(message)
    PaperOptions(n_central=6), PaperOptions(n_central=None), PaperOptions(iterations=1)  # the bounds are allowed


def _linear_model(a_u, b_u, a_v, b_v, scaling=Scaling(1500.0, 1000.0, 1000.0, 1000.0)):
    """delta_u = a_u s + b_u t, delta_v = a_v s + b_v t: the correction is an affine map, whose
    Jacobian is the constant [[1 + a_u / su, b_u / sv], [a_v / su, 1 + b_v / sv]]."""
    from stereocal.polynomial import ErrorModel

    # order-1 tensor terms in the package's order: 1, s, t, s t
    return ErrorModel(AxisPolynomial(1, "tensor", np.array([0.0, a_u, b_u, 0.0]), scaling, np.nan),
                      AxisPolynomial(1, "tensor", np.array([0.0, a_v, b_v, 0.0]), scaling, np.nan))


def test_newton_inverts_an_affine_correction_in_one_step():
    """Newton's method is exact on an affine map: one step from any start, whatever the coupling of
    the axes (here the off-diagonal terms are 40 % of the diagonal ones). The second iteration only
    finds the residual at round-off; a step with a wrong determinant or a wrong adjugate does not."""
    model = _linear_model(100.0, 400.0, 350.0, -150.0)
    J = np.array([[1.1, 0.4], [0.35, 0.85]])
    u0 = np.random.default_rng(8).uniform([0, 0], [3000, 2000], size=(50, 2))
    ideal = model.correct(u0)
    assert np.allclose(ideal - model.correct(np.zeros((1, 2))), u0 @ J.T, rtol=1e-12)  # the map written out
    back, ok = model.invert(ideal, max_iterations=2)
    assert ok.all() and np.abs(back - u0).max() < 1e-9
    _, ok1 = model.invert(ideal, max_iterations=1)  # the first-order start alone is not the answer
    assert not ok1.any()


def test_an_affine_correction_that_reverses_the_image_is_refused_everywhere():
    """det J = (1 + a_u/su)(1 + b_v/sv) - (b_u/sv)(a_v/su) = 1.2 * 1.1 - 1.5 * 1.2 = -0.48 < 0: the map
    is one to one but mirrors the image, so no pixel's solution keeps the orientation (NaN), although
    Newton converges (the residual test alone would accept them)."""
    model = _linear_model(200.0, 1500.0, 1200.0, 100.0)
    u0 = np.random.default_rng(9).uniform([0, 0], [3000, 2000], size=(20, 2))
    got, ok = model.invert(model.correct(u0))
    assert not ok.any() and np.isnan(got).all()
    mirror_free = _linear_model(200.0, 500.0, 1200.0, 100.0)  # det = 1.32 - 0.6 = 0.72 > 0
    got, ok = mirror_free.invert(mirror_free.correct(u0))
    assert ok.all() and np.abs(got - u0).max() < 1e-9


def test_convergence_is_judged_on_both_axes():
    """delta_u = 600 s only: the first-order start is exact in v and off in u by a^2 s / su, so after
    no Newton step at all (max_iterations=1) only the u residual tells that the point has not converged."""
    model = _linear_model(600.0, 0.0, 0.0, 0.0)
    u0 = np.random.default_rng(10).uniform([0, 0], [3000, 2000], size=(20, 2))
    u0 = u0[np.abs(u0[:, 0] - 1500.0) > 100.0]  # s away from 0, where the start is exact in u too
    _, ok = model.invert(model.correct(u0), max_iterations=1)
    assert not ok.any()


def test_the_tolerance_widens_with_the_round_off_of_large_pixels():
    """At pixels of 1e9 the doubles are 2.4e-7 px apart, far above the default 1e-10 px tolerance,
    which is therefore widened by 8 eps |pixel| (1.8e-6 px). Here Newton lands on the exact double (a
    zero residual: the widening is a safeguard, not needed by these points), so they converge; a
    widening of the wrong sign (a negative tolerance beyond 5.6e4 px) would refuse every one."""
    model = _linear_model(100.0, 50.0, -30.0, 80.0, scaling=Scaling(0.0, 0.0, 1e9, 1e9))
    u0 = np.random.default_rng(11).uniform(1e9, 2e9, size=(20, 2))
    back, ok = model.invert(model.correct(u0))
    assert ok.all() and np.abs(back - u0).max() < 1e3 * np.finfo(float).eps * 2e9


def test_a_saved_camera_s_optional_fields_have_their_defaults(saved_camera, scene, monkeypatch):
    """Without hull, central points or iterations a file still reads: no hull (no pixel is outside),
    no central point (an empty integer index, not floats), one iteration. The bounds are inclusive:
    a hull of exactly the largest vertex count, and as many central points as allowed, are read."""
    import stereocal.correction as correction
    from stereocal.errors import InputError

    cam, saved = saved_camera
    bare = {k: v for k, v in saved.items() if k not in ("hull", "central", "iterations")}
    back = correction.PaperCamera.from_dict(bare)
    assert back.hull is None and back.iterations == 1
    assert back.central.shape == (0,) and back.central.dtype.kind == "i"
    _, world, uv = scene
    out = back.outside(uv[:10])
    assert out.dtype == bool and not out.any()
    monkeypatch.setattr(correction, "MAX_HULL_VERTICES", 4)
    monkeypatch.setattr(correction, "MAX_SAVED_CENTRAL", 3)
    square = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
    assert len(correction.PaperCamera.from_dict({**saved, "hull": square, "central": [1, 2, 3]}).hull) == 4
    with pytest.raises(InputError, match="hull: expected a list of 3 to 4 vertices"):
        correction.PaperCamera.from_dict({**saved, "hull": square + [[5.0, 12.0]]})
    with pytest.raises(InputError, match="central: expected a list of at most 3 point indices"):
        correction.PaperCamera.from_dict({**saved, "hull": square, "central": [1, 2, 3, 4]})


def test_a_pixel_on_the_hull_is_inside(saved_camera):
    """A square hull (four vertices: the exact edge-by-edge test) and a 12-gon (the fan search): its
    vertices and the midpoints of its edges are on the boundary, at distance exactly zero, which
    counts as inside; a pixel 1e-6 px beyond an edge is outside. The answer is a boolean per pixel."""
    from stereocal.correction import PaperCamera

    _, saved = saved_camera
    angles = np.arange(12) * np.pi / 6
    polygons = ([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
                np.column_stack([np.cos(angles), np.sin(angles)]) * 64.0 + 100.0)
    for hull in polygons:
        hull = np.asarray(hull, dtype=float)
        cam = PaperCamera.from_dict({**saved, "hull": hull.tolist()})
        mids = (hull + np.roll(hull, -1, axis=0)) / 2
        edge = np.roll(hull, -1, axis=0) - hull
        outward = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.linalg.norm(edge, axis=1)[:, None]
        on = np.vstack([hull, mids])
        got = cam.outside(on)
        assert got.dtype == bool and not got.any()
        assert cam.outside(mids + 1e-6 * outward).all()
        assert not cam.outside(mids + 1e-6 * outward, margin=1e-5).any()


def test_among_many_central_points_the_largest_residuals_are_the_candidates(scene):
    """With more than MAX_OUTLIER_CANDIDATES (100) central points only the 100 the fit of all leaves
    largest are left out in turn. A 2,000 px error on one of 150 points puts it among them, so it is
    found; a test of the 100 smallest residuals (or any 100 without it) would not find it."""
    from stereocal.correction import MAX_OUTLIER_CANDIDATES, central_outlier

    d, world, uv = scene
    central = np.sort(np.argsort(((uv - np.array(SIZE) / 2.0) ** 2).sum(axis=1), kind="stable")[:150])
    assert len(central) > MAX_OUTLIER_CANDIDATES
    bad = uv.copy()
    k = 140  # late in the list: not among the first 100 by position either
    bad[central[k], 0] += 2000.0
    found = central_outlier(world, bad, central)
    assert found is not None and found[0] == k


# --- eq. (7)'s design: conditions, exactly determined fits, defaults -------------------------------

def test_condition_numbers_are_numpy_s_of_the_vandermonde_matrix():
    """design_condition and a fit's reported condition are the 2-norm condition number of eq. (7)'s
    design, here NumPy's tensor Vandermonde matrix (its columns in another order: the singular values
    do not depend on the order). design_condition's defaults: the tensor basis in raw pixels."""
    from stereocal.polynomial import design_condition, fit_axis_polynomials

    uv = np.random.default_rng(12).uniform([0, 0], [3000, 2000], size=(60, 2))
    raw = np.linalg.cond(np.polynomial.polynomial.polyvander2d(uv[:, 0], uv[:, 1], [2, 2]))
    assert abs(design_condition(uv, 2) / raw - 1) < 1e-6
    sc = Scaling.make("image", (3000, 2000))
    st = sc.apply(uv)
    for order in (1, 2, 3):
        want = np.linalg.cond(np.polynomial.polynomial.polyvander2d(st[:, 0], st[:, 1], [order, order]))
        fit = fit_axis_polynomial(uv, uv[:, 0] ** 2 / 3000.0, order, scaling=sc)
        assert abs(fit.condition / want - 1) < 1e-9
    # fit_axis_polynomials' own defaults are the same basis and raw pixels
    target = np.column_stack([np.ones(60), uv[:, 1] / 2000.0])
    fitted, failures, _ = fit_axis_polynomials(st, target, [1])
    assert not failures and fitted[1][0].basis == "tensor" and fitted[1][0].scaling == Scaling()
    assert np.allclose(fitted[1][1](st), target[:, 1], rtol=0, atol=1e-12)


def test_an_exactly_determined_polynomial_interpolates():
    """Order 2 in the tensor basis has 9 coefficients: 9 points in general position determine it, and
    the fit passes through every target (an exactly determined system); 8 points are refused."""
    rng = np.random.default_rng(13)
    uv = rng.uniform([0, 0], [3000, 2000], size=(9, 2))
    target = rng.normal(0, 50, 9)
    sc = Scaling.make("bbox", uv=uv)
    fit = fit_axis_polynomial(uv, target, 2, scaling=sc)
    assert np.abs(fit(uv) - target).max() < 1e-9 * 50 * fit.condition
    with pytest.raises(IllConditionedError, match="9 coefficients but only 8 points"):
        fit_axis_polynomial(uv[:8], target[:8], 2, scaling=Scaling.make("bbox", uv=uv[:8]))


def test_no_exponents_make_no_columns():
    """An empty exponent list is a design of no columns (not an error)."""
    from stereocal.polynomial import design_from_exponents, design_gradients

    st = np.random.default_rng(14).uniform(-1, 1, (5, 2))
    empty = np.empty((0, 2), dtype=int)
    assert design_from_exponents(st, empty).shape == (5, 0)
    assert all(g.shape == (5, 0) for g in design_gradients(st, empty))


def test_refit_dlt_defaults_to_the_normalised_dlt(scene):
    """refit_dlt without a formulation solves as fit_dlt(formulation="normalized") does, per image set."""
    from stereocal.linear import refit_dlt

    _, world, uv = scene
    images = np.stack([uv, uv + 0.3])
    got = refit_dlt(world, images)
    for M, image in zip(got, images):
        want = fit_dlt(world, image, formulation="normalized")
        assert np.abs(normalize_projection(M) - normalize_projection(want)).max() < 1e-9 * np.abs(want).max()


def test_a_left_out_point_s_companions_are_completed_as_step_1_would(scene):
    """Mistake caught: MIN_CENTRAL_CONDITIONING 1e-2 -> 1e-4 (the completion would stop at fewer points).
    Fourteen central points on one face of the block near an edge, and one on the next face, moved by
    360 px. Without that point the others are coplanar, so the test completes them with the points
    nearest the central pixels' centroid, adding 1, 2, 4, 8, ... of them until the normalised DLT's
    inverse condition reaches 1e-2. The median residual without it is recomputed here that way,
    from the definition; the point is named, and the default centre is the centroid."""
    from stereocal.camera import project
    from stereocal.correction import central_outlier

    d, world, uv = scene
    edge = np.flatnonzero((world[:, 0] == 0) & (world[:, 1] == 0) & (world[:, 2] > 80))[0]
    near = lambda idx: idx[np.argsort(((uv[idx] - uv[edge]) ** 2).sum(axis=1))]  # noqa: E731
    face = near(np.flatnonzero((world[:, 0] == 0) & (world[:, 1] > 0) & (world[:, 2] > 0)))[:14]
    other_face = near(np.flatnonzero((world[:, 1] == 0) & (world[:, 0] > 0)))[3]
    central = np.sort(np.append(face, other_face))
    k = int(np.flatnonzero(central == other_face)[0])
    bad = uv.copy()
    bad[other_face] += [300.0, -200.0]
    found = central_outlier(world, bad, central)
    assert found is not None and found[0] == k

    centre = bad[central].mean(axis=0)
    rest = np.setdiff1d(np.arange(len(world)), central)
    rest = rest[np.argsort(((bad[rest] - centre) ** 2).sum(axis=1), kind="stable")]
    others = central[np.arange(len(central)) != k]
    extra = next(e for e in (0, 1, 2, 4, 8, 16, 32, 64)
                 if dlt_conditioning(world[np.r_[others, rest[:e]]], bad[np.r_[others, rest[:e]]]) >= 1e-2)
    assert extra == 8
    idx = np.r_[others, rest[:extra]]
    M = fit_dlt(world[idx], bad[idx])
    without = np.median(np.hypot(*(bad[others] - project(M, world[others])).T))
    assert abs(found[2] - without) < 1e-9 * without
    assert central_outlier(world, bad, central, center=centre) == found
    # completed from elsewhere (the far corner of the image), other points are added
    moved = central_outlier(world, bad, central, center=np.array(SIZE, dtype=float))
    assert moved[0] == k and abs(moved[2] / found[2] - 1) > 1e-3  # measured 0.473 against 0.466 px
