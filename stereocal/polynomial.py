"""The error polynomials of eq. (7): their basis, the scaling of their variables, their fits.

    delta_u = sum a_ik u^i v^k  (order P),    delta_v = sum b_ik u^i v^k  (order Q).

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

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from .errors import IllConditionedError, InputError
from .numeric import singular_values
from .validation import as_points, check_numbers, number

__all__ = ["BASES", "SCALINGS", "MAX_CONDITION", "Scaling", "monomial_exponents", "n_terms", "design_matrix",
           "design_from_exponents", "design_gradients", "design_condition", "AxisPolynomial", "fit_axis_polynomial",
           "graded_exponents", "PolynomialFits", "fit_axis_polynomials", "ErrorModel", "MAX_ORDER", "check_order"]

BASES = ("tensor", "total")
SCALINGS = ("image", "bbox", "raw")
#: Design matrices with a larger 2-norm condition number are refused.
MAX_CONDITION = 1e12
#: Highest order of eq. (7) the package fits or reads: 169 coefficients per axis in the tensor
#: basis, far beyond what any calibration target's points support (the study uses 2 to 6), and a
#: bound on what an argument or a calibration file can make it allocate.
MAX_ORDER = 12
#: :meth:`ErrorModel.invert` stops when the correction of its pixels is this close (px) to the target.
INVERSION_TOLERANCE = 1e-10
MAX_INVERSION_ITERATIONS = 50
EPS = np.finfo(float).eps


@dataclass(frozen=True)
class Scaling:
    """Affine map of pixels to the polynomial's variables: ``((u - cu)/su, (v - cv)/sv)``."""

    cu: float = 0.0
    cv: float = 0.0
    su: float = 1.0
    sv: float = 1.0

    def apply(self, uv: np.ndarray) -> np.ndarray:
        return (uv - np.array([self.cu, self.cv])) / np.array([self.su, self.sv])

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
    return _exponents(check_order(order), _check_basis(basis))


def _check_basis(basis) -> str:
    if basis not in BASES:
        raise InputError(f"basis: expected one of {BASES}, got {basis!r}")
    return basis


def check_order(order) -> int:
    """``order`` as an int, or :class:`InputError` unless it is an integer in ``0..MAX_ORDER``."""
    try:
        ok = not isinstance(order, bool) and int(order) == order and 0 <= order <= MAX_ORDER
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError(f"order: expected an integer from 0 to {MAX_ORDER}, got {order!r}")
    return int(order)


@functools.lru_cache(maxsize=None)
def _exponents(order: int, basis: str) -> np.ndarray:
    pairs = [(i, k) for i in range(order + 1) for k in range(order + 1)
             if basis == "tensor" or i + k <= order]
    pairs.sort(key=lambda p: (p[0] + p[1], -p[0]))
    out = np.array(pairs, dtype=int)
    out.flags.writeable = False  # cached: shared by every caller
    return out


def n_terms(order: int, basis: str = "tensor") -> int:
    """Coefficients of one polynomial of eq. (7): ``(P + 1)^2`` (tensor) or ``(P + 1)(P + 2) / 2`` (total)."""
    p = check_order(order)
    return (p + 1) ** 2 if _check_basis(basis) == "tensor" else (p + 1) * (p + 2) // 2


def design_matrix(uv: np.ndarray, order: int, basis: str, scaling: Scaling) -> np.ndarray:
    """Columns ``s^i t^k`` of the scaled pixels ``(s, t)`` for each term of eq. (7)."""
    return design_from_exponents(scaling.apply(uv), monomial_exponents(order, basis))


def design_from_exponents(st: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Columns ``s^i t^k`` of already scaled pixels ``st`` for the exponents ``exps`` ``(T, 2)``.

    Vectorised: powers are computed once per variable and combined by indexing.
    """
    order = int(exps.max()) if len(exps) else 0
    powers = np.empty((2, len(st), order + 1))  # by repeated products: cheaper than ** per power
    powers[:, :, 0] = 1.0
    for p in range(1, order + 1):
        powers[:, :, p] = powers[:, :, p - 1] * st.T
    return powers[0][:, exps[:, 0]] * powers[1][:, exps[:, 1]]


def design_gradients(st: np.ndarray, exps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The columns' derivatives ``(i s^(i-1) t^k, k s^i t^(k-1))`` with respect to the scaled
    pixel ``(s, t)`` (:func:`design_from_exponents`), each ``(N, T)``."""
    order = int(exps.max()) if len(exps) else 0
    powers = np.empty((2, len(st), order + 1))
    powers[:, :, 0] = 1.0
    for p in range(1, order + 1):
        powers[:, :, p] = powers[:, :, p - 1] * st.T
    i, k = exps[:, 0], exps[:, 1]
    lower_i, lower_k = np.maximum(i - 1, 0), np.maximum(k - 1, 0)
    d_s = i * powers[0][:, lower_i] * powers[1][:, k]
    d_t = k * powers[0][:, i] * powers[1][:, lower_k]
    return d_s, d_t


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

    def gradient(self, uv) -> np.ndarray:
        """``(d delta / du, d delta / dv)`` at observed pixels, shape ``(N, 2)``."""
        uv = as_points(uv, "pixels", 2)
        d_s, d_t = design_gradients(self.scaling.apply(uv), self.exponents)
        return np.column_stack([d_s @ self.coef / self.scaling.su, d_t @ self.coef / self.scaling.sv])

    def to_dict(self) -> dict:
        s = self.scaling
        return {"order": self.order, "basis": self.basis,
                "exponents": self.exponents.tolist(), "coef": self.coef.tolist(),
                "scaling": {"cu": s.cu, "cv": s.cv, "su": s.su, "sv": s.sv}, "condition": self.condition}

    @classmethod
    def from_dict(cls, d: dict) -> "AxisPolynomial":
        """The polynomial :meth:`to_dict` wrote; the coefficient count must match order and basis
        (the order is bounded, :data:`MAX_ORDER`, before anything is allocated)."""
        if not isinstance(d, dict):
            raise InputError(f"polynomial: expected an object, got {type(d).__name__}")
        order, basis = check_order(d["order"]), _check_basis(d["basis"])
        expected = n_terms(order, basis)
        if not isinstance(d["coef"], list) or len(d["coef"]) != expected:
            raise InputError(f"coef: expected a list of {expected} coefficients for order {order} ({basis} basis)")
        check_numbers(d["coef"], "coef")
        coef = np.asarray(d["coef"], dtype=float)
        if coef.shape != (expected,) or not np.isfinite(coef).all():
            raise InputError(f"coef: expected {expected} finite coefficients for order {order} ({basis} basis)")
        if not isinstance(d["scaling"], dict):
            raise InputError("scaling: expected an object with cu, cv, su, sv")
        scaling = Scaling(**{k: number(d["scaling"][k], f"scaling.{k}") for k in ("cu", "cv", "su", "sv")})
        if not (np.isfinite([scaling.cu, scaling.cv, scaling.su, scaling.sv]).all() and scaling.su > 0
                and scaling.sv > 0):
            raise InputError("scaling: expected finite cu, cv and positive su, sv")
        condition = d.get("condition")
        return cls(order, basis, coef, scaling, np.nan if condition is None else float(condition))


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
    uv = as_points(uv, "uv", 2)
    target = np.asarray(target, dtype=float)
    if target.shape != (len(uv),):
        raise InputError(f"target: expected shape ({len(uv)},), one value per pixel, got {target.shape}")
    if not np.isfinite(target).all():
        raise InputError("target: contains NaN or infinite values")
    fitted, failures, _ = fit_axis_polynomials(uv, target[:, None], [order], basis=basis,
                                               scaling=scaling, max_condition=max_condition, names=(name,))
    if failures:
        raise IllConditionedError(failures[order])
    return fitted[order][0]


@functools.lru_cache(maxsize=None)
def graded_exponents(order: int, basis: str) -> tuple[np.ndarray, dict]:
    """Exponents of ``order`` ordered so that every lower order's terms come first, and, for every
    order up to it, the positions of its terms (in :func:`monomial_exponents` order) among them."""
    exps = monomial_exponents(order, basis)
    key = exps.max(axis=1) if basis == "tensor" else exps.sum(axis=1)
    graded = exps[np.lexsort((-exps[:, 0], exps.sum(axis=1), key))]
    graded.flags.writeable = False
    index = {tuple(e): k for k, e in enumerate(graded.tolist())}
    positions = {p: np.array([index[tuple(e)] for e in monomial_exponents(p, basis).tolist()])
                 for p in range(order + 1)}
    return graded, positions


class PolynomialFits(NamedTuple):
    """What :func:`fit_axis_polynomials` returns.

    fitted : dict
        Order -> one :class:`AxisPolynomial` per column of ``targets``.
    failures : dict
        Order -> why it cannot be fitted (fewer points than coefficients, or a
        condition number above ``max_condition``).
    values : dict
        Order -> the fitted polynomials at the fitted pixels, ``(N, n_targets)``
        (the corrections eq. 8 applies to the calibration points).
    """

    fitted: dict
    failures: dict
    values: dict


def fit_axis_polynomials(uv: np.ndarray, targets: np.ndarray, orders, *, basis: str = "tensor",
                         scaling: Scaling = Scaling(), max_condition: float = MAX_CONDITION,
                         names=("delta",)) -> PolynomialFits:
    """Least-squares fits of eq. (7) to each column of ``targets`` at every order, from one factorisation.

    The terms of the largest order are ordered so that each lower order's come
    first (:func:`graded_exponents`). One QR decomposition of that design matrix,
    with the targets as extra columns, gives every order's least squares (the
    leading block of the triangular factor, whose inverse's leading block is its
    inverse) and its exact condition number (the singular values of that block),
    for all targets at once. Where the condition number is so large that a
    pseudo-inverse would truncate singular values (only with ``max_condition``
    raised beyond about 1e13), the order is fitted by SVD as ``numpy.linalg.lstsq`` does.
    """
    orders = sorted(set(check_order(o) for o in orders))
    # the largest order there are points for: no column is built for an order that cannot be fitted
    affordable = [o for o in orders if n_terms(o, basis) <= len(uv)] or orders[:1]
    top, positions = graded_exponents(affordable[-1], basis)
    A = design_from_exponents(scaling.apply(uv), top)
    n_top = len(top)
    factored = scipy.linalg.lapack.dgeqrf(np.concatenate([A, targets], axis=1))[0]  # Householder QR
    R, qt = np.triu(factored[:n_top, :n_top]), factored[:n_top, n_top:]  # and Q^T targets
    failures, conds = {}, {}
    for order in orders:
        p = n_terms(order, basis)
        if len(uv) < p or order > affordable[-1]:
            failures[order] = (f"{names[0]}: order {order} ({basis} basis) has {p} coefficients but only "
                               f"{len(uv)} points to fit them; lower the order or add points")
            continue
        s = singular_values(R[:p, :p])
        conds[order] = cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
        if not cond <= max_condition:
            failures[order] = (f"{names[0]}: the order-{order} design matrix has condition number {cond:.2e} > "
                               f"{max_condition:.0e}; the coefficients cannot be trusted (scale the coordinates "
                               "or lower the order)")
    direct = [o for o, c in conds.items() if o not in failures and c * max(len(uv), n_terms(o, basis)) * EPS < 1]
    if direct:  # one triangular inverse: the leading block of the inverse is the inverse of the leading block
        R_inv = scipy.linalg.lapack.dtrtri(R[:n_terms(direct[-1], basis), :n_terms(direct[-1], basis)])[0]
    fitted, values = {}, {}
    for order in (o for o in orders if o not in failures):
        p = n_terms(order, basis)
        if order in direct:
            graded = R_inv[:p, :p] @ qt[:p]
            values[order] = A[:, :p] @ graded
            coef = graded[positions[order]]
        else:
            coef = np.linalg.lstsq(A[:, positions[order]], targets, rcond=None)[0]
            values[order] = A[:, positions[order]] @ coef
        fitted[order] = [AxisPolynomial(order, basis, coef[:, k].copy(), scaling, conds[order])
                         for k in range(targets.shape[1])]
    return PolynomialFits(fitted, failures, values)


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

    def jacobian(self, uv) -> np.ndarray:
        """The Jacobian of :meth:`correct` at observed pixels, ``(N, 2, 2)``: ``I + d delta / d(u, v)``."""
        return self._corrected_and_jacobian(as_points(uv, "pixels", 2))[1]

    def _corrected_and_jacobian(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`correct` and :meth:`jacobian` of valid pixels from one table of powers (the inner step of
        :meth:`invert`); falls back to each polynomial's own when their scalings differ."""
        du, dv = self.du, self.dv
        J = np.empty((len(uv), 2, 2))
        if du.scaling != dv.scaling:
            J[:, 0], J[:, 1] = du.gradient(uv), dv.gradient(uv)
            corrected = uv + np.column_stack([du(uv), dv(uv)])
        else:
            # delta = sum_ik c_ik s^i t^k = rows of (S C) . T, with S = [s^i], T = [t^k] and C the grid of
            # coefficients: two small matrix products per polynomial and its two derivatives, no gathers
            st = du.scaling.apply(uv)
            top = max(du.order, dv.order)
            powers = np.empty((2, len(st), top + 1))
            slopes = np.zeros((2, len(st), top + 1))  # d s^i / ds = i s^(i-1)
            powers[:, :, 0] = 1.0
            for p in range(1, top + 1):
                powers[:, :, p] = powers[:, :, p - 1] * st.T
                slopes[:, :, p] = p * powers[:, :, p - 1]
            corrected = uv.copy()
            for axis, poly in enumerate((du, dv)):
                n = poly.order + 1
                grid = np.zeros((n, n))
                grid[poly.exponents[:, 0], poly.exponents[:, 1]] = poly.coef
                S, T = powers[0][:, :n], powers[1][:, :n]
                SC = S @ grid
                corrected[:, axis] += np.einsum("ij,ij->i", SC, T)
                J[:, axis, 0] = np.einsum("ij,ij->i", slopes[0][:, :n] @ grid, T) / poly.scaling.su
                J[:, axis, 1] = np.einsum("ij,ij->i", SC, slopes[1][:, :n]) / poly.scaling.sv
        J[:, 0, 0] += 1.0
        J[:, 1, 1] += 1.0
        return corrected, J

    def invert(self, ideal, *, tolerance: float = INVERSION_TOLERANCE,
               max_iterations: int = MAX_INVERSION_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
        """The observed pixels whose correction is ``ideal``: solve ``u + delta(u) = ideal`` (eq. 6).

        Newton's method from ``ideal - delta(ideal)`` (the first-order inverse),
        every point at once. A point converges when the correction of its
        solution is within ``tolerance`` px of ``ideal`` and the Jacobian there
        keeps the image's orientation (``det > 0``: the correction does not fold
        the image onto itself, so the solution is the one the correction maps
        there without ambiguity). Returns the pixels ``(N, 2)``, NaN where a
        point did not converge, and which converged. ``tolerance`` is widened
        by the round-off of pixels too large for it (8 eps times the coordinate).

        Inside the region the polynomials were fitted on, the correction is a
        few percent from the identity and Newton converges in a few steps;
        far outside it the polynomial can fold, and there the observed pixel of
        a 3-D point is not defined by the model.
        """
        ideal = as_points(ideal, "ideal", 2)
        # the tolerance, widened where the pixels are so large that it is below their round-off
        tol = tolerance + 8 * EPS * np.abs(ideal).max(axis=1)
        u = ideal - self(ideal)
        active = np.ones(len(u), dtype=bool)
        residual = np.full(len(u), np.inf)
        for _ in range(max_iterations):
            idx = np.flatnonzero(active)
            if not len(idx):
                break
            corrected, J = self._corrected_and_jacobian(u[idx])
            r = corrected - ideal[idx]
            residual[idx] = np.hypot(r[:, 0], r[:, 1])
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            done = residual[idx] <= tol[idx]
            active[idx[done]] = False
            step = idx[~done]
            if not len(step):
                break
            J, r, det = J[~done], r[~done], det[~done]
            with np.errstate(divide="ignore", invalid="ignore"):
                shift_u = (J[:, 1, 1] * r[:, 0] - J[:, 0, 1] * r[:, 1]) / det
                shift_v = (J[:, 0, 0] * r[:, 1] - J[:, 1, 0] * r[:, 0]) / det
            u[step, 0] -= shift_u
            u[step, 1] -= shift_v
            diverged = ~np.isfinite(u[step]).all(axis=1)
            active[step[diverged]] = False
        with np.errstate(all="ignore"):
            J = self._corrected_and_jacobian(np.where(np.isfinite(u), u, 0.0))[1]
        folded = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0] <= 0
        converged = (residual <= tol) & ~folded & np.isfinite(u).all(axis=1)
        u[~converged] = np.nan
        return u, converged
