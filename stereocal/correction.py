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

The polynomials themselves, their basis and the coordinates of their powers,
are in :mod:`stereocal.polynomial`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import project
from .errors import IllConditionedError, InputError, StereocalError
from .linear import (DLT_FORMULATIONS, MIN_DLT_POINTS, check_origin_depth, fit_dlt, hartley_transforms,
                     normalize_projection, refit_dlt)
from .polynomial import (BASES, MAX_CONDITION, MAX_ORDER, SCALINGS, AxisPolynomial, ErrorModel, Scaling,
                         check_order, design_from_exponents, fit_axis_polynomials, graded_exponents)
from .central import (CENTRAL_OUTLIER_FACTOR, MAX_OUTLIER_CANDIDATES, MIN_CENTRAL_CONDITIONING,  # noqa: F401
                      MIN_CENTRAL_RIG_CONDITIONING, central_outlier, central_points, central_search,
                      effective_n_central)
from .radial import estimate_centre, fit_radial_alignment
from .validation import (as_image_size, as_matrix, as_points, check_duplicates, check_hull, check_image_spread,
                         check_not_coplanar, check_same_length)

__all__ = ["PaperOptions", "PaperCamera", "central_points", "effective_n_central", "OrderFamily", "fit_order_family",
           "fit_paper_camera", "check_calibration_points", "central_outlier", "MIN_CENTRAL_CONDITIONING",
           "MIN_CENTRAL_RIG_CONDITIONING", "CENTRAL_OUTLIER_FACTOR", "FIRST_STEPS", "DISTORTION_CENTRES",
           "radial_first_step"]

#: Most vertices a saved calibration's hull may have, and central points it may list
#: (:meth:`PaperCamera.from_dict`): far beyond any calibration, a bound on what a file can allocate.
MAX_HULL_VERTICES = 10_000
MAX_SAVED_CENTRAL = 10_000_000
#: Pixel-vertex pairs :meth:`PaperCamera.outside` holds in memory at once.
_OUTSIDE_CHUNK = 2_000_000
#: Step 1 of :class:`PaperOptions`: the paper's central points, or every point by the radial alignment.
FIRST_STEPS = ("central", "radial")
#: Where ``first_step="radial"`` puts the centre of distortion.
DISTORTION_CENTRES = ("image", "estimate")


@dataclass(frozen=True)
class PaperOptions:
    """How the paper's method is run on one camera: the choices the paper leaves open.

    Attributes
    ----------
    basis : {"tensor", "total"}
        Reading of eq. (7) (see the module docstring).
    scaling : {"image", "bbox", "raw"}
        Coordinates in which the powers of eq. (7) are taken (:meth:`Scaling.make`).
    formulation : {"m34", "normalized"}
        Formulation of the linear fits: the paper's eq. (5) with ``m34 = 1``, or
        Hartley's normalised DLT (:func:`~stereocal.linear.fit_dlt`).
    n_central : int or None
        Points nearest the image centre used for the initial linear fit (21 in
        the paper; see :func:`effective_n_central` for small sets; ``None``: all).
    max_condition : float
        Design matrices of eq. (7) with a larger condition number are refused.
    iterations : int
        1 runs the paper's method. More repeats steps 1-3 with the refitted M in
        place of the central-point fit, until M changes by less than 1e-10
        (relative) or ``iterations`` is reached (a variant, not the paper's).
    first_step : {"central", "radial"}
        Step 1 as the paper writes it (the DLT of the ``n_central`` central points), or from every
        point by the radial alignment constraint (:mod:`~stereocal.radial`; ``n_central`` unused).
    distortion_centre : {"image", "estimate"}
        The centre of distortion of ``first_step="radial"``: the image centre (Tsai's choice), or
        estimated where the data determine it, else the image centre
        (:func:`~stereocal.radial.estimate_centre`).
    """

    basis: str = "tensor"
    scaling: str = "image"
    formulation: str = "m34"
    n_central: int | None = 21
    max_condition: float = MAX_CONDITION
    iterations: int = 1
    first_step: str = "central"
    distortion_centre: str = "image"

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise InputError(f"basis: expected one of {BASES}, got {self.basis!r}")
        if self.scaling not in SCALINGS:
            raise InputError(f"scaling: expected one of {SCALINGS}, got {self.scaling!r}")
        if self.formulation not in DLT_FORMULATIONS:
            raise InputError(f"formulation: expected one of {DLT_FORMULATIONS}, got {self.formulation!r}")
        if self.n_central is not None and (isinstance(self.n_central, bool) or int(self.n_central) != self.n_central
                                           or self.n_central < MIN_DLT_POINTS):
            raise InputError(f"n_central: the linear fit needs an integer of at least {MIN_DLT_POINTS} points "
                             f"(or None for all), got {self.n_central!r}")
        if isinstance(self.iterations, bool) or int(self.iterations) != self.iterations or self.iterations < 1:
            raise InputError(f"iterations: must be an integer >= 1, got {self.iterations!r}")
        if not self.max_condition > 1:
            raise InputError(f"max_condition: must be > 1, got {self.max_condition!r}")
        if self.first_step not in FIRST_STEPS:
            raise InputError(f"first_step: expected one of {FIRST_STEPS}, got {self.first_step!r}")
        if self.distortion_centre not in DISTORTION_CENTRES:
            raise InputError(f"distortion_centre: expected one of {DISTORTION_CENTRES}, got {self.distortion_centre!r}")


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
    hull : ndarray (H, 2), optional
        Vertices of the convex hull of the calibration pixels, counter-clockwise:
        the image region where the polynomials were fitted (:meth:`outside`).
    first_step : {"central", "radial"}
        How ``M_initial`` was fitted (:class:`PaperOptions`); ``central`` then lists every point.
    formulation : {"m34", "normalized"}
        The DLT formulation of step 3 (and of step 1 with central points).
    distortion_centre : ndarray (2,), optional
        The centre of distortion of the radial first step.
    """

    M: np.ndarray
    M_initial: np.ndarray
    error_model: ErrorModel
    central: np.ndarray
    iterations: int = 1
    hull: np.ndarray | None = None
    first_step: str = "central"
    formulation: str = "m34"
    distortion_centre: np.ndarray | None = None

    def outside(self, pixels, *, margin: float = 0.0) -> np.ndarray:
        """Which pixels lie outside the calibrated region (farther than ``margin`` px from the hull).

        There the correction is a polynomial extrapolated beyond the points it
        was fitted to, and can be wildly wrong (notebooks 05 and 07).
        """
        pixels = as_points(pixels, "pixels", 2, min_count=0)
        if self.hull is None or not len(pixels):
            return np.zeros(len(pixels), dtype=bool)
        if margin == 0.0 and len(self.hull) > 8:
            return ~_inside_convex(self.hull, pixels)
        edges = np.roll(self.hull, -1, axis=0) - self.hull
        lengths = np.linalg.norm(edges, axis=1)
        out = np.empty(len(pixels), dtype=bool)
        step = max(1, _OUTSIDE_CHUNK // len(self.hull))  # memory linear in the pixels, whatever the hull
        for start in range(0, len(pixels), step):
            rel = pixels[start:start + step, None, :] - self.hull[None, :, :]
            cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
            out[start:start + step] = (cross / lengths).min(axis=1) < -margin
        return out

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

    def project(self, world) -> np.ndarray:
        """The observed pixels of world points: the inverse of the correction applied to ``M X``.

        The paper's model maps observed pixels to ideal ones; this solves
        ``u + delta(u) = M X`` for ``u`` (:meth:`~stereocal.polynomial.ErrorModel.invert`),
        so that the model's residuals are measured in the observed image like
        every other method's. NaN where the correction cannot be inverted (it
        folds the image there, far outside the calibrated region).
        """
        return self.error_model.invert(project(self.M, as_points(world, "world", 3)))[0]

    def to_dict(self) -> dict:
        s = self.scaling
        return {"model": "paper", "M": self.M.tolist(), "M_initial": self.M_initial.tolist(),
                "orders": {"P": self.orders[0], "Q": self.orders[1]}, "basis": self.basis,
                "scaling": {"cu": s.cu, "cv": s.cv, "su": s.su, "sv": s.sv},
                "central": [int(i) for i in self.central], "n_central": int(len(self.central)),
                "iterations": self.iterations, "hull": None if self.hull is None else self.hull.tolist(),
                "delta_u": self.error_model.du.to_dict(), "delta_v": self.error_model.dv.to_dict(),
                "first_step": self.first_step, "formulation": self.formulation,
                "distortion_centre": None if self.distortion_centre is None else
                [float(x) for x in self.distortion_centre]}

    @classmethod
    def from_dict(cls, d: dict) -> "PaperCamera":
        """The camera :meth:`to_dict` wrote (raises :class:`InputError` naming a bad field). Every size
        is bounded before it is allocated: the orders (:data:`~stereocal.polynomial.MAX_ORDER`), the hull
        (:data:`MAX_HULL_VERTICES`), the central points and the iterations."""
        try:
            du, dv = (AxisPolynomial.from_dict(d[k]) for k in ("delta_u", "delta_v"))
            hull = d.get("hull")
            if hull is not None:
                if not isinstance(hull, list) or not 3 <= len(hull) <= MAX_HULL_VERTICES:
                    raise InputError(f"hull: expected a list of 3 to {MAX_HULL_VERTICES} vertices")
                hull = check_hull(as_points(hull, "hull", 2, min_count=3))
            central = d.get("central", [])
            if not isinstance(central, list) or len(central) > MAX_SAVED_CENTRAL:
                raise InputError(f"central: expected a list of at most {MAX_SAVED_CENTRAL} point indices")
            if not all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < 2**53 for i in central):
                raise InputError("central: expected non-negative integer point indices")
            iterations = d.get("iterations", 1)
            if isinstance(iterations, bool) or not isinstance(iterations, int) or not 1 <= iterations <= 10_000:
                raise InputError(f"iterations: expected an integer from 1 to 10000, got {iterations!r}")
            first_step, formulation = d.get("first_step", "central"), d.get("formulation", "m34")
            if first_step not in FIRST_STEPS:
                raise InputError(f"first_step: expected one of {FIRST_STEPS}, got {str(first_step)[:40]!r}")
            if formulation not in DLT_FORMULATIONS:
                raise InputError(f"formulation: expected one of {DLT_FORMULATIONS}, got {str(formulation)[:40]!r}")
            centre = d.get("distortion_centre")
            if centre is not None:
                if not isinstance(centre, list) or len(centre) != 2:
                    raise InputError("distortion_centre: expected [u, v] or null")
                centre = as_points(centre, "distortion_centre", 2).ravel()
            return cls(as_matrix(d["M"], "M", (3, 4)), as_matrix(d["M_initial"], "M_initial", (3, 4)),
                       ErrorModel(du, dv), np.asarray(central, dtype=int), iterations, hull, first_step, formulation,
                       centre)
        except StereocalError as exc:
            raise InputError(f"paper camera: {exc}") from None
        except (KeyError, TypeError, ValueError, OverflowError, AttributeError) as exc:
            raise InputError(f"paper camera: missing or malformed field ({exc.__class__.__name__}: {exc})") from None


def _inside_convex(hull: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """Which pixels lie in (or on) a counter-clockwise convex polygon: the fan of triangles from its
    first vertex, each pixel's triangle found by a binary search over the fan's directions
    (``O(N log H)``: cheap whatever the hull's size)."""
    v0, rest = hull[0], hull[1:] - hull[0]
    rel = pixels - v0

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    # side of each pixel against every fan direction would be N x H; the directions are sorted by
    # angle, so the number of directions a pixel is left of is found by bisection on their angles
    angles = np.arctan2(rest[:, 1], rest[:, 0])
    base = angles[0]
    turn = np.mod(angles - base, 2 * np.pi)
    turn[0] = 0.0
    at = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - base, 2 * np.pi)
    k = np.clip(np.searchsorted(turn, at, side="right") - 1, 0, len(rest) - 2)
    a, b = rest[k], rest[k + 1]
    tol = 1e-9 * float(np.abs(hull).max())
    in_fan = (cross(rest[0], rel) >= -tol * np.linalg.norm(rel, axis=1)) & \
             (cross(rel, rest[-1]) >= -tol * np.linalg.norm(rel, axis=1))
    in_triangle = cross(b - a, rel - a) >= -tol * np.linalg.norm(b - a, axis=1)
    return in_fan & in_triangle


def _center_of(image_size, image: np.ndarray) -> np.ndarray:
    if image_size is None:
        lo, hi = image.min(axis=0), image.max(axis=0)
        return (lo + hi) / 2.0
    return np.array([image_size[0] / 2.0, image_size[1] / 2.0])


@dataclass(frozen=True, eq=False)
class OrderFamily:
    """One camera fitted by the paper's method at several orders at once (Section 4, steps 1-3).

    ``delta_u`` depends only on P and ``delta_v`` only on Q, so each is fitted
    once per order, and M is refitted once per ``(P, Q)`` pair; the initial
    linear fit (step 1) is shared by all.

    Attributes
    ----------
    M_initial : ndarray (3, 4)
    central : ndarray of int
    du, dv : dict
        Order -> fitted :class:`AxisPolynomial`.
    M_by_orders : dict
        ``(P, Q)`` -> refitted M (eq. 8).
    failures : dict
        ``("u" or "v", order)`` -> why that polynomial could not be fitted.
    at_points : (dict, dict)
        ``delta_u`` by P and ``delta_v`` by Q at the calibration pixels, as the
        fit computed them (:meth:`errors_at` of those pixels, without its cost).
    """

    M_initial: np.ndarray
    central: np.ndarray
    du: dict
    dv: dict
    M_by_orders: dict
    failures: dict = field(default_factory=dict)
    at_points: tuple = ({}, {})
    first_step: str = "central"
    formulation: str = "m34"
    distortion_centre: np.ndarray | None = None

    def errors_at(self, uv: np.ndarray) -> tuple[dict, dict]:
        """``delta_u`` of every fitted P and ``delta_v`` of every fitted Q at the pixels ``uv`` (N, 2).

        One design matrix of the highest order serves every order (its terms
        graded so that each lower order's come first); ``uv`` must be a valid
        float array (no check: this runs inside the sweep's loops).
        """
        polys = [*self.du.values(), *self.dv.values()]
        if not polys:
            return {}, {}
        exps, positions = graded_exponents(max(poly.order for poly in polys), polys[0].basis)
        coef = np.zeros((len(exps), len(polys)))
        for j, poly in enumerate(polys):
            coef[positions[poly.order], j] = poly.coef
        values = design_from_exponents(polys[0].scaling.apply(uv), exps) @ coef
        n_u = len(self.du)
        return ({o: values[:, j] for j, o in enumerate(self.du)},
                {o: values[:, n_u + j] for j, o in enumerate(self.dv)})

    def camera(self, P: int, Q: int, iterations: int = 1, hull: np.ndarray | None = None) -> PaperCamera:
        """The :class:`PaperCamera` of orders ``(P, Q)`` (``hull``: see :class:`PaperCamera`)."""
        if (P, Q) not in self.M_by_orders:
            raise IllConditionedError(f"orders: (P, Q) = ({P}, {Q}) could not be fitted: "
                                      f"{self.failures.get(('u', P)) or self.failures.get(('v', Q))}")
        return PaperCamera(self.M_by_orders[(P, Q)], self.M_initial, ErrorModel(self.du[P], self.dv[Q]), self.central,
                           iterations, hull, self.first_step, self.formulation, self.distortion_centre)


def fit_order_family(world, image, orders_u, orders_v, *, image_size=None, options: PaperOptions = PaperOptions(),
                     strict: bool = True, initial=None, checked: bool = True) -> OrderFamily:
    """Steps 1-3 of Section 4 for every order in ``orders_u`` x ``orders_v`` (one camera).

    ``initial = (M_initial, central)`` replaces step 1 (used by the iterated
    variant). With ``strict=False`` an order that cannot be fitted is recorded
    in ``failures`` instead of raising. ``checked=False`` skips the checks of
    the points (duplicates, coplanarity, spread of the pixels) for callers that
    made them once, at their entry, before looping over subsets (the
    cross-validation folds): the central points' conditioning is still tested.
    """
    world = as_points(world, "world", 3, min_count=MIN_DLT_POINTS)
    image = as_points(image, "image", 2, min_count=MIN_DLT_POINTS)
    check_same_length(world=world, image=image)
    if checked:
        check_calibration_points(world, image)
    image_size = None if image_size is None else as_image_size(image_size)
    transforms = hartley_transforms(world, image)  # shared by the central search and the refits
    centre = None
    if initial is not None:
        M_initial, central = initial
    elif options.first_step == "radial":
        M_initial, centre = radial_first_step(world, image, _center_of(image_size, image), options.distortion_centre)
        central = np.arange(len(world))
    else:
        n = effective_n_central(len(world), options.n_central)
        central, equations = central_search(image, n, _center_of(image_size, image), world, transforms)
        M_initial = _central_fit(world[central], image[central], options.formulation, equations)
    error = project(M_initial, world) - image  # eq. (6): delta = ideal - observed
    sc = Scaling.make(options.scaling, image_size, image)
    fitted, failed, values = fit_axis_polynomials(image, error, set(orders_u) | set(orders_v), basis=options.basis,
                                                  scaling=sc, max_condition=options.max_condition,
                                                  names=("delta_u/delta_v",))
    if failed and strict and (set(failed) & (set(orders_u) | set(orders_v))):
        raise IllConditionedError(next(iter(failed.values())))
    du = {o: fitted[o][0] for o in orders_u if o in fitted}
    dv = {o: fitted[o][1] for o in orders_v if o in fitted}
    failures = {(axis, o): msg for o, msg in failed.items() for axis, orders in (("u", orders_u), ("v", orders_v))
                if o in orders}
    at_u, at_v = {P: values[P][:, 0] for P in du}, {Q: values[Q][:, 1] for Q in dv}
    family = OrderFamily(M_initial, central, du, dv, {}, failures, (at_u, at_v), options.first_step,
                         options.formulation, centre)
    pairs = [(P, Q) for P in orders_u for Q in orders_v if P in du and Q in dv]
    if pairs:
        corrected = np.empty((len(pairs), len(image), 2))  # eq. (8): every pair's corrected points
        corrected[:, :, 0] = image[:, 0] + np.stack([at_u[P] for P, _ in pairs])
        corrected[:, :, 1] = image[:, 1] + np.stack([at_v[Q] for _, Q in pairs])
        family.M_by_orders.update(zip(pairs, refit_dlt(world, corrected, formulation=options.formulation, world_transform=transforms[0])))
    return family


def radial_first_step(world: np.ndarray, image: np.ndarray, centre, distortion_centre: str = "image"):
    """Step 1 from every point: ``(M_initial, e)`` by the radial alignment constraint
    (:func:`~stereocal.radial.fit_radial_alignment`), ``e`` the image centre ``centre`` or, with
    ``distortion_centre="estimate"``, its estimate where the data determine it."""
    centre = np.asarray(centre, dtype=float)
    if distortion_centre == "estimate":
        centre = estimate_centre(world, image, centre)[0]
    return fit_radial_alignment(world, image, centre).M, centre


def check_calibration_points(world: np.ndarray, image: np.ndarray) -> None:
    """The checks of :func:`~stereocal.linear.fit_dlt` on a camera's calibration points: no duplicated
    world point, not coplanar, pixels not all identical or collinear."""
    check_duplicates(world, "world")
    check_not_coplanar(world, "world")
    check_image_spread(image, "image")


def _central_fit(world: np.ndarray, image: np.ndarray, formulation: str, equations) -> np.ndarray:
    """The linear model of the central points (step 1).

    :func:`central_points` has tested their conditioning on their normal
    ``equations`` (:class:`~stereocal.linear.DLTNormalEquations`); their checks
    were made on the whole set, so the fit solves those equations, with the
    origin-depth test of ``m34 = 1``. Unless no central set was tested or
    well-posed (``equations`` is None: every point, or the points the caller
    asked for): then :func:`~stereocal.linear.fit_dlt` fits them and says why it cannot.
    """
    if equations is None:
        return fit_dlt(world, image, formulation=formulation)
    normalized = equations.solve("normalized")[0]
    if formulation == "normalized":
        return normalized
    check_origin_depth(world, normalized)
    return equations.solve(formulation)[0]


def fit_paper_camera(world, image, *, image_size=None, orders=(3, 2),
                     options: PaperOptions = PaperOptions()) -> PaperCamera:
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
    orders : (int, int)
        ``(P, Q)`` of eq. (7). The paper's best: left (3, 2), right (3, 3).
    options : PaperOptions
        Basis, scaling, DLT formulation, central points, conditioning limit,
        iterations.

    Returns
    -------
    PaperCamera
    """
    P, Q = _order_pair(orders)
    fam = fit_order_family(world, image, [P], [Q], image_size=image_size, options=options)
    done = 1
    while done < options.iterations:
        M_prev = fam.M_by_orders[(P, Q)]
        fam = fit_order_family(world, image, [P], [Q], image_size=image_size, options=options,
                               initial=(M_prev, fam.central))
        done += 1
        if _relative_change(M_prev, fam.M_by_orders[(P, Q)]) < 1e-10:
            break
    return fam.camera(P, Q, done, hull=_convex_hull(np.asarray(image, dtype=float)))


def _convex_hull(pixels: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices of the convex hull of the pixels (``cv2.convexHull``, y up)."""
    index = cv2.convexHull(pixels.astype(np.float32), clockwise=False, returnPoints=False).ravel()
    return pixels[index]


def _order_pair(orders) -> tuple[int, int]:
    try:
        P, Q = (check_order(o) for o in orders)
    except (TypeError, ValueError, InputError):
        raise InputError(f"orders: expected a pair (P, Q) of integers from 0 to {MAX_ORDER}, got {orders!r}") from None
    return P, Q


def _relative_change(A: np.ndarray, B: np.ndarray) -> float:
    A, B = normalize_projection(A), normalize_projection(B)
    return float(np.abs(A - B).max() / np.abs(B).max())
