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
from stereocal.linear import (MIN_ORIGIN_DEPTH, check_origin_depth, dlt_conditioning, fit_dlt, hartley_transforms,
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
    depth is c against point depths of about 1000, so c = 0.9 and 1.1 times the threshold times the
    median depth lie on the two sides."""
    rng = np.random.default_rng(0)
    world = np.column_stack([rng.uniform(-50, 50, 40), rng.uniform(-50, 50, 40), rng.uniform(900, 1100, 40)])
    for factor, refused in ((0.9, True), (1.1, False)):
        c = factor * MIN_ORIGIN_DEPTH * np.median(world[:, 2])
        M = np.array([[1000.0, 0, 0, 0], [0, 1000.0, 0, 0], [0, 0, 1.0, c]])
        depth_ratio = c / np.median(np.abs(world[:, 2] + c))
        assert (depth_ratio < MIN_ORIGIN_DEPTH) == refused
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
    0.3 and 3 times the threshold (checked with numpy's determinant) lie on its two sides."""
    X = np.array([10.0, 5.0, 0.0])
    r0, _ = _ray_ratio(_two_cameras(1.0), X)
    for target, ok in ((3.0, True), (0.3, False)):
        b = np.sqrt(target * MIN_RAY_CONDITIONING / r0)
        Ms = _two_cameras(b)
        ratio, terms = _ray_ratio(Ms, X)
        assert (ratio > MIN_RAY_CONDITIONING) == ok, (ratio, b)
        assert bool(ray_conditioning_ok(terms)[0]) == ok
        pix = [(M @ np.append(X, 1.0))[:2] / (M @ np.append(X, 1.0))[2] for M in Ms]
        got = triangulate(Ms, [p[None] for p in pix], degenerate="nan")
        assert np.isfinite(got).all() == ok


def test_step_1_grows_the_central_points_until_they_are_conditioned(scene):
    """Mistake caught: MIN_CENTRAL_CONDITIONING 1e-2 -> 1e-4. On the default rig the paper's 21 points
    nearest the image centre are too clustered (their normalised DLT's inverse condition, computed here
    by dlt_conditioning on the 21 nearest by distance, is below 1e-2), so step 1 takes more; the set it
    takes reaches the threshold."""
    d, world, uv = scene
    nearest = np.argsort(np.linalg.norm(uv - np.array(SIZE) / 2, axis=1), kind="stable")[:21]
    assert dlt_conditioning(world[nearest], uv[nearest]) < MIN_CENTRAL_CONDITIONING
    cam = fit_paper_camera(world, uv, image_size=SIZE, orders=(2, 2))
    assert len(cam.central) > 21
    assert dlt_conditioning(world[cam.central], uv[cam.central]) >= MIN_CENTRAL_CONDITIONING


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
