"""Linear multi-view triangulation (eq. 9, stacked over cameras)."""

from __future__ import annotations

import numpy as np

from .errors import DegenerateConfigurationError, InputError
from .linear import normalize_projection
from .validation import as_matrix

__all__ = ["triangulate", "triangulation_system", "TRIANGULATION_METHODS"]

TRIANGULATION_METHODS = ("homogeneous", "inhomogeneous")


def triangulation_system(Ms, pixels) -> tuple[np.ndarray, np.ndarray]:
    """The stacked equations of eq. (9): ``(A, n_views)``, ``A`` of shape ``(N, 2C, 4)``.

    For camera ``c`` and point ``n`` the rows ``2c, 2c + 1`` are ``u m3 - m1`` and
    ``v m3 - m2`` (each M scaled to ``|m3| = 1`` first); a camera that does not
    see the point (NaN pixels) contributes two zero rows, which change neither
    the least-squares solution nor its singular vectors.
    """
    Ms = [normalize_projection(as_matrix(M, f"Ms[{c}]", (3, 4))) for c, M in enumerate(Ms)]
    if len(Ms) != len(pixels):
        raise InputError(f"pixels: {len(pixels)} pixel arrays for {len(Ms)} projection matrices")
    pixels = [np.asarray(p, dtype=float) for p in pixels]
    n = len(pixels[0])
    for c, p in enumerate(pixels):
        if p.shape != (n, 2):
            raise InputError(f"pixels[{c}]: expected shape ({n}, 2), got {p.shape}")
        if np.isinf(p).any():
            raise InputError(f"pixels[{c}]: contains infinite values")
    A = np.zeros((n, 2 * len(Ms), 4))
    seen = np.array([~np.isnan(p).any(axis=1) for p in pixels])
    for c, (M, p) in enumerate(zip(Ms, pixels)):
        rows = seen[c]
        A[rows, 2 * c] = p[rows, :1] * M[2] - M[0]
        A[rows, 2 * c + 1] = p[rows, 1:] * M[2] - M[1]
    return A, seen.sum(axis=0)


def triangulate(Ms, pixels, *, method: str = "homogeneous") -> np.ndarray:
    """Reconstruct 3-D points from their pixels in two or more cameras (eq. 9).

    Eliminating each camera's depth ``Zc`` from its projection of eq. (9)
    leaves, per camera and point, the two linear equations ``u m3 - m1``,
    ``v m3 - m2`` in ``(X, Y, Z, 1)``; they are stacked over the cameras that see
    the point and solved in least squares.

    Parameters
    ----------
    Ms : sequence of array_like, shape (3, 4)
        Projection matrices of the C cameras.
    pixels : sequence of array_like, shape (N, 2)
        Each camera's pixels of the N points (already corrected for any lens
        model); NaN pixels mean the camera does not see that point.
    method : {"homogeneous", "inhomogeneous"}
        ``"homogeneous"`` takes the right singular vector of the ``2C x 4``
        system (Hartley & Zisserman Sec. 12.2, what ``cv2.triangulatePoints``
        does for two views); ``"inhomogeneous"`` fixes the fourth coordinate to 1
        and solves the ``2C x 3`` system in least squares, by SVD, as the paper
        words it.

    Each M is first scaled to ``|m3| = 1`` (:func:`~stereocal.linear.normalize_projection`),
    so that an equation's residual is the point's depth times its pixel error
    in every camera alike, whatever scale the calibration returned M in (the
    paper's ``m34 = 1`` scales each camera differently).

    Returns
    -------
    ndarray, shape (N, 3)
        NaN for the points fewer than two cameras see.

    Raises
    ------
    DegenerateConfigurationError
        A point's rays coincide or are parallel (coincident cameras, a point on
        the baseline).
    """
    if method not in TRIANGULATION_METHODS:
        raise InputError(f"method: expected one of {TRIANGULATION_METHODS}, got {method!r}")
    if len(Ms) < 2:
        raise InputError(f"Ms: triangulation needs at least two cameras, got {len(Ms)}")
    A, n_views = triangulation_system(Ms, pixels)
    out = np.full((len(A), 3), np.nan)
    ok = n_views >= 2
    if ok.any():
        out[ok] = _solve(A[ok], method)
    return out


def _solve(A: np.ndarray, method: str) -> np.ndarray:
    """Batched least-squares solutions of the systems ``A`` (one per point), vectorised."""
    if method == "homogeneous":
        _, s, vt = np.linalg.svd(A)
        if np.any(s[:, -2] < 1e-12 * s[:, 0]):
            raise DegenerateConfigurationError(
                "Ms/pixels: the cameras see a point along the same ray (coincident cameras or a "
                "point on the baseline); it cannot be triangulated")
        Xh = vt[:, -1, :]
        w = Xh[:, 3:4]
        if np.any(np.abs(w) < 1e-15 * np.abs(Xh).max(axis=1, keepdims=True)):
            raise DegenerateConfigurationError("pixels: a point triangulates to infinity (parallel rays)")
        return Xh[:, :3] / w
    u, s, vt = np.linalg.svd(A[:, :, :3], full_matrices=False)
    if np.any(s[:, -1] < 1e-15 * s[:, 0]):
        raise DegenerateConfigurationError("pixels: the rays of a point are parallel; it cannot be triangulated")
    coef = np.einsum("nij,ni->nj", u, -A[:, :, 3]) / s
    return np.einsum("nji,nj->ni", vt, coef)
