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
    assert len(pool) >= 3000  # the default sizes fit
    assert [ps.n_points for ps in tiny_sets] == [30, 60]
    small, large = (ps.points for ps in tiny_sets)
    assert len(small) == 30 and len(large) == 60
    assert {tuple(w) for w in small.world} <= {tuple(w) for w in large.world}
    again = bench.make_point_sets([30, 60], seed=3)
    assert np.array_equal(again[1].points.left, large.left)
    other = bench.make_point_sets([30, 60], seed=4)
    assert not np.array_equal(other[1].points.world, large.world)
    assert tiny_sets[0].image_size == size


def test_time_methods_rows(tiny_sets):
    seen = []
    rows = bench.time_methods(tiny_sets, 1, progress=seen.append)
    assert len(rows) == len(seen) == 2 * len(bench.METHODS)
    assert {(r["method"], r["n_points"]) for r in rows} == {(m, n) for m in bench.METHODS for n in (30, 60)}
    for r in rows:
        assert 0 < r["min_s"] <= r["median_s"] <= r["max_s"]
        assert r["repeats"] == 1 and len(r["times_s"]) == 1
        assert r["ratio_to_opencv"] > 0
        if r["method"] == "opencv":
            assert r["ratio_to_opencv"] == 1.0
    sweep = [r for r in rows if r["method"] == "sweep81"]
    assert all(1 <= r["n_combinations"] <= 81 for r in sweep)
    assert sweep[1]["n_combinations"] == 81


def test_time_call_counts_runs_after_warm_up():
    calls = []
    times, result = bench.time_call(lambda: calls.append(1) or len(calls), 3)
    assert len(calls) == 4 and len(times) == 3 and result == 4


def test_targets_and_table_are_reported_not_judged():
    rows = bench.add_ratios([
        {"method": "opencv", "n_points": 300, "median_s": 2.0, "min_s": 1.0, "max_s": 3.0, "repeats": 1},
        {"method": "paper", "n_points": 300, "median_s": 0.1, "min_s": 0.1, "max_s": 0.1, "repeats": 1},
        {"method": "sweep81", "n_points": 300, "median_s": 12.0, "min_s": 11.0, "max_s": 13.0, "repeats": 1},
    ])
    assert rows[1]["ratio_to_opencv"] == pytest.approx(0.05)
    assert rows[1]["min_ratio_to_opencv"] == pytest.approx(0.1)
    targets = {t["method"]: t for t in bench.check_targets(rows)}
    assert targets["paper"]["met"] and not targets["sweep81"]["met"]
    table = bench.format_table(rows)
    assert table.splitlines()[0].split() == ["method", "n_points", "median_s", "min_s", "max_s", "runs",
                                             "ratio_to_opencv", "min_ratio"]
    assert len(table.splitlines()) == 4


def test_summary_sentences_come_from_the_rows():
    def row(method, n, median):
        return {"method": method, "n_points": n, "median_s": median, "min_s": median, "max_s": median,
                "repeats": 1}
    rows = bench.add_ratios([row("opencv", 300, 0.02), row("paper", 300, 0.001), row("sweep81", 300, 0.1),
                             row("tsai", 300, 0.004), row("linear", 300, 0.0005),
                             row("opencv", 3000, 0.03), row("paper", 3000, 0.01), row("sweep81", 3000, 0.9),
                             row("tsai", 3000, 0.006), row("linear", 3000, 0.003)])
    text = bench.summary(rows)
    assert text[0] == ("paper's method, fixed orders, 300 points: 1.00 ms, 0.050 of one cv2.calibrateCamera call "
                       "(20 times faster than OpenCV); at 3000 points 0.333 (3.0 times faster than OpenCV)")
    assert text[1] == ("81-combination sweep, 300 points: 5.0 OpenCV calls (0.100 s); at 3000 points "
                       "30 OpenCV calls (0.90 s)")
    assert "faster than the paper's method at 3000 points" in text[2]
    assert text[3] == "DLT alone: 10 to 40 times faster than OpenCV (300 to 3000 points)"
    assert text[4] == "slowest at 3000 points: sweep81, 0.90 s per run"
    # without OpenCV there are no ratios, hence nothing to say; one size only: no "at N points" part
    assert bench.summary([row("paper", 300, 0.001)]) == []
    one = bench.summary(bench.add_ratios([row("opencv", 50, 0.02), row("paper", 50, 0.04)]))
    assert one[0].endswith("(2.0 times as long as OpenCV)") and "; at" not in one[0]


def test_cli_bench_writes_json(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--sizes", "30,60", "--repeats", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ratio_to_opencv" in text and "cv2.calibrateCamera" in text
    res = json.loads(out.read_text())
    results = res["results"]
    assert {r["method"] for r in results} == {"linear", "paper", "sweep81", "tsai", "opencv"}
    assert {r["n_points"] for r in results} == {30, 60}
    for r in results:
        assert set(r) >= {"method", "n_points", "median_s", "min_s", "max_s"}
        assert all(isinstance(r[k], float) for k in ("median_s", "min_s", "max_s"))
    assert res["settings"]["repeats"] == 1 and res["settings"]["sizes"] == [30, 60]
    assert {"numpy", "cv2", "cpu_count"} <= set(res["machine"])


@pytest.mark.parametrize("sizes, message", [
    ("abc", "--sizes: expected comma-separated"),
    ("0", "at least 25"),
    ("30,,60", "--sizes: expected comma-separated"),
    ("", "--sizes: expected comma-separated"),
    ("30,1000000", "only"),
])
def test_bad_sizes_exit_2_with_one_line(sizes, message, capsys):
    assert main(["bench", "--sizes", sizes, "--repeats", "1"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert err.startswith("stereocal: error: ") and len(err.splitlines()) == 1
    assert message in err


def test_bad_sizes_raise_a_stereocal_error():
    with pytest.raises(StereocalError, match="at least 25"):
        bench.parse_sizes("24")
    with pytest.raises(StereocalError, match="only"):
        bench.make_point_sets([10**6])
    with pytest.raises(StereocalError, match="positive"):
        bench.time_methods([], 0)
    with pytest.raises(StereocalError, match="unknown method"):
        bench.time_methods([], 1, methods=("magic",))
    assert bench.parse_sizes("300, 50,300") == [50, 300]


def test_blas_threads_sets_and_restores_the_thread_counts():
    libs = bench._loaded_openblas()
    before = {name: get() for name, _, get in libs}
    with bench.blas_threads(1) as previous:
        assert previous == before
        assert all(get() == 1 for _, _, get in libs)
    assert {name: get() for name, _, get in libs} == before
    with bench.blas_threads(None) as previous:
        assert previous == {}
