"""The linear camera model: DLT calibration (eq. 5) and decomposition of M.

Two formulations of eq. (5) are offered:

``"m34"``
    The paper's: fix ``m34 = 1`` and solve the 2N x 11 system by least squares.
``"normalized"``
    Hartley's normalised homogeneous DLT (Hartley & Zisserman, 2nd ed., Sec. 4.4
    and 7.1): translate and scale world and image points, take the right singular
    vector of the 2N x 12 system, undo the normalisation.

Both return a 3x4 matrix ``M`` whose sign makes the calibration points lie in
front of the camera (``Zc > 0``).  The paper's M keeps ``m34 = +-1``; the
normalised one is scaled so that ``|m3| = 1`` (then ``m3 . X + m34`` is the depth
in world units).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from .errors import DegenerateConfigurationError, IllConditionedError, InputError
from .numeric import eigh_stack, median_last_axis, solve_stack
from .validation import (as_matrix, as_points, check_duplicates, check_image_spread,
                         check_not_coplanar, check_same_length)

__all__ = ["fit_dlt", "dlt_design_matrix", "dlt_conditioning", "dlt_condition_numbers", "Decomposition",
           "decompose_projection", "normalize_projection", "skew_angle_deg", "left_handed", "refit_dlt",
           "hartley_transforms", "check_origin_depth", "DLTNormalEquations", "dlt_normal_equations",
           "inverse_conditions", "MIN_DLT_POINTS", "DLT_FORMULATIONS"]

MIN_DLT_POINTS = 6
#: ``"normalized"``: Hartley's normalised homogeneous DLT; ``"m34"``: the paper's eq. (5) with ``m34 = 1``.
DLT_FORMULATIONS = ("normalized", "m34")
#: Condition number of the normalised DLT system above which the fit is refused.
MAX_DLT_CONDITION = 1e10
#: The paper's m34 = 1 is refused when the world origin's depth is below this
#: fraction of the points' median depth.
MIN_ORIGIN_DEPTH = 1e-2


def dlt_design_matrix(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """The 2N x 12 homogeneous system ``A m = 0`` behind eq. (5).

    Row pairs are ``[X Y Z 1 0 0 0 0 -uX -uY -uZ -u]`` and
    ``[0 0 0 0 X Y Z 1 -vX -vY -vZ -v]``; eq. (5) is this system with the last
    column moved to the right-hand side after fixing ``m34 = 1``.
    """
    n = len(world)
    Xh = np.column_stack([world, np.ones(n)])
    A = np.zeros((2 * n, 12))
    A[0::2, 0:4] = Xh
    A[1::2, 4:8] = Xh
    A[0::2, 8:12] = -image[:, :1] * Xh
    A[1::2, 8:12] = -image[:, 1:2] * Xh
    return A


def _similarity(points: np.ndarray) -> np.ndarray:
    """Hartley normalisation of a point set ``(N, dim)``, or of each set of a stack ``(S, N, dim)``:
    centroid to the origin, mean distance sqrt(dim). Returns ``(dim + 1, dim + 1)`` (or ``(S, ...)``).

    Written with products rather than reductions along short axes: this runs
    several times per calibration, where numpy's per-call cost dominates.
    """
    n, dim = points.shape[-2:]
    centroid = np.ones(n) @ points / n
    d = points - centroid[..., None, :]
    s = np.sqrt(dim) * n / np.sqrt(np.einsum("...i,...i->...", d, d)).sum(axis=-1)
    T = np.zeros(points.shape[:-2] + (dim + 1, dim + 1))
    for k in range(dim):
        T[..., k, k] = s
    T[..., :dim, dim] = -s[..., None] * centroid
    T[..., dim, dim] = 1.0
    return T


def _similarity_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_similarity`'s transforms (a stack or one)."""
    dim = T.shape[-1] - 1
    s = T[..., 0, 0]
    inv = np.zeros(T.shape)
    for k in range(dim):
        inv[..., k, k] = 1.0 / s
    inv[..., :dim, dim] = -T[..., :dim, dim] / s[..., None]
    inv[..., dim, dim] = 1.0
    return inv


def hartley_transforms(world: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hartley's normalising similarities ``(Tw, Ti)`` of world points and pixels (H&Z Sec. 4.4)."""
    return _similarity(world), _similarity(image)


def dlt_conditioning(world: np.ndarray, image: np.ndarray, *, normalize_like=None) -> float:
    """Inverse condition of the normalised DLT: ``sigma_11 / sigma_1`` of its 2N x 12 system.

    Zero for a critical configuration (coplanar points, a plane plus a line...),
    where M is not determined; the larger, the better M is determined. The
    smallest singular value (``sigma_12``) is the fit residual and is excluded.

    ``normalize_like`` takes Hartley's normalisation from a reference set
    (typically all the calibration points) instead of from these points: its
    transforms ``(Tw, Ti)`` (:func:`hartley_transforms`). The conditioning is
    then judged at the scale of the reference, so that a tiny cluster of
    points (however well spread at its own scale) comes out ill-conditioned.
    """
    Tw, Ti = hartley_transforms(world, image) if normalize_like is None else normalize_like
    A = dlt_design_matrix(world @ Tw[:3, :3].T + Tw[:3, 3], image @ Ti[:2, :2].T + Ti[:2, 2])
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[-2] / s[0])


def dlt_condition_numbers(world, image) -> dict:
    """Condition numbers of the two formulations of eq. (5) for these points.

    ``"m34"``: the paper's 2N x 11 least-squares matrix in raw units (world mm, pixels);
    ``"normalized"``: Hartley's normalised 2N x 12 system, ``sigma_1 / sigma_11``
    (the 12th singular value is the residual, not a direction of the solution).
    """
    world = as_points(world, "world", 3, min_count=MIN_DLT_POINTS)
    image = as_points(image, "image", 2, min_count=MIN_DLT_POINTS)
    check_same_length(world=world, image=image)
    raw = np.linalg.cond(dlt_design_matrix(world, image)[:, :11])
    return {"m34": float(raw), "normalized": float(1.0 / dlt_conditioning(world, image))}


def _orient(M: np.ndarray, world: np.ndarray) -> np.ndarray:
    """Flip the sign of M (one ``(3, 4)`` or a stack) so that most points have positive depth ``m3 . X + m34``."""
    depth = M[..., 2:3, :3] @ world.T + M[..., 2:3, 3:]  # (..., 1, N)
    flip = np.sign(depth).sum(axis=(-2, -1)) < 0
    return np.where(flip[..., None, None], -M, M)


def fit_dlt(world, image, *, formulation: str = "normalized") -> np.ndarray:
    """Fit the linear projection matrix M of eq. (4) from 3-D/2-D correspondences.

    Parameters
    ----------
    world : array_like, shape (N, 3)
        World coordinates of the calibration points, not coplanar, N >= 6.
    image : array_like, shape (N, 2)
        Their pixel coordinates ``(u, v)``.
    formulation : {"normalized", "m34"}
        ``"m34"`` solves eq. (5) with ``m34 = 1`` by linear least squares (the
        paper's); ``"normalized"`` is Hartley's normalised homogeneous DLT.

    Returns
    -------
    M : ndarray, shape (3, 4)

    Raises
    ------
    DegenerateConfigurationError
        Fewer than 6 points, coplanar points or duplicated points.
    IllConditionedError
        The linear system is too ill-conditioned to determine M.
    InputError
        Wrong shapes or non-finite values.

    References
    ----------
    Guo, Jiang & Wu (2008), eq. (5); Hartley & Zisserman (2004), Sec. 4.4, 7.1.
    """
    if formulation not in DLT_FORMULATIONS:
        raise InputError(f"formulation: expected one of {DLT_FORMULATIONS}, got {formulation!r}")
    world = as_points(world, "world", 3, min_count=MIN_DLT_POINTS)
    image = as_points(image, "image", 2, min_count=MIN_DLT_POINTS)
    check_same_length(world=world, image=image)
    check_duplicates(world, "world")
    check_not_coplanar(world, "world")
    check_image_spread(image, "image")
    # Conditioning is judged on the normalised system whatever the method, so that
    # the refusal does not depend on the units of the caller's data.
    M_normalized = _normalized_dlt(world, image)
    if formulation == "normalized":
        return _orient(M_normalized, world)
    check_origin_depth(world, M_normalized)
    A = dlt_design_matrix(world, image)
    m, *_ = np.linalg.lstsq(A[:, :11], -A[:, 11], rcond=None)
    return _orient(np.append(m, 1.0).reshape(3, 4), world)  # the 11 unknowns of eq. (5) and m34 = 1


@dataclass(frozen=True, eq=False)
class DLTNormalEquations:
    """The normal matrices ``A^T A`` of eq. (5)'s homogeneous 2N x 12 system for one set of
    world points and a stack of S pixel sets, in Hartley's normalised coordinates.

    Built by :func:`dlt_normal_equations`. One matrix serves the conditioning
    test (:meth:`inverse_conditions`) and both formulations of the fit
    (:meth:`solve`), so a caller that needs several of them factorises nothing twice.

    Attributes
    ----------
    normal : ndarray (S, 12, 12)
    Tw : ndarray (4, 4)
        The world points' normalising similarity.
    Ti : ndarray (S, 3, 3)
        Each pixel set's.
    world : ndarray (N, 3)
        The world points (for the sign of M).
    """

    normal: np.ndarray
    Tw: np.ndarray
    Ti: np.ndarray
    world: np.ndarray

    @cached_property
    def _eigen(self):
        return eigh_stack(self.normal)  # once per object: the conditioning and the normalised fit share it

    def inverse_conditions(self) -> np.ndarray:
        """``sigma_11 / sigma_1`` of each set's normalised system, as :func:`dlt_conditioning`, shape (S,).

        The square root of the normal matrix's second-smallest to largest
        eigenvalue (the squares of the singular values). Its relative error is
        about ``eps / ratio**2``: 1e-10 at a ratio of 1e-3, ample for the
        thresholds it is compared with; below about 1e-8 it is only known to be tiny.
        """
        lam = self._eigen[0]
        return np.sqrt(np.maximum(lam[:, 1], 0.0) / lam[:, -1])

    def solve(self, formulation: str = "normalized") -> np.ndarray:
        """The S projection matrices ``(S, 3, 4)`` in the caller's coordinates, signed to put the points in front.

        ``"normalized"``: the smallest eigenvector, scaled to ``|m3| = 1``.
        ``"m34"``: the least squares with ``m34 = 1``, which in normalised
        coordinates is a linear constraint ``c . m = 1`` (every equation's
        residual scales by the same image factor, so the two problems have the
        same solution), ``m = N^-1 c / (c . N^-1 c)``.

        On exact data (no noise, a pinhole lens) the camera fits every equation,
        so ``N`` is singular: its null vector ``v`` is the camera, and the
        constrained minimum is ``v / (c . v)``, with no residual. LU solves a
        nearly singular ``N`` as inverse iteration does, towards that same
        ``v``; only a pivot that is exactly zero needs the null vector itself,
        which the eigendecomposition gives (every other matrix keeps the LU
        solution, bit for bit).
        """
        n_sets = len(self.normal)
        if formulation == "normalized":
            m = self._eigen[1][:, :, 0]
        else:
            c = np.zeros(12)
            c[8:12] = self.Tw[:, 3]  # m34 of the caller's M is m3 of the normalised one times Tw's last column
            y, singular = solve_stack(self.normal, c)
            if singular.any():
                y[singular] = self._eigen[1][singular, :, 0]
            m = y / (y @ c)[:, None]
        M = _similarity_inverse(self.Ti) @ m.reshape(n_sets, 3, 4) @ self.Tw
        if formulation == "normalized":
            M = M / np.linalg.norm(M[:, 2, :3], axis=1)[:, None, None]
        return _orient(M, self.world)


def inverse_conditions(*equations: DLTNormalEquations) -> list[np.ndarray]:
    """:meth:`DLTNormalEquations.inverse_conditions` of several sets of equations, from one
    eigendecomposition of all their matrices (which each then keeps for :meth:`~DLTNormalEquations.solve`)."""
    lam, vec = eigh_stack(np.concatenate([e.normal for e in equations]))
    start = 0
    for e in equations:
        stop = start + len(e.normal)
        e.__dict__["_eigen"] = (lam[start:stop], vec[start:stop])  # the cached_property's slot
        start = stop
    return [e.inverse_conditions() for e in equations]


def dlt_normal_equations(world: np.ndarray, images: np.ndarray, *, transforms=None) -> DLTNormalEquations:
    """The :class:`DLTNormalEquations` of the world points ``(N, 3)`` and a stack of pixel sets ``(S, N, 2)``.

    ``transforms = (Tw, Ti)`` (:func:`hartley_transforms` of a reference set)
    normalises with those instead of each set's own; either may be None (the
    points' own: ``(Tw, None)`` reuses a world transform computed before). The inputs are not checked:
    this serves callers inside the package that checked them at their entry.
    The matrix is assembled by blocks, with no design matrix formed: with
    ``G(w) = sum_i w_i Xh_i Xh_i^T``,
    ``N = [[G(1), 0, -G(u)], [0, G(1), -G(v)], [-G(u), -G(v), G(u^2 + v^2)]]``,
    every ``G`` of the stack from one matrix product, and placed by another.
    """
    images = np.asarray(images, dtype=float)
    n_sets, n = images.shape[:2]
    Tw, Ti = (None, None) if transforms is None else transforms
    Tw = _similarity(world) if Tw is None else Tw
    Ti = _similarity(images) if Ti is None else np.broadcast_to(Ti, (n_sets, 3, 3))
    Xh = np.ones((n, 4))
    Xh[:, :3] = world * Tw[0, 0] + Tw[:3, 3]
    im = images * Ti[:, 0, 0, None, None] + Ti[:, None, :2, 2]
    weights = np.ones((n_sets, 4, n))
    weights[:, 1:3] = np.swapaxes(im, 1, 2)
    weights[:, 3] = np.einsum("kni,kni->kn", im, im)
    G = (weights.reshape(4 * n_sets, n) @ np.einsum("ni,nj->nij", Xh, Xh).reshape(n, 16)).reshape(n_sets, 64)
    return DLTNormalEquations((G @ _BLOCKS).reshape(n_sets, 12, 12), Tw, Ti, world)


def _block_placement() -> np.ndarray:
    """The 64 x 144 matrix of zeros and +-1 that places ``G(1), G(u), G(v), G(u^2 + v^2)`` (flattened)
    into N's blocks (:func:`dlt_normal_equations`): one exact matrix product instead of seven copies."""
    placement = np.zeros((4, 4, 4, 12, 12))
    for i in range(4):
        for j in range(4):
            placement[0, i, j, i, j] = placement[0, i, j, 4 + i, 4 + j] = 1.0
            placement[1, i, j, i, 8 + j] = placement[1, i, j, 8 + i, j] = -1.0
            placement[2, i, j, 4 + i, 8 + j] = placement[2, i, j, 8 + i, 4 + j] = -1.0
            placement[3, i, j, 8 + i, 8 + j] = 1.0
    return placement.reshape(64, 144)


_BLOCKS = _block_placement()


def refit_dlt(world: np.ndarray, images: np.ndarray, *, formulation: str = "normalized",
              world_transform: np.ndarray | None = None) -> np.ndarray:
    """The DLT of the same world points for a stack of pixel sets: ``(S, 3, 4)`` from ``images (S, N, 2)``.

    For the refits of the paper's method (eq. 8): the world points were
    checked by the fit at the method's entry and the pixels only moved by the
    correction, so nothing is checked again. Both formulations are solved in
    Hartley's normalised coordinates through the 12x12 normal matrices of the
    stack, in one batch (:func:`dlt_normal_equations`, :meth:`DLTNormalEquations.solve`);
    ``world_transform`` is the world points' normalising similarity if the caller has it.
    """
    return dlt_normal_equations(world, images, transforms=(world_transform, None)).solve(formulation)


def _normalized_dlt(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Hartley's normalised DLT, scaled to ``|m3| = 1``; refuses a null space of dimension > 1."""
    Tw, Ti = _similarity(world), _similarity(image)
    A = dlt_design_matrix(world @ Tw[:3, :3].T + Tw[:3, 3], image @ Ti[:2, :2].T + Ti[:2, 2])
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    if s[-2] <= s[0] / MAX_DLT_CONDITION:
        raise IllConditionedError(
            "world/image: the DLT system has a null space of dimension > 1 (condition "
            f"{s[0] / max(s[-2], 1e-300):.2e}); the points do not determine M"
        )
    M = np.linalg.inv(Ti) @ vt[-1].reshape(3, 4) @ Tw
    return M / np.linalg.norm(M[2, :3])


def check_origin_depth(world: np.ndarray, M: np.ndarray) -> None:
    """Fixing m34 = 1 presumes that the world origin is well in front of (or behind)
    the camera: m34 is its depth. Near the camera's focal plane the constraint is
    ill-posed and the least squares silently fails."""
    depth = world @ M[2, :3] + M[2, 3]
    if abs(M[2, 3]) < MIN_ORIGIN_DEPTH * median_last_axis(np.abs(depth)):
        raise IllConditionedError(
            f"world: the world origin lies near the camera's focal plane (its depth "
            f"{M[2, 3]:.3g} against a median point depth of {np.median(np.abs(depth)):.3g}); "
            "fixing m34 = 1 (eq. 5) is ill-posed: move the world origin or use formulation='normalized'")


def left_handed(world, image) -> bool:
    """True if the world frame is left-handed relative to the image.

    For a camera with positive focal lengths (u to the right, v down, the
    scene in front), ``M = K [R | t]`` with ``det K > 0`` and ``det R = +1``,
    so the left 3x3 block of the normalised DLT, signed to put the points in
    front, has a positive determinant. A negative one means no proper rotation
    maps these world axes to the camera's: the world frame is a mirror image.
    """
    M = fit_dlt(world, image)
    return bool(np.linalg.det(M[:, :3]) < 0)


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Intrinsics and extrinsics of a projection matrix, ``M ~ K [R | t]``."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    scale: float  # M = scale * K [R | t]

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def skew(self) -> float:
        return float(self.K[0, 1])

    @property
    def center(self) -> np.ndarray:
        return -self.R.T @ self.t

    def recompose(self) -> np.ndarray:
        return self.scale * self.K @ np.column_stack([self.R, self.t])


def normalize_projection(M) -> np.ndarray:
    """Scale M so that ``|m3| = 1`` and ``det(M[:, :3]) > 0`` (the proper sign); M may be a stack ``(S, 3, 4)``."""
    M = np.asarray(M, dtype=float) if np.ndim(M) == 3 else as_matrix(M, "M", (3, 4))
    if M.shape[-2:] != (3, 4) or not np.isfinite(M).all():
        raise InputError(f"M: expected finite matrices of shape (3, 4) or (S, 3, 4), got shape {M.shape}")
    # (one matrix: the norm's own summation, as before, so that printed round-off does not move)
    n3 = np.linalg.norm(M[2, :3]) if M.ndim == 2 else np.linalg.norm(M[:, 2, :3], axis=1)
    if not (n3 >= 1e-300).all():
        raise DegenerateConfigurationError("M: the first three entries of its third row are zero")
    M = M / n3[..., None, None]
    return np.where((np.linalg.det(M[..., :3]) < 0)[..., None, None], -M, M)


def decompose_projection(M, *, method: str = "closed_form") -> Decomposition:
    """Split M into ``K``, ``R`` (proper rotation) and ``t``.

    Parameters
    ----------
    M : array_like, shape (3, 4)
    method : {"closed_form", "rq"}
        ``"closed_form"`` is the textbook formula the paper cites (Ma & Zhang
        1998, its ref. [9]), which assumes zero skew:
        ``rho = 1/|m3|``, ``r3 = rho m3``, ``u0 = rho^2 m1.m3``, ``v0 = rho^2 m2.m3``,
        ``alpha_x = rho^2 |m1 x m3|``, ``alpha_y = rho^2 |m2 x m3|``,
        ``r1 = rho (m1 - u0 m3)/alpha_x``, ``r2 = rho (m2 - v0 m3)/alpha_y``,
        ``tz = rho m34``, ``tx = rho (m14 - u0 m34)/alpha_x``,
        ``ty = rho (m24 - v0 m34)/alpha_y``. The resulting R is orthonormal only
        if M is exactly a zero-skew camera; it is returned as computed (the audit
        of the paper's printed M needs that), use ``"rq"`` for a guaranteed rotation.
        ``"rq"`` is the RQ decomposition of ``M[:, :3]`` (Hartley & Zisserman
        Sec. 6.2.4), with signs fixed so that ``diag(K) > 0`` and ``det R = 1``;
        K may then carry a skew.

    The sign of M is chosen so that ``det(M[:, :3]) > 0``, which for a camera with
    positive focal lengths puts the scene in front of it.
    """
    M = as_matrix(M, "M", (3, 4))
    det = np.linalg.det(M[:, :3])
    if abs(det) < 1e-12 * np.linalg.norm(M[:, :3]) ** 3:
        raise DegenerateConfigurationError("M: its left 3x3 block is singular; not a finite camera")
    sign = 1.0 if det > 0 else -1.0
    Ms = sign * M
    if method == "closed_form":
        m1, m2, m3 = Ms[0, :3], Ms[1, :3], Ms[2, :3]
        rho = 1.0 / np.linalg.norm(m3)
        u0 = rho**2 * m1 @ m3
        v0 = rho**2 * m2 @ m3
        ax = rho**2 * np.linalg.norm(np.cross(m1, m3))
        ay = rho**2 * np.linalg.norm(np.cross(m2, m3))
        R = np.vstack([rho * (m1 - u0 * m3) / ax, rho * (m2 - v0 * m3) / ay, rho * m3])
        t = np.array([rho * (Ms[0, 3] - u0 * Ms[2, 3]) / ax,
                      rho * (Ms[1, 3] - v0 * Ms[2, 3]) / ay,
                      rho * Ms[2, 3]])
        K = np.array([[ax, 0.0, u0], [0.0, ay, v0], [0.0, 0.0, 1.0]])
        return Decomposition(K=K, R=R, t=t, scale=sign / rho)
    if method == "rq":
        K, R = scipy.linalg.rq(Ms[:, :3])
        D = np.diag(np.sign(np.diag(K)))
        K, R = K @ D, D @ R  # D = D^-1
        if np.linalg.det(R) < 0:  # cannot happen with det(Ms[:, :3]) > 0 and diag(K) > 0
            raise DegenerateConfigurationError("M: RQ gave an improper rotation")
        scale = K[2, 2]
        K = K / scale
        t = np.linalg.solve(K, Ms[:, 3] / scale)
        return Decomposition(K=K, R=R, t=t, scale=sign * scale)
    raise InputError(f"method: expected 'closed_form' or 'rq', got {method!r}")


def skew_angle_deg(K) -> float:
    """How far the pixel axes of ``K`` are from perpendicular, in degrees: ``atan(K[0, 1] / K[0, 0])``.

    With ``K = [[a, -a cot(theta), u0], [0, b / sin(theta), v0], [0, 0, 1]]``
    (Hartley & Zisserman eq. 6.10), the axes meet at ``theta = 90 deg + atan(s / a)``.
    A DLT fitted to a real camera has a clear skew where the sensor is tilted
    (a Scheimpflug adapter) or the camera looks through a window: the pinhole
    camera with perpendicular axes that every lens model assumes cannot
    represent that.
    """
    K = as_matrix(K, "K", (3, 3))
    return float(np.degrees(np.arctan2(K[0, 1], K[0, 0])))
