"""Linear multi-view triangulation (eq. 9, stacked over cameras), by its normal equations.

Eliminating each camera's depth ``Zc`` from its projection of eq. (9) leaves,
per camera and point, the two linear equations ``a . Xh = 0`` and ``b . Xh = 0``
with ``a = u m3 - m1``, ``b = v m3 - m2`` and ``Xh = (X, Y, Z, 1)``. Stacked
over the cameras that see the point they form ``A Xh = 0``, whose least-squares
solution depends on ``A`` only through the symmetric 4x4 normal matrix
``N = A^T A``: a sum of one term ``a a^T + b b^T`` per camera
(:func:`camera_normal_terms`).

That is what makes the order sweep cheap: each camera's terms are computed once
per order pair and summed for every combination, and every combination and
point is solved at once in closed form, with no per-point LAPACK call. A
normal matrix is kept as its 10 distinct entries (:data:`PACKED`), each a
contiguous array over the batch.
"""

from __future__ import annotations

import numpy as np

from .errors import DegenerateConfigurationError, InputError
from .linear import normalize_projection
from .validation import as_matrix

__all__ = ["triangulate", "point_depths", "ray_conditioning_ok", "camera_normal_terms", "solve_normal_terms", "PACKED", "TRIANGULATION_METHODS", "CHUNK",
           "MIN_RAY_CONDITIONING"]

TRIANGULATION_METHODS = ("homogeneous", "inhomogeneous")
#: The distinct entries ``(i, j)`` of a symmetric 4x4 normal matrix, in the order they are packed.
PACKED = ((0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (3, 3))
#: Smallest ``det(N3) / (trace(N3) / 3)^3`` (about the ratio of the extreme eigenvalues of
#: N's 3x3 block, the squared ratio of the singular values of A's first three columns)
#: before a point is refused as seen along a single ray.
MIN_RAY_CONDITIONING = 1e-12
#: Most iterations of the homogeneous solution, and the relative step after which one more
#: would change it by less than machine precision (the convergence is quadratic).
MAX_ITERATIONS, QUADRATIC_STOP = 10, 1e-7


def camera_normal_terms(M, pixels) -> np.ndarray:
    """One camera's terms of the normal matrices of eq. (9), packed: shape ``(10, ...)``.

    ``a a^T + b b^T`` with ``a = u m3 - m1``, ``b = v m3 - m2`` (entries in the
    order of :data:`PACKED`) and M scaled to ``|m3| = 1``
    (:func:`~stereocal.linear.normalize_projection`), so that an equation's
    residual is the point's depth times its pixel error, in every camera alike,
    whatever scale the calibration returned M in. ``pixels`` has shape
    ``(..., N, 2)``; zero where the camera does not see the point (NaN pixels).
    ``M`` may be a stack ``(S, 3, 4)`` (one camera calibrated S ways, the
    sweep's order pairs) with ``pixels`` of shape ``(S, N, 2)``: the result is
    then ``(10, S, N)``.
    """
    M = normalize_projection(M)
    uv = np.asarray(pixels, dtype=float)
    seen = ~np.isnan(uv[..., 0])
    every = bool(seen.all())
    u, v = (uv[..., 0], uv[..., 1]) if every else (np.where(seen, uv[..., 0], 0.0), np.where(seen, uv[..., 1], 0.0))
    m = M[..., None, :, :] if M.ndim == 3 else M  # broadcast over the points
    a = [u * m[..., 2, k] - m[..., 0, k] for k in range(4)]
    b = [v * m[..., 2, k] - m[..., 1, k] for k in range(4)]
    terms = np.empty((len(PACKED),) + u.shape)
    for k, (i, j) in enumerate(PACKED):
        np.add(a[i] * a[j], b[i] * b[j], out=terms[k])
    if not every:
        terms[:, ~seen] = 0.0
    return terms


class _Shifted3:
    """``(N3 - lambda I) x = -n4`` for packed symmetric matrices ``N = [[N3, n4], [n4^T, n9]]``,
    by the adjugate, for any shift.

    ``adj(N3 - lambda I) = adj(N3) - lambda (tr(N3) I - N3) + lambda^2 I`` and
    ``det(N3 - lambda I) = det(N3) - lambda m + lambda^2 tr(N3) - lambda^3``
    (``m`` the sum of the principal 2x2 minors). With ``p = adj(N3) n4`` and
    ``q = tr(N3) n4 - N3 n4`` computed once, a shifted solve is
    ``x = -(p - lambda (q - lambda n4)) / det(N3 - lambda I)``: a dozen
    vectorised products, no per-matrix LAPACK call.
    """

    def __init__(self, n):
        n00, n01, n02, r0, n11, n12, r1, n22, r2, _ = n
        self.rhs = (r0, r1, r2)
        A, D, F = n11 * n22 - n12 * n12, n00 * n22 - n02 * n02, n00 * n11 - n01 * n01
        B, C, E = n02 * n12 - n01 * n22, n01 * n12 - n02 * n11, n01 * n02 - n00 * n12
        self.det = n00 * A + n01 * B + n02 * C
        self.minors, self.trace = A + D + F, n00 + n11 + n22
        self.p = (A * r0 + B * r1 + C * r2, B * r0 + D * r1 + E * r2, C * r0 + E * r1 + F * r2)
        self.q = ((n11 + n22) * r0 - n01 * r1 - n02 * r2, (n00 + n22) * r1 - n01 * r0 - n12 * r2,
                  (n00 + n11) * r2 - n02 * r0 - n12 * r1)

    def solve(self, shift=None):
        """``(x, det)``; ``shift`` None is the unshifted solve."""
        if shift is None:
            inv = -1.0 / self.det
            return tuple(p * inv for p in self.p), self.det
        det = ((self.trace - shift) * shift - self.minors) * shift + self.det
        inv = -1.0 / det
        return tuple((p - shift * (q - shift * r)) * inv for p, q, r in zip(self.p, self.q, self.rhs)), det

    def take(self, index) -> "_Shifted3":
        """The same systems for the points ``index`` only."""
        out = object.__new__(_Shifted3)
        out.det, out.minors, out.trace = self.det[index], self.minors[index], self.trace[index]
        out.p, out.q, out.rhs = (tuple(c[index] for c in v) for v in (self.p, self.q, self.rhs))
        return out


def _rayleigh(n4, n9, x, shift) -> np.ndarray:
    """``Xh^T N Xh / |Xh|^2`` for ``Xh = (x, 1)``, the point's squared residual, where ``x`` solves
    ``(N3 - shift I) x = -n4``: then ``x^T N3 x = shift |x|^2 - n4 . x``, and the quadratic form
    needs no product with N3 (``n4``: the entries ``N[:3, 3]``, ``n9 = N[3, 3]``)."""
    x0, x1, x2 = x
    norm2 = x0 * x0 + x1 * x1 + x2 * x2
    return (n4[0] * x0 + n4[1] * x1 + n4[2] * x2 + shift * norm2 + n9) / (1.0 + norm2)


def solve_normal_terms(n, *, method: str = "inhomogeneous", coordinates_first: bool = False) -> np.ndarray:
    """Least-squares points ``(..., 3)`` from packed normal matrices ``(10, ...)``
    (``coordinates_first=True``: ``(3, ...)``, each coordinate contiguous, as the solve computes them).

    ``"inhomogeneous"`` fixes the fourth coordinate to 1 and solves the 3x3
    system ``N3 X = -n4``, as the paper words eq. (9). ``"homogeneous"`` takes
    the unit vector ``Xh`` minimising ``|A Xh|``: the eigenvector of N with the
    smallest eigenvalue ``lambda`` (what the right singular vector of A gives,
    Hartley & Zisserman Sec. 12.2, and ``cv2.triangulatePoints`` for two
    views). Its first three rows read ``(N3 - lambda I) X = -n4``: ``X``
    follows from a shifted 3x3 solve given ``lambda``, and ``lambda`` is the
    Rayleigh quotient of ``(X, 1)``; alternating the two from the
    inhomogeneous solution converges to machine precision in a few steps.

    The inhomogeneous solution is the default: with every M scaled to ``|m3| = 1`` each residual is the
    point's depth times its pixel error, so it does not depend on the world frame (a rotation, a
    translation, a change of unit moves the solution with the frame), nor on which other cameras the rig
    has. The homogeneous one does: its unit norm weighs ``X`` against the fourth coordinate, so it moves
    with the world origin (by 0.0003 to 0.9 mm on the study's rig, whose origin sits at the target, and by
    far more for survey coordinates far from the origin).

    Raises
    ------
    DegenerateConfigurationError
        A point's rays coincide (coincident cameras, a point on the baseline:
        ``N3`` singular, :data:`MIN_RAY_CONDITIONING`) or meet at infinity.
    """
    if method not in TRIANGULATION_METHODS:
        raise InputError(f"method: expected one of {TRIANGULATION_METHODS}, got {method!r}")
    n = np.asarray(n, dtype=float)
    flat = np.ascontiguousarray(n.reshape(10, -1))  # each entry's row contiguous, in every chunk too
    # In chunks that stay in the processor's cache: the solve is a few dozen
    # element-wise products, bound by memory traffic on large batches.
    X = np.empty((3, flat.shape[1]))
    for k in range(0, flat.shape[1], CHUNK):
        _solve_chunk(flat[:, k:k + CHUNK], method, X[:, k:k + CHUNK])
    X = X.reshape((3,) + n.shape[1:])
    return X if coordinates_first else np.ascontiguousarray(np.moveaxis(X, 0, -1))


#: Points solved together by :func:`solve_normal_terms` (a few hundred kB of work arrays).
CHUNK = 8192


def _solve_chunk(n: np.ndarray, method: str, out: np.ndarray) -> None:
    """Solve one chunk of packed matrices ``(10, c)`` into ``out`` ``(3, c)``."""
    system = _Shifted3(n)
    with np.errstate(divide="ignore", invalid="ignore"):  # a singular block is refused just below
        x, det = system.solve()
    scale = system.trace / 3.0
    if np.any(~(det > MIN_RAY_CONDITIONING * scale**3)):
        raise DegenerateConfigurationError(
            "Ms/pixels: the cameras see a point along the same ray (coincident cameras or a point on the "
            "baseline); it cannot be triangulated")
    if method == "homogeneous":
        x = _homogeneous(n, system, x, det, scale)
    for c in range(3):
        out[c] = x[c]
    if not np.isfinite(out).all():
        raise DegenerateConfigurationError("pixels: a point triangulates to infinity (parallel rays)")


def _homogeneous(n: np.ndarray, system: _Shifted3, x, det, scale):
    """The shifted-solve iteration of :func:`solve_normal_terms`, with an exact fallback.

    Each point iterates until its own step is below ``QUADRATIC_STOP`` of the
    chunk's scale (its largest coordinate); once most have stopped, the others
    go on alone. Its fixed point is the smallest eigenvalue's eigenvector when that
    eigenvalue is well below the next one, which interlacing bounds from below
    by the smallest eigenvalue of N3, itself at least ``4 det(N3) / trace(N3)^2``.
    Points for which the converged residual is not far below that bound, or
    that did not converge (rays that do not meet: grossly wrong pixels), are
    solved exactly, by an eigendecomposition of their 4x4 matrices.
    """
    size = max(float(np.abs(c).max()) for c in x)  # the scale of the chunk's points, for the stopping test
    n4, n9 = (n[3], n[6], n[8]), n[9]
    at = None  # the points still iterating (None: all of them)
    sub_n4, sub_n9, sub_system, sub_x, sub_shift = n4, n9, system, x, 0.0
    for iteration in range(MAX_ITERATIONS):
        sub_shift = _rayleigh(sub_n4, sub_n9, sub_x, sub_shift)
        new, _ = sub_system.solve(sub_shift)
        if iteration == 0:  # the first step is the inhomogeneous start's error, not tested (at worst one more step)
            sub_x = new
            continue
        sub_step = np.maximum(np.maximum(np.abs(new[0] - sub_x[0]), np.abs(new[1] - sub_x[1])),
                              np.abs(new[2] - sub_x[2]))
        if at is None:
            x, shift, step = list(new), sub_shift, sub_step
        else:
            for c in range(3):
                x[c][at] = new[c]
            shift[at], step[at] = sub_shift, sub_step
        # convergence is quadratic: after a step of 1e-7 the error is far below 1e-12
        going = sub_step > QUADRATIC_STOP * size
        n_going = int(np.count_nonzero(going))
        if not n_going:
            break
        if 2 * n_going <= len(going):  # most have converged: iterate on the others only
            keep = np.flatnonzero(going)
            at = keep if at is None else at[keep]
            sub_n4, sub_n9 = tuple(c[at] for c in n4), n9[at]
            sub_system, sub_x, sub_shift = system.take(at), [c[at] for c in x], shift[at]
        else:
            sub_x = new
    # The residual of the last x is its shift to second order in the last step: no need to recompute it.
    bad = (step > QUADRATIC_STOP * size) | ~(shift <= 0.01 * 4.0 * det / (3.0 * scale) ** 2)
    if bad.any():
        N = np.empty((int(bad.sum()), 4, 4))
        for k, (i, j) in enumerate(PACKED):
            N[:, i, j] = N[:, j, i] = n[k][bad]
        v = np.linalg.eigh(N)[1][:, :, 0]
        x = tuple(np.where(bad, 0.0, c) for c in x)
        for c in range(3):
            x[c][bad] = v[:, c] / v[:, 3]
    return x


def ray_conditioning_ok(terms: np.ndarray) -> np.ndarray:
    """Which packed normal matrices ``(10, N)`` have rays that meet at one point (the test of
    :func:`solve_normal_terms`, ``det(N3) > MIN_RAY_CONDITIONING (trace(N3) / 3)^3``)."""
    system = _Shifted3(np.ascontiguousarray(terms))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        det = system.det
        return det > MIN_RAY_CONDITIONING * (system.trace / 3.0) ** 3


def triangulate(Ms, pixels, *, method: str = "inhomogeneous", degenerate: str = "raise") -> np.ndarray:
    """Reconstruct 3-D points from their pixels in two or more cameras (eq. 9).

    Parameters
    ----------
    Ms : sequence of array_like, shape (3, 4)
        Projection matrices of the C cameras.
    pixels : sequence of array_like, shape (N, 2)
        Each camera's pixels of the N points (already corrected for any lens
        model); NaN pixels mean the camera does not see that point.
    method : {"homogeneous", "inhomogeneous"}
        See :func:`solve_normal_terms`.

    Returns
    -------
    ndarray, shape (N, 3)
        NaN for the points fewer than two cameras see.

    degenerate : {"raise", "nan"}
        What to do with a point whose rays coincide or meet at infinity:
        refuse the whole batch, or give that point NaN (the others still count).

    Raises
    ------
    DegenerateConfigurationError
        A point's rays coincide or are parallel (``degenerate="raise"``).
    """
    if degenerate not in ("raise", "nan"):
        raise InputError(f"degenerate: expected 'raise' or 'nan', got {degenerate!r}")
    if method not in TRIANGULATION_METHODS:
        raise InputError(f"method: expected one of {TRIANGULATION_METHODS}, got {method!r}")
    if len(Ms) < 2:
        raise InputError(f"Ms: triangulation needs at least two cameras, got {len(Ms)}")
    if len(Ms) != len(pixels):
        raise InputError(f"pixels: {len(pixels)} pixel arrays for {len(Ms)} projection matrices")
    Ms = [as_matrix(M, f"Ms[{c}]", (3, 4)) for c, M in enumerate(Ms)]
    pixels = [np.asarray(p, dtype=float) for p in pixels]
    n = len(pixels[0])
    for c, p in enumerate(pixels):
        if p.shape != (n, 2):
            raise InputError(f"pixels[{c}]: expected shape ({n}, 2), got {p.shape}")
        if np.isinf(p).any():
            raise InputError(f"pixels[{c}]: contains infinite values")
    ok = np.flatnonzero(sum((~np.isnan(p[:, 0])).astype(int) for p in pixels) >= 2)
    out = np.full((n, 3), np.nan)
    if len(ok):
        terms = sum(camera_normal_terms(M, p[ok]) for M, p in zip(Ms, pixels))
        if degenerate == "nan":
            good = ray_conditioning_ok(terms)
            ok, terms = ok[good], terms[:, good]
        if len(ok):
            out[ok] = solve_normal_terms(terms, method=method)
    if degenerate == "nan":
        out[~np.isfinite(out).all(axis=1)] = np.nan
    return out


def point_depths(M, world) -> np.ndarray:
    """The depth of world points in front of a camera ``M`` (negative behind it), world units.

    Hartley & Zisserman (2003), eq. (6.15): for ``M = [M3 | m4]`` with third
    row ``m3`` of its left block, ``depth(X) = sign(det M3) w / ||m3||`` where
    ``w`` is the third coordinate of ``M (X, 1)``. It holds for any scale and
    sign of ``M``, so for every camera model that has one (the linear model,
    the paper's refitted ``M``, Tsai's and OpenCV's ``K [R | t]``, a mirrored
    frame's). NaN rows give NaN.
    """
    M = as_matrix(M, "M", (3, 4))
    world = np.asarray(world, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        w = world @ M[2, :3] + M[2, 3]
        return np.sign(np.linalg.det(M[:, :3])) * w / np.linalg.norm(M[2, :3])
