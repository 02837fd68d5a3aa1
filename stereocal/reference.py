"""The paper's method in one readable module: eqs. (5)-(9) and Section 4's steps 1-3, plain NumPy.

Guo, Jiang & Wu (2008), "A New Method of Calibration for Non-Linear Camera Model". Each camera:

1. fit the linear model (DLT, eq. 5) to the points nearest the image centre, where the lens
   distorts least; its projections of all points are their ideal pixels, and ideal minus
   observed is the imaging error (eq. 6);
2. fit that error with one bivariate polynomial per image axis (eq. 7), by least squares;
3. correct the observed pixels with it and refit M from the corrected points (eq. 8).

A stereo pair then reconstructs a point from its corrected pixels by linear triangulation (eq. 9).

Step 1 can instead use every point (``first_step="radial"``, :func:`radial_alignment`): Tsai's radial
alignment constraint in linear form, (R1) and (R2) of :mod:`stereocal.radial`, written here point by
point.

This is the teaching version of what the package computes, and the oracle its tests compare
the fast path against (``tests/test_reference.py``): same numbers, written the way the
equations read. Nothing is cached, batched or solved through normal equations. The package's
refusals (ill-conditioned polynomial designs, the world origin on a focal plane, rays that do
not meet) are not repeated here. Only the input checks and the small-set rule for the number
of central points come from the package. Defaults are the package's: the tensor basis of
eq. (7), pixels centred on the image centre and scaled to [-1, 1], 21 central points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .correction import check_calibration_points, effective_n_central
from .validation import as_image_size, as_points, check_same_length

__all__ = ["hartley_similarity", "dlt_design", "dlt_m34", "dlt_normalized", "fit_linear", "inverse_condition", "central_points",
           "imaging_error", "monomials", "polynomial_design", "fit_polynomial", "correct", "ReferenceCamera",
           "radial_alignment", "calibrate_camera", "triangulate", "reconstruct"]


def hartley_similarity(points: np.ndarray) -> np.ndarray:
    """Hartley's normalising similarity of an ``(N, d)`` point set (H&Z Sec. 4.4), ``(d+1, d+1)``.

    Moves the centroid to the origin and scales the mean distance from it to ``sqrt(d)``, so
    that every column of the normalised DLT system (used for eq. 5) has about the same size.
    """
    centroid = points.mean(axis=0)
    scale = np.sqrt(points.shape[1]) / np.linalg.norm(points - centroid, axis=1).mean()
    T = np.eye(points.shape[1] + 1)
    T[:-1, :-1] *= scale
    T[:-1, -1] = -scale * centroid
    return T


def dlt_design(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """The ``2N x 12`` homogeneous system ``A m = 0`` of eq. (5), ``m`` the rows of M stacked.

    ``Zc u = m1 . Xh`` and ``Zc = m3 . Xh`` give ``m1 . Xh - u m3 . Xh = 0``: row pairs
    ``[Xh, 0, -u Xh]`` and ``[0, Xh, -v Xh]`` with ``Xh = (X, Y, Z, 1)``.
    """
    Xh = np.column_stack([world, np.ones(len(world))])
    zero = np.zeros_like(Xh)
    rows_u = np.hstack([Xh, zero, -image[:, :1] * Xh])
    rows_v = np.hstack([zero, Xh, -image[:, 1:] * Xh])
    return np.stack([rows_u, rows_v], axis=1).reshape(-1, 12)  # interleaved: u row, v row per point


def _in_front(M: np.ndarray, world: np.ndarray) -> np.ndarray:
    """M or -M, whichever puts most points at positive depth ``m3 . Xh``: M is only known up to
    scale, and this fixes the sign the way the package does (so the two can be compared)."""
    depth = world @ M[2, :3] + M[2, 3]
    return -M if np.sign(depth).sum() < 0 else M


def dlt_m34(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Eq. (5) as the paper solves it: fix ``m34 = 1`` and fit the other 11 entries of M.

    With ``m34 = 1`` the last column of the homogeneous system moves to the right-hand side:
    ``[Xh, 0, -u X] k = u`` (and the same for v), solved by linear least squares in raw units.
    """
    A = dlt_design(world, image)
    k, *_ = np.linalg.lstsq(A[:, :11], -A[:, 11], rcond=None)
    return _in_front(np.append(k, 1.0).reshape(3, 4), world)


def dlt_normalized(world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Eq. (5) by Hartley's normalised homogeneous DLT (H&Z Sec. 4.4, 7.1), scaled to ``|m3| = 1``.

    Normalise both point sets, take the unit ``m`` minimising ``|A m|`` (the last right
    singular vector of A), and undo the normalisation: ``M = Ti^-1 M' Tw``.
    """
    Tw, Ti = hartley_similarity(world), hartley_similarity(image)
    A = dlt_design(_apply(Tw, world), _apply(Ti, image))
    M = np.linalg.inv(Ti) @ np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 4) @ Tw
    return _in_front(M / np.linalg.norm(M[2, :3]), world)  # |m3| = 1: m3 . Xh is then the depth


def _apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The similarity ``T`` applied to Cartesian points."""
    return points @ T[:-1, :-1].T + T[:-1, -1]


def fit_linear(world: np.ndarray, image: np.ndarray, formulation: str = "m34") -> np.ndarray:
    """The linear model of eq. (4) by eq. (5): ``"m34"`` (the paper's) or ``"normalized"``."""
    return {"m34": dlt_m34, "normalized": dlt_normalized}[formulation](world, image)


def inverse_condition(world: np.ndarray, image: np.ndarray, Tw: np.ndarray | None = None,
                      Ti: np.ndarray | None = None) -> float:
    """``sigma_11 / sigma_1`` of the DLT system normalised by ``(Tw, Ti)`` (default: the points' own
    similarities): near zero when the points do not fix M (a plane, a plane and a line). The 12th
    singular value is the fit's residual."""
    Tw = hartley_similarity(world) if Tw is None else Tw
    Ti = hartley_similarity(image) if Ti is None else Ti
    s = np.linalg.svd(dlt_design(_apply(Tw, world), _apply(Ti, image)), compute_uv=False)
    return s[10] / s[0]


def central_points(world: np.ndarray, image: np.ndarray, n: int, centre, *, min_own: float = 1e-2,
                   min_rig: float = 1e-3) -> np.ndarray:
    """Step 1's points: the ``n`` nearest the image centre, grown until they fix a camera (sorted indices).

    The paper takes the 21 points nearest the centre. On a block those can be nearly one face
    (coplanar: M undetermined), or a small patch of a dense target. So the next nearest points
    are added one at a time until the normalised DLT of the set is well-conditioned both at
    its own scale (inverse condition ``>= min_own``) and at the scale of all the points
    (normalised with all the points' similarities, ``>= min_rig``); if no smaller set passes,
    every point is used. Written out here as a one-by-one scan, not by reusing the package's
    :func:`stereocal.correction.central_points`: that applies the same two tests but searches the
    count by doubling, then one by one over up to 32 counts or by bisection over more, which gives
    the same count whenever every count beyond the first passing one passes too. The conditioning
    is not always monotone in the count, and then the bisection can return a larger set
    (``tests/test_reference.py`` shows such a case, 211 points for 209).
    """
    order = np.argsort(((image - centre) ** 2).sum(axis=1), kind="stable")  # nearest first; ties by index
    Tw_all, Ti_all = hartley_similarity(world), hartley_similarity(image)
    for k in range(n, len(order)):
        idx = np.sort(order[:k])
        W, U = world[idx], image[idx]
        if inverse_condition(W, U) >= min_own and inverse_condition(W, U, Tw_all, Ti_all) >= min_rig:
            return idx
    return np.sort(order)


def imaging_error(M: np.ndarray, world: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Eq. (6): ``(delta_u, delta_v) = ideal - observed``, the ideal pixels being M's projections."""
    h = world @ M[:, :3].T + M[:, 3]
    return h[:, :2] / h[:, 2:] - image


def monomials(order: int, basis: str = "tensor") -> list[tuple[int, int]]:
    """The exponents ``(i, k)`` of the terms ``u^i v^k`` of eq. (7), in the package's order.

    ``"tensor"``: ``i, k = 0..P``, as eq. (7)'s summation limits read; ``"total"``: ``i + k <= P``.
    Ordered by total degree, then by decreasing power of u, so coefficients line up with the package's.
    """
    pairs = [(i, k) for i in range(order + 1) for k in range(order + 1) if basis == "tensor" or i + k <= order]
    return sorted(pairs, key=lambda p: (p[0] + p[1], -p[0]))


def polynomial_design(uv: np.ndarray, order: int, image_size, basis: str = "tensor") -> np.ndarray:
    """The design matrix of eq. (7): one column ``s^i t^k`` per term, one row per pixel.

    The paper does not say in which coordinates the powers are taken. Raw pixel powers up to
    ``u^4 v^4 ~ 1e26`` would make the least squares hopeless, so (as the package does by
    default) ``s, t`` are the pixels centred on the image centre and scaled to [-1, 1].
    """
    half = np.asarray(image_size, dtype=float) / 2.0
    s, t = ((uv - half) / half).T
    return np.column_stack([s**i * t**k for i, k in monomials(order, basis)])


def fit_polynomial(uv: np.ndarray, target: np.ndarray, order: int, image_size, basis: str = "tensor") -> np.ndarray:
    """Eq. (7) fitted by linear least squares: the coefficients ``a_ik`` (or ``b_ik``) in :func:`monomials` order."""
    coef, *_ = np.linalg.lstsq(polynomial_design(uv, order, image_size, basis), target, rcond=None)
    return coef


def correct(uv: np.ndarray, a: np.ndarray, b: np.ndarray, orders, image_size, basis: str = "tensor") -> np.ndarray:
    """Eqs. (6)-(7) applied, the corrected points of eq. (8): ``(u + delta_u, v + delta_v)``.

    ``delta_u`` has order ``P`` and coefficients ``a``, ``delta_v`` order ``Q`` and ``b`` (``orders = (P, Q)``).
    Both take the *observed* pixels, so a new observation is corrected without knowing its 3-D point.
    """
    P, Q = orders
    return uv + np.column_stack([polynomial_design(uv, P, image_size, basis) @ a,
                                 polynomial_design(uv, Q, image_size, basis) @ b])


@dataclass(frozen=True, eq=False)
class ReferenceCamera:
    """One camera calibrated by :func:`calibrate_camera`.

    ``M`` is refitted from the corrected points (eq. 8), ``M_initial`` fitted to the ``central``
    points (step 1); ``a`` and ``b`` are the coefficients of ``delta_u`` and ``delta_v`` of eq. (7),
    of orders ``(P, Q) = orders``, in :func:`monomials` order.
    """

    M: np.ndarray
    M_initial: np.ndarray
    central: np.ndarray
    a: np.ndarray
    b: np.ndarray
    orders: tuple
    image_size: tuple
    basis: str = "tensor"

    def correct(self, uv) -> np.ndarray:
        """Ideal pixels of observed ones (eqs. 6-7, :func:`correct`)."""
        return correct(as_points(uv, "pixels", 2), self.a, self.b, self.orders, self.image_size, self.basis)


def radial_alignment(world, image, centre) -> np.ndarray:
    """Step 1 from every point: M by the radial alignment constraint (R1) and the depth equations (R2).

    With the pixel origin at the centre of distortion ``e`` and ``p1' = p1 - e_u p3``,
    ``p2' = p2 - e_v p3``, each point gives ``(v - e_v) p1'.X - (u - e_u) p2'.X = 0`` (R1): the
    unit least-squares solution is the last right singular vector. Then, with ``(x, y)`` the
    offsets from ``e`` over their largest length and the lens factor ``g = 1 + c1 x^2 + c2 y^2 +
    c3 x^4 + c4 x^2 y^2 + c5 y^4``, each point gives ``x g (p3.X) = p1'.X`` and
    ``y g (p3.X) = p2'.X`` (R2), linear in ``p3`` and the products ``c_k p3``: ``lstsq``. The world
    points are first normalised by Hartley's similarity.
    """
    world, image = as_points(world, "world", 3), as_points(image, "image", 2)
    centre = np.asarray(centre, dtype=float)
    T = hartley_similarity(world)
    X = _apply(T, world)
    Xh = np.column_stack([X, np.ones(len(X))])
    d = image - centre
    xy = d / np.abs(d).max()
    A = np.array([np.concatenate([y * Xi, -x * Xi]) for (x, y), Xi in zip(xy, Xh)])
    p = np.linalg.svd(A)[2][-1]
    p1, p2 = p[:4], p[4:]
    rows, rhs = [], []
    for (x, y), Xi in zip(xy, Xh):
        terms = [1.0, x**2, y**2, x**4, x**2 * y**2, y**4]
        rows.append(np.concatenate([x * t * Xi for t in terms]))
        rhs.append(p1 @ Xi)
    for (x, y), Xi in zip(xy, Xh):
        terms = [1.0, x**2, y**2, x**4, x**2 * y**2, y**4]
        rows.append(np.concatenate([y * t * Xi for t in terms]))
        rhs.append(p2 @ Xi)
    p3 = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0][:4]
    s = np.abs(d).max()
    M = np.vstack([s * p1 + centre[0] * p3, s * p2 + centre[1] * p3, p3]) @ T
    return _in_front(M, world)


def calibrate_camera(world, image, image_size, orders=(3, 2), *, formulation: str = "m34",
                     basis: str = "tensor", n_central: int | None = 21,
                     first_step: str = "central") -> ReferenceCamera:
    """One camera by the paper's method: Section 4, steps 1-3 (eqs. 5-8).

    Parameters
    ----------
    world : array_like, shape (N, 3)
        Calibration points, not coplanar.
    image : array_like, shape (N, 2)
        Their observed pixels.
    image_size : (int, int)
        Width and height: its centre picks the central points and scales eq. (7)'s variables.
    orders : (int, int)
        ``(P, Q)`` of eq. (7); the paper's best are (3, 2) for its left camera, (3, 3) for its right.
    formulation : {"m34", "normalized"}
        How every DLT of eq. (5) is solved.
    basis : {"tensor", "total"}
        Reading of eq. (7) (:func:`monomials`).
    n_central : int or None
        Step 1's points (21 in the paper; halved on small sets, :func:`~stereocal.correction.effective_n_central`).
    first_step : {"central", "radial"}
        Step 1 as the paper writes it, or from every point (:func:`radial_alignment`, the distortion
        centre at the image centre; ``n_central`` unused).

    Returns
    -------
    ReferenceCamera
    """
    world, image = as_points(world, "world", 3, min_count=6), as_points(image, "image", 2, min_count=6)
    check_same_length(world=world, image=image)
    check_calibration_points(world, image)
    image_size = as_image_size(image_size)
    P, Q = orders
    # Step 1: the linear model of the central points, where distortion is smallest; its
    # projections of every point are the ideal pixels, and eq. (6) the errors to model.
    if first_step == "radial":
        central = np.arange(len(world))
        M_initial = radial_alignment(world, image, np.asarray(image_size, dtype=float) / 2.0)
    else:
        n = effective_n_central(len(world), n_central)
        central = central_points(world, image, n, np.asarray(image_size, dtype=float) / 2.0)
        M_initial = fit_linear(world[central], image[central], formulation)
    delta = imaging_error(M_initial, world, image)
    # Step 2: eq. (7), one polynomial per axis, fitted to every point's error (not only the central ones').
    a = fit_polynomial(image, delta[:, 0], P, image_size, basis)
    b = fit_polynomial(image, delta[:, 1], Q, image_size, basis)
    # Step 3, eq. (8): the corrected points obey the linear model; refit M from all of them.
    M = fit_linear(world, correct(image, a, b, (P, Q), image_size, basis), formulation)
    return ReferenceCamera(M, M_initial, central, a, b, (P, Q), image_size, basis)


def triangulate(Ms, pixels, *, homogeneous: bool = False) -> np.ndarray:
    """Eq. (9): each point from its (corrected) pixels in two or more cameras.

    Eliminating ``Zc = m3 . Xh`` from ``Zc (u, v, 1) = M Xh`` leaves two equations per camera,
    ``(u m3 - m1) . Xh = 0`` and ``(v m3 - m2) . Xh = 0``. Inhomogeneously (the default, eq. 9 as the
    paper writes it) the fourth column moves to the right-hand side and ``lstsq`` solves for X, Y, Z;
    homogeneously (``homogeneous=True``) their unit least-squares solution is the last right singular
    vector (H&Z Sec. 12.2, what ``cv2.triangulatePoints`` computes), which depends on the world frame. Each M is first scaled to ``|m3| = 1``, so that every
    camera's equations weigh its pixel error times the depth alike, whatever scale its fit returned.
    NaN pixels: that camera does not see the point; fewer than two cameras give NaN.
    """
    Ms = [M / np.linalg.norm(M[2, :3]) for M in Ms]
    pixels = [np.asarray(p, dtype=float) for p in pixels]
    out = np.full((len(pixels[0]), 3), np.nan)
    for j in range(len(out)):
        A = np.array([r for M, p in zip(Ms, pixels) if not np.isnan(p[j]).any()
                      for r in (p[j, 0] * M[2] - M[0], p[j, 1] * M[2] - M[1])]).reshape(-1, 4)
        if len(A) < 4:
            continue
        if homogeneous:
            Xh = np.linalg.svd(A)[2][-1]
            out[j] = Xh[:3] / Xh[3]
        else:
            out[j] = np.linalg.lstsq(A[:, :3], -A[:, 3], rcond=None)[0]
    return out


def reconstruct(cameras, pixels) -> np.ndarray:
    """3-D points from every camera's observed pixels (NaN rows: not seen): correct each image
    with its camera's polynomials (eqs. 6-7), then triangulate with the refitted M (eq. 9)."""
    corrected = []
    for camera, uv in zip(cameras, pixels):
        uv = np.asarray(uv, dtype=float)
        out = np.full(uv.shape, np.nan)
        seen = ~np.isnan(uv).any(axis=1)
        out[seen] = camera.correct(uv[seen])
        corrected.append(out)
    return triangulate([camera.M for camera in cameras], corrected)
