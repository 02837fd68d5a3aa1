"""What does calibration cost? Timing the methods against ``cv2.calibrateCamera``.

The paper claims that its linear method is fast enough for on-site calibration
where non-linear methods are not. This module measures that claim on this
machine, in one process, on the same point sets for every method:

``linear``
    :func:`stereocal.linear.fit_dlt` on the left camera (normalised DLT, the default).
``paper``
    :func:`stereocal.correction.fit_paper_camera` on the left camera at the fixed
    orders P = 3, Q = 2 (the paper's best for that camera): central DLT, the two
    error polynomials, the refit of M.
``sweep81``
    :func:`stereocal.sweep.sweep_orders` for the stereo pair: 3^4 = 81 order
    combinations, each reconstructed and scored on the calibration points
    (Section 4, step 2).
``improved``
    The improved variant for the stereo pair (:func:`stereocal.methods.fit_method`
    with ``"improved"``): central points and orders chosen by cross-validation.
``tsai``
    :func:`stereocal.baselines.fit_tsai_camera` on the left camera (two-step,
    first-order radial distortion, Levenberg-Marquardt in stage 2).
``opencv``
    One ``cv2.calibrateCamera`` call on the same points of the left camera, with
    the flags and termination criteria :func:`stereocal.baselines.fit_opencv_camera`
    uses, from its first start (:func:`stereocal.baselines.opencv_guesses`,
    computed outside the timed region: only the call is timed). Its cost is
    chaotic in that start: Levenberg-Marquardt stops when a step changes the
    parameters by less than 1e-10, and a perturbation of the guess at the level
    of round-off (1e-14 relative) changes the number of iterations it takes. On
    the 300 points one such perturbation took the call from 20 to 13 ms, and 30
    of them spread it from 12 to 21 ms. So each run of this case starts from its
    own perturbation of the guess (:func:`opencv_starts`, seeded), and the
    median is that of a typical call, not of one lucky or unlucky start.

The point sets come from the paper-like synthetic rig of :mod:`stereocal.scene`
with the scenario's default lens and noise and a dense cube grid: spacing
:data:`BENCH_SPACING` mm for the sets it holds (several thousand points), and a
denser grid of its own (:data:`DENSE_SPACING`) for larger sets. A set of N points
is the first N of one seeded random permutation of its grid (so the sets of a
grid are nested), sorted.

Every case runs once untimed (warm-up), then ``repeats`` timed runs (at most
:data:`LARGE_REPEATS` beyond :data:`LARGE` points) with :func:`time.perf_counter`,
the garbage collector paused (as :mod:`timeit` does) and the BLAS libraries of
the process held to one thread (threadpoolctl). On one point set the methods
take turns (run 1 of each, then run 2 of each...), so that a burst of load from
another process spoils one run of several methods, which the median ignores,
rather than every run of one. Medians, minima and maxima are reported, with the
ratio of each median to OpenCV's median at the same number of points, and how
each method's cost grows with N (:func:`growth_exponents`). Timings depend on the
machine, its load and its BLAS; nothing here asserts on them.
"""

from __future__ import annotations

import gc
import itertools
import os
import platform
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .points import MultiViewPoints

__all__ = ["METHODS", "METHOD_DESCRIPTIONS", "BENCH_SPACING", "DENSE_SPACING", "MIN_POINTS", "DEFAULT_SIZES",
           "PointSet", "parse_sizes", "available_points", "make_point_sets", "method_calls", "time_methods",
           "add_ratios", "growth_exponents", "opencv_starts", "OPENCV_JITTER", "machine_info", "format_table",
           "results_frame", "run_benchmark"]

METHODS = ("linear", "paper", "propagation", "sweep81", "improved", "tsai", "opencv")
METHOD_DESCRIPTIONS = {
    "linear": "fit_dlt, one camera (normalised DLT)",
    "paper": "fit_paper_camera, one camera, P=3, Q=2",
    "propagation": "camera_uncertainty of that camera: the covariance of its parameters (stereocal.uncertainty)",
    "sweep81": "sweep_orders, stereo pair, 81 combinations on the calibration points",
    "improved": "the improved variant, stereo pair, with its cross-validation",
    "tsai": "fit_tsai_camera, one camera (two-step, kappa1)",
    "opencv": "one cv2.calibrateCamera call, one camera (DLT guess computed outside the timing)",
}
#: Spacing (mm) of the cube grid the point sets are drawn from, and of the denser grid beyond it.
BENCH_SPACING, DENSE_SPACING = 5.0, 2.0
#: Fewest points per set: the sweep's order-4 tensor polynomial has 25 coefficients.
MIN_POINTS = 25
DEFAULT_SIZES = (50, 300, 3000, 30000)
DEFAULT_SEED = 0
#: Beyond this many points a case runs at most ``LARGE_REPEATS`` timed runs (a default run stays short).
LARGE, LARGE_REPEATS = 10000, 3
#: Relative perturbation of OpenCV's intrinsic guess from one timed run to the next (round-off level).
OPENCV_JITTER = 1e-14


@dataclass(frozen=True, eq=False)
class PointSet:
    """One benchmark input: ``n_points`` stereo correspondences and the image size."""

    n_points: int
    points: MultiViewPoints
    image_size: tuple[int, int]
    seed: int


def parse_sizes(text) -> list[int]:
    """Point counts from ``"50,300,3000"`` (or a sequence of ints): sorted, unique.

    Raises :class:`~stereocal.errors.InputError` for anything but integers of at
    least :data:`MIN_POINTS`.
    """
    parts = [p.strip() for p in text.split(",")] if isinstance(text, str) else list(text)
    try:
        sizes = [int(p) for p in parts if str(p)]
    except (TypeError, ValueError):
        raise InputError(f"--sizes: expected comma-separated integers such as 50,300,3000, got {text!r}") from None
    if not sizes or len(sizes) != len(parts):
        raise InputError(f"--sizes: expected comma-separated point counts such as 50,300,3000, got {text!r}")
    small = [s for s in sizes if s < MIN_POINTS]
    if small:
        raise InputError(f"--sizes: each point count must be at least {MIN_POINTS} (the sweep's order-4 "
                         f"polynomials have 25 coefficients), got {small[0]}")
    return sorted(set(sizes))


def available_points(spacing: float = BENCH_SPACING) -> tuple[MultiViewPoints, tuple[int, int]]:
    """All calibration points both cameras see on the paper rig's grid of ``spacing`` mm, and the image size."""
    from .scene import Scenario, generate

    scenario = Scenario(spacing=spacing)
    return generate(scenario).calibration, tuple(scenario.image_size)


def make_point_sets(sizes=DEFAULT_SIZES, seed: int = DEFAULT_SEED) -> list[PointSet]:
    """Seeded random subsets of the dense rig, one per size, each sorted in grid order.

    Sizes the :data:`BENCH_SPACING` grid holds are drawn from it (nested: smaller
    sets are the start of the same permutation); larger ones from the
    :data:`DENSE_SPACING` grid.
    """
    sizes = parse_sizes(sizes)
    out = []
    for spacing in (BENCH_SPACING, DENSE_SPACING):
        pool, image_size = available_points(spacing)
        mine = [n for n in sizes if n <= len(pool) and not any(ps.n_points == n for ps in out)]
        if spacing == DENSE_SPACING and any(n > len(pool) for n in sizes):
            raise InputError(f"--sizes: {max(sizes)} points asked, but the benchmark's dense grid has only "
                             f"{len(pool)} points visible in both cameras")
        perm = np.random.default_rng(seed).permutation(len(pool))
        out += [PointSet(n, pool.subset(np.sort(perm[:n])), image_size, seed) for n in mine]
        if len(out) == len(sizes):
            break
    return sorted(out, key=lambda ps: ps.n_points)


def method_calls(point_set: PointSet) -> dict:
    """The zero-argument callables timed for each method on one point set.

    Everything outside these callables (the OpenCV intrinsic guess) is
    preparation and is not timed.
    """
    from .baselines import calibrate_camera_call, fit_tsai_camera, opencv_guesses
    from .correction import fit_paper_camera
    from .linear import fit_dlt
    from .methods import fit_method
    from .sweep import sweep_orders
    from .uncertainty import camera_uncertainty

    pts, size = point_set.points, point_set.image_size
    world, left = pts.world, pts.left
    starts = itertools.cycle(opencv_starts(opencv_guesses(world, left, image_size=size)["dlt_K"], seed=point_set.seed))
    paper = fit_paper_camera(world, left, image_size=size, orders=(3, 2))  # the camera whose uncertainty is timed
    return {
        "linear": lambda: fit_dlt(world, left),
        "paper": lambda: fit_paper_camera(world, left, image_size=size, orders=(3, 2)),
        "propagation": lambda: camera_uncertainty(paper, world, left, 0.3),
        "sweep81": lambda: sweep_orders(pts, image_size=size, strict=False),
        "improved": lambda: fit_method("improved", pts, image_size=size),
        "tsai": lambda: fit_tsai_camera(world, left, image_size=size),
        "opencv": lambda: calibrate_camera_call(world, left, size, next(starts)),
    }


def opencv_starts(K, count: int = 16, *, seed: int = DEFAULT_SEED) -> list[np.ndarray]:
    """``count`` intrinsic guesses for the timed OpenCV calls: ``K`` itself, then ``K`` with its
    focal lengths and principal point each multiplied by ``1 + OPENCV_JITTER * z``, z standard
    normal (seeded): the same start to round-off, whose iteration counts differ."""
    rng = np.random.default_rng(seed)
    out = [np.array(K, dtype=float)]
    for _ in range(count - 1):
        Kp = out[0].copy()
        Kp[[0, 1, 0, 1], [0, 1, 2, 2]] *= 1.0 + OPENCV_JITTER * rng.standard_normal(4)
        out.append(Kp)
    return out


def _check_count(value, name: str) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise InputError(f"{name}: expected a positive integer, got {value!r}")
    return int(value)


def _timed_runs(calls: dict, runs: dict) -> dict:
    """Round-robin timed runs (after one warm-up each), the garbage collector paused."""
    for call in calls.values():  # warm-up, not timed
        call()
    times = {name: [] for name in calls}
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        for r in range(max(runs.values())):
            for name, call in calls.items():
                if r < runs[name]:
                    start = time.perf_counter()
                    call()
                    times[name].append(time.perf_counter() - start)
    finally:
        if was_enabled:
            gc.enable()
    return times


def time_methods(point_sets, repeats: int = 7, *, methods=METHODS, threads: int | None = 1,
                 progress=None) -> list[dict]:
    """Time every method on every point set.

    Parameters
    ----------
    point_sets : list of PointSet
        From :func:`make_point_sets`.
    repeats : int
        Timed runs per case (after one warm-up run); at most :data:`LARGE_REPEATS`
        beyond :data:`LARGE` points.
    methods : sequence of str
        A subset of :data:`METHODS`.
    threads : int or None
        BLAS threads during the timing (threadpoolctl); ``None`` leaves them as they are.
    progress : callable, optional
        Called with each finished row.

    Returns
    -------
    list of dict
        One row per (method, point set): ``method``, ``n_points``, ``median_s``,
        ``min_s``, ``max_s``, ``repeats``, ``times_s`` (every timed run),
        followed by ``ratio_to_opencv`` and ``min_ratio_to_opencv`` when OpenCV was
        timed (:func:`add_ratios`).
    """
    from threadpoolctl import threadpool_limits

    repeats = _check_count(repeats, "--repeats")
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"methods: unknown method(s) {', '.join(map(str, unknown)) or '(none)'}; choose from "
                         f"{', '.join(METHODS)}")
    rows = []
    with warnings.catch_warnings(), threadpool_limits(limits=threads):
        warnings.simplefilter("ignore")  # small sets make some high orders unfittable: skipped with a warning
        for ps in point_sets:
            calls = {name: call for name, call in method_calls(ps).items() if name in methods}
            n_runs = repeats if ps.n_points <= LARGE else min(repeats, LARGE_REPEATS)
            times = _timed_runs(calls, {name: n_runs for name in calls})
            for name, t in times.items():
                row = {"method": name, "n_points": ps.n_points, "median_s": float(np.median(t)),
                       "min_s": float(min(t)), "max_s": float(max(t)), "repeats": n_runs,
                       "times_s": [float(x) for x in t], "blas_threads": threads}
                rows.append(row)
                if progress is not None:
                    progress(row)
    return add_ratios(rows)


def add_ratios(rows: list[dict]) -> list[dict]:
    """Add ``ratio_to_opencv``: each median over OpenCV's median at the same ``n_points``
    (below 1: faster than OpenCV), and ``min_ratio_to_opencv``, the same with the fastest
    runs (less sensitive to other processes, which slow long runs more than short ones).
    Rows without an OpenCV timing get neither."""
    ref = {r["n_points"]: (r["median_s"], r["min_s"]) for r in rows if r["method"] == "opencv"}
    for r in rows:
        if r["n_points"] in ref:
            med, fastest = ref[r["n_points"]]
            r["ratio_to_opencv"] = r["median_s"] / med
            r["min_ratio_to_opencv"] = r["min_s"] / fastest
    return rows


def growth_exponents(rows: list[dict]) -> dict:
    """How each method's cost grows with N: the slope of log(median time) against log(N),
    least squares over the sizes timed (1: linear in N). Methods timed at one size are left out."""
    out = {}
    for name in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == name]
        if len({r["n_points"] for r in mine}) >= 2:
            x = np.log([r["n_points"] for r in mine])
            y = np.log([r["median_s"] for r in mine])
            out[name] = float(np.polyfit(x, y, 1)[0])
    return out


def machine_info() -> dict:
    """Versions, processors and BLAS libraries of the machine the timings were taken on."""
    import cv2
    import scipy
    from threadpoolctl import threadpool_info

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {"python": platform.python_version(), "implementation": platform.python_implementation(),
            "platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor(), "cpu_count": os.cpu_count(), "usable_cpus": usable,
            "numpy": np.__version__, "scipy": scipy.__version__, "cv2": cv2.__version__,
            "cv2_threads": cv2.getNumThreads(),
            "blas": [{k: lib.get(k) for k in ("internal_api", "version", "num_threads")} for lib in threadpool_info()]}


def format_table(rows: list[dict]) -> str:
    """The results as a fixed-width text table (times in seconds)."""
    lines = [f"{'method':<11} {'n_points':>8} {'median_s':>10} {'min_s':>10} {'max_s':>10} "
             f"{'runs':>4} {'ratio_to_opencv':>15} {'min_ratio':>9}"]
    for r in rows:
        ratio = f"{r['ratio_to_opencv']:.3f}" if "ratio_to_opencv" in r else "-"
        min_ratio = f"{r['min_ratio_to_opencv']:.3f}" if "min_ratio_to_opencv" in r else "-"
        lines.append(f"{r['method']:<11} {r['n_points']:>8} {r['median_s']:>10.5f} {r['min_s']:>10.5f} "
                     f"{r['max_s']:>10.5f} {r['repeats']:>4} {ratio:>15} {min_ratio:>9}")
    return "\n".join(lines)


def results_frame(rows: list[dict]):
    """The results as a :class:`pandas.DataFrame`, one row per (method, n_points), times in ms."""
    import pandas as pd

    df = pd.DataFrame([{"method": r["method"], "n_points": r["n_points"], "median_ms": 1e3 * r["median_s"],
                        "min_ms": 1e3 * r["min_s"], "max_ms": 1e3 * r["max_s"], "runs": r["repeats"],
                        "ratio_to_opencv": r.get("ratio_to_opencv", np.nan),
                        "min_ratio_to_opencv": r.get("min_ratio_to_opencv", np.nan)} for r in rows])
    return df.set_index(["method", "n_points"])


def run_benchmark(args) -> int:
    """``python -m stereocal bench``: time, print the table and the growth, optionally write JSON."""
    from .io import write_json

    sizes = parse_sizes(args.sizes)
    repeats = _check_count(args.repeats, "--repeats")
    start = time.perf_counter()
    rows = time_methods(make_point_sets(sizes, seed=DEFAULT_SEED), repeats)
    total = time.perf_counter() - start
    info = machine_info()
    growth = growth_exponents(rows)
    print(f"stereocal bench: {', '.join(str(s) for s in sizes)} points of the synthetic paper rig "
          f"(grids {BENCH_SPACING:g} and {DENSE_SPACING:g} mm, seed {DEFAULT_SEED}); 1 warm-up + {repeats} timed "
          f"runs per case ({LARGE_REPEATS} beyond {LARGE} points)")
    print(f"numpy {info['numpy']}, opencv {info['cv2']}, {info['cpu_count']} CPUs, BLAS limited to 1 thread; "
          "times in seconds (wall clock, perf_counter)")
    for name in METHODS:
        print(f"  {name:<11} {METHOD_DESCRIPTIONS[name]}")
    print(format_table(rows))
    print("growth of the cost with N (slope of log time against log N): "
          + ", ".join(f"{name} {g:.2f}" for name, g in growth.items()))
    by = {(r["method"], r["n_points"]): r["median_s"] for r in rows}
    print("propagation / the paper's fit (aim: at most 10): " + ", ".join(
        f"{n} points {by[('propagation', n)] / by[('paper', n)]:.2f}" for n in sizes
        if ("propagation", n) in by and ("paper", n) in by))
    print(f"benchmark wall time {total:.1f} s")
    if args.json:
        results = [{k: r[k] for k in ("method", "n_points", "median_s", "min_s", "max_s", "repeats",
                                      "ratio_to_opencv", "min_ratio_to_opencv", "times_s", "blas_threads") if k in r}
                   for r in rows]
        write_json(args.json, {
            "results": results, "growth_exponents": growth, "methods": dict(METHOD_DESCRIPTIONS),
            "settings": {"sizes": sizes, "repeats": repeats, "large": LARGE, "large_repeats": LARGE_REPEATS,
                         "warmup": 1, "seed": DEFAULT_SEED,
                         "grid_spacing_mm": [BENCH_SPACING, DENSE_SPACING], "timer": "time.perf_counter",
                         "blas_threads": 1, "order": "round-robin over the methods",
                         "opencv_timed_region": "the cv2.calibrateCamera call only; its intrinsic guess is "
                                                "computed outside"},
            "machine": info, "wall_time_s": total})
    sys.stdout.flush()
    return 0
