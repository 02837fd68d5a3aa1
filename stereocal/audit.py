"""Audit of the paper's published numbers: do they agree with each other?

Guo, Jiang & Wu (2008) print, in Section 4, two projection matrices ``M_l`` and
``M_r`` (step 3), the intrinsics decomposed from them, four vectors of
correction coefficients ``A1, B1, A2, B2`` of eq. (7) for the chosen orders
(step 2), and the statistics of their Fig. 4 (step 4). This module checks these
numbers against each other and against the equations they come from:

* eq. (4), ``M = M1 M2`` with ``M1`` the zero-skew intrinsics and ``M2`` a
  rotation and translation: decomposing a printed M by the closed-form formula
  the paper cites (Ma & Zhang 1998, its ref. [9];
  :func:`stereocal.linear.decompose_projection`) must give back the printed
  intrinsics and an orthonormal R;
* eq. (7), the polynomial error model: the number of printed coefficients must
  match the basis, and their sizes must give corrections of a few pixels;
* the Fig. 4 statistics must be possible for the quantity they describe;
* the printed M must put the calibration block inside the image.

The printed values are read from ``data/paper_values.csv``, a token-by-token
transcription of the machine-extracted text with the doubtful tokens flagged
(:func:`load_paper_values`). Every function is pure: it takes the loaded table
(a :class:`pandas.DataFrame`) and returns plain numbers, dicts or DataFrames.

Rounding is part of the audit: every printed entry of M has three decimals, so
each is known to +-0.0005 only. :func:`rounding_spread` propagates these
half-units to any derived quantity (linearised worst case), and a difference is
called an inconsistency only when it exceeds that spread.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .camera import Intrinsics, project
from .correction import Scaling, monomial_exponents, n_terms
from .errors import DataFileError, InputError
from .io import parse_number
from .io import study_path
from .linear import decompose_projection
from .validation import as_matrix

__all__ = [
    "VALUES_FILE", "COLUMNS", "REQUIRED_QUANTITIES", "COEFFICIENT_VECTORS", "ENTRY_NAMES",
    "default_values_path", "load_paper_values", "printed_value", "printed_matrix",
    "printed_intrinsics", "printed_coefficients", "coefficient_multiplier", "printed_orders",
    "uncertain_tokens", "for_display", "half_unit", "matrix_half_units", "rounding_spread",
    "closed_form_intrinsics", "row_norm_intrinsics", "intrinsics_comparison",
    "rotation_consistency", "rotation_table", "evaluate_reading", "entry_conditions",
    "reading_table", "entry_scan", "plausible_m13", "m3_norms", "working_distances",
    "coefficient_counts", "term_sizes", "coefficient_magnitudes", "coefficient_profiles",
    "dlt_skew_reference", "focal_length_hypothesis",
    "fig4_checks", "fig4_mean_plausibility", "least_squares_bias", "block_projection",
    "block_reprojection_table", "rig_comparison", "findings", "plot_m13_scan",
    "plot_block_in_image", "plot_term_sizes",
]

VALUES_FILE = "paper_values.csv"
COLUMNS = ("quantity", "camera", "index", "printed_text", "value", "unit", "uncertain", "note",
           "alternatives")
CAMERAS = ("left", "right")
ENTRY_NAMES = tuple(f"m{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3, 4))
#: Vector -> (camera, image axis, which order of that camera sets its length).
COEFFICIENT_VECTORS = {"A1": ("left", "u", "P"), "B1": ("left", "v", "Q"),
                       "A2": ("right", "u", "P"), "B2": ("right", "v", "Q")}
#: ``(quantity, camera, index)`` keys the transcription must hold (besides the
#: coefficient vectors, whose lengths are what the audit counts).
REQUIRED_QUANTITIES = (
    tuple(("M", cam, e) for cam in CAMERAS for e in ENTRY_NAMES)
    + tuple((q, cam, "") for cam in CAMERAS for q in ("alpha_x", "alpha_y", "u0", "v0"))
    + tuple(("order", cam, o) for cam in CAMERAS for o in ("P", "Q"))
    + tuple(("multiplier", COEFFICIENT_VECTORS[v][0], v) for v in COEFFICIENT_VECTORS)
    + (("n_order_combinations", "", ""), ("n_central_points", "", ""), ("n_test_points", "", ""),
       ("n_correction_parameters", "", "abstract"), ("min_points", "", ""),
       ("fig4_linear_min", "", ""), ("fig4_linear_max", "", ""), ("fig4_linear_mean", "", ""),
       ("fig4_linear_statement", "", ""), ("fig4_corrected_min", "", ""),
       ("fig4_corrected_max", "", ""), ("fig4_corrected_mean", "", ""),
       ("working_distance", "", ""), ("image_size", "", ""))
)
_MEAN_UNITS = {"mm": 1.0, "um": 1e-3}
_INTRINSIC_NAMES = ("alpha_x", "alpha_y", "u0", "v0")


# --------------------------------------------------------------------------------------
# Loading the transcription
# --------------------------------------------------------------------------------------

def default_values_path() -> Path:
    """``data/paper_values.csv`` of the study folder (found from the working directory)."""
    return study_path("data", VALUES_FILE)


def load_paper_values(path=None) -> pd.DataFrame:
    """Read and validate the transcription of the paper's printed values.

    Parameters
    ----------
    path : path-like, optional
        The CSV file; :func:`default_values_path` if not given. Columns
        :data:`COLUMNS`: ``quantity, camera, index`` identify a value;
        ``printed_text`` is the raw token of the extracted text; ``value`` its
        most plausible reading (empty for a statement or a value the paper does
        not print); ``uncertain`` is ``true`` or ``false``; ``note`` says why a
        token is doubtful; ``alternatives`` lists other readings, separated by
        ``;``, in the row's unit.

    Returns
    -------
    pandas.DataFrame
        One row per printed value; ``value`` as float (NaN where empty),
        ``uncertain`` as bool, ``alternatives`` as a tuple of floats.

    Raises
    ------
    DataFileError
        Missing or unreadable file, missing columns, a row with the wrong number
        of fields, a ``value`` or alternative that is not a finite number, an
        ``uncertain`` that is not true/false, an uncertain row without a note,
        a duplicated ``(quantity, camera, index)``, a required quantity missing
        (:data:`REQUIRED_QUANTITIES`), a coefficient vector without rows or with
        a gap in its numbering.
    """
    path = Path(path) if path is not None else default_values_path()
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except FileNotFoundError:
        raise DataFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    if not rows:
        raise DataFileError(f"{path}: the file is empty; expected the header {','.join(COLUMNS)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DataFileError(f"{path}: header lacks column(s) {', '.join(missing)}; found {','.join(header)}")
    col = {c: header.index(c) for c in COLUMNS}
    records, seen = [], {}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise DataFileError(f"{path}: row {line} has {len(row)} fields, the header has {len(header)}")
        rec = {c: row[col[c]].strip() for c in COLUMNS}
        if not rec["quantity"]:
            raise DataFileError(f"{path}: row {line}, column quantity: empty")
        rec["value"] = _parse_number(rec["value"], path, line, "value", allow_empty=True)
        rec["alternatives"] = tuple(_parse_number(a, path, line, "alternatives")
                                    for a in rec["alternatives"].split(";") if a.strip())
        flag = rec["uncertain"].lower()
        if flag not in ("true", "false"):
            raise DataFileError(f"{path}: row {line}, column uncertain: {rec['uncertain']!r} is not true or false")
        rec["uncertain"] = flag == "true"
        if rec["uncertain"] and not rec["note"]:
            raise DataFileError(f"{path}: row {line}: an uncertain value needs a note saying why")
        key = (rec["quantity"], rec["camera"], rec["index"])
        if key in seen:
            raise DataFileError(f"{path}: rows {seen[key]} and {line} both define {key}")
        seen[key] = line
        records.append(rec)
    if not records:
        raise DataFileError(f"{path}: has a header but no data rows")
    absent = [k for k in REQUIRED_QUANTITIES if k not in seen]
    if absent:
        raise DataFileError(f"{path}: lacks required value(s) " + ", ".join("/".join(filter(None, k)) for k in absent))
    table = pd.DataFrame.from_records(records, columns=list(COLUMNS))
    numeric_required = [k for k in REQUIRED_QUANTITIES
                        if not k[0].endswith("_statement") and k[0] not in ("working_distance", "image_size")]
    for key in numeric_required:
        if math.isnan(_row(table, *key)["value"]):
            raise DataFileError(f"{path}: row {seen[key]}: {'/'.join(filter(None, key))} needs a numeric value")
    for name, (cam, _, _) in COEFFICIENT_VECTORS.items():
        idx = table.loc[(table["quantity"] == name) & (table["camera"] == cam), "index"]
        if idx.empty:
            raise DataFileError(f"{path}: no coefficients of {name} ({cam} camera)")
        try:
            numbers = sorted(int(i) for i in idx)
        except ValueError:
            raise DataFileError(f"{path}: coefficients of {name} must be numbered 1, 2, ...; got {list(idx)}") from None
        if numbers != list(range(1, len(numbers) + 1)):
            raise DataFileError(f"{path}: coefficients of {name} are not numbered 1..{len(numbers)}: {numbers}")
        if table.loc[idx.index, "value"].isna().any():
            raise DataFileError(f"{path}: a coefficient of {name} has no value")
    table.attrs["path"] = str(path)
    return table


def _parse_number(text: str, path, line: int, column: str, *, allow_empty: bool = False) -> float:
    if not text.strip() and not allow_empty:
        raise DataFileError(f"{path}: row {line}, column {column}: empty")
    return parse_number(text, path, line, column, allow_empty=allow_empty)


def _row(values: pd.DataFrame, quantity: str, camera: str = "", index: str = "") -> pd.Series:
    sel = values[(values["quantity"] == quantity) & (values["camera"] == camera) & (values["index"] == index)]
    if len(sel) != 1:
        raise InputError(f"values: no single row for {quantity}/{camera}/{index} (found {len(sel)})")
    return sel.iloc[0]


def printed_value(values: pd.DataFrame, quantity: str, camera: str = "", index: str = "") -> float:
    """The value (most plausible reading) of one printed quantity."""
    return float(_row(values, quantity, camera, index)["value"])


def _check_camera(camera: str) -> None:
    if camera not in CAMERAS:
        raise InputError(f"camera: expected 'left' or 'right', got {camera!r}")


def _entry(entry: str) -> tuple[int, int]:
    if entry not in ENTRY_NAMES:
        raise InputError(f"entry: expected one of m11..m34, got {entry!r}")
    return int(entry[1]) - 1, int(entry[2]) - 1


def printed_matrix(values: pd.DataFrame, camera: str, *, replace: dict | None = None) -> np.ndarray:
    """The printed ``M_l`` or ``M_r`` of Section 4, step 3 (eq. 4), shape (3, 4).

    ``replace`` maps entry names (``"m13"``) to other readings of those entries.
    """
    _check_camera(camera)
    M = np.array([printed_value(values, "M", camera, e) for e in ENTRY_NAMES]).reshape(3, 4)
    for name, x in (replace or {}).items():
        M[_entry(name)] = float(x)
    return M


def printed_intrinsics(values: pd.DataFrame, camera: str) -> Intrinsics:
    """The printed ``alpha_x, alpha_y, u0, v0`` of one camera (Section 4, step 3)."""
    _check_camera(camera)
    return Intrinsics(*(printed_value(values, q, camera) for q in _INTRINSIC_NAMES))


def printed_coefficients(values: pd.DataFrame, name: str) -> np.ndarray:
    """The printed numbers of one coefficient vector, in printed order, without its multiplier."""
    if name not in COEFFICIENT_VECTORS:
        raise InputError(f"name: expected one of {', '.join(COEFFICIENT_VECTORS)}, got {name!r}")
    sel = values[values["quantity"] == name]
    order = np.argsort(sel["index"].astype(int).to_numpy())
    return sel["value"].to_numpy(dtype=float)[order]


def coefficient_multiplier(values: pd.DataFrame, name: str) -> float:
    """The printed factor in front of a coefficient vector (``A1 = 10^-8 x [...]``)."""
    return printed_value(values, "multiplier", COEFFICIENT_VECTORS[name][0], name)


def printed_orders(values: pd.DataFrame) -> dict:
    """The chosen orders of Section 4, step 2: ``{"left": {"P": 3, "Q": 2}, "right": ...}``."""
    return {cam: {o: int(printed_value(values, "order", cam, o)) for o in ("P", "Q")} for cam in CAMERAS}


def uncertain_tokens(values: pd.DataFrame) -> pd.DataFrame:
    """The flagged rows: what was printed, the reading used, the alternatives and why."""
    sel = values[values["uncertain"]]
    return sel[["quantity", "camera", "index", "printed_text", "value", "alternatives", "note"]].reset_index(drop=True)


def for_display(table: pd.DataFrame, *, decimals: int = 3, significant: int = 4,
                significant_columns=(), zero_below: float = 1e-14) -> pd.DataFrame:
    """A copy of ``table`` rounded for display, so that shown outputs are stable.

    Magnitudes below ``zero_below`` (floating-point noise, e.g. a dot product
    that is zero by construction) become 0. Float columns whose non-zero
    magnitudes then all lie in ``[0.01, 1e6]`` are rounded to ``decimals``
    decimals (pixels, millimetres); the others, and those named in
    ``significant_columns`` (ratios), to ``significant`` significant digits.
    Other columns are left as they are.
    """
    out = table.copy()
    for name in out.columns:
        col = out[name]
        if not pd.api.types.is_float_dtype(col):
            continue
        col = col.where(~(col.abs() < zero_below), 0.0)
        mags = col.abs()[(col != 0) & np.isfinite(col)]
        if name in significant_columns or (len(mags) and (mags.min() < 0.01 or mags.max() > 1e6)):
            out[name] = col.map(lambda x: float(f"{x:.{significant}g}") if np.isfinite(x) else x)
        else:
            out[name] = col.round(decimals)
    return out


# --------------------------------------------------------------------------------------
# Rounding
# --------------------------------------------------------------------------------------

def half_unit(text: str) -> float:
    """Half a unit of the last printed digit of a number as printed.

    Thousands separators of the extraction (spaces, ``&``) are ignored; digits
    after the decimal point count whether or not they are grouped:
    ``"2 & 877. & 773"`` gives 0.0005, ``"-0.012.3"`` gives 0.00005, ``"0"`` gives 0.5.
    """
    cleaned = text.replace("&", " ").replace(" ", "")
    digits = [c for c in cleaned if c.isdigit() or c == "."]
    if not any(c.isdigit() for c in digits):
        raise InputError(f"text: no digits in {text!r}")
    s = "".join(digits)
    if "." not in s:
        return 0.5
    decimals = len(s) - s.index(".") - 1 - s[s.index(".") + 1:].count(".")
    return 0.5 * 10.0 ** (-decimals)


def matrix_half_units(values: pd.DataFrame, camera: str) -> np.ndarray:
    """Half-units of the last printed digit of each entry of the printed M, shape (3, 4)."""
    _check_camera(camera)
    return np.array([half_unit(_row(values, "M", camera, e)["printed_text"]) for e in ENTRY_NAMES]).reshape(3, 4)


def rounding_spread(fun: Callable[[np.ndarray], float], M, half_units, *, skip: tuple = ()) -> float:
    """Linearised worst-case change of ``fun(M)`` when every entry moves by its half-unit.

    ``sum_ij |fun(M + h_ij e_ij) - fun(M - h_ij e_ij)| / 2`` over the entries
    (entries named in ``skip``, e.g. the unknown being solved for, are held fixed).
    A difference between a printed and a recomputed quantity smaller than this
    can be rounding; a larger one cannot.
    """
    M = as_matrix(M, "M", (3, 4))
    h = np.broadcast_to(np.asarray(half_units, dtype=float), (3, 4))
    skipped = {_entry(s) for s in skip}
    total = 0.0
    for i in range(3):
        for j in range(4):
            if (i, j) in skipped or h[i, j] == 0:
                continue
            up, down = M.copy(), M.copy()
            up[i, j] += h[i, j]
            down[i, j] -= h[i, j]
            total += abs(fun(up) - fun(down)) / 2.0
    return float(total)


# --------------------------------------------------------------------------------------
# Decomposition (eq. 4) and orthonormality
# --------------------------------------------------------------------------------------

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
        for name, p in zip(_INTRINSIC_NAMES, (printed.fx, printed.fy, printed.cx, printed.cy)):
            own = half_unit(_row(values, name, cam)["printed_text"].split("=")[-1])
            tol_cf = rounding_spread(lambda A, n=name: closed_form_intrinsics(A)[n], M, h) + own
            tol_rn = rounding_spread(lambda A, n=name: row_norm_intrinsics(A)[n], M, h) + own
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


def dlt_skew_reference(scenario=None) -> pd.DataFrame:
    """Angle between r1 and r2 of the closed-form R of the study's own DLT fits.

    A DLT (eq. 5) has 11 free parameters, one more than a zero-skew camera, so
    a fitted M is never exactly a camera: on the study's synthetic rig
    (distorted, noisy pixels), this is how far from 90 deg it lands, fitted on
    all calibration points and on the central ones (21, or more until the
    DLT is well conditioned, :func:`stereocal.correction.central_points`). The yardstick for the
    printed M's angles.
    """
    from .correction import central_points
    from .linear import fit_dlt
    from .scene import Scenario, generate

    scenario = scenario or Scenario()
    cal = generate(scenario).calibration
    centre = (scenario.image_size[0] / 2.0, scenario.image_size[1] / 2.0)
    rows = []
    for cam, image in (("left", cal.left), ("right", cal.right)):
        for fit, idx in (("all calibration points", np.arange(len(cal))),
                         ("central points", central_points(image, 21, centre, cal.world))):
            M = fit_dlt(cal.world[idx], image[idx], formulation="m34")
            rows.append({"camera": cam, "fitted on": fit, "points": len(idx),
                         "angle_r1_r2_deg": rotation_consistency(M)["angle_r1_r2_deg"]})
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
    ij = _entry(entry)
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
    row = _row(values, "M", camera, entry)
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


# --------------------------------------------------------------------------------------
# The correction coefficients of eq. (7)
# --------------------------------------------------------------------------------------

def _vector_order(values: pd.DataFrame, name: str) -> int:
    cam, _, which = COEFFICIENT_VECTORS[name]
    return printed_orders(values)[cam][which]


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
        order = _vector_order(values, name)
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
        Reading of eq. (7) (:func:`stereocal.correction.monomial_exponents`).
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
    from .scene import PAPER_IMAGE_SIZE

    if assignment not in ("study", "loops", "favourable"):
        raise InputError(f"assignment: expected 'study', 'loops' or 'favourable', got {assignment!r}")
    if coordinates not in ("raw", "scaled"):
        raise InputError(f"coordinates: expected 'raw' or 'scaled', got {coordinates!r}")
    order = _vector_order(values, name)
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


# --------------------------------------------------------------------------------------
# Fig. 4
# --------------------------------------------------------------------------------------

def _fig4(values: pd.DataFrame) -> dict:
    mean_row = _row(values, "fig4_corrected_mean")
    unit = mean_row["unit"]
    if unit not in _MEAN_UNITS:
        raise InputError(f"values: fig4_corrected_mean has unit {unit!r}; expected mm or um")
    return {"lin_min": printed_value(values, "fig4_linear_min"), "lin_max": printed_value(values, "fig4_linear_max"),
            "lin_mean": printed_value(values, "fig4_linear_mean"),
            "cor_min": printed_value(values, "fig4_corrected_min"),
            "cor_max": printed_value(values, "fig4_corrected_max"),
            "cor_mean_mm": float(mean_row["value"]) * _MEAN_UNITS[unit],
            "cor_mean_alt_mm": [a * _MEAN_UNITS[unit] for a in mean_row["alternatives"]],
            "n_test": int(printed_value(values, "n_test_points"))}


def fig4_checks(values: pd.DataFrame) -> pd.DataFrame:
    """Internal consistency of the Fig. 4 statistics (Section 4, step 4).

    Returns one row per check: ``check``, ``value`` (a number, in mm unless
    said) and ``holds`` (bool), with ``meaning``.
    """
    f = _fig4(values)
    bias_share = f["lin_mean"] / f["lin_max"]
    rows = [
        ("linear: mean inside its range [0, 3] mm", f["lin_mean"], f["lin_min"] <= f["lin_mean"] <= f["lin_max"],
         "possible for signed errors and for distances alike"),
        ("corrected: mean inside its range [-1, 1] mm", f["cor_mean_mm"],
         f["cor_min"] <= f["cor_mean_mm"] <= f["cor_max"], "possible"),
        ("corrected: range reaches negative values", f["cor_min"], f["cor_min"] < 0,
         "an 'absolute error' here is signed (绝对误差 = measured - true), not |e|: "
         "a mean of |e| cannot be -0.546 um"),
        ("linear: lower end of the range is >= 0", f["lin_min"], f["lin_min"] >= 0,
         "with signed errors, every linear coordinate is too large or exact: a bias, not scatter "
         "(the text says 'mostly too large': the range must be rounded, or a few values are slightly negative)"),
        ("linear: mean / upper end", bias_share, bias_share > 0.5,
         "the mean (1.87 mm) exceeds the half-width of the range (1.5 mm): the linear error is mostly a "
         "systematic offset, which a least-squares DLT leaves only away from the points it was fitted to"),
        ("linear mean / |corrected mean|", f["lin_mean"] / abs(f["cor_mean_mm"]), True,
         "as printed (um), the correction shrinks the mean 3400-fold while the spread only shrinks from a "
         "3 mm to a 2 mm wide band"),
    ]
    for alt in f["cor_mean_alt_mm"]:
        rows.append((f"linear mean / |corrected mean| if the unit were mm ({alt:g} mm)",
                     f["lin_mean"] / abs(alt), f["cor_min"] <= alt <= f["cor_max"],
                     "a -0.546 mm bias: the correction would overshoot, leaving most coordinates too small"))
    return pd.DataFrame(rows, columns=["check", "value", "holds", "meaning"])


def fig4_mean_plausibility(values: pd.DataFrame, n_values=None) -> pd.DataFrame:
    """How unusual is a mean of -0.546 um for signed errors that fill [-1, 1] mm?

    If the corrected signed errors are spread over the printed band with no
    bias, their standard deviation is about ``half-width/sqrt(3)`` (uniform
    fill) or ``half-width/2.5`` (normal, the band being +-2.5 sigma), and the
    mean of ``n`` of them has standard error ``sigma/sqrt(n)``. The chance that
    such a mean falls within ``+-|printed mean|`` of zero is about
    ``2 |mean| / (sqrt(2 pi) SE)`` (the mean is far below SE).

    ``n_values`` defaults to the 21 test points and their 63 coordinates.
    """
    f = _fig4(values)
    n_values = n_values or (f["n_test"], 3 * f["n_test"])
    half = (f["cor_max"] - f["cor_min"]) / 2.0
    rows = []
    for spread, sigma in (("uniform over the band", half / math.sqrt(3)), ("normal, band = +-2.5 sigma", half / 2.5)):
        for n in n_values:
            se = sigma / math.sqrt(n)
            m = abs(f["cor_mean_mm"])
            rows.append({"spread": spread, "n": int(n), "sigma_mm": sigma, "standard_error_mm": se,
                         "mean_over_se": m / se, "chance": min(1.0, 2 * m / (math.sqrt(2 * math.pi) * se))})
    return pd.DataFrame(rows)


def least_squares_bias(scenario=None, *, n_central: int = 21) -> pd.DataFrame:
    """What mean signed 3-D error does a least-squares DLT leave, and where?

    On the study's synthetic rig (:func:`stereocal.scene.generate`), the paper's
    DLT (eq. 5, ``m34 = 1``) is fitted on (a) all calibration points and (b)
    the 21 points nearest the image centre (Section 4, step 1), and the points
    are triangulated (eq. 9) from both fits: evaluated on the calibration
    points and on the separate test points. As in
    :func:`stereocal.correction.central_points`, the central set grows beyond
    ``n_central`` until the DLT is well conditioned (the nearest points may lie
    on one face of the block). A least-squares fit leaves almost
    no mean signed error on the points it was fitted to; a systematic offset
    like the paper's linear 1.87 mm appears only away from them.

    Returns
    -------
    pandas.DataFrame
        ``fitted on``, ``evaluated on``, ``n``, ``mean_X/Y/Z`` and ``mean_signed``
        (over all coordinates), ``mean_distance``, ``min_signed``, ``max_signed`` (mm).
    """
    from .correction import central_points
    from .linear import fit_dlt
    from .scene import Scenario, generate
    from .triangulation import triangulate

    scenario = scenario or Scenario()
    data = generate(scenario)
    cal, test = data.calibration, data.test
    centre = (scenario.image_size[0] / 2.0, scenario.image_size[1] / 2.0)
    fits = {"all calibration points": (np.arange(len(cal)), np.arange(len(cal)))}
    fits["central points"] = (central_points(cal.left, n_central, centre, cal.world),
                              central_points(cal.right, n_central, centre, cal.world))
    rows = []
    for fit_name, (il, ir) in fits.items():
        Ml = fit_dlt(cal.world[il], cal.left[il], formulation="m34")
        Mr = fit_dlt(cal.world[ir], cal.right[ir], formulation="m34")
        for ev_name, pts in (("calibration points", cal), ("test points", test)):
            e = triangulate([Ml, Mr], [pts.left, pts.right]) - pts.world
            rows.append({"fitted on": fit_name, "fit points (left, right)": f"{len(il)}, {len(ir)}",
                         "evaluated on": ev_name, "n": len(pts),
                         "mean_X": e[:, 0].mean(), "mean_Y": e[:, 1].mean(), "mean_Z": e[:, 2].mean(),
                         "mean_signed": e.mean(), "mean_distance": np.linalg.norm(e, axis=1).mean(),
                         "min_signed": e.min(), "max_signed": e.max()})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------------------
# Where the printed M put the block
# --------------------------------------------------------------------------------------

def block_projection(M, scenario=None) -> dict:
    """The synthetic calibration block's points projected by one M (eq. 4).

    The block is :func:`stereocal.scene.cube_points` with the scenario's size
    and spacing (the paper gives neither). Returns ``world`` (N, 3), ``uv``
    (N, 2), ``depth`` (N,) = ``(m3.X + m34)/|m3|`` in mm and ``inside`` (N,),
    true for points in front of the camera and inside the scenario's image.
    """
    from .scene import Scenario, cube_points

    scenario = scenario or Scenario()
    M = as_matrix(M, "M", (3, 4))
    world, _ = cube_points(scenario.cube_size, scenario.spacing)
    uv = project(M, world)
    depth = (world @ M[2, :3] + M[2, 3]) / np.linalg.norm(M[2, :3])
    w, h = scenario.image_size
    inside = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= w - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= h - 1)
    return {"world": world, "uv": uv, "depth": depth, "inside": inside}


def block_reprojection_table(values: pd.DataFrame, scenario=None, readings: dict | None = None) -> pd.DataFrame:
    """Do the printed M put the block inside the image? One row per reading.

    ``readings`` maps a label to ``(camera, {entry: value})``; by default M_l as
    printed, M_l with :func:`plausible_m13`, and M_r as printed. Columns: points,
    in front, inside the image (count and share), the pixel of the world
    origin (the block's corner, ``(m14/m34, m24/m34)``), the pixel extent and
    size, and the depth range (mm). Two cameras of one model at the same
    distance should see the block at about the same size.
    """
    from .scene import Scenario

    scenario = scenario or Scenario()
    if readings is None:
        readings = {"M_l as printed": ("left", {}),
                    f"M_l, m13 = {plausible_m13(values):.1f}": ("left", {"m13": plausible_m13(values)}),
                    "M_r as printed": ("right", {})}
    rows = []
    for label, (cam, repl) in readings.items():
        p = block_projection(printed_matrix(values, cam, replace=repl), scenario)
        uv = p["uv"]
        M = printed_matrix(values, cam, replace=repl)
        rows.append({"reading": label, "points": len(uv), "in_front": int((p["depth"] > 0).sum()),
                     "inside": int(p["inside"].sum()), "inside_share": p["inside"].mean(),
                     "origin_u": M[0, 3] / M[2, 3], "origin_v": M[1, 3] / M[2, 3],
                     "u_min": uv[:, 0].min(), "u_max": uv[:, 0].max(),
                     "v_min": uv[:, 1].min(), "v_max": uv[:, 1].max(),
                     "width_px": np.ptp(uv[:, 0]), "height_px": np.ptp(uv[:, 1]),
                     "depth_min_mm": p["depth"].min(), "depth_max_mm": p["depth"].max()})
    table = pd.DataFrame(rows)
    table.attrs["image_size"] = tuple(scenario.image_size)
    return table


# --------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------

def rig_comparison(values: pd.DataFrame, *, m13=None) -> pd.DataFrame:
    """The study's synthetic rig (:func:`stereocal.scene.paper_rig`) against the printed M.

    For each camera: the rotation angle between the rig's R and the rotation of
    the RQ decomposition of the printed M (M_l with ``m13``, :func:`plausible_m13`
    by default; RQ's R does not depend on row 1 of M), the distance between the
    camera centres (mm), and the rig's and the closed-form focal lengths (px).
    """
    from .evaluation import rotation_angle_deg
    from .scene import paper_rig

    m13 = plausible_m13(values) if m13 is None else m13
    rows = []
    for cam, rig in zip(CAMERAS, paper_rig()):
        for label, repl in (("as printed", None), (f"m13 = {m13:.1f}", {"m13": m13})):
            if cam == "right" and repl is not None:
                continue
            M = printed_matrix(values, cam, replace=repl)
            rq = decompose_projection(M, method="rq")
            cf = closed_form_intrinsics(M)
            rows.append({"camera": cam, "M": label, "rotation_deg": rotation_angle_deg(rig.R, rq.R),
                         "centre_distance_mm": float(np.linalg.norm(rig.center - rq.center)),
                         "rig_alpha_x": rig.intrinsics.fx, "M_alpha_x": cf["alpha_x"],
                         "rig_alpha_y": rig.intrinsics.fy, "M_alpha_y": cf["alpha_y"]})
    return pd.DataFrame(rows)


def findings(values: pd.DataFrame, scenario=None) -> pd.DataFrame:
    """The audit's findings, each with its numbers and a verdict.

    ``verdict`` is ``"consistent"``, ``"inconsistent"`` or ``"undetermined"``,
    computed from the tables of this module (the criteria are in the text).
    """
    def pick(df, **sel):
        mask = np.ones(len(df), dtype=bool)
        for k, v in sel.items():
            mask &= (df[k] == v).to_numpy()
        return df[mask].iloc[0]

    def verdict(ok):
        return "consistent" if ok else "inconsistent"

    rows = []
    intr = intrinsics_comparison(values)
    m3 = m3_norms(values)
    rows.append(("scaling", "M rescaled to |m3| = 1 (then m34 = tz, the origin's depth), not eq. (5)'s m34 = 1",
                 f"|m3| = {m3['norm_m3'][0]:.5f}, {m3['norm_m3'][1]:.5f} (rounding +-{m3['rounding'].max():.5f}); "
                 f"m34 = {m3['m34'][0]:.3f}, {m3['m34'][1]:.3f} mm", verdict(m3["unit_within_rounding"].all())))
    u, w = pick(intr, camera="right", parameter="u0"), pick(intr, camera="right", parameter="v0")
    rows.append(("intrinsics", "M_r: printed principal point = closed form of ref. [9]",
                 f"du0 = {u['diff_px']:+.2f} px, dv0 = {w['diff_px']:+.2f} px (rounding +-{u['rounding_px']:.1f}, "
                 f"+-{w['rounding_px']:.1f} px)", verdict(u["closed_form_consistent"] and w["closed_form_consistent"])))
    ax, ay = pick(intr, camera="right", parameter="alpha_x"), pick(intr, camera="right", parameter="alpha_y")
    rows.append(("intrinsics", "M_r: printed focal lengths = closed form of ref. [9]",
                 f"closed form {ax['closed_form']:.1f}, {ay['closed_form']:.1f} vs printed {ax['printed']:.1f}, "
                 f"{ay['printed']:.1f} px: closed form {ax['rel_diff']:+.2%}, {ay['rel_diff']:+.2%} of the "
                 f"printed, printed {-ax['diff_px'] / ax['closed_form']:+.2%}, {-ay['diff_px'] / ay['closed_form']:+.2%}"
                 f" of the closed form (rounding +-{max(ax['rounding_px'], ay['rounding_px']):.1f} px)",
                 verdict(ax["closed_form_consistent"] and ay["closed_form_consistent"])))
    lx, lu = pick(intr, camera="left", parameter="alpha_x"), pick(intr, camera="left", parameter="u0")
    ly, lv = pick(intr, camera="left", parameter="alpha_y"), pick(intr, camera="left", parameter="v0")
    rows.append(("intrinsics", "M_l as printed: intrinsics = closed form of ref. [9]",
                 f"alpha_x {lx['closed_form']:.1f} vs {lx['printed']:.1f}, u0 {lu['closed_form']:.1f} vs "
                 f"{lu['printed']:.1f}, alpha_y {ly['closed_form']:.1f} vs {ly['printed']:.1f}, "
                 f"v0 {lv['diff_px']:+.2f} px",
                 verdict(intr[intr["camera"] == "left"]["closed_form_consistent"].all())))
    # The row-norm hypothesis (printed alpha = |m1|, |m2|), judged by the rounding rule like
    # every other finding: one row per testable value. alpha_x of M_l is no test: its m13 is
    # solved from the printed u0 (plausible_m13), which all but fixes |m1|.
    m13 = plausible_m13(values)
    fixed = intrinsics_comparison(values, replace={"left": {"m13": m13}})

    def row_norm_numbers(r, norm):
        d, tol = r["row_norm_diff_px"], r["row_norm_rounding_px"]
        times = abs(d) / tol
        return (f"{norm} - printed = {d:+.4f} px (rounding +-{tol:.4f} px, "
                f"{times:.{1 if times < 10 else 0}f} times it; "
                f"relative {d / r['printed']:+.0e}; closed form {r['diff_px']:+.1f} px)")

    rn_ly = pick(fixed, camera="left", parameter="alpha_y")
    rows.append(("intrinsics", "M_l: printed alpha_y is the row norm |m2| (the decomposition forgot v0^2; "
                 "alpha_x is no test, m13 being solved from u0)",
                 row_norm_numbers(rn_ly, "|m2|"), verdict(rn_ly["row_norm_consistent"])))
    rn_rx = pick(fixed, camera="right", parameter="alpha_x")
    gap = abs(rn_rx["row_norm_diff_px"]) / rn_rx["row_norm_rounding_px"]
    rows.append(("intrinsics", "M_r: printed alpha_x is the row norm |m1|"
                 + (" (marginal: just outside the rounding)" if 1 < gap < 1.5 else ""),
                 row_norm_numbers(rn_rx, "|m1|"), verdict(rn_rx["row_norm_consistent"])))
    rn_ry = pick(fixed, camera="right", parameter="alpha_y")
    cond21 = entry_conditions(values, "right", "m21")
    root = pick(cond21[cond21["m21"] < 0], condition="|m2| = printed alpha (row-norm hypothesis)")
    # Could the doubtful m21 account for a gap? Only if the m21 that gives |m2| = printed
    # alpha_y keeps the closed-form v0 within rounding of the printed v0 (then: undetermined).
    m21_explains = bool(abs(root["v0"] - w["printed"]) <= w["rounding_px"])
    rows.append(("intrinsics", "M_r: printed alpha_y is the row norm |m2|"
                 + ("" if rn_ry["row_norm_consistent"] else
                    "; the doubtful m21 " + ("could" if m21_explains else "does not") + " account for the gap"),
                 row_norm_numbers(rn_ry, "|m2|") + f"; |m2| = printed needs m21 = {root['m21']:.2f}, which "
                 f"moves v0 to {root['v0']:.2f} (printed {w['printed']:.2f} +-{w['rounding_px']:.1f})",
                 "consistent" if rn_ry["row_norm_consistent"] else
                 ("undetermined" if m21_explains else "inconsistent")))
    fl = focal_length_hypothesis(values)
    rows.append(("intrinsics", "real focal lengths if printed alpha = sqrt(alpha^2 + c^2)",
                 "; ".join(f"{c} {a}: {x:.1f} (closed form {y:.1f}) px" for c, a, x, y in
                           zip(fl["camera"], fl["axis"], fl["sqrt(alpha^2 - c^2)"], fl["closed_form_alpha"]))
                 + f"; they differ by {fl['rel_diff'].abs().min():.3%} to {fl['rel_diff'].abs().max():.3%}",
                 verdict((fl["rel_diff"].abs() < 2e-3).all())))
    rot = rotation_table(values)
    ref = dlt_skew_reference(scenario)
    lo, hi = ref["angle_r1_r2_deg"].min(), ref["angle_r1_r2_deg"].max()
    for cam, label in (("left", "M_l as printed"), ("right", "M_r as printed")):
        r = pick(rot, reading=label, **{"R from": "closed form (M alone)"})
        rows.append(("rotation", f"{label}: angle between r1 and r2 of the closed-form R within what a DLT gives",
                     f"{r['angle_r1_r2_deg']:.2f} deg (rounding +-{r['angle_rounding_deg']:.2f}); the study's DLT: "
                     f"{lo:.2f} to {hi:.2f} deg", verdict(lo - 1 <= r["angle_r1_r2_deg"] <= hi + 1)))
    jl = pick(rot, reading="M_l as printed", **{"R from": "printed intrinsics"})
    jr = pick(rot, reading="M_r as printed", **{"R from": "printed intrinsics"})
    rows.append(("rotation", "R = K_printed^-1 M / |m3| has unit rows",
                 f"|r1|, |r2| = {jl['norm_r1']:.4f}, {jl['norm_r2']:.4f} (M_l); {jr['norm_r1']:.4f}, "
                 f"{jr['norm_r2']:.4f} (M_r)", verdict(max(jl["max_dev"], jr["max_dev"]) < 1e-2)))
    cond = entry_conditions(values, "left", "m13")
    agree = cond[cond["condition"].str.contains("r1.r3 = 0|row-norm|zero skew") & (cond["m13"] < 0)]
    unit = cond[cond["condition"].str.startswith("|r1| = 1")]
    rows.append(("m13 of M_l", "printed -197.312 (a repeat of m23) is the m13 the other printed numbers imply",
                 f"u0, |m1| and zero skew give {agree['m13'].max():.1f} to {agree['m13'].min():.1f} "
                 f"(rounding +-{agree['rounding'].max():.1f})", verdict(False)))
    rows.append(("m13 of M_l", "a root of |r1| = 1 (printed intrinsics) restores orthogonality",
                 "roots " + ", ".join(f"{x:.1f} (angle {a:.1f} deg, r1.r3 = {d:+.3f})" for x, a, d in
                                       zip(unit["m13"], unit["angle_r1_r2_deg"], unit["printed_K_r1.r3"])),
                 verdict(bool(((unit["angle_r1_r2_deg"] - 90).abs() < 0.5).any()
                              and (unit["printed_K_r1.r3"].abs() < 1e-2).any()))))
    ca = cond[cond["condition"].str.startswith("closed-form alpha")]
    rows.append(("intrinsics", "some m13 makes the closed form give the printed alpha_x and u0 of M_l together",
                 "closed-form alpha_x = printed at m13 = " + ", ".join(
                     f"{x:.1f} (then u0 = {c:.0f})" for x, c in zip(ca["m13"], ca["u0"])),
                 verdict(bool((abs(ca["u0"] - lu["printed"]) < lu["rounding_px"]).any()))))
    m21 = reading_table(values, "right", "m21")
    v0 = printed_value(values, "v0", "right")
    rows.append(("m21 of M_r", "-1 82.061 read as -182.061 reproduces the printed v0; the other readings do not",
                 "; ".join(f"{x:.3f}: v0 = {c:.2f}" for x, c in zip(m21["m21"], m21["v0"])) + f" (printed {v0:.2f})",
                 verdict(abs(m21["v0"][0] - v0) <= w["rounding_px"] and (abs(m21["v0"][1:] - v0) > 10).all())))
    counts = coefficient_counts(values)
    tot = counts.iloc[-1]
    rows.append(("coefficients", "printed counts match one reading of eq. (7) and the abstract's 10",
                 f"printed {', '.join(str(int(n)) for n in counts['printed'][:-1])} (sum {int(tot['printed'])}); "
                 f"tensor {', '.join(str(int(n)) for n in counts['tensor'][:-1])}; total degree "
                 f"{', '.join(str(int(n)) for n in counts['total'][:-1])}; abstract {int(tot['abstract'])}",
                 verdict(bool(counts["fits_tensor"][:-1].all() or counts["fits_total"][:-1].all()))))
    mags = coefficient_magnitudes(values)
    raw_t = mags[(mags["basis"] == "tensor") & (mags["coordinates"] == "raw")]
    rows.append(("coefficients", "raw pixels, tensor basis: the printed digits determine the correction",
                 f"rounding alone at the corner {raw_t['rounding_px'].min():.1e} to "
                 f"{raw_t['rounding_px'].max():.1e} px;"
                 f" smallest possible largest term {raw_t['favourable_largest_px'].min():.1e} px",
                 verdict(not raw_t["too_coarse"].any())))
    raw_d = mags[(mags["basis"] == "total") & (mags["coordinates"] == "raw")]
    rows.append(("coefficients", "raw pixels, total-degree basis: terms of a few px for some ordering",
                 "smallest possible largest term " + ", ".join(
                     f"{n} {x:.2g} px" for n, x in zip(raw_d["vector"], raw_d["favourable_largest_px"]))
                 + " (A: 4 of 14, B1: 3 of 9 numbers left without a term)",
                 verdict(bool((raw_d["favourable_largest_px"] < 100).all()
                              and (raw_d["printed"] == raw_d["terms"]).all()))))
    sc = mags[(mags["basis"] == "tensor") & (mags["coordinates"] == "scaled")]
    rows.append(("coefficients", "scaled [-1, 1] pixels: the A vectors give a correction of at least 0.01 px",
                 "largest possible u-correction " + ", ".join(
                     f"{n} {x:.1e} px" for n, x in zip(sc["vector"], sc["max_correction_px"]) if n.startswith("A")),
                 verdict(not sc[sc["vector"].str.startswith("A")]["negligible"].any())))
    prof = coefficient_profiles(values)
    pab = pick(prof, pair="A2 vs B2")
    rows.append(("coefficients", "A2 and B2: one magnitude profile, yet multipliers 1e-8 and 1e-4",
                 f"log10 correlation {pab['log_correlation']:.3f}, median {pab['median_decades_apart']:.2f} decades "
                 f"apart; multipliers x{pab['multiplier_ratio']:.0e}", verdict(pab["multiplier_ratio"] < 10)))
    f4 = fig4_checks(values)
    rows.append(("Fig. 4", "'absolute error' is a signed error (its range reaches -1.0 mm, its mean is negative)",
                 "range -1.0 to 1.0 mm, mean -0.546 um",
                 verdict(bool(pick(f4, check="corrected: range reaches negative values")["holds"]))))
    bias = least_squares_bias(scenario)
    own = pick(bias, **{"fitted on": "all calibration points", "evaluated on": "calibration points"})
    cen = pick(bias, **{"fitted on": "central points", "evaluated on": "test points"})
    share = pick(f4, check="linear: mean / upper end")["value"]
    rows.append(("Fig. 4", "linear: errors 0 to 3 mm with mean 1.8684 mm are a bias a least-squares DLT leaves only "
                 "away from the points it was fitted to (Section 4 fits it on the 21 central points)",
                 f"mean = {share:.0%} of the upper end; study's DLT: mean signed {own['mean_signed']:+.3f} mm on its "
                 f"own points, {cen['mean_signed']:+.2f} mm on test points when fitted on the central "
                 f"({cen['fit points (left, right)']}) points",
                 verdict(abs(own["mean_signed"]) < 0.1 * own["mean_distance"])))
    pl = fig4_mean_plausibility(values)
    rows.append(("Fig. 4", "corrected mean -0.546 um is what unbiased errors filling +-1 mm give by chance",
                 f"chance {pl['chance'].min():.1%} to {pl['chance'].max():.1%} (n = 21 or 63)", "undetermined"))
    block = block_reprojection_table(values, scenario)
    for _, b in block.iterrows():
        rows.append(("block", f"{b['reading']} puts the block inside the 3026 x 2166 image",
                     f"{b['inside_share']:.0%} of {b['points']} points inside; {b['width_px']:.0f} x "
                     f"{b['height_px']:.0f} px; corner at ({b['origin_u']:.0f}, {b['origin_v']:.0f})",
                     verdict(b["inside_share"] > 0.9)))
    wl, wf, wr = block["width_px"]
    rows.append(("block", "the two cameras (one model, same distance) see the block at the same size",
                 f"width left/right {wl / wr:.2f} with the printed m13, {wf / wr:.2f} with m13 = {m13:.1f}",
                 verdict(abs(wl / wr - 1) < 0.15)))
    rig = rig_comparison(values)
    rl = rig[(rig["camera"] == "left")].iloc[0]
    rows.append(("study rig", "scene.paper_rig's left camera has the rotation the printed M_l implies",
                 f"rolled {rl['rotation_deg']:.1f} deg about its axis (its r1 comes from the doubtful m13); "
                 f"rig alpha {rl['rig_alpha_x']:.0f}/{rl['rig_alpha_y']:.0f} vs M {rig['M_alpha_x'].iloc[1]:.0f}/"
                 f"{rig['M_alpha_y'].iloc[1]:.0f} px", verdict(rl["rotation_deg"] < 1)))
    return pd.DataFrame(rows, columns=["topic", "finding", "numbers", "verdict"])


# --------------------------------------------------------------------------------------
# Figures (each states its question in its title; axes carry units)
# --------------------------------------------------------------------------------------

def plot_m13_scan(values: pd.DataFrame, grid=None):
    """Which m13 would make the printed M_l a consistent camera? Three panels over m13:
    closed-form u0, the focal length (closed form and row norm |m1|) and the angle
    between r1 and r2, each against its printed or required value."""
    import matplotlib.pyplot as plt

    grid = np.linspace(-2700.0, 300.0, 301) if grid is None else grid
    scan = entry_scan(values, "left", "m13", grid)
    intr = printed_intrinsics(values, "left")
    printed = printed_value(values, "M", "left", "m13")
    best = plausible_m13(values)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True)
    x = scan["m13"]
    axes[0].plot(x, scan["u0"], color="#1f77b4", label="closed-form u0 of M_l")
    axes[0].axhline(intr.cx, color="k", lw=0.9, ls=":", label=f"printed u0 = {intr.cx:.1f}")
    axes[0].set_ylabel("u0 (px)")
    axes[1].plot(x, scan["alpha_x"], color="#1f77b4", label="closed-form alpha_x")
    axes[1].plot(x, scan["norm_m1"], color="#ff7f0e", label="row norm |m1|")
    axes[1].axhline(intr.fx, color="k", lw=0.9, ls=":", label=f"printed alpha_x = {intr.fx:.1f}")
    axes[1].set_ylabel("focal length (px)")
    axes[2].plot(x, scan["angle_r1_r2_deg"], color="#1f77b4", label="angle(r1, r2), closed-form R")
    axes[2].axhline(90.0, color="k", lw=0.9, ls=":", label="90 deg (a real camera)")
    axes[2].set_ylabel("angle (deg)")
    axes[2].set_xlabel("m13 of M_l (px)")
    for ax in axes:
        ax.axvline(printed, color="#d62728", lw=1.2, ls="--")
        ax.axvline(best, color="#2ca02c", lw=1.2, ls="--")
        ax.legend(loc="best", fontsize=8)
    axes[0].text(printed, axes[0].get_ylim()[1], f" printed {printed:.1f}", color="#d62728", va="top", fontsize=8)
    axes[0].text(best, axes[0].get_ylim()[1], f" {best:.1f}", color="#2ca02c", va="top", fontsize=8)
    fig.suptitle("Which m13 would make the printed M_l a consistent camera?")
    fig.tight_layout()
    return fig


def plot_block_in_image(values: pd.DataFrame, scenario=None):
    """Where do the printed M put the calibration block in the image? The block's
    feature points projected by M_l (as printed and with :func:`plausible_m13`) and
    M_r, inside the scenario's image frame."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from .scene import Scenario

    scenario = scenario or Scenario()
    w, h = scenario.image_size
    best = plausible_m13(values)
    printed = printed_value(values, "M", "left", "m13")
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2), sharey=True)
    panels = (("left", [(f"m13 = {best:.1f}", {"m13": best}, "#1f77b4"),
                        (f"as printed (m13 = {printed:.3f})", {}, "#d62728")]),
              ("right", [("as printed", {}, "#1f77b4")]))
    for ax, (cam, readings) in zip(axes, panels):
        ax.add_patch(Rectangle((0, 0), w, h, fill=False, color="k", lw=1.2, label=f"image frame {w} x {h}"))
        for label, repl, color in readings:
            p = block_projection(printed_matrix(values, cam, replace=repl), scenario)
            ax.scatter(p["uv"][:, 0], p["uv"][:, 1], s=3, color=color, alpha=0.55,
                       label=f"M_{cam[0]} {label}: {p['inside'].mean():.0%} inside")
        intr = printed_intrinsics(values, cam)
        ax.scatter([intr.cx], [intr.cy], marker="+", s=150, color="k", linewidths=1.5, label="printed (u0, v0)")
        ax.set_xlim(-150, w + 150)
        ax.set_ylim(h + 350, -150)
        ax.set_aspect("equal")
        ax.set_xlabel("u (px)")
        ax.set_title(f"M_{cam[0]} ({cam} camera)")
        leg = ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=1)
        for handle in leg.legend_handles[1:len(readings) + 1]:
            handle.set_sizes([20])
    axes[0].set_ylabel("v (px)")
    fig.suptitle(f"Where do the printed M put the {scenario.cube_size:.0f} mm block in the {w} x {h} image?")
    fig.tight_layout()
    return fig


def plot_term_sizes(values: pd.DataFrame, *, point=None):
    """Could the printed coefficients be raw-pixel ones? Size of each printed term at
    the image corner under three readings (tensor basis), against a few pixels.
    Printed zeros are not drawn."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9.5, 6.4), sharey=True)
    styles = (("raw pixels, study order", dict(assignment="study"), "o", "#d62728"),
              ("raw pixels, most favourable order", dict(assignment="favourable"), "v", "#ff7f0e"),
              ("scaled to [-1, 1]", dict(coordinates="scaled"), "s", "#1f77b4"))
    for ax, name in zip(axes.ravel(), COEFFICIENT_VECTORS):
        ax.axhspan(0.1, 10.0, color="#2ca02c", alpha=0.15, label="0.1 to 10 px: a plausible correction")
        for label, kw, marker, color in styles:
            t = term_sizes(values, name, basis="tensor", point=point, **kw)
            t = t[t["term_px"] > 0]  # a printed 0 has no size on a log axis
            ax.scatter(t["position"], t["term_px"], marker=marker, s=22, color=color, label=label)
        cam, axis, which = COEFFICIENT_VECTORS[name]
        ax.set_yscale("log")
        ax.set_ylim(1e-13, 1e13)
        ax.set_title(f"{name} ({cam}, delta_{axis}, {which} = {_vector_order(values, name)})")
        ax.set_xlabel("position in the printed vector")
    for ax in axes[:, 0]:
        ax.set_ylabel("|term| at the corner (px)")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle("Could the printed coefficients be raw-pixel ones? Each term at the image corner (3026, 2166),\n"
                 "tensor basis, printed multipliers (printed zeros not drawn)")
    fig.tight_layout()
    return fig
