"""The audit's findings: one small check per printed number or claim of the paper.

Each ``*_finding`` function returns one :class:`~stereocal.audit.verdicts.Finding`:
the paper's tokens quoted from the transcription, the number the study computes
(from the tables of :mod:`~stereocal.audit.matrices`,
:mod:`~stereocal.audit.coefficients`, :mod:`~stereocal.audit.fig4` and
:mod:`~stereocal.audit.simulations`), what it is held against, with which
tolerance, and the verdict that follows (:func:`~stereocal.audit.verdicts.compare`).
No number is written into a text: the criteria are keyword arguments, the
numbers stay numbers until they are shown. :func:`findings` collects them into
one table.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pandas as pd

from ..errors import InputError
from ..scene import Scenario
from .coefficients import coefficient_counts, coefficient_magnitudes, coefficient_profiles
from .fig4 import fig4_mean_plausibility, printed_fig4
from .matrices import (entry_conditions, focal_length_hypothesis, intrinsics_comparison, m3_norms, plausible_m13,
                       rotation_consistency)
from .simulations import block_projection, dlt_skew_reference, least_squares_bias, rig_comparison
from .transcription import (CAMERAS, COEFFICIENT_VECTORS, INTRINSIC_NAMES, printed_intrinsics, printed_matrix,
                            printed_row, printed_value, quote, quote_matrix)
from .verdicts import RESOLUTION, Finding, at_least, at_most, compare

__all__ = ["scale_finding", "intrinsic_finding", "m21_gap_finding", "focal_length_finding", "skew_finding",
           "unit_rows_finding", "entry_finding", "unit_root_finding", "alpha_centre_finding", "basis_count_finding",
           "abstract_count_finding", "rounding_finding", "favourable_finding", "scaled_u_finding",
           "multiplier_finding", "magnitude_error_finding", "bias_share_finding", "central_bias_finding",
           "mean_resolution_finding", "block_inside_finding", "block_size_finding", "rig_rotation_finding",
           "findings", "FINDING_COLUMNS"]

#: Column order of the :func:`findings` table.
FINDING_COLUMNS = ["topic", "claim", "check", "value", "reference", "tolerance", "unit", "verdict"]
_M = {"left": "M_l", "right": "M_r"}
_ROW_NORM = {"alpha_x": "|m1|", "alpha_y": "|m2|"}
_CENTRE = {"1": "u0", "2": "v0"}
_BASIS = {"tensor": "tensor", "total": "total-degree"}


def _row_of(table: pd.DataFrame, **selection) -> pd.Series:
    """The first row of ``table`` whose columns equal ``selection``."""
    mask = np.ones(len(table), dtype=bool)
    for column, value in selection.items():
        mask &= (table[column] == value).to_numpy()
    return table[mask].iloc[0]


def _best_root(values: pd.DataFrame, camera: str, entry: str, condition: str, column: str,
               target: float) -> pd.Series:
    """Of the roots of one condition of :func:`entry_conditions` (label starting with
    ``condition``), the one whose ``column`` is nearest ``target``: a claim that
    *some* value of the entry satisfies both is judged on its best root."""
    cond = entry_conditions(values, camera, entry)
    roots = cond[cond["condition"].str.startswith(condition, na=False) & cond[entry].notna()]
    if roots.empty:
        raise InputError(f"values: the condition {condition!r} has no real root in {entry} of {_M[camera]}")
    return roots.iloc[int(np.argmin(np.abs(roots[column].to_numpy() - target)))]


# --------------------------------------------------------------------------------------
# The projection matrices and intrinsics (eq. 4)
# --------------------------------------------------------------------------------------

def scale_finding(values: pd.DataFrame, camera: str) -> Finding:
    """The printed M is scaled to unit ``|m3|`` (so ``m34`` is the origin's depth), within rounding."""
    m3 = _row_of(m3_norms(values), camera=camera)
    return compare(claim=quote(values, ("m34_fixed", "", ""), ("M", camera, "m34")), value=m3["norm_m3"],
                   reference=1.0, tolerance=m3["rounding"], topic="scaling",
                   check=f"{_M[camera]}: unit |m3| within rounding (M rescaled, so m34 is the depth of the "
                         "origin, not eq. (5)'s fixed m34)")


def intrinsic_finding(values: pd.DataFrame, camera: str, parameter: str, hypothesis: str = "closed_form") -> Finding:
    """A printed intrinsic parameter against its value from the printed M, within rounding.

    ``hypothesis`` is ``"closed_form"`` (ref. [9], :func:`closed_form_intrinsics`)
    or ``"row_norm"`` (the printed alpha are the row norms, :func:`row_norm_intrinsics`;
    for ``alpha_x`` and ``alpha_y`` only).
    """
    row = _row_of(intrinsics_comparison(values), camera=camera, parameter=parameter)
    if hypothesis == "closed_form":
        value, tolerance, how = row["closed_form"], row["rounding_px"], "the closed form of ref. [9]"
    elif hypothesis == "row_norm" and parameter in _ROW_NORM:
        value, tolerance, how = row["row_norm"], row["row_norm_rounding_px"], f"the row norm {_ROW_NORM[parameter]}"
    else:
        raise InputError(f"hypothesis: expected 'closed_form', or 'row_norm' for alpha_x or alpha_y; "
                         f"got {hypothesis!r} for {parameter!r}")
    return compare(claim=quote(values, (parameter, camera, "")), value=value, reference=row["printed"],
                   tolerance=tolerance, unit="px", topic="intrinsics",
                   check=f"{_M[camera]}: printed {parameter} is {how} of M")


def m21_gap_finding(values: pd.DataFrame) -> Finding:
    """Could the doubtful m21 of M_r explain why ``|m2|`` misses the printed alpha_y?

    Only if an m21 that makes ``|m2|`` the printed alpha_y keeps the closed-form
    v0 within rounding of the printed v0.
    """
    v0 = _row_of(intrinsics_comparison(values), camera="right", parameter="v0")
    root = _best_root(values, "right", "m21", "|m2| = printed alpha", "v0", v0["printed"])
    return compare(claim=quote(values, ("M", "right", "m21"), ("alpha_y", "right", "")), value=root["v0"],
                   reference=v0["printed"], tolerance=v0["rounding_px"], unit="px", topic="m21 of M_r",
                   check="M_r: an m21 that makes |m2| the printed alpha_y keeps the closed-form v0 at the printed "
                         "v0 (the doubtful m21 could account for the row-norm gap)")


def focal_length_finding(values: pd.DataFrame, camera: str, axis: str, *, relative_tolerance: float = 2e-3) -> Finding:
    """The printed alpha read as ``sqrt(alpha^2 + c^2)`` give the closed-form focal length of M
    (:func:`focal_length_hypothesis`; M_l with :func:`plausible_m13`), within ``relative_tolerance``."""
    row = _row_of(focal_length_hypothesis(values), camera=camera, axis=axis)
    real = row["sqrt(alpha^2 - c^2)"]
    centre = "u0" if axis == "x" else "v0"
    return compare(claim=quote(values, (f"alpha_{axis}", camera, ""), (centre, camera, "")),
                   value=row["closed_form_alpha"], reference=real, tolerance=relative_tolerance * real, unit="px",
                   topic="intrinsics", check=f"{_M[camera]}: the printed alpha_{axis} read as sqrt(alpha^2 + "
                                             f"{centre}^2) is the closed-form focal length of M")


def skew_finding(values: pd.DataFrame, camera: str, scenario: Scenario | None = None, *,
                 margin_deg: float = 1.0) -> Finding:
    """The angle between r1 and r2 of the closed-form R of the printed M lies within the
    range of the study's own DLT fits (:func:`dlt_skew_reference`, on the paper's
    number of central points), widened by ``margin_deg``."""
    angle = rotation_consistency(printed_matrix(values, camera))["angle_r1_r2_deg"]
    ref = dlt_skew_reference(scenario, n_central=int(printed_value(values, "n_central_points")))["angle_r1_r2_deg"]
    return compare(claim=quote_matrix(values, camera), value=angle, reference=(ref.min(), ref.max()),
                   tolerance=margin_deg, unit="deg", topic="rotation",
                   check=f"{_M[camera]}: angle between r1 and r2 of the closed-form R within what the study's DLT "
                         "fits give")


def unit_rows_finding(values: pd.DataFrame, camera: str, *, tolerance: float = 1e-2) -> Finding:
    """``R = K^-1 M / |m3|`` with the printed intrinsics is a rotation: ``max |R R^T - I|``
    is zero within ``tolerance``."""
    r = rotation_consistency(printed_matrix(values, camera), printed_intrinsics(values, camera))
    return compare(claim=quote(values, *((q, camera, "") for q in INTRINSIC_NAMES)), value=r["max_dev"],
                   reference=0.0, tolerance=tolerance, topic="rotation",
                   check=f"{_M[camera]}: R = K^-1 M / |m3| with the printed intrinsics is a rotation "
                         "(largest entry of |R R^T - I|)")


# --------------------------------------------------------------------------------------
# The doubtful entries: m13 of M_l, m21 of M_r
# --------------------------------------------------------------------------------------

def entry_finding(values: pd.DataFrame, camera: str, entry: str, reading: float | None = None) -> Finding:
    """The value of ``entry`` that makes the closed-form principal coordinate of its row
    equal the printed one, against a reading of the entry (the printed one by default,
    or an alternative of the transcription), within the rounding of that value."""
    printed = printed_row(values, "M", camera, entry)["value"]
    reading = printed if reading is None else reading
    centre = _CENTRE[entry[1]]
    root = _best_root(values, camera, entry, f"r{entry[1]}.r3 = 0", entry, reading)
    which = "printed" if reading == printed else "alternative"
    return compare(claim=quote(values, ("M", camera, entry)), value=root[entry], reference=reading,
                   tolerance=root["rounding"], unit="px", topic=f"{entry} of {_M[camera]}",
                   check=f"{_M[camera]}: the {entry} that makes the closed-form {centre} the printed {centre} "
                         f"is the {which} reading")


def unit_root_finding(values: pd.DataFrame, *, tolerance_deg: float = 0.5) -> Finding:
    """Does an m13 giving r1 unit length (with the printed intrinsics) make the closed-form
    image axes of M_l orthogonal? Judged on the root whose angle is nearest 90 deg."""
    root = _best_root(values, "left", "m13", "|r1| = 1", "angle_r1_r2_deg", 90.0)
    return compare(claim=quote(values, ("M", "left", "m13")), value=root["angle_r1_r2_deg"], reference=90.0,
                   tolerance=tolerance_deg, unit="deg", topic="m13 of M_l",
                   check="M_l: an m13 that gives r1 unit length with the printed intrinsics makes the image axes "
                         "orthogonal")


def alpha_centre_finding(values: pd.DataFrame) -> Finding:
    """Does some m13 make the closed form of M_l give the printed alpha_x and u0 together?
    Judged on the root of "closed-form alpha = printed alpha" whose u0 is nearest the printed u0."""
    u0 = _row_of(intrinsics_comparison(values), camera="left", parameter="u0")
    root = _best_root(values, "left", "m13", "closed-form alpha", "u0", u0["printed"])
    return compare(claim=quote(values, ("M", "left", "m13"), ("alpha_x", "left", ""), ("u0", "left", "")),
                   value=root["u0"], reference=u0["printed"], tolerance=u0["rounding_px"], unit="px",
                   topic="m13 of M_l",
                   check="M_l: an m13 that makes the closed-form alpha_x the printed one gives the printed u0 too")


# --------------------------------------------------------------------------------------
# The coefficients (eq. 7)
# --------------------------------------------------------------------------------------

def basis_count_finding(values: pd.DataFrame, basis: str) -> Finding:
    """Every printed vector has as many numbers as ``basis`` (``"tensor"`` or ``"total"``)
    has terms for its printed order: the number of vectors that do, against all."""
    counts = coefficient_counts(values).iloc[:-1]
    return compare(claim=quote(values, *(("order", cam, o) for cam in CAMERAS for o in ("P", "Q"))),
                   value=int(counts[f"fits_{basis}"].sum()), reference=len(counts), unit="vectors",
                   topic="coefficients",
                   check=f"every printed vector has as many numbers as the {_BASIS[basis]} basis of eq. (7) has terms "
                         "(vectors that do)")


def abstract_count_finding(values: pd.DataFrame) -> Finding:
    """The printed vectors together hold as many numbers as the abstract's correction parameters."""
    total = coefficient_counts(values).iloc[-1]
    return compare(claim=quote(values, ("n_correction_parameters", "", "abstract")), value=int(total["printed"]),
                   reference=int(total["abstract"]), unit="numbers", topic="coefficients",
                   check="the printed vectors together hold as many numbers as the abstract has correction "
                         "parameters")


def _magnitude_finding(values: pd.DataFrame, *, basis: str, coordinates: str, column: str, bound: tuple,
                       vectors, check: str) -> Finding:
    """``column`` of :func:`coefficient_magnitudes` for ``vectors`` against ``bound``, judged on
    the vector nearest to failing it (the largest under an upper bound, the smallest over a lower)."""
    m = coefficient_magnitudes(values)
    sel = m[(m["basis"] == basis) & (m["coordinates"] == coordinates) & m["vector"].isin(vectors)]
    worst = sel[column].max() if math.isinf(bound[0]) else sel[column].min()
    return compare(claim=quote(values, *(("multiplier", COEFFICIENT_VECTORS[v][0], v) for v in vectors)),
                   value=worst, reference=bound, unit="px", topic="coefficients", check=check)


def rounding_finding(values: pd.DataFrame, *, limit_px: float = 1.0) -> Finding:
    """Raw pixels, tensor basis: the printed digits determine the correction at the image
    corner (each vector's rounding uncertainty at most ``limit_px``)."""
    return _magnitude_finding(values, basis="tensor", coordinates="raw", column="rounding_px",
                              bound=at_most(limit_px), vectors=tuple(COEFFICIENT_VECTORS),
                              check="raw pixels, tensor basis: the printed digits determine the correction at the "
                                    "image corner (largest rounding uncertainty of a vector)")


def favourable_finding(values: pd.DataFrame, *, plausible_px: float = 100.0) -> Finding:
    """Raw pixels, total-degree basis: in the most favourable ordering, every vector's largest
    term at the image corner is at most ``plausible_px``."""
    return _magnitude_finding(values, basis="total", coordinates="raw", column="favourable_largest_px",
                              bound=at_most(plausible_px), vectors=tuple(COEFFICIENT_VECTORS),
                              check="raw pixels, total-degree basis: in the most favourable ordering, every "
                                    "vector's largest term at the image corner is a plausible correction")


def scaled_u_finding(values: pd.DataFrame, *, negligible_px: float = 0.01) -> Finding:
    """Scaled pixels, tensor basis: the u-axis vectors can correct u by at least ``negligible_px``."""
    u_vectors = tuple(n for n, (_, axis, _) in COEFFICIENT_VECTORS.items() if axis == "u")
    return _magnitude_finding(values, basis="tensor", coordinates="scaled", column="max_correction_px",
                              bound=at_least(negligible_px), vectors=u_vectors,
                              check="pixels scaled to the image half-size: the u-axis vectors can correct u by "
                                    "more than a negligible amount (smallest largest-possible correction)")


def multiplier_finding(values: pd.DataFrame, a: str = "A2", b: str = "B2", *, max_ratio: float = 10.0) -> Finding:
    """Two vectors that share one magnitude profile (:func:`coefficient_profiles`) should have
    multipliers alike: their ratio within ``1/max_ratio`` and ``max_ratio``."""
    prof = _row_of(coefficient_profiles(values), pair=f"{a} vs {b}")
    return compare(claim=quote(values, *(("multiplier", COEFFICIENT_VECTORS[v][0], v) for v in (a, b))),
                   value=prof["multiplier_ratio"], reference=(1.0 / max_ratio, max_ratio), unit="x",
                   topic="coefficients",
                   check=f"{a} and {b} share one magnitude profile, so their multipliers should be alike "
                         f"(ratio {b} / {a})")


# --------------------------------------------------------------------------------------
# Fig. 4
# --------------------------------------------------------------------------------------

def magnitude_error_finding(values: pd.DataFrame) -> Finding:
    """Can the corrected 'absolute error' (绝对误差) be a magnitude ``|e|``? Not if its printed
    range reaches below zero: then it is signed, measured minus true."""
    return compare(claim=quote(values, ("fig4_corrected_min", "", ""), ("fig4_corrected_mean", "", "")),
                   value=printed_fig4(values)["cor_min"], reference=at_least(0.0), unit="mm", topic="Fig. 4",
                   check="corrected: the 'absolute error' can be a magnitude |e| (never negative; lower end of "
                         "the printed range)")


def bias_share_finding(values: pd.DataFrame) -> Finding:
    """The printed linear mean lies in the upper half of the printed linear range: the linear
    error is mostly a systematic offset, not scatter."""
    f = printed_fig4(values)
    position = (f["lin_mean"] - f["lin_min"]) / (f["lin_max"] - f["lin_min"])
    return compare(claim=quote(values, ("fig4_linear_mean", "", ""), ("fig4_linear_min", "", "")), value=position,
                   reference=at_least(0.5), topic="Fig. 4",
                   check="linear: the printed mean lies in the upper half of the printed range (a systematic "
                         "offset, not scatter; position of the mean in the range)")


def central_bias_finding(values: pd.DataFrame, scenario: Scenario | None = None, *, share: float = 0.1) -> Finding:
    """A bias like the printed linear mean is what a DLT fitted on the paper's central points
    leaves on the other calibration points (:func:`least_squares_bias`): the mean signed
    error is at least ``share`` of the mean 3-D error there."""
    n_central = int(printed_value(values, "n_central_points"))
    row = _row_of(least_squares_bias(scenario, n_central=n_central),
                  **{"fitted on": "central points", "evaluated on": "calibration points"})
    return compare(claim=quote(values, ("n_central_points", "", ""), ("fig4_linear_mean", "", "")),
                   value=abs(row["mean_signed"]) / row["mean_distance"], reference=at_least(share), topic="Fig. 4",
                   check="linear: a DLT fitted on the paper's central points leaves a bias on the other calibration "
                         "points (|mean signed error| / mean 3-D error)")


def mean_resolution_finding(values: pd.DataFrame) -> Finding:
    """Is the printed corrected mean resolvable from zero, for unbiased errors filling the
    printed band (:func:`fig4_mean_plausibility`)? Only if it is at least one standard
    error of the mean, for the most favourable spread and count."""
    pl = fig4_mean_plausibility(values)
    return compare(claim=quote(values, ("fig4_corrected_mean", "", "")), value=pl["mean_over_se"].max(),
                   reference=at_least(1.0), unit="SE", topic="Fig. 4", words=RESOLUTION,
                   check="corrected: the printed mean is a standard error or more from zero, for unbiased errors "
                         "filling the printed band (largest |mean| / SE)")


# --------------------------------------------------------------------------------------
# The block and the study's rig
# --------------------------------------------------------------------------------------

def _reading(values: pd.DataFrame, camera: str, corrected_m13: bool) -> tuple[np.ndarray, str]:
    """A printed M, M_l with :func:`plausible_m13` if ``corrected_m13``, and its description."""
    if not corrected_m13:
        return printed_matrix(values, camera), f"{_M[camera]} as printed"
    if camera != "left":
        raise InputError("corrected_m13: only M_l has a corrected m13")
    return (printed_matrix(values, "left", replace={"m13": plausible_m13(values)}),
            "M_l with the m13 the printed u0 implies")


def block_inside_finding(values: pd.DataFrame, camera: str, scenario: Scenario | None = None, *,
                         corrected_m13: bool = False, share: float = 0.9) -> Finding:
    """The printed M puts at least ``share`` of the block's points inside the image
    (:func:`block_projection`)."""
    M, label = _reading(values, camera, corrected_m13)
    return compare(claim=quote_matrix(values, camera), value=block_projection(M, scenario)["inside"].mean(),
                   reference=at_least(share), topic="block",
                   check=f"{label} puts the calibration block inside the image (share of its points)")


def block_size_finding(values: pd.DataFrame, scenario: Scenario | None = None, *, corrected_m13: bool = False,
                       tolerance: float = 0.15) -> Finding:
    """Two cameras of one model at one distance see the block at about the same width:
    the ratio of its pixel widths in M_l and M_r is one within ``tolerance``."""
    M, label = _reading(values, "left", corrected_m13)
    wl = np.ptp(block_projection(M, scenario)["uv"][:, 0])
    wr = np.ptp(block_projection(printed_matrix(values, "right"), scenario)["uv"][:, 0])
    return compare(claim=quote_matrix(values, "left"), value=wl / wr, reference=1.0, tolerance=tolerance, unit="x",
                   topic="block",
                   check=f"{label} and M_r see the block equally wide (width ratio, left / right)")


def rig_rotation_finding(values: pd.DataFrame, camera: str, *, tolerance_deg: float = 1.0) -> Finding:
    """The study's rig (:func:`stereocal.scene.paper_rig`) has the rotation of the printed M
    (:func:`rig_comparison`): the angle between them is zero within ``tolerance_deg``."""
    row = _row_of(rig_comparison(values), camera=camera, M="as printed")
    return compare(claim=quote_matrix(values, camera), value=row["rotation_deg"], reference=0.0,
                   tolerance=tolerance_deg, unit="deg", topic="study rig",
                   check=f"scene.paper_rig's {camera} camera has the rotation of the printed {_M[camera]}")


def findings(values: pd.DataFrame, scenario: Scenario | None = None) -> pd.DataFrame:
    """The audit's findings: one row per :class:`~stereocal.audit.verdicts.Finding`
    (columns :data:`FINDING_COLUMNS`), every verdict computed from ``values`` (and,
    for the checks against the study's DLT fits and block, ``scenario``)."""
    scenario = scenario or Scenario()
    m21_alternatives = printed_row(values, "M", "right", "m21")["alternatives"]
    checks = [
        *(scale_finding(values, cam) for cam in CAMERAS),
        *(intrinsic_finding(values, cam, p) for cam in ("right", "left") for p in INTRINSIC_NAMES),
        # alpha_x of M_l is no test of the row norm: its m13 is solved from the printed u0
        *(intrinsic_finding(values, cam, p, "row_norm") for cam, p in
          (("left", "alpha_y"), ("right", "alpha_x"), ("right", "alpha_y"))),
        m21_gap_finding(values),
        *(focal_length_finding(values, cam, axis) for cam in CAMERAS for axis in "xy"),
        *(skew_finding(values, cam, scenario) for cam in CAMERAS),
        *(unit_rows_finding(values, cam) for cam in CAMERAS),
        entry_finding(values, "left", "m13"), unit_root_finding(values), alpha_centre_finding(values),
        *(entry_finding(values, "right", "m21", reading) for reading in (None, *m21_alternatives)),
        basis_count_finding(values, "tensor"), basis_count_finding(values, "total"), abstract_count_finding(values),
        rounding_finding(values), favourable_finding(values), scaled_u_finding(values), multiplier_finding(values),
        magnitude_error_finding(values), bias_share_finding(values), central_bias_finding(values, scenario),
        mean_resolution_finding(values),
        block_inside_finding(values, "left", scenario), block_inside_finding(values, "left", scenario, corrected_m13=True),
        block_inside_finding(values, "right", scenario),
        block_size_finding(values, scenario), block_size_finding(values, scenario, corrected_m13=True),
        *(rig_rotation_finding(values, cam) for cam in CAMERAS),
    ]
    return pd.DataFrame([asdict(f) for f in checks])[FINDING_COLUMNS]
