"""The printed correction coefficients against eq. (7): how many, and of what size?

Eq. (7) models the image error of each axis as a polynomial in the observed
pixel, ``delta_u = sum a_ik u^i v^k`` (order P) and ``delta_v = sum b_ik u^i v^k``
(order Q). Section 4 prints the four vectors ``A1, B1`` (left camera) and
``A2, B2`` (right camera) for the orders it chose. The number of printed
coefficients must match the basis, and their sizes must give corrections of a
few pixels.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..polynomial import Scaling, monomial_exponents, n_terms
from ..errors import InputError
from .transcription import (COEFFICIENT_VECTORS, coefficient_multiplier, half_unit, printed_coefficients,
                            printed_value, vector_order)

__all__ = ["coefficient_counts", "term_sizes", "coefficient_magnitudes", "coefficient_profiles"]


def coefficient_counts(values: pd.DataFrame) -> pd.DataFrame:
    """Printed coefficients of each vector against the two readings of eq. (7).

    ``tensor``: ``i, k = 0..P``, ``(P + 1)^2`` terms, as the summation limits of
    eq. (7) and of Section 4 say; ``total``: ``i + k <= P``, ``(P + 1)(P + 2)/2``,
    the only basis that has 10 terms (for P = 3), as in the abstract's "10
    correction parameters". A last row sums the four vectors.
    """
    n_abstract = int(printed_value(values, "n_correction_parameters", "", "abstract"))
    rows = []
    for name, (cam, axis, which) in COEFFICIENT_VECTORS.items():
        order = vector_order(values, name)
        n = len(printed_coefficients(values, name))
        nt, nd = n_terms(order, "tensor"), n_terms(order, "total")
        rows.append({"vector": name, "camera": cam, "axis": axis, "order": f"{which} = {order}", "printed": n,
                     "tensor": nt, "total": nd, "abstract": n_abstract,
                     "fits_tensor": n == nt, "fits_total": n == nd, "fits_abstract": n == n_abstract})
    t = pd.DataFrame(rows)
    total = {"vector": "all four", "camera": "", "axis": "", "order": "",
             "printed": int(t["printed"].sum()), "tensor": int(t["tensor"].sum()),
             "total": int(t["total"].sum()), "abstract": n_abstract}
    total.update(fits_tensor=total["printed"] == total["tensor"], fits_total=total["printed"] == total["total"],
                 fits_abstract=total["printed"] == n_abstract)
    return pd.concat([t, pd.DataFrame([total])], ignore_index=True)


def _exponents(order: int, basis: str, assignment: str) -> np.ndarray:
    if assignment == "loops":  # for i in 0..P, for k in 0..P: the order a double loop stores them
        return np.array([(i, k) for i in range(order + 1) for k in range(order + 1)
                         if basis == "tensor" or i + k <= order], dtype=int)
    return monomial_exponents(order, basis)


def term_sizes(values: pd.DataFrame, name: str, *, basis: str = "tensor", coordinates: str = "raw",
               point=None, assignment: str = "study", multiplier: float | None = None) -> pd.DataFrame:
    """Size of the correction each printed coefficient of ``name`` produces at one pixel.

    Parameters
    ----------
    name : {"A1", "B1", "A2", "B2"}
    basis : {"tensor", "total"}
        Reading of eq. (7) (:func:`stereocal.polynomial.monomial_exponents`).
    coordinates : {"raw", "scaled"}
        ``"raw"``: the powers are of raw pixels, as eq. (7) is written;
        ``"scaled"``: of pixels centred on the image centre and divided by the
        half-size (the study's default, in ``[-1, 1]``).
    point : (u, v), optional
        Pixel where the terms are evaluated; the image corner ``(W, H)`` of
        :data:`stereocal.scene.PAPER_IMAGE_SIZE` by default.
    assignment : {"study", "loops", "favourable"}
        Which monomial each printed number multiplies, since the paper does not
        say: ``"study"`` the order of ``monomial_exponents`` (total degree, then
        decreasing power of u); ``"loops"`` a double loop over i then k;
        ``"favourable"`` the smallest printed magnitudes on the largest monomials,
        using only the smallest monomials when fewer numbers are printed than
        the basis has terms (the assignment that makes the largest term, and
        the sum of the terms, as small as possible: a lower bound over all
        orderings). Printed numbers beyond the basis's length are left out
        (``"favourable"`` leaves out the largest).
    multiplier : float, optional
        Replaces the printed multiplier (to test another reading of it).

    Returns
    -------
    pandas.DataFrame
        One row per term used: ``position`` (1-based, in print), ``printed``
        (mantissa), ``coefficient`` (times the multiplier), ``i``, ``k``,
        ``monomial`` ``s^i t^k`` at the point and ``term_px`` = ``|coefficient x monomial|``.
        ``attrs`` records ``n_printed``, ``n_terms``, ``n_unassigned`` and the
        basis's largest monomial at the point.
    """
    from ..scene import PAPER_IMAGE_SIZE

    if assignment not in ("study", "loops", "favourable"):
        raise InputError(f"assignment: expected 'study', 'loops' or 'favourable', got {assignment!r}")
    if coordinates not in ("raw", "scaled"):
        raise InputError(f"coordinates: expected 'raw' or 'scaled', got {coordinates!r}")
    order = vector_order(values, name)
    c = printed_coefficients(values, name)
    mult = coefficient_multiplier(values, name) if multiplier is None else float(multiplier)
    point = np.asarray(PAPER_IMAGE_SIZE if point is None else point, dtype=float).reshape(1, 2)
    scaling = Scaling.make("image", PAPER_IMAGE_SIZE) if coordinates == "scaled" else Scaling()
    st = scaling.apply(point)[0]
    exps = _exponents(order, basis, assignment)
    mono = np.abs(st[0]) ** exps[:, 0] * np.abs(st[1]) ** exps[:, 1]
    n = min(len(c), len(exps))
    positions = np.arange(1, len(c) + 1)
    if assignment == "favourable":
        keep = np.sort(np.argsort(np.abs(c), kind="stable")[:n])  # the n smallest magnitudes
        by_size = keep[np.argsort(np.abs(c[keep]), kind="stable")]  # ascending magnitude
        slots = np.argsort(mono, kind="stable")[:n][::-1]  # the n smallest monomials, descending
        pos, e, m = positions[by_size], exps[slots], mono[slots]
        cc = c[by_size]
    else:
        pos, e, m, cc = positions[:n], exps[:n], mono[:n], c[:n]
    table = pd.DataFrame({"position": pos, "printed": cc, "coefficient": cc * mult, "i": e[:, 0], "k": e[:, 1],
                          "monomial": m, "term_px": np.abs(cc * mult) * m})
    table.attrs.update(n_printed=len(c), n_terms=len(exps), n_unassigned=len(c) - n,
                       largest_monomial=float(mono.max()))
    return table.sort_values("position", kind="stable").reset_index(drop=True)


def coefficient_magnitudes(values: pd.DataFrame, *, point=None, negligible_px: float = 0.01,
                           rounding_limit_px: float = 1.0, multipliers: dict | None = None) -> pd.DataFrame:
    """Can the printed coefficients be those of a correction of a few pixels?

    For each vector, basis and coordinates (see :func:`term_sizes`), at the
    image corner by default:

    * ``largest_term_px`` with the study's ordering, and ``favourable_largest_px``
      and ``favourable_sum_px``, the lower bounds over every ordering;
    * ``rounding_px``: half a unit of the finest printed digit of the vector
      (over its unflagged tokens) times its multiplier times the basis's
      largest monomial at the point, a
      lower bound of how much the printed rounding alone leaves the correction
      undetermined, whatever the ordering;
    * ``max_correction_px``: ``sum |c| x monomial``, an upper bound of the
      correction the printed vector can produce there (study ordering);
    * ``too_coarse``: ``rounding_px > rounding_limit_px``;
      ``negligible``: ``max_correction_px < negligible_px``.

    ``multipliers`` (``{"A1": 1e-4, ...}``) replaces printed multipliers, to
    test another reading of them.
    """
    rows = []
    for name in COEFFICIENT_VECTORS:
        sel = values[(values["quantity"] == name) & ~values["uncertain"]]
        finest = min(half_unit(t) for t in sel["printed_text"])
        mult = (multipliers or {}).get(name, coefficient_multiplier(values, name))
        for basis in ("tensor", "total"):
            for coords in ("raw", "scaled"):
                study = term_sizes(values, name, basis=basis, coordinates=coords, point=point, multiplier=mult)
                fav = term_sizes(values, name, basis=basis, coordinates=coords, point=point, assignment="favourable",
                                 multiplier=mult)
                rounding = finest * mult * study.attrs["largest_monomial"]
                rows.append({"vector": name, "multiplier": mult, "basis": basis, "coordinates": coords,
                             "printed": study.attrs["n_printed"], "terms": study.attrs["n_terms"],
                             "largest_term_px": study["term_px"].max(),
                             "favourable_largest_px": fav["term_px"].max(),
                             "favourable_sum_px": fav["term_px"].sum(),
                             "max_correction_px": study["term_px"].sum(),
                             "rounding_px": rounding, "too_coarse": rounding > rounding_limit_px,
                             "negligible": study["term_px"].sum() < negligible_px})
    return pd.DataFrame(rows)


def coefficient_profiles(values: pd.DataFrame) -> pd.DataFrame:
    """Do the printed vectors share one magnitude profile, position by position?

    For each pair of vectors of the same length: the correlation of
    ``log10 |printed|`` over the positions where both are non-zero, the median
    of ``|log10 (|a| / |b|)|`` (decades apart, mantissas only), the number of
    positions compared, and the ratio of the printed multipliers. Vectors of
    the same basis and points fitted to errors of the same size have profiles
    set by the monomials; a shared profile with multipliers 1e4 apart makes one
    axis's correction 1e4 times the other's.
    """
    names = list(COEFFICIENT_VECTORS)
    rows = []
    for a_i, a in enumerate(names):
        for b in names[a_i + 1:]:
            ca, cb = printed_coefficients(values, a), printed_coefficients(values, b)
            if len(ca) != len(cb):
                continue
            ok = (ca != 0) & (cb != 0)
            la, lb = np.log10(np.abs(ca[ok])), np.log10(np.abs(cb[ok]))
            rows.append({"pair": f"{a} vs {b}", "positions": int(ok.sum()),
                         "log_correlation": float(np.corrcoef(la, lb)[0, 1]),
                         "median_decades_apart": float(np.median(np.abs(la - lb))),
                         "same_sign": int(np.sum(np.sign(ca[ok]) == np.sign(cb[ok]))),
                         "multiplier_ratio": coefficient_multiplier(values, b) / coefficient_multiplier(values, a)})
    return pd.DataFrame(rows)
