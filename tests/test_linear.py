import cv2
import numpy as np
import pytest
import scipy.linalg.lapack
from hypothesis import given, settings

from stereocal.errors import DegenerateConfigurationError, IllConditionedError, InputError
from stereocal.camera import project as project_points
from stereocal.linear import decompose_projection, fit_dlt, normalize_projection

from helpers import camera_and_points, cameras


def same_up_to_scale(A, B):
    A, B = normalize_projection(A), normalize_projection(B)
    return np.abs(A - B).max() / np.abs(B).max()


@pytest.mark.parametrize("method", ["m34", "normalized"])
def test_dlt_exact_at_zero_noise(pinhole_data, method):
    d = pinhole_data
    for cam, uv in ((d.left, d.calibration.left), (d.right, d.calibration.right)):
        M = fit_dlt(d.calibration.world, uv, formulation=method)
        assert same_up_to_scale(M, cam.M) < 1e-9


def test_paper_formulation_fixes_m34(pinhole_data):
    M = fit_dlt(pinhole_data.calibration.world, pinhole_data.calibration.left, formulation="m34")
    assert M[2, 3] == 1.0


@settings(max_examples=30, deadline=None)
@given(camera_and_points(n=30))
def test_dlt_exact_on_random_cameras(rig):
    cam, world = rig
    for method in ("m34", "normalized"):
        M = fit_dlt(world, cam.project(world, distort=False), formulation=method)
        assert same_up_to_scale(M, cam.M) < 1e-9
        # sign: the points are in front of the fitted camera
        assert np.all(world @ M[2, :3] + M[2, 3] > 0)


@settings(max_examples=30, deadline=None)
@given(cameras())
def test_decompositions_agree_with_truth_and_opencv(cam):
    M = -3.7 * cam.M  # any scale and sign
    ref_K, ref_R, ref_C = cv2.decomposeProjectionMatrix(M)[:3]
    ref_K = ref_K / ref_K[2, 2]
    for method in ("closed_form", "rq"):
        d = decompose_projection(M, method=method)
        assert np.allclose(d.K, cam.K, rtol=1e-9, atol=1e-9 * cam.K.max())
        assert np.allclose(d.R, cam.R, atol=1e-9)
        assert np.allclose(d.t, cam.t, rtol=1e-9, atol=1e-9)
        assert np.isclose(np.linalg.det(d.R), 1.0)
        assert np.allclose(d.R @ d.R.T, np.eye(3), atol=1e-9)
        assert np.allclose(d.recompose(), M, rtol=1e-12, atol=1e-9 * np.abs(M).max())
        # OpenCV returns the same K and R (its signs differ for a negative M:
        # it does not fix the sign, so compare with the proper-sign matrix)
        ref_K2, ref_R2 = cv2.decomposeProjectionMatrix(-M)[:2]
        assert np.allclose(d.K, ref_K2 / ref_K2[2, 2], rtol=1e-9)
        assert np.allclose(d.R, ref_R2, atol=1e-9)
        assert np.allclose(d.center, cam.center, atol=1e-7)


def test_closed_form_and_rq_agree_on_fitted_matrix(default_data):
    M = fit_dlt(default_data.calibration.world, default_data.calibration.left)
    a, b = decompose_projection(M, method="closed_form"), decompose_projection(M, method="rq")
    # A fitted M has a small skew s, which only RQ represents. With K = [[fx, s, cx], [0, fy, cy],
    # [0, 0, 1]], m1 x m3 has norm rho^-2 sqrt(fx^2 + s^2) and m1.m3 = rho^-2 cx: the closed form's
    # alpha_x is hypot(fx, s) and its principal point and alpha_y are RQ's, to round-off.
    assert abs(b.K[0, 1]) > 1e-3 * b.fx  # a skew large enough to tell hypot(fx, s) from fx
    assert abs(a.fx - np.hypot(b.fx, b.K[0, 1])) < 1e-12 * b.fx
    for got, want in ((a.fy, b.fy), (a.cx, b.cx), (a.cy, b.cy)):
        assert abs(got - want) < 1e-12 * b.fx
    assert np.allclose(b.R @ b.R.T, np.eye(3), atol=1e-12)


def test_too_few_points(pinhole_data):
    d = pinhole_data.calibration
    with pytest.raises(DegenerateConfigurationError, match="at least 6 points, got 5"):
        fit_dlt(d.world[:5], d.left[:5])


def test_coplanar_points(pinhole_data):
    d = pinhole_data.calibration
    on_plane = d.world[:, 2] == 0
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        fit_dlt(d.world[on_plane], d.left[on_plane])


def test_nearly_coplanar_points(pinhole_data):
    d = pinhole_data.calibration
    w = d.world[d.world[:, 2] == 0].copy()
    w[0, 2] = 1e-7  # one point lifted by 0.1 nm off a 200 mm plane
    with pytest.raises(DegenerateConfigurationError, match="coplanar"):
        fit_dlt(w, d.left[d.world[:, 2] == 0])


def test_duplicated_points(pinhole_data):
    d = pinhole_data.calibration
    w = np.vstack([d.world[:10], d.world[3:4]])
    uv = np.vstack([d.left[:10], d.left[3:4]])
    with pytest.raises(DegenerateConfigurationError, match="duplicated"):
        fit_dlt(w, uv)


def test_non_finite_values(pinhole_data):
    d = pinhole_data.calibration
    uv = d.left[:20].copy()
    uv[4, 1] = np.inf
    with pytest.raises(InputError, match="image: .*NaN or infinite"):
        fit_dlt(d.world[:20], uv)


def test_mismatched_lengths(pinhole_data):
    d = pinhole_data.calibration
    with pytest.raises(InputError, match="same number of rows"):
        fit_dlt(d.world[:20], d.left[:19])


def test_wrong_shape(pinhole_data):
    d = pinhole_data.calibration
    with pytest.raises(InputError, match=r"world: expected an array of shape \(N, 3\)"):
        fit_dlt(d.world[:20, :2], d.left[:20])


def test_rank_deficient_configuration_is_refused(pinhole_data):
    # Points on a plane plus one point off it: not coplanar, yet they lie on the
    # union of a plane and a line through the camera centre, a critical
    # configuration of the DLT (Hartley & Zisserman Sec. 7.1): M is not unique.
    cam = pinhole_data.left
    rng = np.random.default_rng(1)
    plane = np.column_stack([rng.uniform(0, 100, (12, 2)), np.zeros(12)])
    world = np.vstack([plane, [[50.0, 50.0, 80.0]]])
    with pytest.raises(IllConditionedError, match="do not determine M"):
        fit_dlt(world, cam.project(world, distort=False))


def test_unknown_method(pinhole_data):
    d = pinhole_data.calibration
    with pytest.raises(InputError, match="formulation"):
        fit_dlt(d.world, d.left, formulation="magic")


def test_paper_formulation_refuses_an_origin_in_the_focal_plane(pinhole_data):
    """m34 = 1 presumes the world origin is not in the camera's focal plane (eq. 5)."""
    cam = pinhole_data.left
    world = pinhole_data.calibration.world
    # move the world origin onto the camera's focal plane, 100 mm off its centre
    shift = cam.center + 100.0 * cam.R[0]
    shifted = world - shift
    uv = cam.project(world, distort=False)
    with pytest.raises(IllConditionedError, match="focal plane"):
        fit_dlt(shifted, uv, formulation="m34")
    M = fit_dlt(shifted, uv, formulation="normalized")
    assert np.abs(project_points(M, shifted) - uv).max() < 1e-6


@pytest.mark.parametrize("make, match", [
    (lambda uv: np.tile(uv[:1], (len(uv), 1)), "all identical"),
    (lambda uv: np.column_stack([uv[:, 0], 2 * uv[:, 0] + 5]), "collinear"),
])
def test_pixels_that_do_not_spread_are_refused(pinhole_data, make, match):
    d = pinhole_data.calibration
    with pytest.raises(DegenerateConfigurationError, match=match):
        fit_dlt(d.world[::25], make(d.left[::25]))


def test_normal_equations_are_those_of_the_normalised_design_matrix(default_data):
    from stereocal.linear import dlt_design_matrix, dlt_normal_equations, hartley_transforms
    cal = default_data.calibration
    world, uv = cal.world, cal.left
    eq = dlt_normal_equations(world, uv[None])
    Tw, Ti = hartley_transforms(world, uv)
    A = dlt_design_matrix(world @ Tw[:3, :3].T + Tw[:3, 3], uv @ Ti[:2, :2].T + Ti[:2, 2])
    assert np.abs(eq.normal[0] - A.T @ A).max() <= 1e-12 * np.abs(A.T @ A).max()


@pytest.mark.parametrize("formulation", ["m34", "normalized"])
def test_normal_equations_solve_as_the_dlt_does(default_data, formulation):
    from stereocal.linear import dlt_normal_equations
    cal = default_data.calibration
    world = cal.world
    stack = np.stack([cal.left, cal.right, cal.left + 0.3 * np.sin(cal.left / 50.0)])
    Ms = dlt_normal_equations(world, stack).solve(formulation)  # three pixel sets in one batch
    for M, uv in zip(Ms, stack):
        assert same_up_to_scale(M, fit_dlt(world, uv, formulation=formulation)) < 1e-9
        depth = world @ M[2, :3] + M[2, 3]
        assert (depth > 0).all()  # signed to put the points in front
    if formulation == "m34":
        assert np.allclose(Ms[:, 2, 3], 1.0, rtol=1e-12)


def test_inverse_conditions_are_the_singular_value_ratios(default_data):
    from stereocal.linear import dlt_conditioning, dlt_normal_equations, hartley_transforms, inverse_conditions
    cal = default_data.calibration
    world, uv = cal.world, cal.left
    sub = np.argsort(np.linalg.norm(uv - uv.mean(axis=0), axis=1))[:25]  # a central patch
    rig = hartley_transforms(world, uv)
    own = dlt_normal_equations(world[sub], uv[sub][None])
    at_rig = dlt_normal_equations(world[sub], uv[sub][None], transforms=rig)
    r_own, r_rig = inverse_conditions(own, at_rig)  # one eigendecomposition for both
    assert r_own[0] == pytest.approx(dlt_conditioning(world[sub], uv[sub]), rel=1e-8)
    assert r_rig[0] == pytest.approx(dlt_conditioning(world[sub], uv[sub], normalize_like=rig), rel=1e-8)
    assert r_rig[0] < r_own[0]  # a patch is worse conditioned at the rig's scale
    fresh = dlt_normal_equations(world[sub], uv[sub][None])
    assert np.allclose(fresh.inverse_conditions(), own.inverse_conditions(), rtol=1e-10, atol=0)
    assert same_up_to_scale(own.solve("normalized")[0], fresh.solve("normalized")[0]) < 1e-12


def test_the_m34_refit_of_exact_data_is_the_camera(pinhole_data, monkeypatch):
    """Without noise or lens every equation of eq. (5) holds exactly, so the normal matrix is singular
    up to round-off, and LU meets an exactly zero pivot on some subsets (here, of the first n points
    for some n; which ones depends on the last bits): every refit is the true camera, through the LU
    solution or, where the pivot is zero, the null vector; forced onto the null-vector branch, the
    same. A noisy set keeps the LU solution bit for bit."""
    import stereocal.linear as linear
    from stereocal.linear import dlt_normal_equations, refit_dlt
    from stereocal.numeric import solve_stack

    d = pinhole_data
    world, uv = d.calibration.world, d.calibration.left
    for n in range(600, len(world), 7):
        M = refit_dlt(world[:n], uv[:n][None], formulation="m34")[0]
        assert same_up_to_scale(M, d.left.M) < 1e-9
    monkeypatch.setattr(linear, "solve_stack", lambda N, b: (np.full(N.shape[:2], np.nan), np.ones(len(N), bool)))
    assert same_up_to_scale(refit_dlt(world, uv[None], formulation="m34")[0], d.left.M) < 1e-9
    monkeypatch.undo()
    noisy = uv + np.random.default_rng(0).normal(0, 0.3, uv.shape)
    eq = dlt_normal_equations(world, noisy[None])
    c = np.zeros(12)
    c[8:12] = eq.Tw[:, 3]
    y, singular = solve_stack(eq.normal, c)
    assert not singular.any()
    assert np.array_equal(y[0], scipy.linalg.lapack.dgesv(eq.normal[0], c)[2])


def test_the_paper_method_calibrates_exact_points_behind_a_camera():
    """A third of the points behind the cameras, no noise: every fold of a 10-fold evaluation fits
    (it failed with 'Singular matrix'), and reconstructs the held-out points exactly."""
    from stereocal.evaluation import held_out_errors
    from stereocal.methods import method_fitter
    from stereocal.points import MultiViewPoints
    from stereocal.scene import paper_rig
    from stereocal.camera import Distortion

    left, right = paper_rig(Distortion(), Distortion())
    world = np.random.default_rng(0).uniform(0, 200, (300, 3))
    world[:100] = 2 * left.center - world[:100]
    pts = MultiViewPoints(world, left.project(world), right.project(world))
    result = held_out_errors(method_fitter("paper", image_size=(3026, 2166)), pts, folds=10, repeats=1)
    assert result.failed == ()
    assert np.nanmax(result.distances) < 1e-6
