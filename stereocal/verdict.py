"""The study's one rule for saying that a method is better or worse than another.

A comparison is a ratio of two error statistics measured on the same draws
(the same seeds of a synthetic rig, or the same points of a real data set),
with a 95 % paired-bootstrap interval. The ratio's verdict is one of four:

* ``"lower"`` ("better") when the whole interval lies below 1 (the first method's error is smaller);
* ``"higher"`` ("worse") when it lies above 1;
* ``"equivalent"`` when it contains 1 and lies inside the margin
  ``[1 / (1 + EQUIVALENCE_MARGIN), 1 + EQUIVALENCE_MARGIN]``: the data show no difference of 5 % or more;
* ``"not resolved"`` for the rest: the interval contains 1 and reaches beyond the margin, so a
  difference that would matter is neither shown nor excluded.

The margin, 5 %, is a convention fixed before reading the rows: an error 5 % larger is, for every use
the study knows, the same accuracy (at the default rig's noise floor, 0.01 mm), and a margin much
narrower would call "not resolved" what 30 seeds cannot resolve further. A non-finite interval is an
error, never a verdict. No sentence of the study says "better" or "worse" on any other basis.

The intervals rest on what is resampled: seeds on synthetic rigs (each seed a new calibration), but
points on real data and on fixed splits, where the calibration itself is one draw. A point bootstrap
leaves out the calibration's own variance: its interval is the uncertainty of the comparison on those
points with that calibration, not of a new calibration (the range over fold draws, kept beside it,
shows part of the rest).

* Synthetic rigs: the ratio of the two methods' **mean** errors over seeds
  (each seed's error is the mean 3-D distance of its test points), the seeds
  resampled with replacement, the same seeds for both (:func:`compare_seeds`).
* Real data: the ratio of the **RMS** held-out errors over points, each point's
  error averaged over the fold draws (:attr:`~stereocal.evaluation.HeldOut.distances`),
  the points resampled (:func:`compare_points`); the ratio's range over the
  fold draws is kept beside it, because one draw of the folds is one sample too.

The bootstrap is :func:`~stereocal.evaluation.paired_bootstrap`, from an
explicit seed.

A failure counts as a failure: a method that could not be fitted on a seed (NaN) would otherwise drop
that seed from the pair, and a method that fails more often could score better. A comparison records how
many seeds (or points) it lost to a failure of either method (``failed``), and one that lost any gets no
verdict. On real data a point that neither method reconstructs (seen by one camera only) is not a
test point, not a failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .evaluation import paired_bootstrap

__all__ = ["VERDICTS", "PHRASES", "SHORT_PHRASES", "EQUIVALENCE_MARGIN", "N_BOOT", "Comparison", "verdict_of", "compare_seeds", "compare_points", "mean_over_seeds",
           "relation", "format_ratio"]

VERDICTS = ("lower", "higher", "equivalent", "not resolved")
#: A ratio whose interval contains 1 and lies within ``[1 / (1 + m), 1 + m]`` is "equivalent".
EQUIVALENCE_MARGIN = 0.05
#: Bootstrap resamples of every comparison.
N_BOOT = 10_000


def verdict_of(low: float, high: float) -> str:
    """``"lower"`` if ``high < 1``, ``"higher"`` if ``low > 1``, ``"equivalent"`` if the interval lies inside
    the margin (:data:`EQUIVALENCE_MARGIN`), else ``"not resolved"``.

    Raises
    ------
    InputError
        The interval is not finite, or its ends are in the wrong order.
    """
    if not (math.isfinite(low) and math.isfinite(high)) or low > high:
        raise InputError(f"verdict: the interval [{low}, {high}] is not a finite interval; no verdict can be read "
                         "from it")
    if high < 1:
        return "lower"
    if low > 1:
        return "higher"
    inside = low >= 1 / (1 + EQUIVALENCE_MARGIN) and high <= 1 + EQUIVALENCE_MARGIN
    return "equivalent" if inside else "not resolved"


@dataclass(frozen=True)
class Comparison:
    """A ratio (or a plain mean, ``ratio=False``) with its 95 % interval and what it rests on.

    ``n`` counts the resampled units (seeds, or points); ``draw_low`` and
    ``draw_high`` are the ratio's range over fold draws (NaN where there are none).
    """

    estimate: float
    low: float
    high: float
    n: int
    statistic: str
    ratio: bool = True
    draw_low: float = math.nan
    draw_high: float = math.nan
    failed: int = 0

    @property
    def verdict(self) -> str:
        """:func:`verdict_of` for a ratio; empty for a plain measurement, and for a ratio that lost seeds or
        points to a failure of either method (``failed``)."""
        return verdict_of(self.low, self.high) if self.ratio and not self.failed else ""


def _paired(a, b, what: str):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise InputError(f"{what}: expected two 1-D arrays of the same length, got shapes {a.shape} and {b.shape}")
    return a, b


def compare_seeds(a, b, *, n_boot: int = N_BOOT, seed: int = 0) -> Comparison:
    """Ratio of the mean of ``a`` to the mean of ``b`` over seeds (per-seed errors of two methods,
    NaN where a method failed), with a paired bootstrap over the seeds."""
    a, b = _paired(a, b, "compare_seeds")
    failed = int((~np.isfinite(a) | ~np.isfinite(b)).sum())
    r = paired_bootstrap(a, b, n_boot=n_boot, seed=seed, stat="mean")
    return Comparison(r["ratio"], r["low"], r["high"], r["n"], "ratio of mean errors over seeds", failed=failed)


def compare_points(a, b, *, draws_a=None, draws_b=None, n_boot: int = N_BOOT, seed: int = 0) -> Comparison:
    """Ratio of the RMS of ``a`` to that of ``b`` (per-point errors on the same points), with a paired
    bootstrap over the points and, given the RMS of each fold draw of both, the ratio's range over draws."""
    a, b = _paired(a, b, "compare_points")
    failed = int((np.isfinite(a) != np.isfinite(b)).sum())
    r = paired_bootstrap(a, b, n_boot=n_boot, seed=seed, stat="rms")
    lo = hi = math.nan
    if draws_a is not None and len(draws_a) > 1:
        per_draw = np.asarray(draws_a, dtype=float) / np.asarray(draws_b, dtype=float)
        lo, hi = float(np.nanmin(per_draw)), float(np.nanmax(per_draw))
    return Comparison(r["ratio"], r["low"], r["high"], r["n"], "ratio of RMS held-out errors over points",
                      draw_low=lo, draw_high=hi, failed=failed)


def mean_over_seeds(x, *, n_boot: int = N_BOOT, seed: int = 0) -> Comparison:
    """The mean of a per-seed quantity with a 95 % bootstrap interval over the seeds (no verdict)."""
    x = np.asarray(x, dtype=float)
    failed = int((~np.isfinite(x)).sum())
    x = x[np.isfinite(x)]
    if len(x) < 2:
        raise InputError("mean_over_seeds: needs at least two finite values")
    idx = np.random.default_rng(seed).integers(0, len(x), size=(n_boot, len(x)))
    lo, hi = np.percentile(x[idx].mean(axis=1), [2.5, 97.5])
    return Comparison(float(x.mean()), float(lo), float(hi), int(len(x)), "mean over seeds", ratio=False,
                      failed=failed)


#: The words of each verdict between two methods, in the order of :data:`VERDICTS`, and their short forms.
PHRASES = ("better than", "worse than", "equivalent to", "not resolved against")
SHORT_PHRASES = ("better", "worse", "equivalent", "not resolved")


def relation(verdict: str, lower: str = PHRASES[0], higher: str = PHRASES[1], equivalent: str = PHRASES[2],
             unresolved: str = PHRASES[3]) -> str:
    """The words for a verdict: ``lower`` when the first error is smaller, ``higher``, ``equivalent``,
    ``unresolved``."""
    if verdict not in VERDICTS:
        raise InputError(f"verdict: expected one of {VERDICTS}, got {verdict!r}")
    return dict(zip(VERDICTS, (lower, higher, equivalent, unresolved)))[verdict]


def format_ratio(estimate: float, low: float, high: float, digits: int = 2) -> str:
    """``"0.42 (95% interval 0.32-0.55)"``."""
    return f"{estimate:.{digits}f} (95% interval {low:.{digits}f}-{high:.{digits}f})"
