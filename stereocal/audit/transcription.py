"""The transcription of the paper's printed values (``data/paper_values.csv``).

Guo, Jiang & Wu (2008) print, in Section 4, two projection matrices, the
intrinsics decomposed from them, four vectors of correction coefficients with
their orders, and the statistics of their Fig. 4. The CSV holds each printed
token as extracted (``printed_text``), its most plausible reading (``value``),
and for a doubtful token a note and the other readings. This module reads and
validates it (through :func:`stereocal.io.read_csv_rows` and
:func:`stereocal.io.parse_number`, which name the file, row and column of a bad
field) and gives the printed quantities by name. It also knows how precisely a
number was printed (:func:`half_unit`), which every later check uses as its
tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..camera import Intrinsics
from ..errors import DataFileError, InputError
from ..io import parse_number, read_csv_rows, study_path

__all__ = [
    "VALUES_FILE", "COLUMNS", "CAMERAS", "ENTRY_NAMES", "INTRINSIC_NAMES", "COEFFICIENT_VECTORS",
    "REQUIRED_QUANTITIES", "default_values_path", "load_paper_values", "printed_row", "printed_value",
    "quote", "quote_matrix", "check_camera", "entry_position", "printed_matrix", "printed_intrinsics", "printed_coefficients",
    "coefficient_multiplier", "printed_orders", "vector_order", "uncertain_tokens", "half_unit",
    "matrix_half_units",
]

VALUES_FILE = "paper_values.csv"
COLUMNS = ("quantity", "camera", "index", "printed_text", "value", "unit", "uncertain", "note",
           "alternatives")
CAMERAS = ("left", "right")
ENTRY_NAMES = tuple(f"m{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3, 4))
#: The printed intrinsics of each camera, in the order of :class:`stereocal.camera.Intrinsics`.
INTRINSIC_NAMES = ("alpha_x", "alpha_y", "u0", "v0")
#: Vector -> (camera, image axis, which order of that camera sets its length).
COEFFICIENT_VECTORS = {"A1": ("left", "u", "P"), "B1": ("left", "v", "Q"),
                       "A2": ("right", "u", "P"), "B2": ("right", "v", "Q")}
#: Quantities that are statements or that the paper does not print: they may have no value.
_TEXT_QUANTITIES = ("fig4_linear_statement", "fig4_corrected_statement", "working_distance", "image_size")
#: ``(quantity, camera, index)`` keys the transcription must hold (besides the
#: coefficient vectors, whose lengths are what the audit counts).
REQUIRED_QUANTITIES = (
    tuple(("M", cam, e) for cam in CAMERAS for e in ENTRY_NAMES)
    + tuple((q, cam, "") for cam in CAMERAS for q in INTRINSIC_NAMES)
    + tuple(("order", cam, o) for cam in CAMERAS for o in ("P", "Q"))
    + tuple(("multiplier", COEFFICIENT_VECTORS[v][0], v) for v in COEFFICIENT_VECTORS)
    + (("n_order_combinations", "", ""), ("n_central_points", "", ""), ("n_test_points", "", ""),
       ("n_correction_parameters", "", "abstract"), ("min_points", "", ""), ("m34_fixed", "", ""),
       ("fig4_linear_min", "", ""), ("fig4_linear_max", "", ""), ("fig4_linear_mean", "", ""),
       ("fig4_linear_statement", "", ""), ("fig4_corrected_min", "", ""),
       ("fig4_corrected_max", "", ""), ("fig4_corrected_mean", "", ""), ("fig4_corrected_statement", "", ""),
       ("working_distance", "", ""), ("image_size", "", ""))
)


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
        ``uncertain`` as bool, ``alternatives`` as a tuple of floats;
        ``attrs["path"]`` is the file read.

    Raises
    ------
    DataFileError
        Missing or unreadable file, missing columns, a row with the wrong number
        of fields, a ``value`` or alternative that is not a finite number, an
        ``uncertain`` that is not true/false, an uncertain row without a note,
        a duplicated ``(quantity, camera, index)``, a required quantity missing
        or without a value (:data:`REQUIRED_QUANTITIES`), a coefficient vector
        without rows, with a gap in its numbering or with an empty value.
    """
    path = Path(path) if path is not None else default_values_path()
    header, rows = read_csv_rows(path)
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DataFileError(f"{path}: header lacks column(s) {', '.join(missing)}; found {','.join(header)}")
    records, lines = [], {}
    for line, fields in rows:
        rec = _parse_record(path, line, {c: fields[header.index(c)].strip() for c in COLUMNS})
        key = (rec["quantity"], rec["camera"], rec["index"])
        if key in lines:
            raise DataFileError(f"{path}: rows {lines[key]} and {line} both define {key}")
        lines[key] = line
        records.append(rec)
    table = pd.DataFrame.from_records(records, columns=list(COLUMNS))
    _check_required(path, table, lines)
    for name in COEFFICIENT_VECTORS:
        _check_vector(path, table, name)
    table.attrs["path"] = str(path)
    return table


def _parse_record(path, line: int, rec: dict) -> dict:
    """One row of the CSV with its value, alternatives and flag parsed."""
    if not rec["quantity"]:
        raise DataFileError(f"{path}: row {line}, column quantity: empty")
    rec["value"] = parse_number(rec["value"], path, line, "value", allow_empty=True)
    rec["alternatives"] = tuple(parse_number(a, path, line, "alternatives")
                                for a in rec["alternatives"].split(";") if a.strip())
    flag = rec["uncertain"].lower()
    if flag not in ("true", "false"):
        raise DataFileError(f"{path}: row {line}, column uncertain: {rec['uncertain']!r} is not true or false")
    rec["uncertain"] = flag == "true"
    if rec["uncertain"] and not rec["note"]:
        raise DataFileError(f"{path}: row {line}: an uncertain value needs a note saying why")
    return rec


def _label(key: tuple) -> str:
    return "/".join(filter(None, key))


def _check_required(path, table: pd.DataFrame, lines: dict) -> None:
    absent = [k for k in REQUIRED_QUANTITIES if k not in lines]
    if absent:
        raise DataFileError(f"{path}: lacks required value(s) " + ", ".join(_label(k) for k in absent))
    for key in REQUIRED_QUANTITIES:
        if key[0] not in _TEXT_QUANTITIES and np.isnan(printed_row(table, *key)["value"]):
            raise DataFileError(f"{path}: row {lines[key]}: {_label(key)} needs a numeric value")


def _check_vector(path, table: pd.DataFrame, name: str) -> None:
    cam = COEFFICIENT_VECTORS[name][0]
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


def printed_row(values: pd.DataFrame, quantity: str, camera: str = "", index: str = "") -> pd.Series:
    """The row of one printed quantity (all its columns)."""
    # NumPy masks: the audit looks up thousands of rows, and pandas' own masks cost a millisecond each
    found = np.flatnonzero((values["quantity"].to_numpy() == quantity) & (values["camera"].to_numpy() == camera)
                           & (values["index"].to_numpy() == index))
    if len(found) != 1:
        raise InputError(f"values: no single row for {quantity}/{camera}/{index} (found {len(found)})")
    return values.iloc[int(found[0])]


def printed_value(values: pd.DataFrame, quantity: str, camera: str = "", index: str = "") -> float:
    """The value (most plausible reading) of one printed quantity."""
    return float(printed_row(values, quantity, camera, index)["value"])


def quote(values: pd.DataFrame, *keys: tuple) -> str:
    """The printed tokens of the given ``(quantity, camera, index)`` keys, as the paper has them.

    Each is shown as ``quantity camera index: printed_text``; several are joined
    by ``"; "``. This is what a finding quotes as the paper's claim.
    """
    return "; ".join(f"{' '.join(filter(None, key))}: {printed_row(values, *key)['printed_text']}" for key in keys)


def quote_matrix(values: pd.DataFrame, camera: str) -> str:
    """The printed tokens of one M, row by row: ``M left: [m11, m12, m13, m14; m21, ...]``."""
    check_camera(camera)
    rows = (", ".join(printed_row(values, "M", camera, f"m{i}{j}")["printed_text"] for j in (1, 2, 3, 4))
            for i in (1, 2, 3))
    return f"M {camera}: [{'; '.join(rows)}]"


def check_camera(camera: str) -> None:
    """Raise :class:`InputError` unless ``camera`` is ``"left"`` or ``"right"``."""
    if camera not in CAMERAS:
        raise InputError(f"camera: expected 'left' or 'right', got {camera!r}")


def entry_position(entry: str) -> tuple[int, int]:
    """Row and column (0-based) of an entry name of M: ``"m13"`` gives ``(0, 2)``."""
    if entry not in ENTRY_NAMES:
        raise InputError(f"entry: expected one of m11..m34, got {entry!r}")
    return int(entry[1]) - 1, int(entry[2]) - 1


def printed_matrix(values: pd.DataFrame, camera: str, *, replace: dict | None = None) -> np.ndarray:
    """The printed ``M_l`` or ``M_r`` of Section 4, step 3 (eq. 4), shape (3, 4).

    ``replace`` maps entry names (``"m13"``) to other readings of those entries.
    """
    check_camera(camera)
    M = np.array([printed_value(values, "M", camera, e) for e in ENTRY_NAMES]).reshape(3, 4)
    for name, x in (replace or {}).items():
        M[entry_position(name)] = float(x)
    return M


def printed_intrinsics(values: pd.DataFrame, camera: str) -> Intrinsics:
    """The printed ``alpha_x, alpha_y, u0, v0`` of one camera (Section 4, step 3)."""
    check_camera(camera)
    return Intrinsics(*(printed_value(values, q, camera) for q in INTRINSIC_NAMES))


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


def vector_order(values: pd.DataFrame, name: str) -> int:
    """The printed order (P or Q of its camera) that sets the length of one coefficient vector."""
    cam, _, which = COEFFICIENT_VECTORS[name]
    return printed_orders(values)[cam][which]


def uncertain_tokens(values: pd.DataFrame) -> pd.DataFrame:
    """The flagged rows: what was printed, the reading used, the alternatives and why."""
    sel = values[values["uncertain"]]
    return sel[["quantity", "camera", "index", "printed_text", "value", "alternatives", "note"]].reset_index(drop=True)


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
    check_camera(camera)
    return np.array([half_unit(printed_row(values, "M", camera, e)["printed_text"])
                     for e in ENTRY_NAMES]).reshape(3, 4)
