"""Command line: ``python -m stereocal calibrate | reconstruct | points | export | import | bench``.

Errors in the input or the arguments end the program with a one-line message
on stderr and exit code 2. ``calibrate`` exits 0 when at least one method
produced results and 3 when every method failed.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import warnings

import cv2
import numpy as np

from .errors import DataFileError, StereocalError
from .evaluation import evaluation_scheme
from .openptv import OPTV_REQUIREMENT, require_optv
from .polynomial import MAX_ORDER, check_order
from .io import (check_output_folder, check_output_path, read_json, read_observations_csv, read_points_csv, write_columns_csv,
                 write_json)
from .report import DEFAULT_METHODS, FIT_COST, OPTIONAL_METHODS, calibration_report, check_pixels_inside, format_report
from .saved import COVARIANCE_COLUMNS, covariance_columns, read_calibration, reconstruct_observations
from .targets import add_points_arguments
from .validation import as_image_sizes

__all__ = ["main", "build_parser"]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too)
        raise _UsageError(message)


def _argument(convert, accept, expected: str):
    """An argparse type: ``convert`` the text and keep the value that ``accept`` takes, else one line naming
    what was ``expected``."""

    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return parse


_positive_int = _argument(int, lambda v: v > 0, "a positive integer")
_non_negative_int = _argument(int, lambda v: v >= 0, "a non-negative integer")
_positive_float = _argument(float, lambda v: bool(np.isfinite(v) and v > 0), "a positive number")
_pixel_centre = _argument(float, lambda v: bool(np.isfinite(v) and -1 <= v <= 1), "a number between -1 and 1")


def _order(text: str) -> int:
    try:
        return check_order(int(text))
    except (ValueError, StereocalError):
        raise argparse.ArgumentTypeError(f"expected an order from 0 to {MAX_ORDER}, got {text!r}") from None


def _add_calibrate(sub) -> None:
    cal = sub.add_parser("calibrate", help="calibrate cameras from a CSV of 3-D/2-D correspondences")
    cal.add_argument("points", help="CSV with a header row and columns X,Y,Z,u1,v1,...,uN,vN "
                                    "(or uL,vL,uR,vR; or u,v for one camera)")
    cal.add_argument("--image-size", nargs="+", type=_positive_int, metavar="W H", required=True,
                     help="image width and height in pixels (origin top-left), for every camera, or one "
                          "W H pair per camera")
    cal.add_argument("--json", metavar="OUT.json", help="also write the results and calibrations as JSON")
    cal.add_argument("--orders", nargs="+", type=_order, metavar="P Q",
                     help="fixed polynomial orders for the paper's method, one P Q pair per camera "
                          "(default: chosen by cross-validation among 2, 3, 4)")
    cal.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                     help=f"comma-separated methods (default: {','.join(DEFAULT_METHODS)}; "
                          f"also: {','.join(OPTIONAL_METHODS)})")
    cal.add_argument("--folds", type=_positive_int,
                     help="folds of the held-out evaluation (default 5; leave-one-out where 5 folds would "
                          "leave fewer than 50 training points)")
    cal.add_argument("--repeats", type=_positive_int,
                     help="draws of the folds (default 10 up to 2,000 points, 1 beyond; leave-one-out has one)")
    cal.add_argument("--test", metavar="TEST.csv",
                     help="calibrate on every point of POINTS and report the errors of these points "
                          "(same columns) instead of cross-validating")
    cal.add_argument("--seed", type=_non_negative_int, default=0, help="seed of the fold draws (default 0)")
    cal.add_argument("--pixel-sigma", nargs="+", type=float, metavar="S",
                     help="pixel noise (px) of the calibration points, one value or one per camera, for the "
                          "propagated uncertainty (default: estimated from each calibration's residuals)")
    cal.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_pixel_centre(cal)


def _add_pixel_centre(parser) -> None:
    parser.add_argument("--pixel-centre", type=_pixel_centre, default=0.0, metavar="C",
                        help="where the files put the centre of the top-left pixel, (C, C): 0 is the project's "
                             "convention (OpenCV's, the default), 0.5 the bailus files', 1 MATLAB's; the pixels are "
                             "moved by -C on the way in")


def _add_transfer(sub) -> None:
    from .formats import FORMATS

    exp = sub.add_parser("export", help="write a saved calibration as a peer's camera files (OpenCV, OpenPTV, "
                                         "proPTV's Soloff)")
    exp.add_argument("calibration", help="JSON written by calibrate --json (or import)")
    exp.add_argument("--method", required=True, help="which method's calibration to write")
    exp.add_argument("--format", required=True, choices=FORMATS, help="the peer's format")
    exp.add_argument("--out", required=True, metavar="DIR", help="folder for the files (created if missing)")
    exp.add_argument("--pixel-size", type=_positive_float, nargs="+", metavar="MM",
                     help="pixel width (and height) in mm (openptv; one number: the height the cameras need)")
    imp = sub.add_parser("import", help="read a peer's camera files into a calibration JSON for reconstruct")
    imp.add_argument("files", nargs="+", help="the camera files, in camera order (opencv: one .yml per camera; "
                                              "soloff: soloff_c<k>x.txt, soloff_c<k>y.txt and soloff_volume.txt)")
    imp.add_argument("--format", required=True, choices=FORMATS, help="the peer's format")
    imp.add_argument("--out", required=True, metavar="CALIB.json", help="output calibration JSON")
    imp.add_argument("--image-size", nargs=2, type=_positive_int, metavar=("W", "H"),
                     help="image width and height in pixels (soloff, openptv; OpenCV's files carry theirs)")
    imp.add_argument("--pixel-size", type=_positive_float, nargs="+", metavar="MM",
                     help="pixel width and height in mm, as ptv.par's pix_x pix_y (openptv; one number: square)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m stereocal",
                     description="Polynomial camera calibration (Guo, Jiang & Wu 2008) and its baselines.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_calibrate(sub)
    rec = sub.add_parser("reconstruct", help="3-D points from pixel observations with a saved calibration")
    rec.add_argument("calibration", help="JSON written by calibrate --json")
    rec.add_argument("observations", help="CSV with the calibration's pixel columns (u1,v1,... or uL,vL,uR,vR); "
                                          "other columns are carried through")
    rec.add_argument("--method", required=True, help="which method's calibration to apply")
    rec.add_argument("--out", required=True, metavar="XYZ.csv", help="output CSV")
    _add_pixel_centre(rec)

    add_points_arguments(sub.add_parser("points", help="calibration points from images of a known target"))
    _add_transfer(sub)

    bench = sub.add_parser("bench", help="time the methods against cv2.calibrateCamera")
    bench.add_argument("--json", metavar="OUT.json", help="also write the timings as JSON")
    bench.add_argument("--repeats", type=_positive_int, default=7, help="timed runs per case (default 7)")
    bench.add_argument("--sizes", default="50,300,3000,30000", help="point counts (default 50,300,3000,30000)")
    return parser


def _method_names(text: str) -> list[str]:
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in DEFAULT_METHODS + OPTIONAL_METHODS]
    if unknown or not names:
        raise StereocalError(f"--methods: unknown method(s) {', '.join(unknown) or '(none)'}; choose from "
                             f"{', '.join(DEFAULT_METHODS + OPTIONAL_METHODS)}")
    if "openptv" in names:
        try:
            require_optv()
        except StereocalError:
            raise StereocalError(f"--methods openptv: needs OpenPTV's library (optv), which is not installed: "
                                 f"pip install {OPTV_REQUIREMENT}") from None
    return list(dict.fromkeys(names))


def _image_sizes(values: list[int], n_cameras: int) -> list:
    if len(values) == 2:
        return as_image_sizes(tuple(values), n_cameras)
    if len(values) != 2 * n_cameras:
        raise StereocalError(f"--image-size: expected W H for every camera, or {n_cameras} W H pairs; "
                             f"got {len(values)} numbers")
    return as_image_sizes([tuple(values[i:i + 2]) for i in range(0, len(values), 2)], n_cameras)


#: The progress bar counts weighted work, not fits: its percentage and time left, no count.
_BAR = "{l_bar}{bar}| [{elapsed}<{remaining}]"


@contextlib.contextmanager
def _progress_bar(total: int, quiet: bool):
    """A tqdm bar on stderr after 2 s; silent when stderr is not a terminal or with --quiet."""
    if quiet or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=total, file=sys.stderr, delay=2.0, unit="fit", leave=False, bar_format=_BAR) as bar:
        yield lambda weight=1: bar.update(weight)


def _calibrate(args) -> int:
    if args.json:  # before any work: an unwritable output, or one that would replace an input
        _check_output(args.json, [args.points] + ([args.test] if args.test else []), "--json")
    points = read_points_csv(args.points).in_project_convention(args.pixel_centre)
    names = _method_names(args.methods)
    sizes = _image_sizes(args.image_size, points.n_cameras)
    check_pixels_inside(points, sizes, args.points)
    test = None
    if args.test:
        if args.folds is not None or args.repeats is not None:
            raise StereocalError("--folds/--repeats: a test set (--test) replaces the cross-validation; give one "
                                 "or the other")
        test = read_points_csv(args.test).in_project_convention(args.pixel_centre)
        check_pixels_inside(test, sizes, args.test)
    if args.orders is not None and "paper" not in names:
        raise StereocalError(f"--orders: only the paper's method has fixed orders, and --methods {args.methods} does "
                             "not include paper (the improved variant chooses its own)")
    if args.orders is not None and len(args.orders) != 2 * points.n_cameras:
        raise StereocalError(f"--orders: expected one P Q pair per camera ({2 * points.n_cameras} numbers), "
                             f"got {len(args.orders)}")
    try:
        scheme = None if test is not None else evaluation_scheme(len(points), folds=args.folds,
                                                                 repeats=args.repeats, seed=args.seed)
    except StereocalError as exc:
        raise StereocalError(f"--{exc}") from None
    n_fits = sum(FIT_COST.get(n, 1) for n in names) * (1 + (0 if scheme is None else scheme.folds * scheme.repeats))
    with warnings.catch_warnings(), np.errstate(all="ignore"), _progress_bar(n_fits, args.quiet) as progress:
        warnings.simplefilter("ignore")
        result = calibration_report(points, image_size=sizes, methods=names, folds=args.folds, repeats=args.repeats,
                                    seed=args.seed, test=test, orders=args.orders, source=args.points,
                                    progress=progress, pixel_sigma=args.pixel_sigma)
    if test is not None:
        result["evaluation"]["test"] = str(args.test)
    if args.json:  # first: a closed stdout (| head) must not lose it
        _write(write_json, args.json, result)
    _print("\n".join(format_report(result)))
    return 0 if any("error" not in e for e in result["methods"].values()) else 3


def _write(writer, path, *content, **options) -> None:
    """Write an output, naming the user's path (not the temporary file) if that fails."""
    try:
        writer(path, *content, **options)
    except OSError as exc:
        raise DataFileError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def _print(text: str) -> None:
    """Print to stdout; a reader that closed it (``| head``) ends the output quietly."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)  # no second error when Python flushes stdout at exit
        os.dup2(devnull, sys.stdout.fileno())


def _renamed(others: dict, added: list[str]) -> tuple[dict, list[str]]:
    """Input columns renamed where an output column would overwrite them (``X`` -> ``X_input``)."""
    out, renamed = {}, []
    for name, values in others.items():
        new = name
        while new in added or new in out:
            new = f"{new}_input"
        if new != name:
            renamed.append(f"{name} -> {new}")
        out[new] = values
    return out, renamed


def _reconstruct(args) -> int:
    _check_output(args.out, [args.calibration, args.observations], "--out")
    saved = read_calibration(read_json(args.calibration), args.calibration)
    model = saved.model(args.method)  # a missing or failed method before the observations are read
    pixels, others = read_observations_csv(args.observations, list(saved.names))
    pixels = [np.asarray(uv, dtype=float) - args.pixel_centre for uv in pixels]
    if len(model.cameras) < 2:
        raise StereocalError("calibration: a single camera cannot reconstruct 3-D points")
    result = reconstruct_observations(saved, args.method, pixels)
    X = result["X"]
    added = ["X", "Y", "Z"] + list(COVARIANCE_COLUMNS) + [f"residual_{name}_px" for name in result["residuals"]]
    added += ["outside_calibrated_region"] * (result["outside"] is not None) + ["not_reconstructed_because"]
    others, renamed = _renamed(others, added)
    columns = {**others, "X": X[:, 0], "Y": X[:, 1], "Z": X[:, 2]}
    columns.update(covariance_columns(result.get("covariance"), len(X)))
    columns.update({f"residual_{name}_px": r for name, r in result["residuals"].items()})
    if result["outside"] is not None:
        columns["outside_calibrated_region"] = ["1" if o else "0" for o in result["outside"]]
    columns["not_reconstructed_because"] = list(result["why"])
    _write(write_columns_csv, args.out, columns, decimals=9, min_significant=7)
    missing = int(np.isnan(X[:, 0]).sum())
    unseen = int((result["why"] == "seen by fewer than two cameras").sum())
    behind = int(np.char.startswith(result["why"].astype(str), "the rays meet behind").sum())
    outside = result["outside"]
    _print(f"{len(X) - missing} of {len(X)} points reconstructed with {args.method} to {args.out}"
           + (f"; {unseen} seen by fewer than two cameras left empty" if unseen else "")
           + (f"; {behind} whose rays meet behind a camera left empty" if behind else "")
           + (f"; {missing - unseen - behind} whose rays do not meet left empty" if missing > unseen + behind else "")
           + (" (column not_reconstructed_because)" if missing > unseen else "")
           + (f"; {int(outside.sum())} outside the calibrated image region (the correction extrapolates there)"
              if outside is not None and outside.any() else "")
           + (f"; input column(s) renamed: {', '.join(renamed)}" if renamed else "")
           + _undetermined_terms(saved.names, model)
           + _far_origin(args.method, saved.origin_distance)
           + ("" if result.get("covariance") is not None else
              f"; {args.method} has no propagated uncertainty: the covariance columns are empty"))
    return 0


def _export(args) -> int:
    from .formats import export_calibration, output_names

    check_output_folder(args.out, [], inputs=[args.calibration])  # before reading: a file in the folder's place
    saved = read_calibration(read_json(args.calibration), args.calibration)
    model = saved.model(args.method)
    if args.pixel_size is not None and args.format != "openptv":
        raise StereocalError(f"--pixel-size: only OpenPTV's files have a pixel size, not {args.format}'s")
    if args.pixel_size is not None and len(args.pixel_size) > 2:
        raise StereocalError(f"--pixel-size: expected the pixel width and at most its height, got "
                             f"{len(args.pixel_size)} numbers")
    check_output_folder(args.out, output_names(args.format, len(model.cameras)), inputs=[args.calibration])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        lines = export_calibration(saved, args.method, args.format, args.out, pixel_size=args.pixel_size)
    _print("\n".join([f"{args.method} written as {args.format} files to {args.out}:"] + [f"  {x}" for x in lines]))
    return 0


def _import(args) -> int:
    from .formats import import_calibration

    check_output_path(args.out, inputs=args.files, option="--out")
    if args.format == "opencv" and args.image_size is not None:
        raise StereocalError("--image-size: OpenCV's files give their image size (image_width, image_height)")
    if args.pixel_size is not None and args.format != "openptv":
        raise StereocalError(f"--pixel-size: only OpenPTV's files have a pixel size, not {args.format}'s")
    if args.pixel_size is not None and len(args.pixel_size) > 2:
        raise StereocalError(f"--pixel-size: expected the pixel width and at most its height, got "
                             f"{len(args.pixel_size)} numbers")
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        result, lines = import_calibration(args.format, args.files, image_size=args.image_size,
                                           pixel_size=args.pixel_size)
    read_calibration(result, args.out)  # what reconstruct will read: valid as a whole before it is written
    _write(write_json, args.out, result)
    _print("\n".join([f"{len(lines)} camera(s) imported from {args.format} files to {args.out} (method "
                       f"{args.format}):"] + [f"  {x}" for x in lines]))
    return 0


def _far_origin(method: str, distance) -> str:
    """What ``reconstruct`` says of a method that fixes m34 = 1 when the calibration's origin lay far from its
    points (``origin_distance``, as calibrate measured and saved it)."""
    from .report import FAR_ORIGIN, ORIGIN_DEPENDENT

    if method not in ORIGIN_DEPENDENT or distance is None or not distance > FAR_ORIGIN:
        return ""
    return (f"; the calibration's world origin lies {distance:.3g} target sizes from its points: {method} fixes "
            "m34 = 1 (eq. 5), so these points and their error bars depend on where it lies (move the origin into "
            "the target, or use radial)")


def _undetermined_terms(names, model) -> str:
    """What ``reconstruct`` says of a model fitted without some of its terms (the Soloff polynomial's)."""
    dropped = [f"camera {n or 1}: {', '.join(c.dropped)}" for n, c in zip(names, model.cameras)
               if getattr(c, "dropped", ())]
    return ("; terms the calibration target did not determine are 0 (points off the target's surfaces depend on "
            f"them): {'; '.join(dropped)}" if dropped else "")


def _points(args) -> int:
    from .targets import check_points_outputs, report_lines, run_points, write_points

    check_points_outputs(args)  # before any work
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        run = run_points(args)
        write_points(args, run)
    _print("\n".join(report_lines(run, args.out)))
    return 0


class _Terminated(BaseException):
    """SIGTERM or SIGHUP, raised where the program is, so that a temporary output is removed as for Ctrl-C."""


def _terminate(signum, frame):
    raise _Terminated(signal.Signals(signum).name, signum)


@contextlib.contextmanager
def _terminating_signals():
    """SIGTERM and SIGHUP end the run as Ctrl-C does (the ``finally`` of every writer runs), the
    previous handlers restored after it (the main thread only: elsewhere signals cannot be set)."""
    names = [s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    try:
        old = {s: signal.signal(s, _terminate) for s in names}
    except ValueError:  # not the main thread
        old = {}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    """Run a command; every failure ends with a one-line message on stderr, never a traceback
    (set ``STEREOCAL_DEBUG=1`` to see one for an internal error)."""
    with _terminating_signals(), warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # an overflow on hostile numbers ends as NaN, said per row
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "reconstruct":
            return _reconstruct(args)
        if args.command == "export":
            return _export(args)
        if args.command == "import":
            return _import(args)
        if args.command == "points":
            return _points(args)
        if args.command == "bench":
            from .bench import run_benchmark

            if args.json:  # before the work, as calibrate's
                _check_output(args.json, [], "--json")
            return run_benchmark(args)
    except (_UsageError, StereocalError) as exc:
        return _fail(str(exc))
    except _Terminated as exc:
        return _fail(f"terminated by {exc.args[0]}; no output was written", code=128 + exc.args[1])
    except OSError as exc:
        return _fail(f"{getattr(exc, 'filename', None) or 'file'}: {exc.strerror or exc}")
    except (np.linalg.LinAlgError, cv2.error) as exc:  # a numerical failure on degenerate data
        first = str(exc).strip().splitlines()[-1] if str(exc).strip() else exc.__class__.__name__
        return _fail(f"the points are numerically degenerate ({first})")
    except KeyboardInterrupt:
        return _fail("interrupted; no output was written", code=130)
    except MemoryError:
        return _fail("out of memory; no output was written (fewer points, or lower --orders / --repeats)")
    except RecursionError:
        return _fail("the input is nested too deeply")
    except Exception as exc:  # a bug of ours: one line, the traceback only on request
        if os.environ.get("STEREOCAL_DEBUG") == "1":
            raise
        return _fail(f"internal error ({exc.__class__.__name__}: {str(exc)[:200]}); rerun with STEREOCAL_DEBUG=1 "
                     "for the traceback", code=1)
    return 2


def _fail(message: str, *, code: int = 2) -> int:
    """One line on stderr: a line break inside the message (a file name holding one) is shown as ``\\n``."""
    text = message.replace("\r", "\\r").replace("\n", "\\n") if message else "failed"
    print(f"stereocal: error: {text}", file=sys.stderr)
    return code


def _check_output(path: str, inputs: list, option: str) -> None:
    """:func:`~stereocal.io.check_output_path`, and a path that names a folder (``DIR/``) or stdout
    (``-``) refused: the output is written to a temporary file beside it that then replaces it."""
    if path == "-":
        raise StereocalError(f"{option}: '-' (stdout) is not supported; give a file name")
    if path.endswith(("/", os.sep)):
        raise StereocalError(f"{option}: {path} ends with '/', a folder; give a file name (e.g. {path}out"
                             f"{'.json' if option == '--json' else '.csv'})")
    check_output_path(path, inputs=inputs, option=option)
