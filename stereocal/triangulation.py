"""Linear two-view triangulation (eq. 9)."""

from __future__ import annotations

import numpy as np

from .errors import DegenerateConfigurationError
from .linear import normalize_projection
from .validation import as_matrix, as_points, check_same_length

__all__ = ["triangulate"]


def triangulate(M_left, M_right, uv_left, uv_right, *, method: str = "homogeneous") -> np.ndarray:
    """Reconstruct 3-D points seen by two cameras (eq. 9).

    Eliminating ``Zc1`` and ``Zc2`` from the two projections of eq. (9) leaves,
    per point, the four linear equations ``u m3 - m1``, ``v m3 - m2`` (one pair
    per camera) in ``(X, Y, Z, 1)``.

    Parameters
    ----------
    M_left, M_right : array_like, shape (3, 4)
        Projection matrices of the two cameras.
    uv_left, uv_right : array_like, shape (N, 2)
        Corresponding pixels (already corrected for any lens model).
    method : {"homogeneous", "inhomogeneous"}
        ``"homogeneous"`` takes the right singular vector of the 4x4 system
        (Hartley & Zisserman Sec. 12.2, what ``cv2.triangulatePoints`` does);
        ``"inhomogeneous"`` fixes the fourth coordinate to 1 and solves the
        overdetermined 4x3 system in least squares, by SVD, as the paper words it.

    Each M is first scaled to ``|m3| = 1`` (:func:`~stereocal.linear.normalize_projection`),
    so that an equation's residual is the point's depth times its pixel error
    in both cameras alike, whatever scale the calibration returned M in (the
    paper's ``m34 = 1`` scales each camera differently).

    Returns
    -------
    ndarray, shape (N, 3)

    Notes
    -----
    Vectorised over points: one batched SVD, no Python loop per point.
    """
    Ml = normalize_projection(as_matrix(M_left, "M_left", (3, 4)))
    Mr = normalize_projection(as_matrix(M_right, "M_right", (3, 4)))
    uv_left = as_points(uv_left, "uv_left", 2)
    uv_right = as_points(uv_right, "uv_right", 2)
    n = check_same_length(uv_left=uv_left, uv_right=uv_right)
    A = np.empty((n, 4, 4))
    A[:, 0] = uv_left[:, :1] * Ml[2] - Ml[0]
    A[:, 1] = uv_left[:, 1:] * Ml[2] - Ml[1]
    A[:, 2] = uv_right[:, :1] * Mr[2] - Mr[0]
    A[:, 3] = uv_right[:, 1:] * Mr[2] - Mr[1]
    if method == "homogeneous":
        _, s, vt = np.linalg.svd(A)
        if np.any(s[:, -2] < 1e-12 * s[:, 0]):
            raise DegenerateConfigurationError(
                "M_left/M_right: the two cameras see a point along the same ray (coincident "
                "cameras or a point on the baseline); it cannot be triangulated")
        Xh = vt[:, -1, :]
        w = Xh[:, 3:4]
        if np.any(np.abs(w) < 1e-15 * np.abs(Xh).max(axis=1, keepdims=True)):
            raise DegenerateConfigurationError(
                "uv_left/uv_right: a point triangulates to infinity (parallel rays)"
            )
        return Xh[:, :3] / w
    if method == "inhomogeneous":
        u, s, vt = np.linalg.svd(A[:, :, :3], full_matrices=False)
        if np.any(s[:, -1] < 1e-15 * s[:, 0]):
            raise DegenerateConfigurationError(
                "uv_left/uv_right: the rays of a point are parallel; it cannot be triangulated"
            )
        rhs = -A[:, :, 3]
        coef = np.einsum("nij,ni->nj", u, rhs) / s
        return np.einsum("nji,nj->ni", vt, coef)
    raise ValueError(f"method: expected 'homogeneous' or 'inhomogeneous', got {method!r}")
