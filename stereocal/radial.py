"""Step 1 from every point: Tsai's radial alignment constraint in linear form.

The paper's step 1 (Section 4) fits the DLT of eq. (5) to the ~21 points nearest
the image centre, where distortion is small, and every later step trusts that
camera; with so few points its camera centre is tens of millimetres off
(notebook 06). This module gives a first step that uses *every* calibration
point and stays linear, after Tsai (1987, the radial alignment constraint) in
the homogeneous form of Hartley & Kang (2007, Sec. 3).

Let ``e = (e_u, e_v)`` be the centre of distortion and ``p1, p2, p3`` the rows of
M (eq. 4). A lens that moves each image point along the ray from ``e`` (any
radial distortion about ``e``, even one with a different factor along u and v)
keeps the *direction* of ``(u - e_u, v - e_v)``, so the ideal pixel of eq. (4)
and the observed one are parallel about ``e``. With ``p1' = p1 - e_u p3`` and
``p2' = p2 - e_v p3`` (the rows of M with the pixel origin moved to ``e``),

    (v - e_v) p1'.X - (u - e_u) p2'.X = 0                                   (R1)

for every world point ``X`` (homogeneous): 8 unknowns up to scale, one equation
per point, solved homogeneously (the smallest right singular vector). The
distortion's size drops out of (R1), so no lens of that kind biases it; what
does bias it is what turns a point *across* the ray: decentring (tangential)
terms, and an ``e`` that is not where the lens is centred.

(R1) leaves ``p3``. The ideal offset from ``e`` is ``(p1'.X, p2'.X) / (p3.X)``
and the observed one ``d = (u - e_u, v - e_v)``; modelling the lens as a factor
``g(x, y) = 1 + c . m(x, y)`` of the centred, scaled observed pixel ``(x, y) = d / s``
with the even terms ``m = (x^2, y^2, x^4, x^2 y^2, y^4)``,

    d g(x, y) (p3.X) = (p1'.X, p2'.X)                                       (R2)

is bilinear in ``p3`` and ``c``; taking the products ``w_k = c_k p3`` as unknowns of
their own makes it linear: 24 unknowns ``(p3, w_1..w_5)``, two equations per point,
by linear least squares. Four lens factors are tried (:data:`FACTOR_FAMILIES`: the five terms,
the isotropic ``r^2, r^4``, ``r^2``, none), each where the points determine it, and the one
whose leave-one-point-out prediction error of (R2) (PRESS, from the hat matrix: no refit) is
smallest by a margin (:data:`PRESS_MARGIN`, richest first) is kept: with 26 points on two planes
the five terms fit the points and nothing else. Then ``M = [p1' + e_u p3; p2' + e_v p3; p3]``. The paper's
steps 2-3 (eqs. 6-8) follow from that camera unchanged (:mod:`.correction`,
``PaperOptions(first_step="radial")``).

Both systems are solved in a well-conditioned frame: the world points by
Hartley's similarity (centroid at the origin, mean distance sqrt 3) and the
pixels centred on ``e`` and divided by their RMS distance from it, then mapped
back, so the camera does not depend on where the world origin lies or on the
world's unit.

``e`` is the image centre unless given, as Tsai fixes it. :func:`estimate_centre`
estimates it from the lifted form of (R1) with ``e`` unknown (12 unknowns,
Hartley & Kang 2007, eq. 6), but only where the data determine it: without
distortion every ``e`` satisfies (R1), which shows as a null space of dimension 3
instead of 1, so the estimate is used only when the second smallest singular
value of that system is at least :data:`CENTRE_DETERMINED` times the smallest.

References
----------
R. Y. Tsai, "A versatile camera calibration technique for high-accuracy 3D machine vision metrology
using off-the-shelf TV cameras and lenses", IEEE J. Robotics and Automation 3(4), 1987, 323-344.
R. Hartley and S. B. Kang, "Parameter-free radial distortion correction with center of distortion
estimation", IEEE TPAMI 29(8), 2007, 1309-1321.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .errors import DegenerateConfigurationError, IllConditionedError
from .linear import hartley_transforms
from .validation import as_points, check_duplicates, check_not_coplanar, check_same_length

__all__ = ["RadialFit", "fit_radial_alignment", "radial_jacobian", "estimate_centre", "alignment_system",
           "MIN_RADIAL_POINTS", "FACTOR_TERMS", "FACTOR_FAMILIES", "PRESS_MARGIN", "CENTRE_DETERMINED", "MAX_RADIAL_CONDITION"]

#: Unknowns of (R2) are 24 (p3 and five products): at least 12 points, two equations each.
MIN_RADIAL_POINTS = 12
#: Exponents ``(i, j)`` of ``x^i y^j`` in the lens factor ``g = 1 + sum c_k x^i y^j`` of (R2).
FACTOR_TERMS = ((2, 0), (0, 2), (4, 0), (2, 2), (0, 4))
#: The lens factors (R2) tries, richest first, each term a sum of ``(coefficient, i, j)`` monomials: the five
#: even terms; the isotropic ``r^2, r^4``; ``r^2``; none. A target that does not determine a family's
#: 4 (1 + terms) unknowns (a few points on two planes) falls back to the next.
FACTOR_FAMILIES = (
    tuple(((1.0, i, j),) for i, j in FACTOR_TERMS),
    (((1.0, 2, 0), (1.0, 0, 2)), ((1.0, 4, 0), (2.0, 2, 2), (1.0, 0, 4))),
    (((1.0, 2, 0), (1.0, 0, 2)),),
    (),
)
#: A simpler lens factor of (R2) replaces a richer one only when its PRESS is smaller by this factor: noise
#: alone (every factor fits a lens-free camera as well) does not flip the choice from draw to draw.
PRESS_MARGIN = 1.25
#: (R1)'s system is refused when its second smallest singular value is below the largest over this
#: (a null space of dimension > 1: the constraint does not determine ``p1', p2'``); so is (R2)'s
#: design beyond this condition number.
MAX_RADIAL_CONDITION = 1e10
#: :func:`estimate_centre` uses its estimate when the lifted system's second smallest singular value
#: is at least this many times its smallest (one centre singled out), else keeps the given centre.
CENTRE_DETERMINED = 10.0


@dataclass(frozen=True, eq=False)
class RadialFit:
    """The camera of (R1)-(R2) and the pieces a propagation needs.

    Attributes
    ----------
    M : ndarray (3, 4)
        ``[p1' + e_u p3; p2' + e_v p3; p3]`` in the caller's world and pixel frames, signed so the
        points have positive depth.
    centre : ndarray (2,)
        The centre of distortion ``e`` used.
    factor : ndarray (k,)
        ``c`` of the lens factor ``g`` of (R2) (in the scaled pixel ``(x, y)``), ``w_k . p3 / |p3|^2``, one per
        term of the family used (:data:`FACTOR_FAMILIES`).
    scale : float
        ``s``, the RMS distance of the pixels from ``e``: ``(x, y) = (u - e) / s``.
    world_transform : ndarray (4, 4)
        Hartley's similarity of the world points.
    p : ndarray (8,)
        ``(p1', p2')`` of (R1) in the scaled frames, unit norm.
    w : ndarray (24,)
        ``(p3, w_1..w_5)`` of (R2) in the scaled frames.
    singular_values : ndarray (8,)
        Of (R1)'s system, largest first.
    sign : float
        +1 or -1: the sign that put the points in front.
    family : int
        Which of :data:`FACTOR_FAMILIES` (R2) used: the one of smallest PRESS among those the points
        determine.
    """

    M: np.ndarray
    centre: np.ndarray
    factor: np.ndarray
    scale: float
    world_transform: np.ndarray
    p: np.ndarray
    w: np.ndarray
    singular_values: np.ndarray
    sign: float
    family: int = 0


def _frames(world: np.ndarray, image: np.ndarray, centre: np.ndarray):
    Tw = hartley_transforms(world, image)[0]
    Xh = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    d = image - centre
    scale = float(np.sqrt((d**2).sum(axis=1).mean()))
    return Xh, d / scale, Tw, scale


def alignment_system(Xh: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(R1)'s ``N x 8`` system: the rows ``[y X^T, -x X^T]`` of homogeneous world points ``Xh`` (N, 4) and
    centred pixels ``xy`` (N, 2)."""
    return np.hstack([xy[:, 1:2] * Xh, -xy[:, 0:1] * Xh])


def _factor_terms(xy: np.ndarray, family: int = 0):
    """``m(x, y)`` of (R2)'s lens-factor family and its derivatives along x and y, each ``(N, k)``."""
    x, y = xy[:, 0], xy[:, 1]
    terms = FACTOR_FAMILIES[family]
    m, mx, my = (np.zeros((len(xy), len(terms))) for _ in range(3))
    for k, term in enumerate(terms):
        for c, i, j in term:
            m[:, k] += c * x**i * y**j
            mx[:, k] += c * i * x**max(i - 1, 0) * y**j
            my[:, k] += c * j * x**i * y**max(j - 1, 0)
    return m, mx, my


def _depth_system(Xh: np.ndarray, xy: np.ndarray, family: int = 0):
    """(R2)'s ``2N x 4(1 + k)`` design ``C`` (u rows, then v rows) and its per-point block ``K = [X, m_k X]``."""
    m, _, _ = _factor_terms(xy, family)
    K = np.hstack([Xh] + [m[:, k:k + 1] * Xh for k in range(m.shape[1])])
    return np.vstack([xy[:, :1] * K, xy[:, 1:] * K]), K


def _check(world, image, centre, name: str):
    world = as_points(world, "world", 3, min_count=MIN_RADIAL_POINTS)
    image = as_points(image, "image", 2, min_count=MIN_RADIAL_POINTS)
    check_same_length(world=world, image=image)
    check_duplicates(world, "world")
    check_not_coplanar(world, "world")
    centre = as_points(centre, "centre", 2).ravel()
    d = image - centre
    moments = np.linalg.eigvalsh(d.T @ d)
    if not moments[-1] > 0 or moments[0] <= 1e-12 * moments[-1]:
        raise DegenerateConfigurationError(
            f"image: every pixel lies on one line through the centre of distortion {tuple(np.round(centre, 3))}; "
            f"the radial alignment constraint ({name}) does not determine the camera there")
    return world, image, centre


def fit_radial_alignment(world, image, centre) -> RadialFit:
    """A camera from every calibration point by (R1) then (R2) (see the module docstring).

    Parameters
    ----------
    world : array_like (N, 3)
        Calibration points, not coplanar, at least :data:`MIN_RADIAL_POINTS`.
    image : array_like (N, 2)
        Their observed pixels.
    centre : array_like (2,)
        The centre of distortion ``e`` (px).

    Returns
    -------
    RadialFit

    Raises
    ------
    DegenerateConfigurationError
        Too few points, coplanar points (one face: (R1) has two more zero singular values), every
        pixel on one line through ``e``.
    IllConditionedError
        (R1) does not determine its unknowns, or (R2) does not even without a lens factor.
    """
    world, image, centre = _check(world, image, centre, "R1")
    Xh, xy, Tw, scale = _frames(world, image, centre)
    _, s, vt = np.linalg.svd(alignment_system(Xh, xy), full_matrices=False)
    if s[-2] <= s[0] / MAX_RADIAL_CONDITION:
        raise IllConditionedError(
            f"world/image: the radial alignment constraint (R1) has a null space of dimension > 1 (condition "
            f"{s[0] / max(s[-2], 1e-300):.2e}); these points do not determine the camera's first two rows")
    p = vt[-1]
    b = np.concatenate([Xh @ p[:4], Xh @ p[4:]])
    family, w, condition = None, None, np.inf
    best = np.inf
    for k in range(len(FACTOR_FAMILIES)):
        C, _ = _depth_system(Xh, xy, k)
        sc = np.linalg.svd(C, compute_uv=False)
        condition = min(condition, sc[0] / max(sc[-1], 1e-300))
        if not sc[-1] > sc[0] / MAX_RADIAL_CONDITION:
            continue
        press, wk = _press(C, b)
        if family is None or (press * PRESS_MARGIN < best and best > 1e-20 * (b @ b)):  # exact data: all fit
            best, family, w = press, k, wk
    if family is None:
        raise IllConditionedError(
            f"world/image: the depth equations (R2) do not determine p3 even without a lens factor (condition "
            f"{condition:.2e}); add points that spread over the image and in depth")
    q = w[:4]
    sign = 1.0 if np.sign(Xh @ q).sum() >= 0 else -1.0
    M = sign * (_unscale(centre, scale) @ np.vstack([p[:4], p[4:], q]) @ Tw)
    factor = w[4:].reshape(-1, 4) @ q / (q @ q)
    return RadialFit(M, centre, factor, scale, Tw, p, w, s, sign, family)


def _press(C: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """Least squares of ``C w = b`` (u rows, then v rows, as :func:`_depth_system`) and its leave-one-point-out
    prediction error (PRESS): each point's two residuals as if it had been left out, ``(I - H_ii)^-1 r_i`` with
    ``H_ii`` its 2x2 block of the hat matrix, summed in squares."""
    n = len(C) // 2
    Q, R = np.linalg.qr(C)
    w = scipy.linalg.solve_triangular(R, Q.T @ b)
    r = b - C @ w
    Qi = np.stack([Q[:n], Q[n:]], axis=1)  # (n, 2, k): the hat matrix's 2x2 blocks are Q_i Q_i^T
    H = np.einsum("nak,nbk->nab", Qi, Qi)
    with np.errstate(all="ignore"):
        e = np.linalg.solve(np.eye(2) - H, np.column_stack([r[:n], r[n:]])[:, :, None])[:, :, 0]
    press = float((e**2).sum())
    return (press if np.isfinite(press) else np.inf), w


def _unscale(centre: np.ndarray, scale: float) -> np.ndarray:
    """``H^-1``: scaled pixels centred on ``e`` back to pixels."""
    return np.array([[scale, 0.0, centre[0]], [0.0, scale, centre[1]], [0.0, 0.0, 1.0]])


def radial_jacobian(world, image, fit: RadialFit) -> np.ndarray:
    """``d vec(M) / d z`` ``(12, 2N)`` of :func:`fit_radial_alignment` at its solution ``fit``, with
    ``z = (u_1..u_N, v_1..v_N)`` and ``vec`` row by row, as :func:`~stereocal.uncertainty.dlt_jacobian`.

    Both steps are least squares, differentiated through their normal equations (the implicit function
    theorem): (R1)'s smallest eigenvector ``p`` of ``N = A^T A`` moves by ``-(N - lambda I)^+ dN p``, and
    (R2)'s ``w`` by ``(C^T C)^-1 (C^T (db - dC w) + dC^T r)``, where ``b`` moves with ``p``. The frames
    (the world's similarity, ``e`` and the pixel scale ``s``) are held at their values: ``s`` moves only
    the overall scale of M, a gauge that no projection sees.
    """
    world = as_points(world, "world", 3)
    image = as_points(image, "image", 2)
    n = len(world)
    Xh, xy, Tw, scale = _frames(world, image, fit.centre)
    A = alignment_system(Xh, xy)
    p, w = fit.p, fit.w
    lam, vec = np.linalg.eigh(A.T @ A)
    pinv = (vec[:, 1:] / (lam[1:] - lam[0])) @ vec[:, 1:].T
    r1 = A @ p
    zeros = np.zeros_like(Xh)
    # (R1): x_i moves row i by [0, -X_i], y_i by [X_i, 0]; dN p = dA^T (A p) + A^T (dA p)
    gx = np.hstack([zeros, -Xh]) * r1[:, None] - A * (Xh @ p[4:])[:, None]
    gy = np.hstack([Xh, zeros]) * r1[:, None] + A * (Xh @ p[:4])[:, None]
    dp = -pinv @ np.vstack([gx, gy]).T / scale  # (8, 2N): per pixel coordinate of the caller
    # (R2): C w = b, b = (X . p1', X . p2')
    C, K = _depth_system(Xh, xy, fit.family)
    m, mx, my = _factor_terms(xy, fit.family)
    G_inv = np.linalg.inv(C.T @ C)
    r2 = np.concatenate([Xh @ p[:4], Xh @ p[4:]]) - C @ w
    B = np.zeros((2 * n, 8))
    B[:n, :4], B[n:, 4:] = Xh, Xh
    dw = G_inv @ (C.T @ B) @ dp
    x, y = xy[:, :1], xy[:, 1:]
    for axis, dm in ((0, mx), (1, my)):
        dK = np.hstack([zeros] + [dm[:, k:k + 1] * Xh for k in range(dm.shape[1])])  # d K_i / d (x or y)_i
        d_row_u = (K if axis == 0 else 0.0) + x * dK
        d_row_v = (K if axis == 1 else 0.0) + y * dK
        dCw_u, dCw_v = d_row_u @ w, d_row_v @ w
        rhs = -(C[:n] * dCw_u[:, None] + C[n:] * dCw_v[:, None]).T  # -C^T dC w, one column per point
        rhs += (d_row_u * r2[:n, None] + d_row_v * r2[n:, None]).T  # + dC^T r
        dw[:, axis * n:(axis + 1) * n] += G_inv @ rhs / scale
    dMhat = np.concatenate([dp, dw[:4]]).T.reshape(2 * n, 3, 4)
    dM = fit.sign * (_unscale(fit.centre, scale) @ dMhat @ Tw)
    return dM.reshape(2 * n, 12).T


def estimate_centre(world, image, centre) -> tuple[np.ndarray, bool]:
    """The centre of distortion from the lifted form of (R1), where the data determine it.

    With ``e`` unknown, (R1) reads ``v (alpha . X) + u (beta . X) + gamma . X = 0`` with
    ``alpha = p1'``, ``beta = -p2'`` and ``gamma = e_u p2' - e_v p1'``: 12 unknowns, linear and
    homogeneous (Hartley & Kang 2007). Then ``gamma + e_u beta + e_v alpha = 0`` gives ``e`` by least
    squares. Solved in Hartley's frames (the pixels' own similarity), mapped back.

    Returns
    -------
    centre : ndarray (2,)
        The estimate, or the given ``centre`` where the data do not determine one.
    determined : bool
        Whether the second smallest singular value is at least :data:`CENTRE_DETERMINED` times the
        smallest (without distortion every centre fits: a null space of dimension 3).
    """
    world, image, centre = _check(world, image, centre, "R1 lifted")
    Tw, Ti = hartley_transforms(world, image)
    Xh = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    uv = image @ Ti[:2, :2].T + Ti[:2, 2]
    L = np.hstack([uv[:, 1:2] * Xh, uv[:, 0:1] * Xh, Xh])
    _, s, vt = np.linalg.svd(L, full_matrices=False)
    if not s[-2] >= CENTRE_DETERMINED * s[-1]:
        return centre, False
    alpha, beta, gamma = vt[-1].reshape(3, 4)
    e_scaled = np.linalg.lstsq(np.column_stack([beta, alpha]), -gamma, rcond=None)[0]
    e = (e_scaled - Ti[:2, 2]) / Ti[0, 0]
    if not np.isfinite(e).all():
        return centre, False
    return e, True
