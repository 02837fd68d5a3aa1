"""The benchmark runs and reports the right structure. Nothing here asserts on wall-clock time."""

import json

import numpy as np
import pytest

from stereocal import bench
from stereocal.cli import main
from stereocal.errors import StereocalError


@pytest.fixture(scope="module")
def tiny_sets():
    return bench.make_point_sets([30, 60], seed=3)


def test_point_sets_are_seeded_nested_subsets_of_the_dense_rig(tiny_sets):
    pool, size = bench.available_points()
    assert len(pool) >= 3000  # the default sizes up to 3000 come from this grid
    assert [ps.n_points for ps in tiny_sets] == [30, 60]
    small, large = (ps.points for ps in tiny_sets)
    assert {tuple(w) for w in small.world} <= {tuple(w) for w in large.world}
    again = bench.make_point_sets([30, 60], seed=3)
    assert np.array_equal(again[1].points.left, large.left)
    other = bench.make_point_sets([30, 60], seed=4)
    assert not np.array_equal(other[1].points.world, large.world)
    assert tiny_sets[0].image_size == size


def test_large_sets_come_from_the_denser_grid():
    pool, _ = bench.available_points()
    sets = bench.make_point_sets([300, len(pool) + 1], seed=0)
    assert [ps.n_points for ps in sets] == [300, len(pool) + 1]
    spacing = np.diff(np.unique(sets[1].points.world[:, 0]))
    assert spacing.min() == pytest.approx(bench.DENSE_SPACING)  # its own, finer grid


def test_time_methods_rows(tiny_sets):
    seen = []
    methods = ("linear", "paper", "opencv")
    rows = bench.time_methods(tiny_sets, 2, methods=methods, progress=seen.append)
    assert len(rows) == len(seen) == 2 * len(methods)
    assert {(r["method"], r["n_points"]) for r in rows} == {(m, n) for m in methods for n in (30, 60)}
    for r in rows:
        assert 0 < r["min_s"] <= r["median_s"] <= r["max_s"]
        assert r["repeats"] == 2 and len(r["times_s"]) == 2 and r["blas_threads"] == 1
        assert r["ratio_to_opencv"] == pytest.approx(r["median_s"] / next(
            o["median_s"] for o in rows if o["method"] == "opencv" and o["n_points"] == r["n_points"]))


def test_every_method_has_a_call_that_runs(tiny_sets):
    calls = bench.method_calls(tiny_sets[1])
    assert set(calls) == set(bench.METHODS)
    sweep = calls["sweep81"]()
    assert len(sweep) == 81
    assert calls["improved"]().name == "improved"


def test_opencv_starts_are_the_guess_to_round_off():
    K = np.array([[3000.0, 0.0, 1000.0], [0.0, 2900.0, 1400.0], [0.0, 0.0, 1.0]])
    starts = bench.opencv_starts(K, 8, seed=3)
    assert len(starts) == 8 and np.array_equal(starts[0], K)
    assert len({s.tobytes() for s in starts}) == 8  # every run its own start
    for s in starts:
        assert np.abs(s - K).max() <= 10 * bench.OPENCV_JITTER * np.abs(K).max()
        assert (s[[0, 1, 2, 2, 2], [1, 0, 0, 1, 2]] == [0, 0, 0, 0, 1]).all()  # still a zero-skew K
    assert all(np.array_equal(a, b) for a, b in zip(starts, bench.opencv_starts(K, 8, seed=3)))  # seeded


def test_ratios_and_growth_are_computed_from_the_rows():
    rows = [{"method": m, "n_points": n, "median_s": c * n**g, "min_s": 0.5 * c * n**g, "max_s": 2 * c * n**g,
             "repeats": 1} for m, c, g in (("opencv", 1e-4, 0.5), ("paper", 1e-6, 1.0), ("sweep81", 1e-7, 1.5))
            for n in (100, 1000, 10000)]
    rows = bench.add_ratios(rows)
    paper_300 = next(r for r in rows if r["method"] == "paper" and r["n_points"] == 100)
    assert paper_300["ratio_to_opencv"] == pytest.approx(1e-4 / 1e-3)
    assert paper_300["min_ratio_to_opencv"] == pytest.approx(paper_300["ratio_to_opencv"])
    growth = bench.growth_exponents(rows)
    assert growth == pytest.approx({"opencv": 0.5, "paper": 1.0, "sweep81": 1.5})
    assert bench.growth_exponents(rows[:1]) == {}
    table = bench.format_table(rows)
    assert table.splitlines()[0].split() == ["method", "n_points", "median_s", "min_s", "max_s", "runs",
                                             "ratio_to_opencv", "min_ratio"]
    assert len(table.splitlines()) == 1 + len(rows)


def test_cli_bench_writes_json(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--sizes", "30,60", "--repeats", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ratio_to_opencv" in text and "cv2.calibrateCamera" in text and "growth of the cost" in text
    res = json.loads(out.read_text())
    assert {r["method"] for r in res["results"]} == set(bench.METHODS)
    assert {r["n_points"] for r in res["results"]} == {30, 60}
    assert set(res["growth_exponents"]) == set(bench.METHODS)
    assert res["settings"]["repeats"] == 1 and res["settings"]["sizes"] == [30, 60]
    assert {"numpy", "cv2", "cpu_count", "blas"} <= set(res["machine"])


@pytest.mark.parametrize("sizes, message", [
    ("abc", "--sizes: expected comma-separated"),
    ("0", "at least 25"),
    ("30,,60", "--sizes: expected comma-separated"),
    ("", "--sizes: expected comma-separated"),
    ("30,10000000", "only"),
])
def test_bad_sizes_exit_2_with_one_line(sizes, message, capsys):
    assert main(["bench", "--sizes", sizes, "--repeats", "1"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert err.startswith("stereocal: error: ") and len(err.splitlines()) == 1
    assert message in err


def test_bad_arguments_raise_a_stereocal_error():
    with pytest.raises(StereocalError, match="at least 25"):
        bench.parse_sizes("24")
    with pytest.raises(StereocalError, match="positive"):
        bench.time_methods([], 0)
    with pytest.raises(StereocalError, match="unknown method"):
        bench.time_methods([], 1, methods=("magic",))
    assert bench.parse_sizes("300, 50,300") == [50, 300]
