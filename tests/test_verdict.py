"""The study's one verdict rule (stereocal.verdict) and the held-out evaluation scheme it is applied to."""

import numpy as np
import pytest

from stereocal.errors import InputError
from stereocal.evaluation import HeldOut, evaluation_scheme, kfold_indices
from stereocal.verdict import compare_points, compare_seeds, mean_over_seeds, relation, verdict_of


def test_a_verdict_needs_the_whole_interval_on_one_side_of_one_or_inside_the_margin():
    """Four words: lower / higher when the interval excludes 1 (even inside the margin), equivalent when it
    contains 1 and lies within [1/1.05, 1.05], not resolved otherwise; the margin's ends belong to it."""
    assert verdict_of(0.5, 0.99) == "lower" and verdict_of(1.01, 2.0) == "higher"
    assert verdict_of(1.003, 1.005) == "higher" and verdict_of(0.96, 0.999) == "lower"
    assert verdict_of(0.97, 1.0) == verdict_of(1.0, 1.04) == verdict_of(1 / 1.05, 1.05) == "equivalent"
    assert verdict_of(0.9, 1.0) == verdict_of(1.0, 1.06) == verdict_of(0.5, 1.5) == "not resolved"
    assert verdict_of(0.95, 1.01) == "not resolved"  # 0.95 < 1/1.05: a 5 % gain is not excluded
    for low, high in ((np.nan, 0.5), (0.5, np.inf), (1.2, 0.8)):
        with pytest.raises(InputError, match="not a finite interval"):
            verdict_of(low, high)
    assert relation("lower") == "better than" and relation("equivalent") == "equivalent to"
    assert relation("not resolved") == "not resolved against"
    with pytest.raises(InputError):
        relation("indistinguishable")


def test_compare_seeds_is_a_ratio_of_means_with_a_paired_interval():
    """The estimate is mean(a) / mean(b), not a mean of ratios; pairing removes the seed-to-seed
    variation both methods share, so a 2 % gain under a 30 % shared spread is resolved."""
    rng = np.random.default_rng(0)
    shared = rng.lognormal(0.0, 0.3, 30)
    a, b = 0.98 * shared * rng.normal(1, 0.002, 30), shared
    c = compare_seeds(a, b)
    assert c.estimate == pytest.approx(a.mean() / b.mean(), rel=1e-12)
    assert c.low < c.estimate < c.high < 1 and c.verdict == "lower" and c.n == 30
    unpaired = compare_seeds(a, rng.permutation(b))  # the same values without their pairing
    assert unpaired.verdict == "not resolved"  # its interval, about 0.9 to 1.1, reaches beyond the margin
    # a failed seed of either method drops that seed from both
    a[3] = np.nan
    assert compare_seeds(a, b).n == 29


def test_compare_points_keeps_the_range_over_draws():
    rng = np.random.default_rng(1)
    a, b = rng.rayleigh(1.0, 200), rng.rayleigh(1.2, 200)
    c = compare_points(a, b, draws_a=[1.0, 1.1, 0.9], draws_b=[1.0, 1.0, 1.2])
    assert c.estimate == pytest.approx(np.sqrt((a ** 2).mean() / (b ** 2).mean()), rel=1e-12)
    assert (c.draw_low, c.draw_high) == pytest.approx((0.75, 1.1))
    assert np.isnan(compare_points(a, b).draw_low)


def test_mean_over_seeds_has_no_verdict():
    c = mean_over_seeds(np.arange(10.0))
    assert c.estimate == 4.5 and c.low < 4.5 < c.high and c.verdict == ""


def test_the_default_scheme():
    """5-fold, 10 draws up to 2,000 points, one beyond; leave-one-out where 5 folds would leave
    fewer than 50 training points (62 points leave 49)."""
    assert evaluation_scheme(300).name == "5-fold x 10"
    assert evaluation_scheme(2001).name == "5-fold"
    assert evaluation_scheme(63).name == "5-fold x 10"
    small = evaluation_scheme(62)
    assert small.leave_one_out and small.repeats == 1 and "leave-one-out" in small.reason
    assert evaluation_scheme(26, folds=5).name == "5-fold x 10"  # asked for: no reason needed
    assert evaluation_scheme(300, folds=300, repeats=4).repeats == 1
    for bad in (dict(folds=1), dict(folds=301), dict(repeats=0), dict(seed=-1)):
        with pytest.raises(InputError):
            evaluation_scheme(300, **bad)


def test_every_draw_holds_every_point_out_once_and_draws_differ():
    scheme = evaluation_scheme(103, repeats=3, seed=7)
    held = {}
    for r, idx in scheme.splits():
        held.setdefault(r, []).append(idx)
    for r, folds in held.items():
        assert len(folds) == 5 and np.array_equal(np.sort(np.concatenate(folds)), np.arange(103))
    assert not np.array_equal(held[0][0], held[1][0])
    assert np.array_equal(held[0][0], kfold_indices(103, 5, (7, 0))[0])


def test_held_out_distances_average_over_draws_quadratically():
    """A point's error is the RMS of its errors over the draws (NaN draws left out), so the RMS
    over points that every draw has equals the RMS over every draw of them."""
    draws = np.zeros((2, 3, 3))
    draws[0, :, 0] = [3.0, 1.0, np.nan]
    draws[1, :, 0] = [4.0, 1.0, 2.0]
    h = HeldOut(draws, evaluation_scheme(3, folds=3))
    assert np.allclose(h.distances, [np.sqrt(12.5), 1.0, 2.0])
    assert np.allclose(h.rms_by_draw, [np.sqrt(5.0), np.sqrt(7.0)])
    assert np.sqrt(np.mean(h.distances[:2] ** 2)) == pytest.approx(np.sqrt((9 + 16 + 1 + 1) / 4))
