"""The real data sets and the statistics notebook 07 draws from them."""

import numpy as np
import pytest

from stereocal.cli import main
from stereocal.evaluation import outlier_threshold, paired_bootstrap
from stereocal.io import read_points_csv
from stereocal.real import REAL_DATA_SETS, bootstrap_table, comparison, level_splits

from stereocal.reference import dlt_normalized, imaging_error


@pytest.mark.parametrize("key, n_points, n_cameras", [("bailus", 26, 2), ("bailus_dense", 211, 2), ("myptv", 433, 3),
                                                      ("heikkila", 491, 1)])
def test_data_sets_load_as_documented(key, n_points, n_cameras):
    pts = REAL_DATA_SETS[key].points()
    assert (len(pts), pts.n_cameras) == (n_points, n_cameras)
    if key == "myptv":  # data/real/README.md: 421, 432 and 411 points per camera
        assert pts.seen.sum(axis=1).tolist() == [421, 432, 411]
    for c in range(n_cameras if REAL_DATA_SETS[key].images else 0):
        image = REAL_DATA_SETS[key].image(c)
        assert image.shape[::-1] == REAL_DATA_SETS[key].image_size


@pytest.mark.parametrize("path, size", [("bailus_shoot1/corners.csv", "3000 3000"),
                                        ("myptv_example/points.csv", "1280 1024"),
                                        ("heikkila_3d/points.csv", "768 576")])
def test_calibrate_reports_the_default_methods_on_real_data(path, size, capsys):
    """The report's table on real data, checked against what the data file and plain NumPy give:
    the point and camera counts, the points with an error (seen by two cameras, or by the one
    camera), the linear model's in-sample reprojection RMS of each camera (a normalised DLT of
    that camera's points, :func:`stereocal.reference.dlt_normalized`), and mean <= rms <= max."""
    file = REAL_DATA_SETS["bailus"].path("x").parents[1] / path
    pts = read_points_csv(file)
    assert main(["calibrate", str(file), "--image-size", *size.split(), "--folds", "3"]) == 0
    text = capsys.readouterr().out
    assert "failed" not in text
    assert text.startswith(f"{len(pts)} points, {pts.n_cameras} camera(s) from ")
    header = next(line.split() for line in text.splitlines() if line.startswith("method "))
    rows = {line.split()[0]: line.split() for line in text.splitlines()
            if line.split()[:1] and line.split()[0] in ("linear", "paper", "tsai", "opencv")}
    assert set(rows) == {"linear", "paper", "tsai", "opencv"}
    # columns: method, mean, median, rms, rms range over draws, max, n, then one in-sample RMS (px) per camera
    assert header[:10] == ["method", "mean", "median", "rms", "rms", "range", "over", "draws", "max", "n"]
    assert header[10:10 + 2 * pts.n_cameras:2] == ["rms"] * pts.n_cameras
    with_error = int((pts.seen.sum(axis=0) >= min(2, pts.n_cameras)).sum())
    for name, row in rows.items():
        mean, median, rms, maximum, n = (float(row[k]) for k in (1, 2, 3, 5, 6))
        low, high = (float(x) for x in row[4].split("-"))
        assert n == with_error, name
        # mean <= rms (Cauchy-Schwarz) <= max, median <= max, low <= high; printed to 4 decimals
        assert mean <= rms + 1e-4 and rms <= maximum and median <= maximum and low <= high, name
    for c in range(pts.n_cameras):
        visible = np.isfinite(pts.pixels[c]).all(axis=1)
        world, uv = pts.world[visible], pts.pixels[c][visible]
        residual = imaging_error(dlt_normalized(world, uv), world, uv)
        expected = np.sqrt(np.mean(np.sum(residual**2, axis=1)))
        assert float(rows["linear"][7 + c]) == pytest.approx(expected, abs=5e-4), c  # printed to 3 decimals


def test_level_splits_hold_out_each_depth():
    pts = REAL_DATA_SETS["myptv"].points()
    splits = level_splits(pts)
    assert [level for level, _, _ in splits] == [-12.0, -6.0, 0.0]
    assert sorted(np.concatenate([test for _, _, test in splits]).tolist()) == list(range(len(pts)))
    for level, train, test in splits:
        assert (pts.world[test, 2] == level).all() and (pts.world[train, 2] != level).all()


def test_paired_bootstrap():
    rng = np.random.default_rng(0)
    b = rng.uniform(1, 2, 200)
    same = paired_bootstrap(b, b)
    assert same["ratio"] == same["low"] == same["high"] == 1.0
    double = paired_bootstrap(2 * b, b)
    assert double["ratio"] == pytest.approx(2) and double["low"] == pytest.approx(2)
    noisy = paired_bootstrap(b * rng.uniform(0.5, 1.5, 200), b)  # true RMS ratio about 1.04
    assert noisy["low"] < 1.04 < noisy["high"] and noisy["high"] - noisy["low"] < 0.3
    with_nan = paired_bootstrap(np.append(b, np.nan), np.append(b, 1.0))
    assert with_nan["n"] == 200


def test_comparison_words_follow_the_interval():
    rng = np.random.default_rng(2)
    linear = rng.uniform(0.5, 1.5, 100)
    result = {"methods": {"linear": {"per_point": list(linear)}, "good": {"per_point": list(0.5 * linear)},
                          "bad": {"per_point": list(2 * linear)},
                          "same": {"per_point": list(rng.uniform(0.5, 1.5, 100))}}}
    table = bootstrap_table(result)
    assert comparison(table, "good", "linear").startswith("good better than linear (RMS ratio 0.50")
    assert comparison(table, "bad", "linear").startswith("bad worse than linear (RMS ratio 2.00")
    assert comparison(table, "same", "linear").startswith("same not resolved against linear")


def test_outlier_threshold_flags_only_far_points():
    d = np.r_[np.random.default_rng(1).normal(1.0, 0.1, 500), 3.0]
    threshold = outlier_threshold(d)
    assert 1.3 < threshold < 1.8 and (d > threshold).sum() == 1
