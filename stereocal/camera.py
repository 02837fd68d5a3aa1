"""The pinhole camera of the paper (eqs. 1-4) with Brown-Conrady lens distortion.

Notation follows Hartley & Zisserman and OpenCV: ``P = K [R | t]`` maps homogeneous
world points to homogeneous pixels; the paper writes the same matrix as ``M = M1 M2``
(eq. 4) with ``K = [[alpha_x, 0, u0], [0, alpha_y, v0], [0, 0, 1]]``.

Distortion uses OpenCV's convention (coefficients ``k1, k2, p1, p2, k3``): with
normalised ideal coordinates ``(x, y) = (Xc/Zc, Yc/Zc)`` and ``r^2 = x^2 + y^2``,

    x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y

and the observed pixel is ``K [x_d, y_d, 1]^T``.  This is the "imaging error"
``(delta_u, delta_v)`` of the paper's eq. (6), generated from a physical model so
that the study knows the truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConvergenceError, InputError
from .validation import as_matrix, as_points, as_rotation

__all__ = [
    "Intrinsics",
    "Distortion",
    "Camera",
    "projection_matrix",
    "project",
    "distort_normalized",
    "undistort_normalized",
    "distort_pixels",
    "undistort_pixels",
    "rotation_from_axis_angle",
]


@dataclass(frozen=True)
class Intrinsics:
    """Zero-skew intrinsics of eq. (4): ``alpha_x = f/dx``, ``alpha_y = f/dy``, ``(u0, v0)``."""

    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> np.ndarray:
        """The 3x3 calibration matrix (the left 3x3 block of the paper's ``M1``)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_K(cls, K) -> "Intrinsics":
        K = as_matrix(K, "K", (3, 3))
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))


@dataclass(frozen=True)
class Distortion:
    """Brown-Conrady coefficients in OpenCV's order ``(k1, k2, p1, p2, k3)``."""

    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0

    def as_opencv(self) -> np.ndarray:
        """Coefficients as the 5-vector ``cv2.projectPoints`` expects."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3], dtype=float)

    @classmethod
    def from_opencv(cls, coeffs) -> "Distortion":
        c = np.zeros(5)
        flat = np.asarray(coeffs, dtype=float).ravel()
        c[: min(5, flat.size)] = flat[:5]
        return cls(*map(float, c))

    @property
    def is_zero(self) -> bool:
        return not np.any(self.as_opencv())

    def scaled(self, factor: float) -> "Distortion":
        """The same lens shape with every coefficient's effect scaled by ``factor``.

        Radial terms scale linearly in ``k1`` (the dominant term) and the higher
        terms are scaled alike, so ``factor = 0`` gives a perfect lens.
        """
        return Distortion(*(factor * self.as_opencv()))


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: intrinsics, pose ``(R, t)`` (eq. 1), distortion and image size.

    ``R`` and ``t`` map world to camera coordinates, ``Xc = R Xw + t``.
    """

    intrinsics: Intrinsics
    R: np.ndarray
    t: np.ndarray
    distortion: Distortion = field(default_factory=Distortion)
    image_size: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "R", as_rotation(self.R))
        object.__setattr__(self, "t", as_matrix(np.ravel(self.t), "t", (3,)))

    @property
    def K(self) -> np.ndarray:
        return self.intrinsics.K

    @property
    def M(self) -> np.ndarray:
        """The 3x4 projection matrix ``M = K [R | t]`` of eq. (4) (then ``|m3| = 1``)."""
        return projection_matrix(self.K, self.R, self.t)

    @property
    def center(self) -> np.ndarray:
        """Optical centre in world coordinates, ``-R^T t``."""
        return -self.R.T @ self.t

    def depth(self, world) -> np.ndarray:
        """``Zc`` of each world point (positive in front of the camera)."""
        world = as_points(world, "world", 3)
        return world @ self.R[2] + self.t[2]

    def project(self, world, *, distort: bool = True) -> np.ndarray:
        """Pixels of world points, with lens distortion unless ``distort=False``."""
        world = as_points(world, "world", 3)
        cam = world @ self.R.T + self.t
        xy = cam[:, :2] / cam[:, 2:3]
        if distort:
            xy = distort_normalized(xy, self.distortion)
        return xy @ self.K[:2, :2].T + self.K[:2, 2]

    def undistort(self, pixels) -> np.ndarray:
        """Ideal (pinhole) pixels of observed pixels: the inverse of the lens model."""
        return undistort_pixels(pixels, self.K, self.distortion)

    # With M, the camera-model interface shared by every calibration method
    # (:mod:`stereocal.methods`): a map from observed to ideal pixels. A true
    # camera is the oracle.
    def correct(self, pixels) -> np.ndarray:
        return self.undistort(pixels)

    def to_dict(self) -> dict:
        return {
            "model": "camera",
            "intrinsics": {"fx": self.intrinsics.fx, "fy": self.intrinsics.fy,
                           "cx": self.intrinsics.cx, "cy": self.intrinsics.cy},
            "R": self.R.tolist(),
            "t": self.t.tolist(),
            "distortion": dict(zip(("k1", "k2", "p1", "p2", "k3"), self.distortion.as_opencv().tolist())),
            "image_size": list(self.image_size),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Camera":
        return cls(
            intrinsics=Intrinsics(**{k: float(v) for k, v in d["intrinsics"].items()}),
            R=np.asarray(d["R"], dtype=float),
            t=np.asarray(d["t"], dtype=float),
            distortion=Distortion(**{k: float(v) for k, v in d.get("distortion", {}).items()}),
            image_size=tuple(int(x) for x in d.get("image_size", (0, 0))),
        )


def projection_matrix(K, R, t) -> np.ndarray:
    """``K [R | t]`` (eq. 4, ``M = M1 M2``)."""
    K = as_matrix(K, "K", (3, 3))
    R = as_matrix(R, "R", (3, 3))
    t = as_matrix(np.ravel(t), "t", (3,))
    return K @ np.column_stack([R, t])


def project(M, world) -> np.ndarray:
    """Pixels ``(u, v)`` of world points under a 3x4 projection matrix (eq. 4).

    Raises :class:`InputError` if a point projects to infinity (``Zc = 0``).
    """
    M = as_matrix(M, "M", (3, 4))
    world = as_points(world, "world", 3)
    h = world @ M[:, :3].T + M[:, 3]
    if np.any(np.abs(h[:, 2]) < 1e-300):
        raise InputError("world: a point lies in the focal plane of the camera (Zc = 0)")
    return h[:, :2] / h[:, 2:3]


def distort_normalized(xy: np.ndarray, dist: Distortion) -> np.ndarray:
    """Apply Brown-Conrady distortion to normalised ideal coordinates ``(N, 2)``."""
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (dist.k1 + r2 * (dist.k2 + r2 * dist.k3))
    xd = x * radial + 2.0 * dist.p1 * x * y + dist.p2 * (r2 + 2.0 * x * x)
    yd = y * radial + dist.p1 * (r2 + 2.0 * y * y) + 2.0 * dist.p2 * x * y
    return np.column_stack([xd, yd])


def _distortion_jacobian(xy: np.ndarray, dist: Distortion) -> np.ndarray:
    """Jacobian ``d(x_d, y_d)/d(x, y)`` of :func:`distort_normalized`, shape ``(N, 2, 2)``."""
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (dist.k1 + r2 * (dist.k2 + r2 * dist.k3))
    g = dist.k1 + 2.0 * dist.k2 * r2 + 3.0 * dist.k3 * r2 * r2  # d radial / d r2
    J = np.empty((len(x), 2, 2))
    J[:, 0, 0] = radial + 2.0 * g * x * x + 2.0 * dist.p1 * y + 6.0 * dist.p2 * x
    J[:, 0, 1] = 2.0 * g * x * y + 2.0 * dist.p1 * x + 2.0 * dist.p2 * y
    J[:, 1, 0] = 2.0 * g * x * y + 2.0 * dist.p1 * x + 2.0 * dist.p2 * y
    J[:, 1, 1] = radial + 2.0 * g * y * y + 6.0 * dist.p1 * y + 2.0 * dist.p2 * x
    return J


def undistort_normalized(xy_d: np.ndarray, dist: Distortion, *, tol: float = 1e-14,
                         max_iter: int = 50) -> np.ndarray:
    """Invert :func:`distort_normalized` by Newton's method.

    Converges quadratically; ``tol`` is in normalised units, so with focal
    lengths of a few thousand pixels ``1e-14`` is far below 1e-9 px.

    Raises
    ------
    ConvergenceError
        If some points do not converge (outside the region where the lens model
        is invertible, for example far outside the image of a strong barrel lens).
    """
    if dist.is_zero:
        return xy_d.copy()
    xy = xy_d.copy()
    active = np.ones(len(xy), dtype=bool)
    for _ in range(max_iter):
        if not active.any():
            break
        sub = xy[active]
        residual = distort_normalized(sub, dist) - xy_d[active]
        step = np.linalg.solve(_distortion_jacobian(sub, dist), residual[:, :, None])[:, :, 0]
        xy[active] = sub - step
        still = np.abs(step).max(axis=1) > tol
        idx = np.flatnonzero(active)
        active[idx[~still]] = False
    residual = np.abs(distort_normalized(xy, dist) - xy_d).max(axis=1)
    # A root where the lens map folds over (det J <= 0) or turns the ray around
    # (radial factor <= 0) is a spurious inverse on a far branch of the
    # polynomial, not the point that was imaged.
    r2 = (xy**2).sum(axis=1)
    radial = 1.0 + r2 * (dist.k1 + r2 * (dist.k2 + r2 * dist.k3))
    folded = (np.linalg.det(_distortion_jacobian(xy, dist)) <= 0) | (radial <= 0)
    bad = ~np.isfinite(residual) | (residual > 1e3 * tol) | active | folded
    if bad.any():
        raise ConvergenceError(
            f"pixels: lens undistortion did not converge for {int(bad.sum())} of {len(xy)} "
            "point(s); they lie where the distortion model is not invertible"
        )
    return xy


def distort_pixels(pixels, K, dist: Distortion) -> np.ndarray:
    """Distort ideal pixels: ``K . distort(K^-1 . pixels)``."""
    pixels = as_points(pixels, "pixels", 2)
    K = as_matrix(K, "K", (3, 3))
    xy = (pixels - K[:2, 2]) @ np.linalg.inv(K[:2, :2]).T
    return distort_normalized(xy, dist) @ K[:2, :2].T + K[:2, 2]


def undistort_pixels(pixels, K, dist: Distortion) -> np.ndarray:
    """Ideal pixels from observed ones (inverse of :func:`distort_pixels`)."""
    pixels = as_points(pixels, "pixels", 2)
    K = as_matrix(K, "K", (3, 3))
    xy_d = (pixels - K[:2, 2]) @ np.linalg.inv(K[:2, :2]).T
    return undistort_normalized(xy_d, dist) @ K[:2, :2].T + K[:2, 2]


def rotation_from_axis_angle(rvec) -> np.ndarray:
    """Rodrigues' formula: the rotation of angle ``|rvec|`` about ``rvec``."""
    rvec = as_matrix(np.ravel(rvec), "rvec", (3,))
    theta = np.linalg.norm(rvec)
    if theta < 1e-300:
        return np.eye(3)
    k = rvec / theta
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * Kx + (1 - np.cos(theta)) * (Kx @ Kx)
