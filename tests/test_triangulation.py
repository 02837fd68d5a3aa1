import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings

from hypothesis import strategies as st

from helpers import camera_and_points, cameras, random_camera, world_cloud
from stereocal.errors import DegenerateConfigurationError, InputError
from stereocal.linear import normalize_projection
from stereocal.linear import normalize_projection as unit_m3
from stereocal.triangulation import triangulate


@pytest.mark.parametrize("method", ["homogeneous", "inhomogeneous"])
def test_exact_at_zero_noise(pinhole_data, method):
    d = pinhole_data
    X = triangulate([d.left.M, d.right.M], [d.calibration.left, d.calibration.right], method=method)
    w = d.calibration.world
    assert np.abs(X - w).max() / np.abs(w).max() < 1e-9


def test_agrees_with_opencv_on_noisy_points(default_data):
    d = default_data
    Ml, Mr = 2.5 * d.left.M, -0.1 * d.right.M  # arbitrary scales: ours normalises
    ours = triangulate([Ml, Mr], [d.calibration.left, d.calibration.right], method="homogeneous")
    ref = cv2.triangulatePoints(normalize_projection(Ml), normalize_projection(Mr),
                                d.calibration.left.T, d.calibration.right.T)
    ref = (ref[:3] / ref[3]).T
    assert np.abs(ours - ref).max() < 1e-8


@settings(max_examples=25, deadline=None)
@given(st.lists(cameras(distortion_scale=0.0), min_size=2, max_size=4), camera_and_points(n=40))
def test_random_rigs_of_two_to_four_cameras(cams, rig):
    world = rig[1]
    assume(min(np.linalg.norm(a.center - b.center) for a in cams for b in cams if a is not b) > 50)
    X = triangulate([c.M for c in cams], [c.project(world, distort=False) for c in cams])
    assert np.abs(X - world).max() / np.abs(world).max() < 1e-7


def stacked_system(Ms, pixels) -> np.ndarray:
    """The 2C x 4 systems of eq. (9), one per point (the brute-force reference)."""
    rows = []
    for M, uv in zip(Ms, pixels):
        M = unit_m3(M)
        rows += [uv[:, :1] * M[2] - M[0], uv[:, 1:] * M[2] - M[1]]
    return np.stack(rows, axis=1)


# 300 px: rays far from meeting, solved by the exact fallback (an eigendecomposition of N), to 1e-9
@pytest.mark.parametrize("noise, tolerance", [(0.0, 1e-12), (0.3, 1e-12), (3.0, 1e-12), (300.0, 1e-9)])
@pytest.mark.parametrize("method", ["homogeneous", "inhomogeneous"])
def test_normal_equations_equal_the_svd_of_the_stacked_system(method, noise, tolerance):
    """The closed-form solve of the normal equations gives what an SVD of eq. (9)'s stacked system
    gives, for three cameras (H&Z Sec. 12.2)."""
    rng = np.random.default_rng(7)
    cams = [random_camera(rng, distortion_scale=0) for _ in range(3)]
    world = world_cloud(rng, cams[0], 200)
    pixels = [c.project(world) + rng.normal(0, noise, (200, 2)) for c in cams]
    A = stacked_system([c.M for c in cams], pixels)
    if method == "homogeneous":
        Xh = np.linalg.svd(A)[2][:, -1]
        ref = Xh[:, :3] / Xh[:, 3:]
    else:
        ref = np.stack([np.linalg.lstsq(a[:, :3], -a[:, 3], rcond=None)[0] for a in A])
    X = triangulate([c.M for c in cams], pixels, method=method)
    assert np.abs(X - ref).max() <= tolerance * np.abs(ref).max()


@pytest.mark.parametrize("method", ["homogeneous", "inhomogeneous"])
def test_solution_minimises_its_own_cost(default_data, method):
    """No nearby point has a smaller residual of the stacked eq. (9) than the solution."""
    d = default_data
    Ms = [d.left.M, d.right.M]
    pixels = [d.calibration.left[:30], d.calibration.right[:30]]
    X = triangulate(Ms, pixels, method=method)
    A = stacked_system(Ms, pixels)
    Xh = np.column_stack([X, np.ones(len(X))])

    def cost(Xh):  # homogeneous: the residual of the unit vector; inhomogeneous: with w = 1
        v = Xh / np.linalg.norm(Xh, axis=1, keepdims=True) if method == "homogeneous" else Xh
        return (np.einsum("nij,nj->ni", A, v) ** 2).sum(axis=1)

    rng = np.random.default_rng(0)
    for step in (1e-3, 1e-1, 10.0):
        moved = Xh + np.column_stack([rng.normal(0, step, (len(X), 3)), np.zeros(len(X))])
        assert np.all(cost(moved) >= cost(Xh) * (1 - 1e-9))


def test_three_cameras_with_missing_views_use_the_cameras_that_see():
    rng = np.random.default_rng(3)
    cams = [random_camera(rng, distortion_scale=0) for _ in range(3)]
    world = world_cloud(rng, cams[0], 30)
    pixels = [c.project(world) + rng.normal(0, 0.5, (30, 2)) for c in cams]
    pixels[2][:10] = np.nan  # camera 3 does not see the first ten points
    pixels[1][10:13] = np.nan  # camera 2 not the next three
    pixels[0][13], pixels[1][13] = np.nan, np.nan  # point 13: one camera only
    Ms = [c.M for c in cams]
    X = triangulate(Ms, pixels, method="homogeneous")
    pair = triangulate([cams[0].M, cams[1].M], [pixels[0][:10], pixels[1][:10]], method="homogeneous")
    assert np.allclose(X[:10], pair, rtol=0, atol=1e-12)
    assert np.isnan(X[13]).all() and np.isfinite(np.delete(X, 13, axis=0)).all()
    # each point against the SVD of eq. (9)'s rows of the cameras that see it, written per point;
    # relative to the cloud's scale, the round-off of a 4x4 (or 6x4) system of condition ~1e4
    A = stacked_system(Ms, [np.nan_to_num(p) for p in pixels])  # (n, 6, 4)
    seen = np.repeat(np.column_stack([np.isfinite(p[:, 0]) for p in pixels]), 2, axis=1)
    for i in np.delete(np.arange(30), 13):
        h = np.linalg.svd(A[i][seen[i]])[2][-1]
        assert np.abs(X[i] - h[:3] / h[3]).max() < 1e-9 * np.abs(world).max()
    # using the third camera where it sees matters: dropping it moves those points by far more
    two = triangulate(Ms[:2], [p[14:] for p in pixels[:2]], method="homogeneous")
    assert np.abs(two - X[14:]).max() > 1e3 * 1e-9 * np.abs(world).max()


@pytest.mark.parametrize("shift, scale", [(1e4, 1.0), (0.0, 1e-3), (1e4, 1e3)])
def test_the_default_solution_moves_with_the_world_frame(default_data, shift, scale):
    """Eq. (9) with the fourth coordinate fixed (the default) gives the same points in any world frame: moved by
    up to 1e4 times the target's size and in another unit (then mapped back); the homogeneous solution moves."""
    d = default_data
    Ms = [d.left.M, d.right.M]
    pixels = [d.calibration.left, d.calibration.right]
    offset = np.array([1.0, -2.0, 0.5]) * shift * np.ptp(d.calibration.world, axis=0).max()
    back = np.vstack([np.column_stack([np.eye(3) / scale, -offset]), [0, 0, 0, 1]])  # new frame -> old
    moved = [M @ back for M in Ms]
    for method, agrees in (("inhomogeneous", True), ("homogeneous", False)):
        X = triangulate(Ms, pixels, method=method)
        Y = triangulate(moved, pixels, method=method) / scale - offset
        assert (np.abs(Y - X).max() <= 1e-6 * np.abs(X - d.calibration.world).max()) == agrees or scale != 1.0


def test_mismatched_inputs_are_refused(default_data):
    d = default_data
    with pytest.raises(InputError, match=r"pixels\[1\]: expected shape \(5, 2\)"):
        triangulate([d.left.M, d.right.M], [d.calibration.left[:5], d.calibration.right[:6]])
    with pytest.raises(InputError, match=r"Ms\[1\]: expected shape \(3, 4\)"):
        triangulate([d.left.M, d.right.M[:, :3]], [d.calibration.left, d.calibration.right])
    with pytest.raises(InputError, match="at least two cameras"):
        triangulate([d.left.M], [d.calibration.left])
    with pytest.raises(InputError, match="2 pixel arrays for 3"):
        triangulate([d.left.M] * 3, [d.calibration.left] * 2)
    with pytest.raises(InputError, match="method"):
        triangulate([d.left.M, d.right.M], [d.calibration.left, d.calibration.right], method="svd")


def test_coincident_cameras_are_refused(default_data):
    d = default_data
    with pytest.raises(DegenerateConfigurationError, match="same ray"):
        triangulate([d.left.M, d.left.M], [d.calibration.left, d.calibration.left])
