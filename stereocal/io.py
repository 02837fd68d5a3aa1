"""Reading and writing point sets (CSV) and cameras or calibrations (JSON).

Every loader validates what it reads and reports a bad file with a
:class:`~stereocal.errors.DataFileError` naming the file, the row and the column.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import stat
from pathlib import Path

import numpy as np

from .camera import Camera
from .errors import DataFileError
from .points import MAX_CAMERAS, MultiViewPoints

__all__ = ["POINT_COLUMNS", "parse_number", "read_points_csv", "write_points_csv", "read_table_csv", "camera_names",
           "replacing", "read_observations_csv", "write_columns_csv", "read_image", "read_csv_rows",
           "write_json", "read_json", "write_table", "write_cameras_json", "read_cameras_json", "study_path",
           "check_output_path", "check_output_folder", "MAX_JSON_BYTES", "MAX_CSV_BYTES", "MAX_JSON_CONTAINERS",
           "read_bytes", "output_path", "OUTPUT_DIR_ENV"]

POINT_COLUMNS = ("X", "Y", "Z", "uL", "vL", "uR", "vR")


def read_csv_rows(path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and non-empty data rows ``(line number as an editor shows it, fields)`` of a CSV.

    A record's number is the line where it starts, blank lines and fields
    quoted across lines included. A UTF-8 byte-order mark (spreadsheets write one)
    is accepted.
    """
    path = Path(path)
    try:
        text = read_bytes(path, MAX_CSV_BYTES, "CSV file").decode("utf-8-sig")
        reader = csv.reader(io.StringIO(text, newline=""))
        rows, start = [], 1
        for record in reader:  # a record is numbered by the line where it starts (quoted fields may span lines)
            rows.append((start, record))
            start = reader.line_num + 1
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    except csv.Error as exc:
        raise DataFileError(f"{path}: not a valid CSV file ({exc})") from None
    numbered = [(i, r) for i, r in rows if any(cell.strip() for cell in r)]
    if not numbered:
        raise DataFileError(f"{path}: the file is empty; expected a header row")
    header = [h.strip() for h in numbered[0][1]]
    for sep, name in ((";", "semicolons"), ("\t", "tabs")):
        if len(header) == 1 and sep in header[0]:  # a spreadsheet's export in another locale
            raise DataFileError(f"{path}: the header is one field holding {name}; the file is read as "
                                "comma-separated values (X,Y,Z,uL,vL,...), with '.' as the decimal point")
    if all(_is_number(h) for h in header):
        raise DataFileError(f"{path}: the first row is numbers, not a header; expected a header row such as "
                            "X,Y,Z,uL,vL,uR,vR")
    if len(set(header)) != len(header):
        raise DataFileError(f"{path}: header has duplicated column names: {','.join(header)}")
    if len(numbered) == 1:
        raise DataFileError(f"{path}: has a header but no data rows")
    for i, row in numbered[1:]:
        if len(row) != len(header):
            raise DataFileError(f"{path}: row {i} has {len(row)} fields, the header has {len(header)}")
    return header, numbered[1:]


def read_table_csv(path, required: tuple[str, ...], *, allow_empty: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header row; return the required columns by name.

    Extra columns are ignored. Raises :class:`DataFileError` when the file is
    missing or unreadable, the header lacks a required column, a row has the
    wrong number of fields, or a required field is not a finite number (an
    empty field of a column in ``allow_empty`` gives NaN).
    """
    return _numeric_columns(path, *read_csv_rows(path), required, allow_empty)


def _numeric_columns(path, header, rows, required, allow_empty) -> dict[str, np.ndarray]:
    """The ``required`` columns of rows already read (:func:`read_table_csv`)."""
    missing = [c for c in required if c not in header]
    if missing:
        raise DataFileError(f"{path}: header lacks column(s) {', '.join(missing)}; found {','.join(header)}")
    out = {}
    for c in required:
        j = header.index(c)
        texts = [row[j].strip() for _, row in rows]
        # The whole column at once: what float() reads beyond the CSV grammar is non-ASCII digits,
        # underscores and the words nan / inf, which the finiteness test catches. Cell by cell only
        # to name a bad cell.
        joined = "".join(texts)
        if joined.isascii() and "_" not in joined and (c in allow_empty or all(texts)):
            empty = np.array([not t for t in texts])
            try:
                values = np.array([t or "nan" for t in texts], dtype=float)
            except ValueError:
                values = None
            if values is not None and np.isfinite(values[~empty]).all():
                out[c] = values
                continue
        out[c] = np.array([parse_number(t, path, i, c, allow_empty=c in allow_empty)
                           for t, (i, _) in zip(texts, rows)])
    return out


def parse_number(text: str, path, row: int, column: str, *, allow_empty: bool = False) -> float:
    """One CSV field as a finite float, or a :class:`DataFileError` naming file, row and column.

    An empty field gives NaN if ``allow_empty``.
    """
    text = text.strip()
    if not text and allow_empty:
        return float("nan")
    if text.lstrip("+-").lower() in ("nan", "inf", "infinity"):
        raise DataFileError(f"{path}: row {row}, column {column}: {text!r} is not a finite number")
    if not _DECIMAL.fullmatch(text):  # float() also takes '1_2.5', other scripts' digits, 'nan', 'infinity'
        raise DataFileError(f"{path}: row {row}, column {column}: {text[:40]!r} is not a number (expected "
                            "ASCII digits with an optional sign, '.' and exponent, such as -12.5 or 3e-4)")
    try:
        value = float(text)
    except ValueError:
        raise DataFileError(f"{path}: row {row}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise DataFileError(f"{path}: row {row}, column {column}: {text!r} is not a finite number")
    return value


#: The numbers of CSV exports: ASCII digits, an optional sign, decimal point and exponent.
_NUMBER = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_DECIMAL = re.compile(_NUMBER)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def camera_names(header, path="CSV") -> tuple[str, ...]:
    """The cameras of a header: ``u1,v1,...,uN,vN``, or ``uL,vL,uR,vR``, or ``u,v``.

    Returns the column suffixes (``("1", ..., "N")``, ``("L", "R")`` or ``("",)``).
    """
    header = set(header)
    pairs: dict[int, set] = {}
    for h in header:
        if len(h) > 1 and h[0] in "uv" and h[1:].isdigit() and h[1:] == str(int(h[1:])):
            pairs.setdefault(int(h[1:]), set()).add(h[0])
    numbered = sorted(pairs)
    if len(numbered) > MAX_CAMERAS:
        raise DataFileError(f"{path}: {len(numbered)} numbered cameras (u1,v1,...); at most {MAX_CAMERAS} are "
                            "supported")
    half = [(f"{a}{k}", f"{b}{k}") for k in numbered for a, b in ("uv", "vu") if pairs[k] == {a}]
    if half:
        raise DataFileError(f"{path}: column {half[0][0]} without {half[0][1]}; each camera needs both of its "
                            "pixel columns")
    if numbered and numbered[0] == 0:
        raise DataFileError(f"{path}: pixel columns are numbered from 0 (u0, v0, ...); the cameras are numbered "
                            "from 1: rename the columns u1,v1,u2,v2,... (add 1 to each number)")
    if numbered and numbered != list(range(1, len(numbered) + 1)):
        missing = sorted(set(range(1, numbered[-1] + 1)) - set(numbered))
        raise DataFileError(f"{path}: pixel columns u1,v1,...,uN,vN must be numbered without a gap; camera(s) "
                            f"{', '.join(map(str, missing))} missing (found {', '.join(f'u{k}' for k in numbered)})")
    found = []
    if numbered:
        found.append(tuple(str(k) for k in numbered))
    if header & {"uL", "vL", "uR", "vR"}:
        found.append(("L", "R"))
    if header & {"u", "v"}:
        found.append(("",))
    complete = [f for f in found if all(f"{a}{n}" in header for n in f for a in "uv")]
    if len(found) > 1 and len(complete) == 1:
        found = complete  # a column of another naming that is not complete (a lone 'v') is an extra column
    if not found:
        raise DataFileError(f"{path}: no pixel columns; expected u1,v1,...,uN,vN (or uL,vL,uR,vR for two "
                            f"cameras, u,v for one); found {','.join(sorted(header))}")
    if len(found) > 1:
        raise DataFileError(f"{path}: ambiguous pixel columns: use one naming, u1,v1,...,uN,vN or "
                            "uL,vL,uR,vR or u,v")
    missing = [f"{a}{n}" for n in found[0] for a in "uv" if f"{a}{n}" not in header]
    if missing:
        raise DataFileError(f"{path}: header lacks column(s) {', '.join(missing)}")
    return found[0]


def _pixel_columns(names) -> tuple[str, ...]:
    return tuple(f"{a}{n}" for n in names for a in "uv")


def read_points_csv(path) -> MultiViewPoints:
    """Read a calibration point set: ``X,Y,Z`` and one ``u,v`` pair per camera (:func:`camera_names`).

    A pixel pair left empty (both fields) means the camera does not see that
    point; an empty world coordinate, or half a pixel pair, is an error naming
    the row.
    """
    header, rows = read_csv_rows(path)
    names = camera_names(header, path)
    pixel_columns = _pixel_columns(names)
    cols = _numeric_columns(path, header, rows, ("X", "Y", "Z") + pixel_columns, pixel_columns)
    world = np.column_stack([cols["X"], cols["Y"], cols["Z"]])
    pixels = [np.column_stack([cols[f"u{n}"], cols[f"v{n}"]]) for n in names]
    _check_pairs(path, pixels, names, [i for i, _ in rows])
    return MultiViewPoints(world, *pixels, names=names, rows=[i for i, _ in rows])


def _check_pairs(path, pixels, names, row_numbers) -> None:
    for uv, n in zip(pixels, names):
        half = np.isnan(uv).any(axis=1) & ~np.isnan(uv).all(axis=1)
        if half.any():
            raise DataFileError(f"{path}: row {row_numbers[int(np.flatnonzero(half)[0])]}: u{n}, v{n}: one pixel "
                                "coordinate is empty and the other is not")


def read_observations_csv(path, names) -> tuple[list[np.ndarray], dict[str, list[str]]]:
    """Pixels ``u<name>, v<name>`` of the cameras ``names`` (empty pair: not seen) and every other
    column as text, to carry through (e.g. a point id)."""
    header, rows = read_csv_rows(path)
    pixel_columns = _pixel_columns(names)
    cols = _numeric_columns(path, header, rows, pixel_columns, pixel_columns)
    pixels = [np.column_stack([cols[f"u{n}"], cols[f"v{n}"]]) for n in names]
    _check_pairs(path, pixels, names, [i for i, _ in rows])
    others = {h: [row[j] for _, row in rows] for j, h in enumerate(header) if h not in pixel_columns}
    return pixels, others


def write_points_csv(path, points: MultiViewPoints, extra: dict[str, np.ndarray] | None = None,
                     *, decimals: int = 6) -> None:
    """Write a point set as CSV (empty fields where a camera does not see a point), optionally
    with extra named columns.

    Values are written with a fixed number of decimals so that regenerating the
    file on another machine gives the same bytes.
    """
    columns = dict(zip(points.columns(), points.as_array().T))
    for name, values in (extra or {}).items():
        columns[name] = np.asarray(values, dtype=float)
    write_columns_csv(path, columns, decimals=decimals)


def write_columns_csv(path, columns: dict, *, decimals: int = 6, min_significant: int | None = None) -> None:
    """Write named columns as CSV: floats with fixed decimals (NaN as an empty field), text as is.

    With ``min_significant``, a value that the fixed decimals would leave with fewer significant
    digits (a covariance in km^2, 1e-12) is written with that many significant digits instead
    (``7.475304e-12``), so that no unit of the world loses it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    texts = [values if _is_text(values) else _fmt_column(values, decimals, min_significant)
             for values in columns.values()]
    with replacing(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns.keys())
        w.writerows(zip(*texts))


def _is_text(values) -> bool:
    return not isinstance(values, np.ndarray) and len(values) > 0 and isinstance(values[0], str)


def _fmt_column(values, decimals: int, min_significant: int | None = None) -> list[str]:
    """:func:`_fmt` of a whole column (the same text, several times faster on many rows); see
    :func:`write_columns_csv` for ``min_significant``."""
    values = np.asarray(values, dtype=float)
    finite = np.isfinite(values)
    text = list(map(f"{{:.{decimals}f}}".format, np.where(finite, values, 0.0).tolist()))
    zero = "0." + "0" * decimals
    for k in np.flatnonzero(~finite | (np.abs(values) < 10.0 ** -decimals)):  # NaN, and "-0.000" -> "0.000"
        text[k] = "" if not finite[k] else zero if text[k] == "-" + zero else text[k]
    if min_significant is not None:
        small = finite & (values != 0) & (np.abs(values) < 10.0 ** (min_significant - 1 - decimals))
        for k in np.flatnonzero(small):
            text[k] = f"{values[k]:.{min_significant}g}"
    return text


def _fmt(value: float, decimals: int) -> str:
    if not math.isfinite(value):
        return ""
    text = f"{value:.{decimals}f}"
    return "0." + "0" * decimals if text.lstrip("-").strip("0.") == "" else text


def write_table(table, name: str, *, folder=None, decimals: int = 5) -> Path:
    """Write a pandas table as ``data/<name>.csv`` (:func:`output_path`) with fixed decimals (stable bytes)."""
    folder = Path(folder) if folder is not None else output_path("data")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.csv"
    with replacing(path) as tmp:
        table.to_csv(tmp, index=False, float_format=f"%.{decimals}f", lineterminator="\n")
    return path


@contextlib.contextmanager
def replacing(path):
    """A temporary path beside ``path`` to write to, which then replaces ``path`` in one step.

    A reader (another notebook, run at the same time by ``make test``) sees the
    old file or the new one, never half of one. The temporary name keeps the
    suffix, so that writers that choose the format by it (matplotlib) still can.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _round_floats(obj, digits: int):
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}") if math.isfinite(obj) else None  # JSON has no NaN
    if isinstance(obj, dict):
        return {k: _round_floats(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_round_floats(v, digits) for v in obj]
    if isinstance(obj, np.ndarray):
        return _round_floats(obj.tolist(), digits)
    if isinstance(obj, np.generic):
        return _round_floats(obj.item(), digits)
    return obj


def write_json(path, obj, *, digits: int = 12) -> None:
    """Write JSON with floats rounded to ``digits`` significant digits (stable across BLAS)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(_round_floats(obj, digits), indent=2, allow_nan=False) + "\n", encoding="utf-8")


#: Largest JSON file :func:`read_json` reads. A calibration of the study is a few hundred kB, one of
#: 200,511 points about 10 MB (its per-point errors): beyond 64 MB a file is not a calibration, and the
#: bound keeps what parsing allocates (up to about 15 bytes of Python objects per byte of JSON) under 1 GB.
MAX_JSON_BYTES = 64 * 2**20
#: Most objects and arrays (``{`` and ``[``) a JSON file may hold: a saved calibration has a few per
#: camera and one per hull vertex and covariance row; each costs about 60 bytes of memory when parsed.
MAX_JSON_CONTAINERS = 2_000_000
#: Largest CSV file :func:`read_csv_rows` reads (about 3 million stereo points).
MAX_CSV_BYTES = 256 * 2**20


def read_bytes(path, limit: int, what: str = "file") -> bytes:
    """The bytes of an input, at most ``limit`` of them, or :class:`DataFileError` naming it.

    A regular file or a pipe (``<(...)``, a FIFO) is read; a device (``/dev/zero``), a socket or a
    folder is refused. The input is opened without blocking, so a FIFO that no program writes to
    reads as empty instead of waiting forever, and read in chunks, so that an endless stream stops
    at ``limit + 1`` bytes.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise DataFileError(f"{path}: file not found") from None
    except OSError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise DataFileError(f"{path}: is a folder, not a {what}")
        if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
            raise DataFileError(f"{path}: is a device or socket, not a {what}")
        if stat.S_ISREG(mode) and os.fstat(fd).st_size > limit:
            raise DataFileError(f"{path}: larger than {limit // 2**20} MB; not a {what} stereocal reads")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(2**20, limit + 1 - total))
            if not chunk:
                if stat.S_ISFIFO(mode) and not chunks:
                    raise DataFileError(f"{path}: a pipe that nothing was written to; not a {what}")
                return b"".join(chunks)
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise DataFileError(f"{path}: larger than {limit // 2**20} MB; not a {what} stereocal reads")
    except OSError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)


def read_json(path) -> dict:
    """A JSON file, or :class:`DataFileError` naming it: missing, unreadable, not a file, larger than
    :data:`MAX_JSON_BYTES` or holding more than :data:`MAX_JSON_CONTAINERS` objects and arrays, not JSON,
    nested too deeply to parse, or holding an integer of more digits than Python converts (4,300). A
    number beyond a float's range (``1e400``) reads as infinite, for the reader of its field to refuse
    (:func:`stereocal.saved.read_calibration`)."""
    path = Path(path)
    data = read_bytes(path, MAX_JSON_BYTES, "JSON file")
    if data.count(b"{") + data.count(b"[") > MAX_JSON_CONTAINERS:
        raise DataFileError(f"{path}: more than {MAX_JSON_CONTAINERS:,} objects and arrays; not a calibration file")
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{path}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise DataFileError(f"{path}: nested too deeply to be a calibration file") from None
    except ValueError as exc:  # an integer beyond Python's 4,300 digits
        raise DataFileError(f"{path}: a number no calibration holds ({str(exc).split(';')[0]})") from None


def write_cameras_json(path, cameras: dict[str, Camera], extra: dict | None = None) -> None:
    """Write named cameras (e.g. ``{"left": ..., "right": ...}``) as JSON."""
    obj = dict(extra or {})
    obj["cameras"] = {name: cam.to_dict() for name, cam in cameras.items()}
    write_json(path, obj)


def read_cameras_json(path) -> dict[str, Camera]:
    """Read cameras written by :func:`write_cameras_json`, validating every field."""
    obj = read_json(path)
    if not isinstance(obj, dict) or not isinstance(obj.get("cameras"), dict):
        raise DataFileError(f"{path}: expected an object with a 'cameras' object")
    out = {}
    for name, d in obj["cameras"].items():
        try:
            out[name] = Camera.from_dict(d)
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFileError(f"{path}: camera {name!r} is malformed ({exc.__class__.__name__}: {exc})") from None
    return out


def read_image(path) -> np.ndarray:
    """An image file as an 8-bit grey-level array, or :class:`DataFileError` naming the file."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"{path}: image file not found")
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None or gray.size == 0:
        raise DataFileError(f"{path}: cannot be decoded as an image (not a JPEG/PNG file, or corrupted)")
    return gray


def study_path(*parts: str) -> Path:
    """A path inside the study repository, found from the working directory upward.

    Notebooks run with their own folder as working directory; this finds the
    repository root (the folder holding ``environment.txt``) so that they write to
    the top-level ``data/`` and ``figures/``.
    """
    here = Path.cwd().resolve()
    for folder in (here, *here.parents):
        if (folder / "environment.txt").is_file() and (folder / "stereocal").is_dir():
            return folder.joinpath(*parts)
    raise DataFileError(f"cannot find the study folder (with environment.txt) above {here}")


def check_output_path(path, *, inputs=(), option: str = "output") -> Path:
    """Refuse, before any work, an output that cannot be written or would destroy an input.

    ``path`` must not be any of ``inputs`` (the same file, through a symbolic
    link or another spelling included), must not be a folder, and its folder
    must exist or be creatable (no file in its way) and be writable. Messages
    name the user's path. Returns it as a :class:`~pathlib.Path`.
    """
    out = Path(path)
    for name, where in [(path, option)] + [(src, "input") for src in inputs]:
        try:
            Path(name).resolve()
        except (RuntimeError, OSError):  # Python 3.11 raises RuntimeError on a loop
            raise DataFileError(f"{where}: {name} is a symbolic link that loops (it points, through links, to "
                                "itself)") from None
    for src in inputs:
        src = Path(src)
        same = out.resolve() == src.resolve()
        if not same and out.exists() and src.exists():
            try:
                same = os.path.samefile(out, src)
            except OSError:
                same = False
        if same:
            raise DataFileError(f"{option}: {path} is the input file {src}; writing it would destroy the input "
                                "(choose another name)")
    if out.is_dir():
        raise DataFileError(f"{option}: {path} is a folder; give a file name")
    folder = out.resolve().parent
    existing = folder
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise DataFileError(f"{option}: {path} lies under {existing}, which is a file, not a folder")
    try:  # a real write: permissions, read-only mounts and root alike
        import tempfile

        with tempfile.NamedTemporaryFile(dir=existing, prefix=".stereocal-probe-"):
            pass
    except OSError as exc:
        raise DataFileError(f"{option}: cannot write to the folder {existing} of {path} ({exc.strerror})") from None
    return out


def check_output_folder(folder, names, *, inputs=(), option: str = "--out") -> Path:
    """Refuse, before any work, an output folder that cannot hold ``names``: a file in its place, a folder in
    the way of one of the files, an unwritable folder, or a file that is one of ``inputs``."""
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise DataFileError(f"{option}: {folder} is a file; give a folder")
    for name in names:
        check_output_path(out / name, inputs=inputs, option=option)
    return out


#: Set to a folder, the study's notebooks write their tables and figures there instead of into the
#: repository (``make test`` does, so that running the notebooks under nbval changes no tracked file);
#: what they read still comes from the repository.
OUTPUT_DIR_ENV = "STEREOCAL_OUTPUT_DIR"


def output_path(*parts: str) -> Path:
    """Where the study writes ``data/...`` or ``figures/...``: the repository (:func:`study_path`), or the
    folder named by the environment variable :data:`OUTPUT_DIR_ENV`."""
    redirect = os.environ.get(OUTPUT_DIR_ENV)
    return Path(redirect).joinpath(*parts) if redirect else study_path(*parts)
