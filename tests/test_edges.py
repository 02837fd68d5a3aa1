"""Property tests at the edges of the method: narrow baselines, nearly coplanar calibration points,
focal lengths from 100 to 20,000 px, a world origin near the camera's focal plane.

The strategies of helpers.py stay in the middle of the range (f 800-4000 px, general clouds);
these draw near-degenerate cases on purpose. Each case either is refused with the error of
stereocal.errors that names the problem, or meets an accuracy bound derived from its geometry.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stereocal.camera import Camera, Intrinsics, rotation_from_axis_angle
from stereocal.errors import DegenerateConfigurationError, IllConditionedError
from stereocal.linear import fit_dlt, normalize_projection
from stereocal.triangulation import triangulate
from stereocal.validation import check_not_coplanar

from stereocal.reference import inverse_condition

SIZE = (1600, 1200)
CX, CY = 800.0, 600.0
EPS = np.finfo(float).eps


def _floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _log_floats(lo, hi):
    """Log-uniform in [lo, hi]: every decade is drawn as often."""
    return _floats(math.log10(lo), math.log10(hi)).map(lambda x: 10.0**x)


def _rotation(draw, scale=1.0):
    return rotation_from_axis_angle([draw(_floats(-scale, scale)) for _ in range(3)])


def _rng(draw):
    """A generator for the bulk of the points: Hypothesis draws the geometry that makes a case
    near-degenerate (focal length, baseline, thickness...), NumPy the many point coordinates."""
    return np.random.default_rng(draw(st.integers(0, 2**32 - 1)))


def _in_view(rng, f, n, depth=(400.0, 700.0)):
    """``n`` camera-frame points at the given depths whose pixels fall inside the image (90 % of it)."""
    z = rng.uniform(*depth, n)
    return np.column_stack([rng.uniform(-0.45, 0.45, n) * SIZE[0] / f * z, rng.uniform(-0.45, 0.45, n) * SIZE[1] / f * z, z])


@st.composite
def rectified_pairs(draw, baseline=(1e-5, 10.0)):
    """Two cameras with one K (f from 100 to 20,000 px) and one orientation, their centres
    ``b`` apart along the image's u axis (b from 10 nm to 10 mm at 400-700 mm depth), pixels
    with uniform noise of at most ``sigma`` (0 to 0.5 px) per coordinate."""
    f = draw(_log_floats(100.0, 20000.0))
    b = draw(_log_floats(*baseline))
    sigma = draw(st.one_of(st.just(0.0), _floats(0.0, 0.5)))
    R = _rotation(draw)
    t1 = np.array([draw(_floats(-20, 20)), draw(_floats(-20, 20)), 0.0])
    rng = _rng(draw)
    K = Intrinsics(f, f, CX, CY)
    left, right = Camera(K, R, t1, image_size=SIZE), Camera(K, R, t1 - [b, 0.0, 0.0], image_size=SIZE)
    cam = _in_view(rng, f, 12)
    world = (cam - t1) @ R  # camera-frame points cam = R X + t1
    noise = rng.uniform(-sigma, sigma, (len(world), 4))
    return left, right, b, f, world, cam, left.project(world) + noise[:, :2], right.project(world) + noise[:, 2:]


@settings(max_examples=50, deadline=None)
@given(rectified_pairs())
def test_narrow_baselines_are_refused_or_triangulated_to_the_closed_form_of_rectified_stereo(rig):
    """For two cameras ``K [R | t]`` and ``K [R | t - (b, 0, 0)]`` eq. (9) with W = 1 reads, in
    the camera frame (a = u - cx, c = v - cy): ``a_i Z - f X + f b_i = 0``, ``c_i Z - f Y = 0``
    (b_1 = 0, b_2 = b). Its least squares has a closed form: X and Y eliminated, what remains is
    ``(Z Da - f b)^2 + (Z Dc)^2`` with Da = a1 - a2, Dc = c1 - c2, so ``Z = f b Da / (Da^2 + Dc^2)``,
    ``X = (Z (a1 + a2) + f b) / 2f``, ``Y = Z (c1 + c2) / 2f``.

    The system's 4 x 3 matrix A3 (rows ``(-f, 0, a_i)``, ``(0, -f, c_i)``) has a condition number
    k that grows as the baseline narrows. The ray test (triangulation.MIN_RAY_CONDITIONING) refuses
    a batch when a point has ``det N3 <= 1e-12 (tr N3 / 3)^3``, ``N3 = A3^T A3``, computed here
    from A3 (a factor 2 either side left to round-off: det N3 is known to ~eps k^2 relative, 1e-4
    at the largest k accepted). An accepted batch is solved through the normal equations, which
    square k: the error is within ``100 eps k^2`` of the scene's scale (measured: 1.2 eps k^2).
    """
    left, right, b, f, world, cam, uv1, uv2 = rig
    a1, a2, c1, c2 = uv1[:, 0] - CX, uv2[:, 0] - CX, uv1[:, 1] - CY, uv2[:, 1] - CY
    A3 = [np.array([[-f, 0, a1[i]], [0, -f, c1[i]], [-f, 0, a2[i]], [0, -f, c2[i]]]) for i in range(len(cam))]
    k = np.array([np.linalg.cond(A) for A in A3])
    ratio = np.array([np.linalg.det(A.T @ A) / (np.trace(A.T @ A) / 3) ** 3 for A in A3])
    try:
        X = triangulate([left.M, right.M], [uv1, uv2], method="inhomogeneous")
    except DegenerateConfigurationError as error:
        assert "along the same ray" in str(error)
        assert ratio.min() < 2e-12  # refused only where the ray test says so
        return
    assert ratio.min() > 0.5e-12  # accepted only where it must be
    da, dc = a1 - a2, c1 - c2
    Z = f * b * da / (da**2 + dc**2)
    expected = np.column_stack([(Z * (a1 + a2) + f * b) / (2 * f), Z * (c1 + c2) / (2 * f), Z])
    got = X @ left.R.T + left.t  # back to the camera frame
    scale = np.maximum(np.abs(expected).max(axis=1), np.abs(cam).max(axis=1))
    assert (np.abs(got - expected).max(axis=1) <= 100 * EPS * k**2 * scale).all()


@settings(max_examples=30, deadline=None)
@given(rectified_pairs(), _log_floats(1e-12, 1e-5), st.booleans())
def test_coincident_camera_centres_are_refused_naming_the_ray(rig, b, exact):
    """Centres 1e-12 to 1e-5 mm apart (or exactly together) at 400-700 mm: the rays of a point
    meet at an angle below b / Z = 2.5e-8 rad, so A3 above has k > 4e7 > 5.2e6 and the ray test
    refuses; with ``degenerate="nan"`` every point is NaN instead."""
    left, _, _, _, world, _, _, _ = rig
    right = Camera(left.intrinsics, left.R, left.t - [0.0 if exact else b, 0.0, 0.0], image_size=SIZE)
    pixels = [left.project(world), right.project(world)]
    with pytest.raises(DegenerateConfigurationError, match="along the same ray"):
        triangulate([left.M, right.M], pixels)
    assert np.isnan(triangulate([left.M, right.M], pixels, degenerate="nan")).all()


def _ray_ratio(f, uv1, uv2):
    """``det N3 / (tr N3 / 3)^3`` of one point of a rectified pair (A3 of the test above)."""
    (a1, c1), (a2, c2) = uv1 - [CX, CY], uv2 - [CX, CY]
    A = np.array([[-f, 0, a1], [0, -f, c1], [-f, 0, a2], [0, -f, c2]])
    return np.linalg.det(A.T @ A) / (np.trace(A.T @ A) / 3) ** 3


@pytest.mark.parametrize("target, refused", [(0.3e-12, True), (3e-12, False)])
def test_the_ray_test_refuses_on_either_side_of_its_documented_threshold(target, refused):
    """Both sides of the documented threshold 1e-12: a baseline chosen so that one point's ratio
    is 0.3e-12 or 3e-12 (the ratio grows as b^2 at these angles: b scaled from a first guess)."""
    K, R, world = Intrinsics(1000.0, 1000.0, CX, CY), rotation_from_axis_angle([0.2, 0.1, -0.3]), np.array([[10.0, 5.0, 500.0]])

    def pair(b):
        left, right = Camera(K, R, np.zeros(3), image_size=SIZE), Camera(K, R, -np.array([b, 0.0, 0.0]), image_size=SIZE)
        return left, right, left.project(world @ R), right.project(world @ R)
    b = 1e-3
    for _ in range(3):  # converges to 1e-6 relative: the b^2 law holds to O(b^2 / Z^2)
        ratio = _ray_ratio(1000.0, *(p[0] for p in pair(b)[2:]))
        b *= math.sqrt(target / ratio)
    left, right, uv1, uv2 = pair(b)
    assert _ray_ratio(1000.0, uv1[0], uv2[0]) == pytest.approx(target, rel=1e-3)
    if refused:
        with pytest.raises(DegenerateConfigurationError, match="along the same ray"):
            triangulate([left.M, right.M], [uv1, uv2])
    else:
        np.testing.assert_allclose(triangulate([left.M, right.M], [uv1, uv2]), world @ R, rtol=1e-3)


@st.composite
def thin_slabs(draw):
    """A pinhole camera (f from 100 to 20,000 px) and 30 points on a tilted slab in front of it,
    its thickness 1e-8 to 1e-2 of its extent, exact pixels."""
    f = draw(_log_floats(100.0, 20000.0))
    R = _rotation(draw)
    cam = Camera(Intrinsics(f * draw(_floats(0.9, 1.1)), f, CX, CY), R, np.array([0.0, 0.0, 500.0]), image_size=SIZE)
    thickness = draw(_log_floats(1e-8, 1e-2))
    tilt = _rotation(draw, 0.6)
    extent = 0.8 * 500 * SIZE[1] / f  # fits the image at the slab's depth
    slab = _rng(draw).uniform(-0.5, 0.5, (30, 3)) * [extent, extent, thickness * extent]
    points = slab @ tilt.T + [0.0, 0.0, 500.0]  # camera frame
    world = (points - cam.t) @ R
    return cam, world, cam.project(world)


@settings(max_examples=50, deadline=None)
@given(thin_slabs())
def test_nearly_coplanar_points_are_refused_or_fitted_to_their_conditioning(case):
    """Flatness ``sigma_min / sigma_max`` of the centred points (SVD written here) below 1e-6:
    refused, the message naming coplanar points and the flatness. Above it: the normalised DLT
    of exact pixels is the camera, to round-off amplified by its condition number
    ``sigma_1 / sigma_11`` (about 1 / flatness), within ``1e3 eps cond`` (measured: 15 eps cond,
    and cond at most 64 / flatness)."""
    cam, world, uv = case
    s = np.linalg.svd(world - world.mean(axis=0), compute_uv=False)
    flatness = s[-1] / s[0]
    if flatness < 1e-6:
        with pytest.raises(DegenerateConfigurationError, match=r"coplanar or collinear \(flatness"):
            fit_dlt(world, uv)
        return
    M = normalize_projection(fit_dlt(world, uv))
    cond = 1.0 / inverse_condition(world, uv)
    truth = normalize_projection(cam.M)
    assert np.abs(M - truth).max() <= 1e3 * EPS * cond * np.abs(truth).max()
    assert cond < 1e3 / flatness  # the conditioning is the flatness's, not worse


def test_the_flatness_guard_refuses_on_either_side_of_its_documented_threshold():
    """The guard's documented threshold, on both sides (a slab of three points per corner of a square)."""
    square = np.array([[x, y, 0.0] for x in (0.0, 100.0) for y in (0.0, 100.0)] * 3)
    square[:, 2] = np.repeat([-1.0, 0.0, 1.0], 4)
    for thickness, refused in ((0.99e-6, True), (1.01e-6, False)):
        pts = square * [1.0, 1.0, thickness * 50 * math.sqrt(3 / 2)]  # sigma_z / sigma_xy = thickness
        s = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        assert s[-1] / s[0] == pytest.approx(thickness, rel=1e-9)
        if refused:
            with pytest.raises(DegenerateConfigurationError, match="coplanar"):
                check_not_coplanar(pts, "world")
        else:
            check_not_coplanar(pts, "world")


@st.composite
def wide_focal_clouds(draw):
    """A pinhole camera with f from 100 to 20,000 px, 30 points filling its view at 400-700 mm,
    and the world origin at a depth 1e-4 to 1 times the points' median depth."""
    f = draw(_log_floats(100.0, 20000.0))
    rho = draw(_log_floats(1e-4, 1.0))
    R = _rotation(draw)
    fx = f * draw(_floats(0.9, 1.1))
    cam_pts = _in_view(_rng(draw), f, 30)
    t = np.array([draw(_floats(-50, 50)), draw(_floats(-50, 50)), rho * np.median(cam_pts[:, 2])])
    cam = Camera(Intrinsics(fx, f, CX, CY), R, t, image_size=SIZE)
    world = (cam_pts - t) @ R
    return cam, world, cam.project(world), rho


@pytest.mark.parametrize("rho, refused", [(0.5e-2, True), (0.95e-2, True), (1.05e-2, False), (2e-2, False)])
def test_m34_is_refused_just_below_the_documented_origin_depth(rho, refused):
    """Both sides of MIN_ORIGIN_DEPTH = 1e-2: the world origin on the optical axis at ``rho`` times
    the points' median depth (exact pixels, so the normalised DLT that measures it is exact)."""
    rng = np.random.default_rng(0)
    cam_pts = _in_view(rng, 2000.0, 30)
    t = np.array([0.0, 0.0, rho * np.median(cam_pts[:, 2])])
    cam = Camera(Intrinsics(2000.0, 2000.0, CX, CY), rotation_from_axis_angle([0.3, -0.2, 0.1]), t, image_size=SIZE)
    world = (cam_pts - t) @ cam.R
    if refused:
        with pytest.raises(IllConditionedError, match="near the camera's focal plane"):
            fit_dlt(world, cam.project(world), formulation="m34")
    else:
        M = normalize_projection(fit_dlt(world, cam.project(world), formulation="m34"))
        np.testing.assert_allclose(M, normalize_projection(cam.M), rtol=0, atol=1e-6 * np.abs(M).max())


def _raw_m34_condition(world, uv):
    """Condition number of eq. (5)'s 2N x 11 matrix in raw units (world mm, pixels), written out."""
    n = len(world)
    A = np.zeros((2 * n, 11))
    A[0::2, 0:3], A[0::2, 3] = world, 1.0
    A[1::2, 4:7], A[1::2, 7] = world, 1.0
    A[0::2, 8:] = -uv[:, :1] * world
    A[1::2, 8:] = -uv[:, 1:2] * world
    return np.linalg.cond(A)


@settings(max_examples=40, deadline=None)
@given(wide_focal_clouds())
def test_wide_focal_range_dlt_is_exact_to_its_conditioning_and_m34_refuses_a_near_origin(case):
    """Exact pixels of a general cloud: both formulations of eq. (5) give the camera to
    ``1e3 eps cond`` of their own systems (measured: 1.6 and 70 eps cond). Fixing m34 = 1 is
    refused when the world origin's depth is below 1e-2 of the median point depth (m34 is that
    depth: near zero the constraint is ill-posed), with a message naming the focal plane."""
    cam, world, uv, rho = case
    truth = normalize_projection(cam.M)
    M = normalize_projection(fit_dlt(world, uv))
    assert np.abs(M - truth).max() <= 1e3 * EPS / inverse_condition(world, uv) * np.abs(truth).max()
    if rho < 1e-2:  # linear.MIN_ORIGIN_DEPTH
        with pytest.raises(IllConditionedError, match="focal plane"):
            fit_dlt(world, uv, formulation="m34")
        return
    M34 = normalize_projection(fit_dlt(world, uv, formulation="m34"))
    assert np.abs(M34 - truth).max() <= 1e3 * EPS * _raw_m34_condition(world, uv) * np.abs(truth).max()
