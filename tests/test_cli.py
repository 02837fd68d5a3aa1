"""The command line as a user with their own data meets it: calibrate, --test, reconstruct, bad input."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from helpers import run
from stereocal.io import read_points_csv, write_points_csv
from stereocal.methods import fit_method
from stereocal.points import MultiViewPoints
from stereocal.scene import write_scenario

SIZE = ["--image-size", "3026", "2166"]
REAL = Path(__file__).resolve().parents[1] / "data" / "real"


@pytest.fixture(scope="module")
def scenario_csvs(tmp_path_factory, default_data):
    folder = tmp_path_factory.mktemp("scenario")
    paths = write_scenario(default_data, folder)
    return paths[0], paths[1]


@pytest.fixture(scope="module")
def small_csv(tmp_path_factory, scenario_csvs):
    """26 points of the scenario: leave-one-out by default."""
    pts = read_points_csv(scenario_csvs[0])
    path = tmp_path_factory.mktemp("small") / "small.csv"
    write_points_csv(path, pts.subset(np.random.default_rng(1).choice(len(pts), 26, replace=False)))
    return path


def test_stereo_leave_one_out_reports_every_method(tmp_path, small_csv, capsys):
    out = tmp_path / "out.json"
    code, text, err = run(["calibrate", small_csv, *SIZE, "--orders", 3, 3, 3, 3, "--json", out], capsys)
    assert code == 0 and err == ""  # no progress bar when stderr is not a terminal
    assert "leave-one-out" in text and "L 3/3, R 3/3" in text
    res = json.loads(out.read_text())
    assert res["format"] == "stereocal-calibration/1" and res["unit"] == "world"
    assert res["evaluation"] == {"scheme": "leave-one-out", "folds": 26, "repeats": 1, "seed": 0,
                                 "reason": "5 folds would leave fewer than 50 training points: leave-one-out instead"}
    assert "note: 5 folds would leave fewer than 50 training points" in text
    for name in ("linear", "paper", "tsai", "opencv"):
        entry = res["methods"][name]
        s = entry["held_out"]
        assert s["n"] == 26 and s["failed_folds"] == 0
        assert 0 < s["mean"] <= s["rms"] <= s["max"]
        assert len(entry["per_point"]) == 26 and max(entry["per_point"]) == pytest.approx(s["max"])
        assert set(entry["reprojection_rms_px"]) == {"L", "R"}
    # a DLT fitted by the linear model is not flagged against itself; the strong lens beats it everywhere else
    assert res["methods"]["linear"]["flags"] == [] and res["methods"]["opencv"]["flags"] == []


def test_test_set_mode(tmp_path, scenario_csvs, capsys):
    cal, test = scenario_csvs
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", cal, *SIZE, "--test", test, "--methods", "linear,paper", "--orders",
                         4, 4, 4, 4, "--json", out], capsys)
    assert code == 0 and "test set" in text
    res = json.loads(out.read_text())
    assert res["evaluation"]["scheme"] == "test set" and res["evaluation"]["n_test"] == 21
    assert res["methods"]["paper"]["test"]["n"] == 21
    assert res["methods"]["paper"]["test"]["rms"] < 0.5 * res["methods"]["linear"]["test"]["rms"]
    code, _, err = run(["calibrate", cal, *SIZE, "--test", test, "--folds", 5], capsys)
    assert code == 2 and "--folds" in err and len(err.strip().splitlines()) == 1


def test_reconstruct_from_the_json_gives_the_points_of_calibrate(tmp_path, small_csv, capsys):
    out = tmp_path / "cal.json"
    assert run(["calibrate", small_csv, *SIZE, "--methods", "linear,paper,opencv", "--orders", 3, 2, 3, 3,
                "--json", out], capsys)[0] == 0
    pts = read_points_csv(small_csv)
    obs = tmp_path / "obs.csv"
    lines = ["id,uL,vL,uR,vR"] + [f"p{i},{a},{b},{c},{d}" for i, (a, b, c, d) in
                                  enumerate(np.column_stack([pts.left, pts.right]))]
    obs.write_text("\n".join(lines) + "\n")
    for name, opts in (("paper", {"orders": (3, 2, 3, 3)}), ("opencv", {}), ("linear", {})):
        xyz = tmp_path / f"{name}.csv"
        code, text, _ = run(["reconstruct", out, obs, "--method", name, "--out", xyz], capsys)
        assert code == 0 and "26 of 26 points" in text
        rows = xyz.read_text().splitlines()
        extra = ",outside_calibrated_region" if name == "paper" else ""
        cov = "cov_XX,cov_XY,cov_XZ,cov_YY,cov_YZ,cov_ZZ,sigma"
        assert rows[0] == f"id,X,Y,Z,{cov},residual_L_px,residual_R_px" + extra + ",not_reconstructed_because"
        assert rows[1].startswith("p0,")
        sigma = rows[1].split(",")[10]
        assert (sigma == "") == (name == "opencv")  # a propagated uncertainty for linear and paper only
        assert ("no propagated uncertainty" in text) == (name == "opencv")
        got = np.array([[float(x) for x in r.split(",")[1:4]] for r in rows[1:]])
        inside = fit_method(name, pts, image_size=(3026, 2166), **opts).reconstruct_points(pts)
        assert np.abs(got - inside).max() <= 1e-9 * np.abs(inside).max()


def test_three_cameras_with_unseen_points(tmp_path, capsys):
    pts = read_points_csv(REAL / "myptv_example" / "points.csv")
    assert pts.n_cameras == 3 and not pts.complete
    subset = tmp_path / "three.csv"
    partial = np.flatnonzero(~pts.seen.all(axis=0))
    keep = np.union1d(np.arange(0, len(pts), 5), partial)
    write_points_csv(subset, pts.subset(keep))
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", subset, "--image-size", 1280, 1024, "--methods", "linear,paper",
                         "--orders", 2, 2, 2, 2, 2, 2, "--folds", 4, "--json", out], capsys)
    assert code == 0 and "3 camera(s)" in text
    res = json.loads(out.read_text())
    seen = pts.subset(keep).seen
    per_point = res["methods"]["linear"]["per_point"]
    assert [p is None for p in per_point] == list(seen.sum(axis=0) < 2)
    assert set(res["methods"]["paper"]["reprojection_rms_px"]) == {"1", "2", "3"}
    assert [d["n_points"] for d in res["linear_diagnostics"]] == list(seen.sum(axis=1))


def test_one_camera_reports_pixels(tmp_path, capsys):
    pts = read_points_csv(REAL / "heikkila_3d" / "points.csv")
    assert pts.n_cameras == 1
    subset = tmp_path / "one.csv"
    write_points_csv(subset, pts.subset(np.arange(0, len(pts), 4)))
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", subset, "--image-size", 768, 576, "--methods", "linear,paper",
                         "--orders", 3, 3, "--folds", 5, "--json", out], capsys)
    assert code == 0 and "reprojection error" in text and ", px" in text
    res = json.loads(out.read_text())
    assert res["unit"] == "px" and any("in the observed image for every method" in n for n in res["notes"])
    assert res["methods"]["paper"]["held_out"]["rms"] < 0.5 * res["methods"]["linear"]["held_out"]["rms"]
    code, _, err = run(["reconstruct", out, subset, "--method", "paper", "--out", tmp_path / "x.csv"], capsys)
    assert code == 2 and "single camera" in err


def test_left_handed_world_is_mirrored_and_said(tmp_path, capsys):
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", REAL / "bailus_shoot1" / "points.csv", "--image-size", 3000, 3000,
                         "--methods", "linear,tsai", "--json", out], capsys)
    assert code == 0
    res = json.loads(out.read_text())
    assert "left-handed" in text and any("left-handed" in n and "tsai" in n for n in res["notes"])
    tsai = res["methods"]["tsai"]
    assert tsai["calibration"]["cameras"][0]["model"] == "mirrored"
    assert tsai["held_out"]["rms"] < 1.5 * res["methods"]["linear"]["held_out"]["rms"]


def test_a_failing_method_does_not_stop_the_others(tmp_path, scenario_csvs, capsys):
    pts = read_points_csv(scenario_csvs[0])
    six = tmp_path / "six.csv"
    write_points_csv(six, pts.subset([0, 40, 200, 400, 600, 800]))
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", six, *SIZE, "--test", scenario_csvs[1], "--methods", "linear,tsai",
                         "--json", out], capsys)
    assert code == 0 and "tsai          failed: world: Tsai's stage 1" in text
    res = json.loads(out.read_text())
    assert "at least 7" in res["methods"]["tsai"]["error"] and "test" in res["methods"]["linear"]
    code, text, _ = run(["calibrate", six, *SIZE, "--test", scenario_csvs[1], "--methods", "tsai"], capsys)
    assert code == 3 and "failed" in text


def test_folds_that_cannot_be_fitted_are_counted(tmp_path, capsys):
    """A plane plus two points: holding out either of the two leaves a critical configuration."""
    rng = np.random.default_rng(0)
    plane = np.column_stack([rng.uniform(0, 100, (10, 2)), np.zeros(10)])
    world = np.vstack([plane, [[20.0, 30.0, 60.0], [70.0, 60.0, 40.0]]])
    from stereocal.scene import paper_rig

    left, right = paper_rig()
    path = tmp_path / "plane.csv"
    rows = ["X,Y,Z,uL,vL,uR,vR"] + [",".join(map(str, r)) for r in
                                    np.column_stack([world, left.project(world, distort=False),
                                                     right.project(world, distort=False)])]
    path.write_text("\n".join(rows) + "\n")
    code, text, _ = run(["calibrate", path, *SIZE, "--methods", "linear"], capsys)
    assert code == 0
    assert "linear: 2 of 12 folds could not be fitted" in text
    row = next(line for line in text.splitlines() if line.startswith("linear "))
    assert row.split()[5] == "10"  # statistics over the 10 points that could be evaluated


def test_bom_and_empty_pixel_pairs_are_accepted(tmp_path, small_csv, capsys):
    text = small_csv.read_text().splitlines()
    header, rows = text[0], text[1:]
    fields = rows[3].split(",")
    fields[5:7] = ["", ""]  # the right camera does not see this point
    rows[3] = ",".join(fields)
    path = tmp_path / "bom.csv"
    path.write_bytes(("\ufeff" + "\n".join([header] + rows) + "\n").encode("utf-8"))
    out = tmp_path / "out.json"
    code, _, _ = run(["calibrate", path, *SIZE, "--methods", "linear", "--json", out], capsys)
    assert code == 0
    per_point = json.loads(out.read_text())["methods"]["linear"]["per_point"]
    assert per_point[3] is None and sum(p is None for p in per_point) == 1


GOOD = "X,Y,Z,uL,vL,uR,vR\n" + "".join(f"{x},{x * x % 7},{x % 3},{100 + 7 * x},{90 + x * x % 11},"
                                         f"{200 + 5 * x},{300 + x % 5}\n" for x in range(12))


@pytest.mark.parametrize("content, args, message", [
    ("X,Y,Z,uL,vL,uR,vR\n1,2,x,4,5,6,7\n", [], "row 2, column Z"),
    ("X,Y,Z,uL\n1,2,3,4\n", [], "lacks column(s) vL"),
    ("X,Y,Z,a,b\n1,2,3,4,5\n", [], "no pixel columns"),
    ("X;Y;Z;uL;vL;uR;vR\n1;2;3;4,5;5;6;7\n", [], "one field holding semicolons; the file is read as comma"),
    ("X\tY\tZ\tu\tv\n1\t2\t3\t4\t5\n", [], "one field holding tabs"),
    ("X,Y,Z,u,v,u1,v1\n1,2,3,4,5,6,7\n", [], "ambiguous pixel columns"),
    (None, [], "file not found"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "1,2,3,4,5,6,7\n" * 3, [], "at least 6 points"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,,4,5,6,7\n", [], "row 2, column Z: '' is not a number"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,3,4,,6,7\n", [], "row 2: uL, vL: one pixel coordinate is empty"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "".join(f"{x},{x * x % 7},{x % 3},100,100,200,200\n" for x in range(12)), [],
     "camera L: image: the pixels are all identical"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "".join(f"{x},{(3 * x) % 7},0,{100 + x},{100 + x * x % 9},{110 + x},{100 + x % 4}\n"
                                     for x in range(12)), [], "camera L: world: the points are coplanar"),
    (GOOD, ["--methods", "magic"], "unknown method"),
    (GOOD, ["--image-size", "0", "5"], "positive integer"),
    (GOOD, ["--image-size", "30", "50", "60"], "expected W H for every camera, or 2 W H pairs"),
    (GOOD, ["--orders", "3", "2"], "one P Q pair per camera (4 numbers)"),
    (GOOD, ["--folds", "40"], "need 2 <= folds <= 12"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,3,4000,5,6,7\n", [], "outside the 3026x2166 image"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "".join(f"{x},{x * x % 7},{x % 3},100,100,200,200\n" for x in range(12)),
     ["--methods", "linear", "--test", "-"], "file not found"),
])
def test_bad_input_gives_one_line_and_exit_2(tmp_path, capsys, content, args, message):
    path = tmp_path / "p.csv"
    if content is not None:
        path.write_text(content)
    code, _, err = run(["calibrate", path, *SIZE, *args], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("stereocal: error:") and message in lines[0], err




def test_python_dash_m_entry_point(tmp_path):
    """One real process: the module entry point, its one-line error and its exit code."""
    proc = subprocess.run([sys.executable, "-m", "stereocal", "calibrate", str(tmp_path / "none.csv"), *SIZE],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.strip() == f"stereocal: error: {tmp_path / 'none.csv'}: file not found"


def test_a_depth_level_held_out_as_a_test_set(tmp_path, capsys):
    """Calibrate MyPTV on its two deeper levels and test on the top one, as users validate targets."""
    pts = read_points_csv(REAL / "myptv_example" / "points.csv")
    top = pts.world[:, 2] == 0
    cal, test = tmp_path / "cal.csv", tmp_path / "test.csv"
    write_points_csv(cal, pts.subset(~top))
    write_points_csv(test, pts.subset(top))
    out = tmp_path / "out.json"
    code, text, _ = run(["calibrate", cal, "--image-size", 1280, 1024, "--test", test, "--methods",
                         "linear,paper", "--orders", 2, 2, 2, 2, 2, 2, "--json", out], capsys)
    assert code == 0
    res = json.loads(out.read_text())
    paper, linear = res["methods"]["paper"]["test"], res["methods"]["linear"]["test"]
    assert paper["outside_calibrated_region"] > 100 and "outside_calibrated_region" not in linear
    assert "lie outside the image region the calibration points cover" in text
    assert linear["n"] == paper["n"] == int((top & (pts.seen.sum(axis=0) >= 2)).sum())


def test_a_gross_error_in_a_central_point_is_named(tmp_path, scenario_csvs, capsys):
    """A target mislabelled by 500 px that lands among the central points wrecks the paper's method
    (every later step trusts those points); the report names its row, and nothing on the clean file."""
    pts = read_points_csv(scenario_csvs[0])
    clean, wrong = tmp_path / "clean.csv", tmp_path / "wrong.csv"
    write_points_csv(clean, pts)
    k = int(np.argmin(np.hypot(*(pts.left + [500.0, 0.0] - [1513.0, 1083.0]).T)))  # lands at the image centre
    left = pts.left.copy()
    left[k] += [500.0, 0.0]
    write_points_csv(wrong, type(pts)(pts.world, left, pts.right, names=pts.names))
    args = [*SIZE, "--methods", "linear,paper", "--orders", 3, 2, 3, 3, "--folds", 3]
    code, text, _ = run(["calibrate", clean, *args], capsys)
    assert code == 0 and "grossly wrong" not in text
    code, text, _ = run(["calibrate", wrong, *args], capsys)
    assert code == 0 and f"paper: camera L: row {k + 2} looks grossly wrong" in text


def test_pixel_centre_converts_a_files_convention_on_the_way_in(tmp_path, small_csv, capsys):
    """A file whose pixels put the top-left pixel's centre at (0.5, 0.5) (bailus's) or (1, 1) (MATLAB's),
    read with --pixel-centre, calibrates and reconstructs as the same points in the project's convention."""
    pts = read_points_csv(small_csv)
    base = tmp_path / "base.json"
    assert run(["calibrate", small_csv, *SIZE, "--methods", "linear,tsai", "--json", base], capsys)[0] == 0
    expected = json.loads(base.read_text())["methods"]
    for centre in (0.5, 1.0):
        moved = tmp_path / f"moved{centre}.csv"
        write_points_csv(moved, MultiViewPoints(pts.world, *[uv + centre for uv in pts.pixels]), decimals=12)
        out = tmp_path / f"cal{centre}.json"
        assert run(["calibrate", moved, *SIZE, "--methods", "linear,tsai", "--json", out, "--pixel-centre", centre],
                   capsys)[0] == 0
        got = json.loads(out.read_text())["methods"]
        for method in ("linear", "tsai"):
            assert got[method]["held_out"]["rms"] == pytest.approx(expected[method]["held_out"]["rms"], rel=1e-7)
        unread = tmp_path / f"raw{centre}.json"
        assert run(["calibrate", moved, *SIZE, "--methods", "tsai", "--json", unread], capsys)[0] == 0
        assert json.loads(unread.read_text())["methods"]["tsai"]["held_out"]["rms"] != pytest.approx(
            expected["tsai"]["held_out"]["rms"], rel=1e-7)  # Tsai's fixed image centre sees the shift
        xyz, xyz0 = tmp_path / "xyz.csv", tmp_path / "xyz0.csv"
        assert run(["reconstruct", out, moved, "--method", "linear", "--out", xyz, "--pixel-centre", centre],
                   capsys)[0] == 0
        assert run(["reconstruct", base, small_csv, "--method", "linear", "--out", xyz0], capsys)[0] == 0
        a, b = pd.read_csv(xyz), pd.read_csv(xyz0)
        assert np.allclose(a[["X", "Y", "Z"]], b[["X", "Y", "Z"]], rtol=0, atol=1e-6)
    code, _, err = run(["calibrate", small_csv, *SIZE, "--pixel-centre", "2"], capsys)
    assert code == 2 and "--pixel-centre" in err and len(err.strip().splitlines()) == 1
