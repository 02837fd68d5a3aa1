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
        # the summaries are those of the timed runs it reports
        assert (r["median_s"], r["min_s"], r["max_s"]) == (np.median(r["times_s"]), min(r["times_s"]),
                                                           max(r["times_s"]))
        assert 0 < r["min_s"] <= r["median_s"] <= r["max_s"]
        assert r["repeats"] == 2 and len(r["times_s"]) == 2 and r["blas_threads"] == 1
        assert r["ratio_to_opencv"] == pytest.approx(r["median_s"] / next(
            o["median_s"] for o in rows if o["method"] == "opencv" and o["n_points"] == r["n_points"]))


@pytest.mark.filterwarnings("ignore:candidate_orders")  # 60 points: the improved variant lowers its orders
def test_every_method_call_computes_what_its_description_says(tiny_sets, monkeypatch):
    """Each timed callable returns what calling the function METHOD_DESCRIPTIONS names, on the
    inputs it names (the left camera, orders P = 3, Q = 2, the stereo pair), would return; and the
    OpenCV runs start from opencv_starts of the DLT guess, one start per run, in order."""
    from stereocal import baselines
    from stereocal.baselines import fit_tsai_camera, opencv_guesses
    from stereocal.correction import fit_paper_camera
    from stereocal.linear import fit_dlt
    from stereocal.methods import fit_method
    from stereocal.sweep import sweep_orders
    from stereocal.uncertainty import camera_uncertainty

    ps = tiny_sets[1]
    pts, size = ps.points, ps.image_size
    world, left = pts.world, pts.left
    starts_seen = []
    real_call = baselines.calibrate_camera_call

    def recording_call(w, uv, sz, K0, **kw):
        starts_seen.append(np.array(K0))
        return real_call(w, uv, sz, K0, **kw)
    monkeypatch.setattr(baselines, "calibrate_camera_call", recording_call)
    calls = bench.method_calls(ps)
    assert set(calls) == set(bench.METHODS) == set(bench.METHOD_DESCRIPTIONS)
    assert np.array_equal(calls["linear"](), fit_dlt(world, left))
    paper = fit_paper_camera(world, left, image_size=size, orders=(3, 2))
    assert np.array_equal(calls["paper"]().M, paper.M) and calls["paper"]().orders == (3, 2)
    assert np.array_equal(calls["propagation"]().covariance,
                          camera_uncertainty(paper, world, left, 0.3).covariance)
    sweep = calls["sweep81"]()
    assert sweep.equals(sweep_orders(pts, image_size=size, strict=False))
    assert len(sweep) == 3**4 and {c for c in sweep.columns if c.startswith(("P_", "Q_"))} == \
        {f"{a}_{c}" for a in "PQ" for c in pts.names}
    improved = calls["improved"]()
    assert improved.name == "improved"
    np.testing.assert_array_equal(improved.reconstruct_points(pts),
                                  fit_method("improved", pts, image_size=size).reconstruct_points(pts))
    assert np.array_equal(calls["tsai"]().M, fit_tsai_camera(world, left, image_size=size).M)
    for _ in range(3):
        K, dist, R, t = calls["opencv"]()
        assert K.shape == (3, 3) and R.shape == (3, 3)
    expected = bench.opencv_starts(opencv_guesses(world, left, image_size=size)["dlt_K"], seed=ps.seed)[:3]
    assert len(starts_seen) == 3 and all(np.array_equal(a, b) for a, b in zip(starts_seen, expected))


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
    assert main(["bench", "--sizes", "30,60", "--repeats", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ratio_to_opencv" in text and "cv2.calibrateCamera" in text and "growth of the cost" in text
    res = json.loads(out.read_text())
    assert {r["method"] for r in res["results"]} == set(bench.METHODS)
    assert {r["n_points"] for r in res["results"]} == {30, 60}
    assert set(res["growth_exponents"]) == set(bench.METHODS)
    assert res["settings"]["repeats"] == 2 and res["settings"]["sizes"] == [30, 60]
    assert {"numpy", "cv2", "cpu_count", "blas"} <= set(res["machine"])
    # the printed table holds the reported numbers (seconds to 5 decimals, ratios to 3: half a unit of
    # the last digit), and each ratio is the one of the reported times
    printed = {(line.split()[0], int(line.split()[1])): line.split() for line in text.splitlines()
               if line.split()[:1] and line.split()[0] in bench.METHODS and len(line.split()) == 8}
    assert len(printed) == len(res["results"])
    opencv = {r["n_points"]: r for r in res["results"] if r["method"] == "opencv"}
    for r in res["results"]:
        row = printed[(r["method"], r["n_points"])]
        assert r["repeats"] == len(r["times_s"]) == 2  # two runs: the median and the minimum differ
        assert (r["median_s"], r["min_s"]) == pytest.approx((np.median(r["times_s"]), min(r["times_s"])), rel=1e-10)
        assert [float(x) for x in row[2:5]] == pytest.approx([r["median_s"], r["min_s"], r["max_s"]], abs=5e-6)
        # (the JSON keeps 12 significant digits: the ratio of rounded times is known to ~1e-11)
        assert r["ratio_to_opencv"] == pytest.approx(r["median_s"] / opencv[r["n_points"]]["median_s"], rel=1e-10)
        assert r["min_ratio_to_opencv"] == pytest.approx(r["min_s"] / opencv[r["n_points"]]["min_s"], rel=1e-10)
        assert float(row[6]) == pytest.approx(r["ratio_to_opencv"], abs=5e-4)
        assert float(row[7]) == pytest.approx(r["min_ratio_to_opencv"], abs=5e-4)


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
