"""Command line: ``python -m stereocal calibrate`` and ``python -m stereocal bench``.

Errors in the input or the arguments end the program with a one-line message
on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
import warnings

import cv2
import numpy as np

from .errors import StereocalError
from .evaluation import default_folds, held_out_errors, summary_statistics
from .io import read_points_csv, write_json
from .methods import fit_method

__all__ = ["main"]

CALIBRATE_METHODS = ("linear", "paper", "tsai", "opencv")
#: Accepted by --methods besides the defaults (slower: see notebook 07).
OPTIONAL_METHODS = ("improved", "tsai_full", "opencv_k1")


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too)
        raise _UsageError(message)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m stereocal",
                     description="Polynomial stereo calibration (Guo, Jiang & Wu 2008) and its baselines.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    cal = sub.add_parser("calibrate", help="calibrate a stereo rig from a CSV of 3-D/2-D correspondences")
    cal.add_argument("points", help="CSV with a header row and columns X,Y,Z,uL,vL,uR,vR")
    cal.add_argument("--image-size", nargs=2, type=_positive_int, metavar=("W", "H"), required=True,
                     help="image width and height in pixels (origin top-left)")
    cal.add_argument("--json", metavar="OUT.json", help="also write the results as JSON")
    cal.add_argument("--orders", nargs=4, type=int, metavar=("PL", "QL", "PR", "QR"),
                     help="fixed polynomial orders for the paper's method (default: chosen by "
                          "cross-validation among 2, 3, 4)")
    cal.add_argument("--methods", default=",".join(CALIBRATE_METHODS),
                     help=f"comma-separated methods (default: {','.join(CALIBRATE_METHODS)}; "
                          f"also: {','.join(OPTIONAL_METHODS)})")
    cal.add_argument("--folds", type=_positive_int,
                     help="folds of the held-out evaluation (default: leave-one-out up to 100 "
                          "points, 10-fold beyond)")
    cal.add_argument("--seed", type=int, default=0, help="seed of the fold assignment (default 0)")

    bench = sub.add_parser("bench", help="time the methods against cv2.calibrateCamera")
    bench.add_argument("--json", metavar="OUT.json", help="also write the timings as JSON")
    bench.add_argument("--repeats", type=_positive_int, default=7, help="timed runs per case (default 7)")
    bench.add_argument("--sizes", default="50,300,3000", help="point counts (default 50,300,3000)")
    return parser


def _calibrate(args) -> int:
    points = read_points_csv(args.points)
    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in names if m not in CALIBRATE_METHODS + OPTIONAL_METHODS]
    if unknown or not names:
        raise StereocalError(f"--methods: unknown method(s) {', '.join(unknown) or '(none)'}; choose from "
                             f"{', '.join(CALIBRATE_METHODS + OPTIONAL_METHODS)}")
    image_size = tuple(args.image_size)
    for side, uv in (("left", points.left), ("right", points.right)):
        outside = ((uv < 0) | (uv > np.array(image_size) - 1 + 0.5)).any(axis=1)
        if outside.any():
            row = int(np.flatnonzero(outside)[0]) + 2
            raise StereocalError(f"{args.points}: row {row}: the {side} pixel lies outside the "
                                 f"{image_size[0]}x{image_size[1]} image given by --image-size")
    folds = default_folds(len(points)) if args.folds is None else args.folds
    if folds > len(points):
        raise StereocalError(f"--folds: {folds} folds for {len(points)} points")
    scheme = "leave-one-out" if folds == len(points) else f"{folds}-fold cross-validation"
    paper_opts = {"orders": tuple(args.orders)} if args.orders else {"orders": "cv"}
    result = {"input": str(args.points), "n_points": len(points), "image_size": list(image_size),
              "held_out": {"scheme": scheme, "folds": folds, "seed": args.seed}, "methods": {}}
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in names:
            opts = paper_opts if name == "paper" else {}
            model = fit_method(name, points, image_size=image_size, **opts)
            errors = held_out_errors(name, points, image_size=image_size, folds=folds, seed=args.seed, **opts)
            stats = summary_statistics(errors)
            entry = {"loo": {**stats, "scheme": scheme}, "calibration": model.to_dict()}
            result["methods"][name] = entry
            rows.append((name, stats, _orders_text(model)))
    print(f"{len(points)} points from {args.points}; held-out 3-D error ({scheme}), world units")
    print(f"{'method':<9} {'mean':>10} {'median':>10} {'rms':>10} {'max':>10}  orders")
    for name, s, orders in rows:
        print(f"{name:<9} {s['mean']:>10.4f} {s['median']:>10.4f} {s['rms']:>10.4f} {s['max']:>10.4f}  {orders}")
    if args.json:
        write_json(args.json, result)
    return 0


def _orders_text(model) -> str:
    o = model.info.get("orders")
    if not o:
        return ""
    return f"L {o['left']['P']}/{o['left']['Q']}, R {o['right']['P']}/{o['right']['Q']}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "calibrate":
            return _calibrate(args)
        if args.command == "bench":
            from .bench import run_benchmark

            return run_benchmark(args)
    except _UsageError as exc:
        print(f"stereocal: error: {exc}", file=sys.stderr)
        return 2
    except (StereocalError, OSError) as exc:
        print(f"stereocal: error: {exc}", file=sys.stderr)
        return 2
    except (np.linalg.LinAlgError, cv2.error) as exc:  # a numerical failure on degenerate data
        first = str(exc).strip().splitlines()[-1] if str(exc).strip() else exc.__class__.__name__
        print(f"stereocal: error: the points are numerically degenerate ({first})", file=sys.stderr)
        return 2
    return 2
