"""The paper's method: a polynomial model of the imaging error (eqs. 6-8, Section 4).

Each camera is first calibrated with the linear model on the points nearest the
image centre, where distortion is small (Section 4, step 1).  That linear model
gives the *ideal* pixels ``(u~, v~)`` of every calibration point; the imaging
error ``(delta_u, delta_v) = (u~ - u, v~ - v)`` (eq. 6) is fitted by least squares
as a bivariate polynomial of the *observed* pixels (eq. 7),

    delta_u = sum a_ik u^i v^k  (order P),    delta_v = sum b_ik u^i v^k  (order Q),

the observed points are corrected with it, and M is refitted from the corrected
points (eq. 8).  New observations are corrected with the same polynomials before
triangulation (eq. 9).

Two readings of the basis of eq. (7) are offered:

``"tensor"`` (default)
    ``i, k = 0..P`` independently: ``(P + 1)^2`` terms. This is what the summation
    limits of eq. (7) and of the Section 4 formulas say, and the printed B1
    (Q = 2) has exactly 9 = 3^2 numbers; the printed A1, A2, B2 (order 3) have 14,
    closer to 16 = 4^2 than to 10.
``"total"``
    ``i + k <= P``: ``(P + 1)(P + 2)/2`` terms. The abstract's "10 correction
    parameters" matches a total-degree cubic.

The paper does not say in which coordinates the powers are taken. By default the
pixels are centred on the image centre and scaled to ``[-1, 1]``
(:class:`Scaling`); ``scaling="raw"`` keeps raw pixels, whose powers up to
``u^4 v^4 ~ 1e26`` make the least squares hopelessly ill-conditioned (every fit
reports the condition number of its design matrix).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .camera import project
from .errors import DegenerateConfigurationError, IllConditionedError, InputError
from .linear import MIN_DLT_POINTS, dlt_conditioning, fit_dlt, normalize_projection
from .validation import as_image_size, as_points, check_same_length

__all__ = [
    "BASES", "Scaling", "monomial_exponents", "n_terms", "design_matrix", "design_condition",
    "AxisPolynomial", "fit_axis_polynomial", "ErrorModel", "PaperCamera", "central_points",
    "effective_n_central", "fit_paper_camera", "fit_paper_stereo", "MAX_CONDITION",
]

BASES = ("tensor", "total")
#: Design matrices with a larger 2-norm condition number are refused.
MAX_CONDITION = 1e12
#: Smallest inverse condition of the normalised DLT on the central points used for
#: the initial linear fit; see :func:`central_points`.
MIN_CENTRAL_CONDITIONING = 1e-2


@dataclass(frozen=True)
class Scaling:
    """Affine map of pixels to the polynomial's variables: ``((u - cu)/su, (v - cv)/sv)``."""

    cu: float = 0.0
    cv: float = 0.0
    su: float = 1.0
    sv: float = 1.0

    def apply(self, uv: np.ndarray) -> np.ndarray:
        return np.column_stack([(uv[:, 0] - self.cu) / self.su, (uv[:, 1] - self.cv) / self.sv])

    @classmethod
    def make(cls, kind: str, image_size=None, uv: np.ndarray | None = None) -> "Scaling":
        """``"image"``: image centre and half-size; ``"bbox"``: the points' bounding box;
        ``"raw"``: identity (raw pixels)."""
        if kind == "raw":
            return cls()
        if kind == "image":
            if image_size is None:
                raise InputError("image_size: needed for scaling='image' (or use scaling='bbox')")
            w, h = image_size
            return cls(w / 2.0, h / 2.0, w / 2.0, h / 2.0)
        if kind == "bbox":
            lo, hi = uv.min(axis=0), uv.max(axis=0)
            half = np.maximum((hi - lo) / 2.0, 1e-12)
            return cls(*((lo + hi) / 2.0), *half)
        raise InputError(f"scaling: expected 'image', 'bbox' or 'raw', got {kind!r}")


def monomial_exponents(order: int, basis: str = "tensor") -> np.ndarray:
    """Exponents ``(i, k)`` of the terms ``u^i v^k`` of eq. (7), shape ``(n_terms, 2)``.

    Ordered by total degree, then by decreasing power of u.
    """
    if basis not in BASES:
        raise InputError(f"basis: expected one of {BASES}, got {basis!r}")
    if int(order) != order or order < 0:
        raise InputError(f"order: must be a non-negative integer, got {order!r}")
    pairs = [(i, k) for i in range(order + 1) for k in range(order + 1)
             if basis == "tensor" or i + k <= order]
    pairs.sort(key=lambda p: (p[0] + p[1], -p[0]))
    return np.array(pairs, dtype=int)


def n_terms(order: int, basis: str = "tensor") -> int:
    return len(monomial_exponents(order, basis))


def design_matrix(uv: np.ndarray, order: int, basis: str, scaling: Scaling) -> np.ndarray:
    """Columns ``s^i t^k`` of the scaled pixels ``(s, t)`` for each term of eq. (7).

    Vectorised: powers are computed once per variable and combined by indexing.
    """
    st = scaling.apply(uv)
    exps = monomial_exponents(order, basis)
    powers = np.empty((2, len(st), order + 1))  # by repeated products: cheaper than ** per power
    powers[:, :, 0] = 1.0
    for p in range(1, order + 1):
        powers[:, :, p] = powers[:, :, p - 1] * st.T
    return powers[0][:, exps[:, 0]] * powers[1][:, exps[:, 1]]


def design_condition(uv, order: int, basis: str = "tensor", scaling: Scaling = Scaling()) -> float:
    """2-norm condition number of the design matrix of eq. (7) for these pixels."""
    uv = as_points(uv, "uv", 2)
    return float(np.linalg.cond(design_matrix(uv, order, basis, scaling)))


@dataclass(frozen=True, eq=False)
class AxisPolynomial:
    """One fitted polynomial of eq. (7): ``delta(u, v) = sum c_j s^i_j t^k_j``."""

    order: int
    basis: str
    coef: np.ndarray
    scaling: Scaling
    condition: float

    @property
    def exponents(self) -> np.ndarray:
        return monomial_exponents(self.order, self.basis)

    def __call__(self, uv) -> np.ndarray:
        uv = as_points(uv, "pixels", 2)
        return design_matrix(uv, self.order, self.basis, self.scaling) @ self.coef

    def to_dict(self) -> dict:
        return {"order": self.order, "basis": self.basis,
                "exponents": self.exponents.tolist(), "coef": self.coef.tolist(),
                "condition": self.condition}


def fit_axis_polynomial(uv: np.ndarray, target: np.ndarray, order: int, *, basis: str = "tensor",
                        scaling: Scaling = Scaling(), max_condition: float = MAX_CONDITION,
                        name: str = "delta") -> AxisPolynomial:
    """Least-squares fit of one error polynomial (eq. 7) to ``target`` at pixels ``uv``.

    Raises
    ------
    IllConditionedError
        If there are fewer points than coefficients, or the design matrix's
        condition number exceeds ``max_condition``.
    """
    A = design_matrix(uv, order, basis, scaling)
    if A.shape[0] < A.shape[1]:
        raise IllConditionedError(
            f"{name}: order {order} ({basis} basis) has {A.shape[1]} coefficients but only "
            f"{A.shape[0]} points to fit them; lower the order or add points")
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    if not cond <= max_condition:
        raise IllConditionedError(
            f"{name}: the order-{order} design matrix has condition number {cond:.2e} > "
            f"{max_condition:.0e}; the coefficients cannot be trusted (scale the coordinates or "
            "lower the order)")
    keep = s > s[0] * max(A.shape) * np.finfo(float).eps  # lstsq's default cut-off
    coef = Vt[keep].T @ ((U[:, keep].T @ target) / s[keep])
    return AxisPolynomial(int(order), basis, coef, scaling, cond)


@dataclass(frozen=True, eq=False)
class ErrorModel:
    """The pair of polynomials ``(delta_u, delta_v)`` of eqs. (6)-(7) for one camera."""

    du: AxisPolynomial
    dv: AxisPolynomial

    def __call__(self, uv) -> np.ndarray:
        """The imaging error ``(delta_u, delta_v)`` at observed pixels."""
        uv = as_points(uv, "pixels", 2)
        return np.column_stack([self.du(uv), self.dv(uv)])

    def correct(self, uv) -> np.ndarray:
        """Ideal pixels ``(u + delta_u, v + delta_v)`` (eq. 6)."""
        uv = as_points(uv, "pixels", 2)
        return uv + self(uv)


@dataclass(frozen=True, eq=False)
class PaperCamera:
    """A camera calibrated by the paper's method.

    Attributes
    ----------
    M : ndarray (3, 4)
        Projection matrix refitted from the corrected points (eq. 8).
    M_initial : ndarray (3, 4)
        Linear model from the central points (step 1).
    error_model : ErrorModel
        The fitted ``delta_u`` (order P) and ``delta_v`` (order Q).
    central : ndarray of int
        Indices of the calibration points used for ``M_initial``.
    iterations : int
        Number of times steps 1-3 were run (1 for the paper's method).
    """

    M: np.ndarray
    M_initial: np.ndarray
    error_model: ErrorModel
    central: np.ndarray
    iterations: int = 1

    @property
    def orders(self) -> tuple[int, int]:
        return self.error_model.du.order, self.error_model.dv.order

    @property
    def basis(self) -> str:
        return self.error_model.du.basis

    @property
    def scaling(self) -> Scaling:
        return self.error_model.du.scaling

    def correct(self, pixels) -> np.ndarray:
        """Ideal pixels of new observations (eq. 6 with the fitted eq. 7)."""
        return self.error_model.correct(pixels)

    def to_dict(self) -> dict:
        s = self.scaling
        return {"M": self.M.tolist(), "M_initial": self.M_initial.tolist(),
                "orders": {"P": self.orders[0], "Q": self.orders[1]}, "basis": self.basis,
                "scaling": {"cu": s.cu, "cv": s.cv, "su": s.su, "sv": s.sv},
                "n_central": int(len(self.central)), "iterations": self.iterations,
                "delta_u": self.error_model.du.to_dict(), "delta_v": self.error_model.dv.to_dict()}


def effective_n_central(n_points: int, n_central: int | None) -> int:
    """The number of central points actually used for the initial linear fit.

    The paper uses 21. On a small point set (fewer than twice ``n_central``
    points) that would make the "central" fit use most points, central or not,
    so it is lowered to half the points, never below 8 (the DLT's minimum of 6
    plus two for redundancy). ``None`` means every point (the initial fit is then
    the linear model itself).
    """
    if n_points < MIN_DLT_POINTS:
        raise DegenerateConfigurationError(f"world: needs at least {MIN_DLT_POINTS} points, got {n_points}")
    if n_central is None:
        return n_points
    if int(n_central) != n_central or n_central < MIN_DLT_POINTS:
        raise InputError(f"n_central: the linear fit needs an integer of at least {MIN_DLT_POINTS} points, "
                         f"got {n_central!r}")
    if 2 * n_central <= n_points:
        return int(n_central)
    return max(min(MIN_DLT_POINTS + 2, n_points), n_points // 2)


def central_points(image: np.ndarray, n: int, center, world: np.ndarray | None = None, *,
                   min_conditioning: float = MIN_CENTRAL_CONDITIONING) -> np.ndarray:
    """Indices of the ``n`` observed points nearest ``center`` (step 1), sorted.

    The paper takes the 21 points nearest the image centre. If ``world`` is
    given and those points leave the linear fit ill-posed, which happens when
    the image centre falls on one face of the block (the nearest points are then
    coplanar, or a plane plus a few points on a line), the next nearest points
    are added until the normalised DLT's inverse condition
    (:func:`~stereocal.linear.dlt_conditioning`) reaches ``min_conditioning``.
    The number actually used is the length of the result.
    """
    d2 = ((image - np.asarray(center, dtype=float)) ** 2).sum(axis=1)
    order = np.argsort(d2, kind="stable")
    if world is not None:
        while n < len(order) and dlt_conditioning(world[order[:n]], image[order[:n]]) < min_conditioning:
            n += 1
    return np.sort(order[:n])


def _center_of(image_size, image: np.ndarray) -> np.ndarray:
    if image_size is None:
        lo, hi = image.min(axis=0), image.max(axis=0)
        return (lo + hi) / 2.0
    return np.array([image_size[0] / 2.0, image_size[1] / 2.0])


@dataclass(frozen=True, eq=False)
class _CameraFamily:
    """Everything the order sweep needs for one camera, fitted once per order."""

    M_initial: np.ndarray
    central: np.ndarray
    du: dict  # P -> AxisPolynomial
    dv: dict  # Q -> AxisPolynomial
    M: dict  # (P, Q) -> refitted M
    failures: dict = field(default_factory=dict)  # order or (P, Q) -> message


def _validate(world, image, name):
    world = as_points(world, "world", 3, min_count=MIN_DLT_POINTS)
    image = as_points(image, name, 2, min_count=MIN_DLT_POINTS)
    check_same_length(world=world, **{name: image})
    return world, image


def _fit_family(world: np.ndarray, image: np.ndarray, orders_u, orders_v, *, pairs=None,
                image_size=None, n_central: int | None = 21, basis: str = "tensor", scaling: str = "image",
                dlt: str = "paper", max_condition: float = MAX_CONDITION, M_initial=None,
                central=None, strict: bool = True) -> _CameraFamily:
    """Steps 1-3 of Section 4 for every order in ``orders_u`` x ``orders_v``.

    ``delta_u`` depends only on P and ``delta_v`` only on Q, so they are fitted
    once per order; M is refitted once per ``(P, Q)`` pair.  With ``strict=False``
    an order that cannot be fitted is recorded in ``failures`` instead of raising.
    """
    if image_size is not None:
        image_size = as_image_size(image_size)
    if M_initial is None:
        n = effective_n_central(len(world), n_central)
        central = central_points(image, n, _center_of(image_size, image), world)
        M_initial = fit_dlt(world[central], image[central], method=dlt)
    ideal = project(M_initial, world)
    error = ideal - image  # eq. (6): delta = ideal - observed
    sc = Scaling.make(scaling, image_size, image)
    failures: dict = {}
    du, dv = {}, {}
    for axis, orders, store in ((0, orders_u, du), (1, orders_v, dv)):
        for order in orders:
            try:
                store[order] = fit_axis_polynomial(image, error[:, axis], order, basis=basis, scaling=sc,
                                                   max_condition=max_condition,
                                                   name=f"delta_{'uv'[axis]}")
            except IllConditionedError as exc:
                if strict:
                    raise
                failures[("uv"[axis], order)] = str(exc)
    Ms = {}
    for P, Q in (pairs if pairs is not None else [(p, q) for p in orders_u for q in orders_v]):
        if P in du and Q in dv:
            corrected = image + np.column_stack([du[P](image), dv[Q](image)])
            Ms[(P, Q)] = fit_dlt(world, corrected, method=dlt)
    return _CameraFamily(M_initial, central, du, dv, Ms, failures)


def fit_paper_camera(world, image, *, image_size=None, order_u: int = 3, order_v: int = 2,
                     n_central: int | None = 21, basis: str = "tensor", scaling: str = "image",
                     dlt: str = "paper", max_condition: float = MAX_CONDITION,
                     iterations: int = 1, tol: float = 1e-10) -> PaperCamera:
    """Calibrate one camera by the paper's method (Section 4, steps 1-3).

    Parameters
    ----------
    world : array_like (N, 3)
        Calibration points, not coplanar.
    image : array_like (N, 2)
        Their observed pixels.
    image_size : (int, int), optional
        Width and height; the central points are those nearest the image centre
        (the centre of the points' bounding box if not given).
    order_u, order_v : int
        P and Q of eq. (7). The paper's best: left 3/2, right 3/3.
    n_central : int
        Points nearest the centre used for the initial linear fit (21 in the
        paper; see :func:`effective_n_central` for small sets).
    basis : {"tensor", "total"}
        Reading of eq. (7) (see the module docstring).
    scaling : {"image", "bbox", "raw"}
        Coordinates in which the powers are taken.
    dlt : {"paper", "normalized"}
        Formulation of the linear fits (eq. 5 with ``m34 = 1``, or Hartley's).
    max_condition : float
        Refuse design matrices with a larger condition number.
    iterations : int
        1 runs the paper's method. More repeats steps 1-3 with the refitted M in
        place of the central-point fit, until M changes by less than ``tol``
        (relative) or ``iterations`` is reached (a variant, not the paper's).

    Returns
    -------
    PaperCamera
    """
    world, image = _validate(world, image, "image")
    if iterations < 1:
        raise InputError(f"iterations: must be >= 1, got {iterations}")
    fam = _fit_family(world, image, [order_u], [order_v], image_size=image_size, n_central=n_central,
                      basis=basis, scaling=scaling, dlt=dlt, max_condition=max_condition)
    done = 1
    while done < iterations:
        M_prev = fam.M[(order_u, order_v)]
        fam = _fit_family(world, image, [order_u], [order_v], image_size=image_size, basis=basis,
                          scaling=scaling, dlt=dlt, max_condition=max_condition,
                          M_initial=M_prev, central=fam.central)
        done += 1
        M_new = fam.M[(order_u, order_v)]
        if _relative_change(M_prev, M_new) < tol:
            break
    return PaperCamera(fam.M[(order_u, order_v)], fam.M_initial, ErrorModel(fam.du[order_u], fam.dv[order_v]),
                       fam.central, done)


def _relative_change(A: np.ndarray, B: np.ndarray) -> float:
    A, B = normalize_projection(A), normalize_projection(B)
    return float(np.abs(A - B).max() / np.abs(B).max())


def fit_paper_stereo(calibration, *, image_size=None, orders="cv", candidate_orders=(2, 3, 4),
                     folds: int = 5, seed: int = 0, n_central: int | None | str = 21,
                     candidate_n_central=(21, 50, 100, 200), basis: str = "tensor",
                     scaling: str = "image", dlt: str = "paper", max_condition: float = MAX_CONDITION,
                     iterations: int = 1):
    """Calibrate both cameras by the paper's method, choosing the orders if asked.

    Parameters
    ----------
    calibration : StereoPoints
    orders : (P_L, Q_L, P_R, Q_R) or {"cv", "paper"}
        Fixed orders, or ``"cv"`` to choose them by k-fold cross-validation over
        the calibration points, or ``"paper"`` to choose them by the paper's rule
        on the calibration points themselves (see :mod:`stereocal.sweep`).
        Combinations that cannot be fitted (more coefficients than points) are
        skipped with a warning when choosing automatically.
    n_central : int, None or "cv"
        Central points of step 1 (None: all points). ``"cv"`` chooses it among
        ``candidate_n_central`` together with the orders, by cross-validation
        (needs ``orders="cv"``); this is not in the paper (see notebook 07).

    Returns
    -------
    left, right : PaperCamera
    info : dict
        ``orders``, ``n_central`` and, when chosen, ``selection`` and the rule used.
    """
    from .sweep import choose_orders, choose_orders_and_central

    info: dict = {}
    common = dict(image_size=image_size, basis=basis, scaling=scaling, dlt=dlt, max_condition=max_condition)
    if n_central == "cv":
        if orders != "cv":
            raise InputError("n_central: 'cv' chooses it together with the orders; use orders='cv'")
        n_central, chosen, how = choose_orders_and_central(
            calibration, candidate_n_central=candidate_n_central, candidate_orders=candidate_orders,
            folds=folds, seed=seed, **common)
        info["selection"] = how
    elif isinstance(orders, str):
        chosen, how = choose_orders(calibration, rule=orders, candidate_orders=candidate_orders, folds=folds,
                                    seed=seed, n_central=n_central, **common)
        info["selection"] = how
    else:
        try:
            chosen = tuple(int(o) for o in orders)
        except (TypeError, ValueError):
            raise InputError(f"orders: expected (P_L, Q_L, P_R, Q_R), 'cv' or 'paper', got {orders!r}") from None
        if len(chosen) != 4:
            raise InputError(f"orders: expected four orders (P_L, Q_L, P_R, Q_R), got {orders!r}")
    PL, QL, PR, QR = chosen
    opts = dict(n_central=n_central, iterations=iterations, **common)
    left = fit_paper_camera(calibration.world, calibration.left, order_u=PL, order_v=QL, **opts)
    right = fit_paper_camera(calibration.world, calibration.right, order_u=PR, order_v=QR, **opts)
    info["orders"] = {"left": {"P": PL, "Q": QL}, "right": {"P": PR, "Q": QR}}
    info["n_central"] = {"requested": n_central, "left": int(len(left.central)), "right": int(len(right.central))}
    return left, right, info
