"""Test helpers shared by several test files: random but valid cameras and scenes."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stereocal.camera import Camera, Distortion, Intrinsics, rotation_from_axis_angle


def random_camera(rng: np.random.Generator, *, distortion_scale: float = 1.0) -> Camera:
    """A camera looking at the origin from about 500 units, with a random lens."""
    f = rng.uniform(800, 4000)
    intr = Intrinsics(f * rng.uniform(0.9, 1.1), f, rng.uniform(600, 1000), rng.uniform(400, 700))
    R = rotation_from_axis_angle(rng.normal(size=3) * 0.5)
    t = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(400, 600)])
    dist = Distortion(k1=rng.uniform(-0.3, 0.1), k2=rng.uniform(-0.05, 0.1), p1=rng.uniform(-1e-3, 1e-3),
                      p2=rng.uniform(-1e-3, 1e-3), k3=rng.uniform(-0.01, 0.01)).scaled(distortion_scale)
    return Camera(intr, R, t, dist, (1600, 1200))


def world_cloud(rng: np.random.Generator, camera: Camera, n: int = 60) -> np.ndarray:
    """Random 3-D points in a box in front of ``camera`` (general position)."""
    cam = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.25, 0.25, n), np.ones(n)])
    cam *= rng.uniform(400, 700, n)[:, None]
    return (cam - camera.t) @ camera.R




def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def cameras(draw, *, distortion_scale: float = 1.0) -> Camera:
    """A Hypothesis strategy: a camera about 500 units from the origin with a random lens.

    Every parameter is drawn by Hypothesis (so a failing example shrinks to a
    simple camera), in the ranges of :func:`random_camera`.
    """
    f = draw(_floats(800, 4000))
    intr = Intrinsics(f * draw(_floats(0.9, 1.1)), f, draw(_floats(600, 1000)), draw(_floats(400, 700)))
    R = rotation_from_axis_angle([draw(_floats(-1.0, 1.0)) for _ in range(3)])
    t = np.array([draw(_floats(-20, 20)), draw(_floats(-20, 20)), draw(_floats(400, 600))])
    dist = Distortion(k1=draw(_floats(-0.3, 0.1)), k2=draw(_floats(-0.05, 0.1)), p1=draw(_floats(-1e-3, 1e-3)),
                      p2=draw(_floats(-1e-3, 1e-3)), k3=draw(_floats(-0.01, 0.01))).scaled(distortion_scale)
    return Camera(intr, R, t, dist, (1600, 1200))


@st.composite
def camera_and_points(draw, *, n: int = 40, distortion_scale: float = 1.0) -> tuple[Camera, np.ndarray]:
    """A camera (:func:`cameras`) and ``n`` world points in general position in a box in front of it,
    all drawn by Hypothesis (degenerate clouds, nearly coplanar or with points closer than 1 unit,
    are rejected: no calibration can use them)."""
    camera = draw(cameras(distortion_scale=distortion_scale))
    unit = draw(arrays(np.float64, (n, 3), elements=st.floats(0.0, 1.0, allow_nan=False), fill=st.nothing()))
    cam = np.column_stack([0.6 * unit[:, 0] - 0.3, 0.5 * unit[:, 1] - 0.25, np.ones(n)]) * (400 + 300 * unit[:, 2:])
    world = (cam - camera.t) @ camera.R
    spread = np.linalg.svd(world - world.mean(axis=0), compute_uv=False)
    gaps = np.linalg.norm(world[:, None] - world[None], axis=2) + np.eye(n) * 1e9
    assume(spread[-1] > 0.05 * spread[0] and gaps.min() > 1.0)
    return camera, world


# ---------------------------------------------------------------- plain NumPy oracles
# Re-derivations of the paper's steps written from the equations (METHOD.md), sharing no code with
# the package: tests compare the package against them.

def plain_similarity(points: np.ndarray) -> np.ndarray:
    """Hartley's normalising similarity (H&Z Sec. 4.4): centroid to the origin, mean distance sqrt(dim)."""
    c = points.mean(axis=0)
    s = np.sqrt(points.shape[1]) / np.linalg.norm(points - c, axis=1).mean()
    T = np.eye(points.shape[1] + 1)
    T[:-1, :-1] *= s
    T[:-1, -1] = -s * c
    return T


def plain_inverse_condition(world: np.ndarray, image: np.ndarray, Tw=None, Ti=None) -> float:
    """``sigma_11 / sigma_1`` of the 2N x 12 DLT system of eq. (5) in normalised coordinates (the
    points' own normalisation, or ``Tw, Ti`` of a reference set)."""
    Tw = plain_similarity(world) if Tw is None else Tw
    Ti = plain_similarity(image) if Ti is None else Ti
    X = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    x = np.column_stack([image, np.ones(len(image))]) @ Ti.T
    A = np.zeros((2 * len(world), 12))
    A[0::2, 0:4] = X
    A[1::2, 4:8] = X
    A[0::2, 8:] = -x[:, :1] * X
    A[1::2, 8:] = -x[:, 1:2] * X
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[-2] / s[0])


def plain_normalised_dlt(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Hartley's normalised DLT (H&Z Sec. 4.4): the right singular vector of the normalised
    2N x 12 system of eq. (5), the normalisations undone (sign and scale arbitrary)."""
    Tw, Ti = plain_similarity(world), plain_similarity(image)
    X = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    x = np.column_stack([image, np.ones(len(image))]) @ Ti.T
    A = np.zeros((2 * len(world), 12))
    A[0::2, 0:4] = X
    A[1::2, 4:8] = X
    A[0::2, 8:] = -x[:, :1] * X
    A[1::2, 8:] = -x[:, 1:2] * X
    return np.linalg.inv(Ti) @ np.linalg.svd(A)[2][-1].reshape(3, 4) @ Tw


def plain_project(M: np.ndarray, world: np.ndarray) -> np.ndarray:
    """Eq. (4): pixels of world points under M."""
    p = np.column_stack([world, np.ones(len(world))]) @ M.T
    return p[:, :2] / p[:, 2:]


def plain_central_points(world, image, centre, n, own_min, rig_min) -> np.ndarray:
    """Step 1's central points by brute force: the k nearest points to ``centre`` (squared distance,
    ties by index) for the smallest k >= n whose DLT system is well-posed at their own scale
    (inverse condition >= ``own_min``) and at the scale of all points (>= ``rig_min``); sorted."""
    order = np.argsort(((image - centre) ** 2).sum(axis=1), kind="stable")
    Tw, Ti = plain_similarity(world), plain_similarity(image)
    for k in range(n, len(order) + 1):
        sub = np.sort(order[:k])
        if (plain_inverse_condition(world[sub], image[sub]) >= own_min
                and plain_inverse_condition(world[sub], image[sub], Tw, Ti) >= rig_min):
            return sub
    return np.sort(order)


def plain_m34_dlt(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Eq. (5) as printed: m34 = 1 and the 11 other entries by numpy.linalg.lstsq of
    ``[X Y Z 1 0 0 0 0 -uX -uY -uZ] K = u`` and the same for v."""
    n = len(world)
    Xh = np.column_stack([world, np.ones(n)])
    A = np.zeros((2 * n, 11))
    A[0::2, 0:4] = Xh
    A[1::2, 4:8] = Xh
    A[0::2, 8:] = -image[:, :1] * world
    A[1::2, 8:] = -image[:, 1:2] * world
    m, *_ = np.linalg.lstsq(A, image.reshape(-1), rcond=None)
    return np.append(m, 1.0).reshape(3, 4)


def plain_triangulate(Ms, pixels) -> np.ndarray:
    """Eq. (9) point by point: with each M scaled to |m3| = 1, the rows ``u m3 - m1`` and
    ``v m3 - m2`` of every camera, and the right singular vector of that 2C x 4 system."""
    Ms = [M / np.linalg.norm(M[2, :3]) for M in Ms]
    out = np.empty((len(pixels[0]), 3))
    for i in range(len(out)):
        A = np.vstack([[p[i, 0] * M[2] - M[0], p[i, 1] * M[2] - M[1]] for M, p in zip(Ms, pixels)])
        h = np.linalg.svd(A)[2][-1]
        out[i] = h[:3] / h[3]
    return out
