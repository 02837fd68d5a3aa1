"""The printed projection matrices against eq. (4): decomposition, rotation, doubtful entries.

Eq. (4) writes ``M = M1 M2`` with ``M1`` the zero-skew intrinsics and ``M2`` a
rotation and translation. Decomposing a printed M by the closed-form formula
the paper cites (Ma & Zhang 1998, its ref. [9];
:func:`stereocal.linear.decompose_projection`) must give back the printed
intrinsics and an orthonormal R. Where it does not, the doubtful entries of the
transcription (m13 of M_l, m21 of M_r) are solved for: which value would make
the printed numbers one camera?

Rounding is part of the audit: every printed entry of M has three decimals, so
each is known to +-0.0005 only. :func:`rounding_spread` propagates these
half-units to any derived quantity (linearised worst case), and a difference is
called an inconsistency only when it exceeds that spread.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pandas as pd

from ..camera import Intrinsics
from ..errors import InputError
from ..linear import decompose_projection
from ..validation import as_matrix
from .transcription import (CAMERAS, INTRINSIC_NAMES, entry_position, half_unit, matrix_half_units,
                            printed_intrinsics, printed_matrix, printed_row)

__all__ = ["rounding_spread", "closed_form_intrinsics", "row_norm_intrinsics", "intrinsics_comparison",
           "rotation_consistency", "rotation_table", "focal_length_hypothesis", "evaluate_reading",
           "entry_conditions", "reading_table", "entry_scan", "plausible_m13", "m3_norms", "working_distances"]


def rounding_spread(fun: Callable[[np.ndarray], float], M, half_units, *, skip: tuple = ()) -> float:
    """Linearised worst-case change of ``fun(M)`` when every entry moves by its half-unit.

    ``sum_ij |fun(M + h_ij e_ij) - fun(M - h_ij e_ij)| / 2`` over the entries
    (entries named in ``skip``, e.g. the unknown being solved for, are held fixed).
    A difference between a printed and a recomputed quantity smaller than this
    can be rounding; a larger one cannot. ``fun`` may return an array (several
    quantities from one evaluation): the result is then one spread per element.
    """
    M = as_matrix(M, "M", (3, 4))
    h = np.broadcast_to(np.asarray(half_units, dtype=float), (3, 4))
    skipped = {entry_position(s) for s in skip}
    total = 0.0
    for i in range(3):
        for j in range(4):
            if (i, j) in skipped or h[i, j] == 0:
                continue
            up, down = M.copy(), M.copy()
            up[i, j] += h[i, j]
            down[i, j] -= h[i, j]
            total = total + np.abs(np.asarray(fun(up)) - np.asarray(fun(down))) / 2.0
    return float(total) if np.ndim(total) == 0 else total


def closed_form_intrinsics(M) -> dict:
    """``alpha_x, alpha_y, u0, v0`` of M by Ma & Zhang's closed form (the paper's ref. [9]).

    ``u0 = m1.m3/|m3|^2``, ``alpha_x = |m1 x m3|/|m3|^2`` and the same for v
    (:func:`stereocal.linear.decompose_projection`, ``method="closed_form"``).
    """
    d = decompose_projection(M, method="closed_form")
    return {"alpha_x": d.fx, "alpha_y": d.fy, "u0": d.cx, "v0": d.cy}


def row_norm_intrinsics(M) -> dict:
    """The hypothesis that the paper took ``alpha_x = |m1|`` and ``alpha_y = |m2|``.

    For a zero-skew camera scaled to ``|m3| = 1``, eq. (4) gives
    ``m1 = alpha_x r1 + u0 r3``, so ``|m1| = sqrt(alpha_x^2 + u0^2)``: taking the
    row norm for the focal length forgets the ``u0^2`` term. ``u0`` and ``v0``
    are the closed-form ones (this hypothesis concerns the focal lengths only).
    """
    M = as_matrix(M, "M", (3, 4))
    out = closed_form_intrinsics(M)
    out["alpha_x"] = float(np.linalg.norm(M[0, :3]))
    out["alpha_y"] = float(np.linalg.norm(M[1, :3]))
    return out


def intrinsics_comparison(values: pd.DataFrame, *, replace: dict | None = None) -> pd.DataFrame:
    """Printed intrinsics against those decomposed from the printed M (Section 4, step 3).

    For each camera and parameter: the printed value; the closed-form value
    from the printed M (eq. 4 decomposed by ref. [9]); the difference in px and
    relative; the rounding spread of the closed-form value (three printed
    decimals per entry) plus half a unit of the printed value's last digit;
    whether the difference is within it; and the same for the row-norm
    hypothesis (:func:`row_norm_intrinsics`).

    ``replace`` is ``{camera: {entry: value}}``, to test other readings.
    """
    rows = []
    for cam in CAMERAS:
        M = printed_matrix(values, cam, replace=(replace or {}).get(cam))
        h = matrix_half_units(values, cam)
        printed = printed_intrinsics(values, cam)
        cf, rn = closed_form_intrinsics(M), row_norm_intrinsics(M)
        # one decomposition per perturbed M gives the spreads of all four parameters
        spread_cf = rounding_spread(lambda A: [closed_form_intrinsics(A)[n] for n in INTRINSIC_NAMES], M, h)
        spread_rn = rounding_spread(lambda A: [row_norm_intrinsics(A)[n] for n in INTRINSIC_NAMES], M, h)
        for k, (name, p) in enumerate(zip(INTRINSIC_NAMES, (printed.fx, printed.fy, printed.cx, printed.cy))):
            own = half_unit(printed_row(values, name, cam)["printed_text"].split("=")[-1])
            tol_cf, tol_rn = spread_cf[k] + own, spread_rn[k] + own
            rows.append({"camera": cam, "parameter": name, "printed": p,
                         "closed_form": cf[name], "diff_px": cf[name] - p, "rel_diff": (cf[name] - p) / p,
                         "rounding_px": tol_cf, "closed_form_consistent": abs(cf[name] - p) <= tol_cf,
                         "row_norm": rn[name], "row_norm_diff_px": rn[name] - p, "row_norm_rounding_px": tol_rn,
                         "row_norm_consistent": abs(rn[name] - p) <= tol_rn})
    return pd.DataFrame(rows)


def rotation_consistency(M, intrinsics: Intrinsics | None = None) -> dict:
    """How far from orthonormal is the rotation R hidden in M (eq. 4: ``M = M1 M2``)?

    Parameters
    ----------
    M : array_like (3, 4)
    intrinsics : Intrinsics, optional
        Without it, R is the closed-form one of ref. [9]
        (``r1 = (m1 - u0 m3)/(alpha_x |m3|)`` with ``u0, alpha_x`` from M itself):
        then ``|r1| = |r2| = |r3| = 1`` and ``r1.r3 = r2.r3 = 0`` *by construction*
        and the only possible inconsistency is ``r1.r2`` (a skewed M). With it,
        R is ``K^-1 M / |m3|`` for the given (e.g. printed) intrinsics, and every
        norm and dot product is a test that M and those intrinsics belong to one
        camera.

    Returns
    -------
    dict
        ``norm_r1, norm_r2, norm_r3``, ``r1.r2, r1.r3, r2.r3``,
        ``angle_r1_r2_deg`` (90 for a real camera), ``det`` and
        ``max_dev`` = ``max |R R^T - I|`` (0 for a rotation).
    """
    M = as_matrix(M, "M", (3, 4))
    if intrinsics is None:
        R = decompose_projection(M, method="closed_form").R
    else:
        A = M[:, :3] / np.linalg.norm(M[2, :3])
        A = -A if np.linalg.det(A) < 0 else A
        R = np.linalg.solve(intrinsics.K, A)
    n = np.linalg.norm(R, axis=1)
    G = R @ R.T
    cos12 = G[0, 1] / (n[0] * n[1])
    return {"norm_r1": n[0], "norm_r2": n[1], "norm_r3": n[2],
            "r1.r2": G[0, 1], "r1.r3": G[0, 2], "r2.r3": G[1, 2],
            "angle_r1_r2_deg": float(np.degrees(np.arccos(np.clip(cos12, -1.0, 1.0)))),
            "det": float(np.linalg.det(R)), "max_dev": float(np.abs(G - np.eye(3)).max())}


def rotation_table(values: pd.DataFrame, readings: dict | None = None) -> pd.DataFrame:
    """:func:`rotation_consistency` of each printed M, alone and with the printed intrinsics.

    ``readings`` maps a label to ``(camera, {entry: value})``; by default the
    printed M_l and M_r. One row per (reading, which R).
    """
    readings = readings or {"M_l as printed": ("left", {}), "M_r as printed": ("right", {})}
    rows = []
    for label, (cam, repl) in readings.items():
        M = printed_matrix(values, cam, replace=repl)
        h = matrix_half_units(values, cam)
        for which, intr in (("closed form (M alone)", None), ("printed intrinsics", printed_intrinsics(values, cam))):
            spread = rounding_spread(lambda A, k=intr: rotation_consistency(A, k)["angle_r1_r2_deg"], M, h)
            rows.append({"reading": label, "R from": which, **rotation_consistency(M, intr),
                         "angle_rounding_deg": spread})
    return pd.DataFrame(rows)


def focal_length_hypothesis(values: pd.DataFrame, *, m13=None) -> pd.DataFrame:
    """If the printed alpha are ``sqrt(alpha^2 + c^2)`` (:func:`row_norm_intrinsics`),
    what are the real focal lengths, and does M give them?

    For each camera and axis: the printed alpha and principal coordinate c,
    ``sqrt(alpha_printed^2 - c^2)``, the closed-form alpha of the printed M
    (M_l with ``m13``, :func:`plausible_m13` by default) and their difference.
    """
    m13 = plausible_m13(values) if m13 is None else m13
    rows = []
    for cam in CAMERAS:
        intr = printed_intrinsics(values, cam)
        M = printed_matrix(values, cam, replace={"m13": m13} if cam == "left" else None)
        cf = closed_form_intrinsics(M)
        for axis, alpha, c in (("x", intr.fx, intr.cx), ("y", intr.fy, intr.cy)):
            corrected = math.sqrt(alpha**2 - c**2)
            rows.append({"camera": cam, "axis": axis, "printed_alpha": alpha, "printed_c": c,
                         "sqrt(alpha^2 - c^2)": corrected, "closed_form_alpha": cf[f"alpha_{axis}"],
                         "diff_px": cf[f"alpha_{axis}"] - corrected,
                         "rel_diff": (cf[f"alpha_{axis}"] - corrected) / corrected})
    table = pd.DataFrame(rows)
    table.attrs["m13"] = m13
    return table


# --------------------------------------------------------------------------------------
# The doubtful entries: m13 of M_l, m21 of M_r
# --------------------------------------------------------------------------------------

def evaluate_reading(M, intrinsics: Intrinsics) -> dict:
    """What one reading of M implies: closed-form intrinsics, skew angle, row norms,
    and the norms and dot products of R with the printed intrinsics."""
    M = as_matrix(M, "M", (3, 4))
    cf = closed_form_intrinsics(M)
    alone = rotation_consistency(M)
    joint = rotation_consistency(M, intrinsics)
    return {"u0": cf["u0"], "v0": cf["v0"], "alpha_x": cf["alpha_x"], "alpha_y": cf["alpha_y"],
            "angle_r1_r2_deg": alone["angle_r1_r2_deg"],
            "norm_m1": float(np.linalg.norm(M[0, :3])), "norm_m2": float(np.linalg.norm(M[1, :3])),
            "printed_K_norm_r1": joint["norm_r1"], "printed_K_norm_r2": joint["norm_r2"],
            "printed_K_r1.r2": joint["r1.r2"], "printed_K_r1.r3": joint["r1.r3"],
            "printed_K_r2.r3": joint["r2.r3"]}


def _conditions(row: int, intr: Intrinsics) -> list[tuple[str, int, Callable[[np.ndarray], float]]]:
    """Conditions a consistent (M, printed intrinsics) pair satisfies that involve row ``row`` of M.

    Each is ``(label, degree in one entry of that row, g)`` with ``g(M) = 0`` when met.
    """
    alpha = intr.fx if row == 0 else intr.fy
    centre = intr.cx if row == 0 else intr.cy
    axis, c = ("r1", "u0") if row == 0 else ("r2", "v0")

    def norm_r(M):
        m3 = M[2, :3]
        r = (M[row, :3] / np.linalg.norm(m3) - centre * m3 / np.linalg.norm(m3)) / alpha
        return float(r @ r - 1.0)

    def centre_eq(M):
        m3 = M[2, :3]
        return float(M[row, :3] @ m3 / (m3 @ m3) - centre)

    def row_norm(M):
        return float(M[row, :3] @ M[row, :3] - alpha**2)

    def closed_alpha(M):  # (closed-form alpha)^2 |m3|^4 - (printed alpha)^2 |m3|^4
        m3 = M[2, :3]
        cr = np.cross(M[row, :3], m3)
        return float(cr @ cr - alpha**2 * (m3 @ m3) ** 2)

    def skew_alone(M):  # r1.r2 of the closed-form R, up to a positive factor
        m1, m2, m3 = M[0, :3], M[1, :3], M[2, :3]
        return float(m1 @ m2 - (m1 @ m3) * (m2 @ m3) / (m3 @ m3))

    def skew_printed(M):  # r1.r2 with the printed intrinsics, up to a positive factor
        m3 = M[2, :3] / np.linalg.norm(M[2, :3])
        s = np.linalg.norm(M[2, :3])
        return float((M[0, :3] / s - intr.cx * m3) @ (M[1, :3] / s - intr.cy * m3))

    return [
        (f"|{axis}| = 1 with the printed intrinsics", 2, norm_r),
        (f"{axis}.r3 = 0 with the printed intrinsics (closed-form {c} = printed {c})", 1, centre_eq),
        ("closed-form alpha = printed alpha", 2, closed_alpha),
        (f"|m{row + 1}| = printed alpha (row-norm hypothesis)", 2, row_norm),
        ("r1.r2 = 0 of the closed-form R (zero skew)", 1, skew_alone),
        ("r1.r2 = 0 with the printed intrinsics", 1, skew_printed),
    ]


def _roots(g: Callable[[np.ndarray], float], M: np.ndarray, ij: tuple[int, int], degree: int,
           scale: float) -> np.ndarray:
    """Real roots in entry ``ij`` of ``g``, a polynomial of the given degree in that entry."""
    xs = np.array([-scale, 0.0, scale]) if degree == 2 else np.array([-scale, scale])
    ys = []
    for x in xs:
        A = M.copy()
        A[ij] = x
        ys.append(g(A))
    coef = np.polyfit(xs, ys, degree)
    if degree == 1:
        return np.array([-coef[1] / coef[0]]) if coef[0] != 0 else np.array([])
    disc = coef[1] ** 2 - 4 * coef[0] * coef[2]
    if disc < 0:
        return np.array([])
    q = -0.5 * (coef[1] + math.copysign(math.sqrt(disc), coef[1]))
    return np.sort(np.array([q / coef[0], coef[2] / q]))


def entry_conditions(values: pd.DataFrame, camera: str, entry: str) -> pd.DataFrame:
    """The values of one entry of a printed M that would make it consistent.

    For each condition a real camera satisfies (eq. 4 with the printed
    intrinsics, or zero skew), the value(s) of ``entry`` that satisfy it, both
    roots where the condition is quadratic (``|r1| = 1``, ``|m1| = alpha_x``),
    with the rounding spread of the root (the other entries moved by their
    printed half-units) and what that value implies (:func:`evaluate_reading`).
    Used for m13 of M_l, which repeats m23 in the extracted text, and m21 of M_r.
    """
    M = printed_matrix(values, camera)
    ij = entry_position(entry)
    if ij[0] == 2:
        raise InputError("entry: only entries of the first two rows can be solved for")
    intr = printed_intrinsics(values, camera)
    h = matrix_half_units(values, camera)
    scale = max(abs(M[ij[0], :3]).max(), 1.0)
    rows = []
    for label, degree, g in _conditions(ij[0], intr):
        roots = _roots(g, M, ij, degree, scale)
        if roots.size == 0:
            rows.append({"condition": label, "root": "none (no real solution)", entry: np.nan})
            continue
        for k, x in enumerate(roots):
            def root_k(A, k=k, n=roots.size):
                r = _roots(g, A, ij, degree, scale)
                return float(r[k]) if r.size == n else float("nan")
            tol = rounding_spread(root_k, M, h, skip=(entry,))
            A = M.copy()
            A[ij] = x
            name = "only root" if roots.size == 1 else ("smaller root", "larger root")[k]
            rows.append({"condition": label, "root": name, entry: float(x), "rounding": tol,
                         **evaluate_reading(A, intr)})
    return pd.DataFrame(rows)


def reading_table(values: pd.DataFrame, camera: str, entry: str, readings=None) -> pd.DataFrame:
    """:func:`evaluate_reading` for several readings of one entry (default: the printed
    value and the transcription's alternatives)."""
    row = printed_row(values, "M", camera, entry)
    readings = [float(row["value"]), *row["alternatives"]] if readings is None else list(readings)
    intr = printed_intrinsics(values, camera)
    out = []
    for x in readings:
        M = printed_matrix(values, camera, replace={entry: x})
        out.append({entry: x, "as printed": x == row["value"], **evaluate_reading(M, intr)})
    return pd.DataFrame(out)


def entry_scan(values: pd.DataFrame, camera: str, entry: str, grid) -> pd.DataFrame:
    """:func:`evaluate_reading` over a grid of values of one entry (for a figure)."""
    intr = printed_intrinsics(values, camera)
    rows = [{entry: float(x), **evaluate_reading(printed_matrix(values, camera, replace={entry: x}), intr)}
            for x in np.asarray(grid, dtype=float)]
    return pd.DataFrame(rows)


def plausible_m13(values: pd.DataFrame) -> float:
    """The m13 of M_l for which the closed-form u0 equals the printed u0 (about -2088).

    It is the only condition of :func:`entry_conditions` that is linear, uses no
    focal length and so does not depend on how the paper computed alpha_x; the
    others agree with it within a few units (see the notebook).
    """
    M = printed_matrix(values, "left")
    intr = printed_intrinsics(values, "left")
    label, degree, g = _conditions(0, intr)[1]
    return float(_roots(g, M, (0, 2), degree, abs(M[0, :3]).max())[0])


def m3_norms(values: pd.DataFrame) -> pd.DataFrame:
    """``|m3|`` of each printed M and its rounding spread.

    Eq. (5) fixes ``m34 = 1``, but the printed M have ``m34 ~ 428``: they were
    rescaled, apparently to ``|m3| = 1`` (then ``m34 = tz``, the depth of the
    world origin), as the decomposition of ref. [9] does.
    """
    rows = []
    for cam in CAMERAS:
        M = printed_matrix(values, cam)
        n = float(np.linalg.norm(M[2, :3]))
        tol = rounding_spread(lambda A: float(np.linalg.norm(A[2, :3])), M, matrix_half_units(values, cam))
        rows.append({"camera": cam, "norm_m3": n, "rounding": tol, "unit_within_rounding": abs(n - 1) <= tol,
                     "m34": M[2, 3]})
    return pd.DataFrame(rows)


def working_distances(values: pd.DataFrame, *, replace: dict | None = None) -> pd.DataFrame:
    """Depth of the world origin (the block's corner) ``tz = m34/|m3|`` and the distance
    from each camera centre ``C = -M[:, :3]^-1 m4`` to it, in mm; the baseline between
    the two centres. The paper prints no working distance."""
    rows, centres = [], {}
    for cam in CAMERAS:
        M = printed_matrix(values, cam, replace=(replace or {}).get(cam))
        C = -np.linalg.solve(M[:, :3], M[:, 3])
        centres[cam] = C
        rows.append({"camera": cam, "tz_mm": M[2, 3] / np.linalg.norm(M[2, :3]),
                     "centre_X_mm": C[0], "centre_Y_mm": C[1], "centre_Z_mm": C[2],
                     "distance_to_origin_mm": float(np.linalg.norm(C))})
    table = pd.DataFrame(rows)
    table.attrs["baseline_mm"] = float(np.linalg.norm(centres["left"] - centres["right"]))
    return table
