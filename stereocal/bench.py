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
``tsai``
    :func:`stereocal.baselines.fit_tsai_camera` on the left camera (two-step,
    first-order radial distortion, Levenberg-Marquardt in stage 2).
``opencv``
    One ``cv2.calibrateCamera`` call on the same points of the left camera, with
    the flags and termination criteria :func:`stereocal.baselines.fit_opencv_camera`
    uses (``CALIB_USE_INTRINSIC_GUESS``, full Brown-Conrady lens). Its intrinsic
    guess (the normalised DLT decomposed by RQ) and the float32 copies of the
    points are computed *outside* the timed region: only the call is timed (the
    guess is copied inside, because OpenCV overwrites it in place; a copy of a 3x3
    array costs about a microsecond). ``fit_opencv_camera`` itself makes two such
    calls; the benchmark times one.

The point sets come from the paper-like synthetic rig of :mod:`stereocal.scene`
with a dense cube grid (spacing :data:`BENCH_SPACING` mm, several thousand points
seen by both cameras) and the scenario's default lens and noise; a set of N points
is the first N of one seeded random permutation (so the sets are nested), sorted.

Every case runs once untimed (warm-up), then ``repeats`` timed runs with
:func:`time.perf_counter`, the garbage collector paused (as :mod:`timeit` does)
and every OpenBLAS in the process limited to one thread (:func:`blas_threads`).
On one point set the methods take turns (run 1 of each, then run 2 of each...),
so that a burst of load from another process spoils one run of several methods,
which the median ignores, rather than every run of one. Medians, minima and
maxima are reported, with the ratio of each median to OpenCV's median at the
same number of points (and of each minimum to OpenCV's minimum). Timings depend
on the machine, its load and its BLAS; nothing here asserts on them.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import os
import platform
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .points import MultiViewPoints

__all__ = ["METHODS", "METHOD_DESCRIPTIONS", "BENCH_SPACING", "MIN_POINTS", "DEFAULT_SIZES", "TARGETS",
           "PointSet", "parse_sizes", "benchmark_scenario", "available_points", "make_point_sets",
           "method_calls", "time_call", "time_methods", "add_ratios", "check_targets", "summary", "machine_info",
           "format_table", "results_frame", "plot_cost", "blas_threads", "run_benchmark"]

METHODS = ("linear", "paper", "sweep81", "tsai", "opencv")
METHOD_DESCRIPTIONS = {
    "linear": "fit_dlt, one camera (normalised DLT)",
    "paper": "fit_paper_camera, one camera, P=3, Q=2",
    "sweep81": "sweep_orders, stereo pair, 81 combinations on the calibration points",
    "tsai": "fit_tsai_camera, one camera (two-step, kappa1)",
    "opencv": "one cv2.calibrateCamera call, one camera (DLT guess computed outside the timing)",
}
#: Spacing (mm) of the cube grid the point sets are drawn from.
BENCH_SPACING = 5.0
#: Fewest points per set: the sweep's order-4 tensor polynomial has 25 coefficients.
MIN_POINTS = 25
DEFAULT_SIZES = (50, 300, 3000)
DEFAULT_SEED = 0
#: BLAS threads during ``python -m stereocal bench`` (see :func:`blas_threads`).
BENCH_BLAS_THREADS = 1
#: The issue's targets, reported (never asserted): (method, n_points, largest ratio to OpenCV).
TARGETS = (
    ("paper", 300, 0.1, "paper's pipeline at fixed orders >= 10x faster than cv2.calibrateCamera"),
    ("sweep81", 300, 5.0, "81-combination stereo sweep within 5x one cv2.calibrateCamera call"),
)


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
    if isinstance(text, str):
        parts = [p.strip() for p in text.split(",")]
        if not all(parts):
            raise InputError(f"--sizes: expected comma-separated point counts such as 50,300,3000, got {text!r}")
        try:
            sizes = [int(p) for p in parts]
        except ValueError:
            raise InputError(f"--sizes: expected comma-separated integers such as 50,300,3000, "
                             f"got {text!r}") from None
    else:
        try:
            sizes = [int(s) for s in text]
        except (TypeError, ValueError):
            raise InputError(f"--sizes: expected integers, got {text!r}") from None
        if not sizes:
            raise InputError("--sizes: no point count given")
    small = [s for s in sizes if s < MIN_POINTS]
    if small:
        raise InputError(f"--sizes: each point count must be at least {MIN_POINTS} (the sweep's order-4 "
                         f"polynomials have 25 coefficients), got {small[0]}")
    return sorted(set(sizes))


def benchmark_scenario():
    """The paper-like rig with a dense grid; lens and noise are the scenario defaults."""
    from .scene import Scenario

    return Scenario(spacing=BENCH_SPACING)


def available_points(scenario=None) -> tuple[MultiViewPoints, tuple[int, int]]:
    """All calibration points both cameras see in ``scenario``, and its image size."""
    from .scene import generate

    scenario = scenario or benchmark_scenario()
    data = generate(scenario)
    return data.calibration, tuple(scenario.image_size)


def make_point_sets(sizes=DEFAULT_SIZES, seed: int = DEFAULT_SEED, scenario=None) -> list[PointSet]:
    """Seeded random subsets of the dense rig, one per size (nested: smaller sets are
    the start of the same permutation), each sorted in grid order."""
    sizes = parse_sizes(sizes)
    pool, image_size = available_points(scenario)
    if sizes[-1] > len(pool):
        raise InputError(f"--sizes: {sizes[-1]} points asked, but the benchmark rig has only {len(pool)} "
                         f"points visible in both cameras (grid spacing {BENCH_SPACING:g} mm)")
    perm = np.random.default_rng(seed).permutation(len(pool))
    return [PointSet(n, pool.subset(np.sort(perm[:n])), image_size, seed) for n in sizes]


def method_calls(point_set: PointSet) -> dict:
    """The zero-argument callables timed for each method on one point set.

    Everything outside these callables (the OpenCV intrinsic guess, the float32
    copies of the points) is preparation and is not timed.
    """
    from .baselines import calibrate_camera_call, fit_tsai_camera, opencv_guesses
    from .correction import fit_paper_camera
    from .linear import fit_dlt
    from .sweep import sweep_orders

    pts, size = point_set.points, point_set.image_size
    world, left = pts.world, pts.left
    # OpenCV needs an intrinsic guess for a 3-D rig; prepared here, outside the timing,
    # exactly as fit_opencv_camera computes its first start.
    K_guess = opencv_guesses(world, left, image_size=size)["dlt_K"]

    def opencv():
        return calibrate_camera_call(world, left, size, K_guess)

    return {
        "linear": lambda: fit_dlt(world, left),
        "paper": lambda: fit_paper_camera(world, left, image_size=size, orders=(3, 2)),
        "sweep81": lambda: sweep_orders(pts, image_size=size, strict=False),
        "tsai": lambda: fit_tsai_camera(world, left, image_size=size),
        "opencv": opencv,
    }


#: (set, get) entry points of the OpenBLAS builds found in numpy, scipy and OpenCV wheels.
_OPENBLAS_THREAD_SYMBOLS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),  # numpy
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),  # scipy
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),  # OpenCV's bundled OpenBLAS
)


def _loaded_openblas() -> list:
    """``(name, set, get)`` for every OpenBLAS library loaded in this process (Linux only)."""
    import cv2  # noqa: F401  (load every library whose BLAS the methods use)
    import scipy.linalg  # noqa: F401
    import scipy.optimize  # noqa: F401

    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = sorted({line.split()[-1] for line in fh if "openblas" in line.rsplit("/", 1)[-1].lower()})
    except OSError:
        return []
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in _OPENBLAS_THREAD_SYMBOLS:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype, getter.restype = [ctypes.c_int], None, ctypes.c_int
                found.append((os.path.basename(path), setter, getter))
                break
    return found


@contextlib.contextmanager
def blas_threads(n: int | None = 1):
    """Limit every loaded OpenBLAS (numpy's, scipy's, OpenCV's) to ``n`` threads, then restore.

    Yields a dict ``{library: previous thread count}`` (empty if none could be
    controlled, e.g. off Linux). ``n=None`` changes nothing.

    Why: the three wheels each bring their own OpenBLAS thread pool, whose idle
    workers spin for a while after every call. On a 2-core machine with other
    processes running, that made the same 3 ms DLT take 3 or 110 ms depending on
    what ran before it. The benchmark's problems are small (design matrices of
    at most 6000 rows), so one thread costs them little and makes the timings
    repeatable.
    """
    libs = _loaded_openblas() if n is not None else []
    previous = {name: int(get()) for name, _, get in libs}
    try:
        for _, setter, _ in libs:
            setter(int(n))
        yield previous
    finally:
        for name, setter, _ in libs:
            setter(previous[name])


def time_call(fn, repeats: int, *, warmup: int = 1) -> tuple[list[float], object]:
    """Run ``fn`` ``warmup`` times untimed, then ``repeats`` timed runs.

    Returns the wall times in seconds (:func:`time.perf_counter`) and the last result.
    The garbage collector is paused during the timed runs.
    """
    result = None
    for _ in range(warmup):
        result = fn()
    times = []
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            start = time.perf_counter()
            result = fn()
            times.append(time.perf_counter() - start)
    finally:
        if was_enabled:
            gc.enable()
    return times, result


def _check_repeats(repeats, name="--repeats") -> int:
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise InputError(f"{name}: expected a positive integer, got {repeats!r}")
    return int(repeats)


def time_methods(point_sets, repeats: int = 7, *, methods=METHODS, sweep_repeats: int | None = None,
                 threads: int | None = 1, progress=None) -> list[dict]:
    """Time every method on every point set.

    Parameters
    ----------
    point_sets : list of PointSet
        From :func:`make_point_sets`.
    repeats : int
        Timed runs per case (after one warm-up run).
    methods : sequence of str
        A subset of :data:`METHODS`.
    sweep_repeats : int, optional
        Timed runs of ``sweep81`` (default ``repeats``).
    threads : int or None
        BLAS threads during the timing (see :func:`blas_threads`); ``None`` leaves
        the libraries as they are.
    progress : callable, optional
        Called with each finished row.

    Returns
    -------
    list of dict
        One row per (method, point set): ``method``, ``n_points``, ``median_s``,
        ``min_s``, ``max_s``, ``repeats``, ``times_s`` (every timed run) and, for
        the sweep, ``n_combinations`` (combinations that could be fitted),
        followed by ``ratio_to_opencv`` and ``min_ratio_to_opencv`` when OpenCV was
        timed (:func:`add_ratios`).
    """
    repeats = _check_repeats(repeats)
    sweep_repeats = repeats if sweep_repeats is None else _check_repeats(sweep_repeats, "sweep_repeats")
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"methods: unknown method(s) {', '.join(map(str, unknown)) or '(none)'}; choose from "
                         f"{', '.join(METHODS)}")
    if threads is not None:
        threads = _check_repeats(threads, "threads")
    rows = []
    with warnings.catch_warnings(), blas_threads(threads):
        # Small sets make some high orders unfittable: the sweep skips them with a warning.
        warnings.simplefilter("ignore")
        for ps in point_sets:
            calls = method_calls(ps)
            runs = {name: sweep_repeats if name == "sweep81" else repeats for name in methods}
            results = {name: calls[name]() for name in methods}  # warm-up, not timed
            times = {name: [] for name in methods}
            # Round-robin: run r of every method, then run r + 1, so that a burst of load
            # from elsewhere on the machine spoils one run of several methods (which the
            # median ignores) rather than every run of one method.
            was_enabled = gc.isenabled()
            gc.collect()
            gc.disable()
            try:
                for r in range(max(runs.values())):
                    for name in methods:
                        if r < runs[name]:
                            start = time.perf_counter()
                            calls[name]()
                            times[name].append(time.perf_counter() - start)
            finally:
                if was_enabled:
                    gc.enable()
            for name in methods:
                t = times[name]
                row = {"method": name, "n_points": ps.n_points, "median_s": float(np.median(t)),
                       "min_s": float(min(t)), "max_s": float(max(t)), "repeats": runs[name],
                       "times_s": [float(x) for x in t], "blas_threads": threads}
                if name == "sweep81":
                    row["n_combinations"] = int(len(results[name]))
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


def check_targets(rows: list[dict]) -> list[dict]:
    """The issue's targets (:data:`TARGETS`) against the measured ratios; reported, never asserted."""
    out = []
    for method, n, limit, text in TARGETS:
        row = next((r for r in rows if r["method"] == method and r["n_points"] == n
                    and "ratio_to_opencv" in r), None)
        if row is None:
            continue
        ratio = row["ratio_to_opencv"]
        out.append({"method": method, "n_points": n, "target": text, "max_ratio": limit,
                    "ratio_to_opencv": ratio, "min_ratio_to_opencv": row.get("min_ratio_to_opencv"),
                    "met": bool(ratio <= limit)})
    return out


def _times_faster(ratio: float) -> str:
    """``0.063`` -> ``"16 times faster than"``; ``2.5`` -> ``"2.5 times as long as"``."""
    if ratio < 1:
        x = 1 / ratio
        return f"{x:.{1 if x < 10 else 0}f} times faster than"
    return f"{ratio:.{1 if ratio < 10 else 0}f} times as long as"


def summary(rows: list[dict]) -> list[str]:
    """This run's headline numbers as sentences (for notebook 08): computed from ``rows``
    (with ratios, :func:`add_ratios`), never asserted. The sizes quoted are the target's
    (300 points, else the middle size) and the largest; methods or sizes that were not timed
    are left out. The targets themselves are :func:`check_targets`."""
    by = {(r["method"], r["n_points"]): r for r in rows if "ratio_to_opencv" in r}
    sizes = sorted({n for _, n in by})
    if not sizes:
        return []
    target_n = TARGETS[0][1]
    mid = target_n if target_n in sizes else sizes[len(sizes) // 2]
    big = sizes[-1]
    lines = []
    if ("paper", mid) in by:
        r = by[("paper", mid)]
        line = (f"paper's method, fixed orders, {mid} points: {1e3 * r['median_s']:.2f} ms, "
                f"{r['ratio_to_opencv']:.3f} of one cv2.calibrateCamera call ({_times_faster(r['ratio_to_opencv'])} "
                f"OpenCV)")
        if big != mid and ("paper", big) in by:
            b = by[("paper", big)]
            line += f"; at {big} points {b['ratio_to_opencv']:.3f} ({_times_faster(b['ratio_to_opencv'])} OpenCV)"
        lines.append(line)
    if ("sweep81", mid) in by:
        r = by[("sweep81", mid)]
        line = f"81-combination sweep, {mid} points: {r['ratio_to_opencv']:.1f} OpenCV calls ({r['median_s']:.3f} s)"
        if big != mid and ("sweep81", big) in by:
            b = by[("sweep81", big)]
            line += f"; at {big} points {b['ratio_to_opencv']:.0f} OpenCV calls ({b['median_s']:.2f} s)"
        lines.append(line)
    tsai = [(n, by[("tsai", n)]["ratio_to_opencv"]) for n in (mid, big) if ("tsai", n) in by]
    if tsai:
        line = "Tsai two-step: " + ", ".join(f"{x:.3f} of OpenCV at {n} points" for n, x in dict(tsai).items())
        if ("paper", big) in by and ("tsai", big) in by:
            faster = by[("tsai", big)]["median_s"] < by[("paper", big)]["median_s"]
            line += f" ({'faster' if faster else 'slower'} than the paper's method at {big} points)"
        lines.append(line)
    lin = [by[("linear", n)]["ratio_to_opencv"] for n in sizes if ("linear", n) in by]
    if lin:
        lines.append(f"DLT alone: {1 / max(lin):.0f} to {1 / min(lin):.0f} times faster than OpenCV "
                     f"({sizes[0]} to {big} points)")
    slowest = max((r for r in rows if r["n_points"] == big), key=lambda r: r["median_s"])
    lines.append(f"slowest at {big} points: {slowest['method']}, {slowest['median_s']:.2f} s per run")
    return lines


def machine_info() -> dict:
    """Versions and processor count of the machine the timings were taken on."""
    import cv2
    import scipy

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {"python": platform.python_version(), "implementation": platform.python_implementation(),
            "platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor(), "cpu_count": os.cpu_count(), "usable_cpus": usable,
            "numpy": np.__version__, "scipy": scipy.__version__, "cv2": cv2.__version__,
            "cv2_threads": cv2.getNumThreads(),
            "openblas_threads_default": {name: int(get()) for name, _, get in _loaded_openblas()},
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE")}


def format_table(rows: list[dict]) -> str:
    """The results as a fixed-width text table (times in seconds)."""
    lines = [f"{'method':<8} {'n_points':>8} {'median_s':>10} {'min_s':>10} {'max_s':>10} "
             f"{'runs':>4} {'ratio_to_opencv':>15} {'min_ratio':>9}"]
    for r in rows:
        ratio = f"{r['ratio_to_opencv']:.3f}" if "ratio_to_opencv" in r else "-"
        min_ratio = f"{r['min_ratio_to_opencv']:.3f}" if "min_ratio_to_opencv" in r else "-"
        lines.append(f"{r['method']:<8} {r['n_points']:>8} {r['median_s']:>10.5f} {r['min_s']:>10.5f} "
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


_PLOT_STYLE = {
    "linear": ("#d62728", "o", "linear (DLT), one camera"),
    "paper": ("#1f77b4", "s", "paper's method P=3, Q=2, one camera"),
    "sweep81": ("#8c564b", "D", "paper's 81-order sweep, stereo pair"),
    "tsai": ("#ff7f0e", "^", "Tsai two-step, one camera"),
    "opencv": ("#2ca02c", "v", "cv2.calibrateCamera, one call"),
}


def plot_cost(rows: list[dict], *, title: str | None = None):
    """Median wall time against the number of points (log-log, min-max bars), and the
    ratio of each median to OpenCV's, with the issue's targets marked."""
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_r) = plt.subplots(1, 2, figsize=(12, 4.8))
    for name in METHODS:
        mine = sorted((r for r in rows if r["method"] == name), key=lambda r: r["n_points"])
        if not mine:
            continue
        color, marker, label = _PLOT_STYLE[name]
        n = np.array([r["n_points"] for r in mine])
        med = np.array([r["median_s"] for r in mine])
        err = np.array([[m - r["min_s"], r["max_s"] - m] for m, r in zip(med, mine)]).T
        ax_t.errorbar(n, med, yerr=err, color=color, marker=marker, ms=5, capsize=3, lw=1.3, label=label)
        if all("ratio_to_opencv" in r for r in mine):
            ax_r.plot(n, [r["ratio_to_opencv"] for r in mine], color=color, marker=marker, ms=5, lw=1.3,
                      label=label)
    sizes = sorted({r["n_points"] for r in rows})
    for ax in (ax_t, ax_r):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.set_xlabel("number of calibration points")
    ax_t.set_ylabel("wall time per run (s)")
    ax_t.set_title("How long does one calibration take?")
    ax_t.legend(loc="upper left")
    ax_r.axhline(1.0, color="#2ca02c", lw=1, ls="--")
    ax_r.annotate("as slow as OpenCV", (sizes[-1], 1.0), xytext=(0, 4), textcoords="offset points",
                  color="#2ca02c", fontsize=8, ha="right", va="bottom")
    for method, n, limit, _ in TARGETS:
        ax_r.plot([n / 1.35, n * 1.35], [limit, limit], color=_PLOT_STYLE[method][0], lw=3.5, alpha=0.45,
                  solid_capstyle="butt")
    ax_r.set_ylabel("median time / cv2.calibrateCamera median")
    targets = ", ".join(f"{m} <= {lim:g}" for m, _, lim, _ in TARGETS)
    ax_r.set_title(f"How many OpenCV calibrations is that? (colours as left)\n"
                   f"short bars: the targets at 300 points ({targets})")
    fig.suptitle(title or "What does calibration cost? Median of repeated runs on this machine "
                 "(error bars: min to max)")
    fig.tight_layout()
    return fig


def run_benchmark(args) -> int:
    """``python -m stereocal bench``: time, print the table, optionally write JSON."""
    from .io import write_json

    sizes = parse_sizes(args.sizes)
    repeats = _check_repeats(args.repeats)
    start = time.perf_counter()
    point_sets = make_point_sets(sizes, seed=DEFAULT_SEED)
    rows = time_methods(point_sets, repeats, threads=BENCH_BLAS_THREADS)
    total = time.perf_counter() - start
    info = machine_info()
    targets = check_targets(rows)

    print(f"stereocal bench: {', '.join(str(s) for s in sizes)} points of the synthetic paper rig "
          f"(grid {BENCH_SPACING:g} mm, seed {DEFAULT_SEED}); 1 warm-up + {repeats} timed runs per case")
    print(f"numpy {info['numpy']}, opencv {info['cv2']}, {info['cpu_count']} CPUs, BLAS limited to "
          f"{BENCH_BLAS_THREADS} thread; times in seconds (wall clock, perf_counter)")
    for name in METHODS:
        print(f"  {name:<8} {METHOD_DESCRIPTIONS[name]}")
    print(format_table(rows))
    for t in targets:
        print(f"target: {t['target']} (ratio <= {t['max_ratio']:g} at {t['n_points']} points): "
              f"measured {t['ratio_to_opencv']:.3f}, {'met' if t['met'] else 'NOT met'} "
              f"(fastest runs: {t['min_ratio_to_opencv']:.3f})")
    print(f"benchmark wall time {total:.1f} s")
    if args.json:
        results = [{k: r[k] for k in ("method", "n_points", "median_s", "min_s", "max_s", "repeats",
                                      "ratio_to_opencv", "min_ratio_to_opencv", "n_combinations",
                                      "times_s", "blas_threads") if k in r}
                   for r in rows]
        write_json(args.json, {
            "results": results,
            "methods": dict(METHOD_DESCRIPTIONS),
            "settings": {"sizes": sizes, "repeats": repeats, "warmup": 1, "seed": DEFAULT_SEED,
                         "grid_spacing_mm": BENCH_SPACING, "timer": "time.perf_counter",
                         "blas_threads": BENCH_BLAS_THREADS, "order": "round-robin over the methods",
                         "opencv_timed_region": "the cv2.calibrateCamera call only; the DLT intrinsic "
                                                "guess is computed outside"},
            "targets": targets,
            "machine": info,
            "wall_time_s": total,
        })
    sys.stdout.flush()
    return 0
