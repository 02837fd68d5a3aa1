"""The command line against a second round of hostile input (issue 30, items 2-9): numbers that keep
their digits in any unit, points behind the cameras, one camera limit, malformed calibration fields,
exit 2 for what used to be internal errors, bounded reading, no RuntimeWarning, and small things.
Each case: the exit code, one line on stderr (no traceback), and no silently wrong answer."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stereocal.cli import main
from stereocal.io import write_columns_csv, write_points_csv
from stereocal.points import MAX_CAMERAS, MultiViewPoints
from helpers import SIZE, calibrated_files, one_line_error, run

ROOT = Path(__file__).parents[1]
SENTINEL = "sentinel: must survive\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory, default_data):
    """A small stereo point file, its calibration by four methods, and observations of test points."""
    return calibrated_files(tmp_path_factory.mktemp("hostile2"), default_data, every=4,
                            methods="linear,paper,tsai,opencv", extra=("--folds", "2"), observed=default_data.test)


def rows_of(path: Path) -> list[dict]:
    lines = path.read_text().splitlines()
    import csv

    return list(csv.DictReader(lines))


def _tampered(files, tmp_path, change, name="bad.json") -> Path:
    obj = json.loads(files["cal"].read_text())
    change(obj)
    path = tmp_path / name
    path.write_text(json.dumps(obj))
    return path


def _camera(obj, method, k=0):
    return obj["methods"][method]["calibration"]["cameras"][k]


def _uncertainty(obj, method, k=0):
    return obj["methods"][method]["calibration"]["uncertainty"]["cameras"][k]


# item 2: printed numbers keep their significant digits in any unit

def test_the_report_keeps_significant_digits_in_kilometres(files, tmp_path, capsys):
    pts = files["points"].subset(np.arange(0, len(files["points"]), 4))
    km = tmp_path / "km.csv"
    write_points_csv(km, MultiViewPoints(pts.world * 1e-6, *pts.pixels), decimals=12)
    out = tmp_path / "km.json"
    code, text, err = run(["calibrate", km, *SIZE, "--methods", "linear", "--folds", "2", "--repeats", "1",
                           "--json", out], capsys)
    assert code == 0 and err == ""
    row = next(line for line in text.splitlines() if line.startswith("linear "))
    printed = [float(x) for x in row.split()[1:5]]
    stats = json.loads(out.read_text())["methods"]["linear"]["held_out"]
    expected = [stats[k] for k in ("mean", "median", "rms", "max")]
    assert all(p > 0 for p in printed), row  # today: 0.0000 every one
    np.testing.assert_allclose(printed, expected, rtol=1e-3)


def test_error_text_keeps_the_millimetre_output_and_three_digits_elsewhere():
    from stereocal.report import error_text

    assert [error_text(x) for x in (0.30391, 2.01212, 62.0, 9.46378, 0.0)] == ["0.3039", "2.0121", "62.0000",
                                                                               "9.4638", "0.0000"]
    for x in (2.0121e-6, 3.3e-3, 1.234e9, 7.7e7):
        text = error_text(x)
        assert len(text) <= 9 and abs(float(text) - x) <= 1e-3 * x, text


def test_reconstruct_keeps_significant_digits_of_tiny_covariances(tmp_path):
    path = tmp_path / "c.csv"
    values = np.array([7.4753035e-12, -2.5e-8, 131.25, 0.0, 1.0e-3])
    write_columns_csv(path, {"c": values}, decimals=9, min_significant=7)
    back = [float(t) for t in path.read_text().split()[1:]]
    np.testing.assert_allclose(back, values, rtol=1e-6)
    assert path.read_text().split()[3] == "131.250000000"  # a millimetre coordinate: written as before


# item 3: points behind the cameras

def _behind_observations(files, tmp_path) -> Path:
    """Observations of points behind both cameras (beyond the camera centres, away from the target), and
    three test points in front, by the saved linear cameras."""
    from stereocal.camera import project

    obj = json.loads(files["cal"].read_text())
    Ms = [np.array(_camera(obj, "linear", k)["M"]) for k in (0, 1)]
    centres = [np.linalg.svd(M)[2][-1] for M in Ms]
    mid = np.mean([c[:3] / c[3] for c in centres], axis=0)
    target = files["points"].world.mean(axis=0)
    behind = np.array([mid + k * (mid - target) for k in (1.0, 1.5, 3.0)])
    world = np.vstack([files["points"].world[[5, 50, 120]], behind])
    pixels = np.column_stack([project(M, world) for M in Ms])
    path = tmp_path / "behind.csv"
    path.write_text("id,uL,vL,uR,vR\n" + "".join(f"p{i}," + ",".join(f"{x:.6f}" for x in row) + "\n"
                                                 for i, row in enumerate(pixels)))
    return path


def test_depth_from_M_is_the_camera_z_for_any_scale_and_sign():
    from stereocal.camera import Camera, Intrinsics
    from stereocal.triangulation import point_depths

    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec([0.2, -0.4, 0.1]).as_matrix()
    cam = Camera(Intrinsics(fx=2000.0, fy=2100.0, cx=1500.0, cy=1000.0), R, np.array([10.0, -5.0, 800.0]))
    X = rng.uniform(-3000, 3000, size=(50, 3))
    zc = (X @ R.T + cam.t)[:, 2]  # the camera frame's depth, the oracle
    for scale in (1.0, -3.0, 1e-6):
        np.testing.assert_allclose(point_depths(scale * cam.M, X), zc, rtol=1e-9, atol=1e-9)
    assert (zc < 0).any() and (zc > 0).any()


@pytest.mark.parametrize("method", ["linear", "paper", "tsai", "opencv"])
def test_a_point_behind_the_cameras_is_left_empty_with_its_reason(files, tmp_path, capsys, method):
    obs = _behind_observations(files, tmp_path)
    out = tmp_path / "xyz.csv"
    code, text, err = run(["reconstruct", files["cal"], obs, "--method", method, "--out", out], capsys)
    assert code == 0 and err == "", err  # tsai today: the whole file refused
    rows = rows_of(out)
    assert [r["X"] != "" for r in rows] == [True] * 3 + [False] * 3
    assert all("behind camera(s) L, R" in r["not_reconstructed_because"] for r in rows[3:])
    assert all(r["not_reconstructed_because"] == "" for r in rows[:3])
    assert "3 of 6 points reconstructed" in text and "3 whose rays meet behind a camera" in text


# item 4: what calibrate writes, reconstruct reads

def _many_cameras(n_cameras: int, default_data) -> MultiViewPoints:
    """``n_cameras`` views of 120 points of the study's target: the left camera turned about the target."""
    from scipy.spatial.transform import Rotation

    from stereocal.camera import project
    from stereocal.linear import fit_dlt

    pts = default_data.calibration.subset(np.arange(0, 808, 7)[:120])
    M = fit_dlt(pts.world, pts.left)
    centre = pts.world.mean(axis=0)
    pixels = []
    for k in range(n_cameras):
        R = Rotation.from_rotvec([0.0, 0.0, 0.0003 * (k - n_cameras / 2)]).as_matrix()
        pixels.append(project(M, (pts.world - centre) @ R.T + centre))
    inside = np.all([((uv > 10) & (uv < [3000, 2150])).all(axis=1) for uv in pixels], axis=0)
    world, pixels = pts.world[inside], [uv[inside] for uv in pixels]
    return MultiViewPoints(world, *pixels) if n_cameras <= MAX_CAMERAS else (world, pixels)


def _write_many(path: Path, world, pixels) -> None:
    n = len(pixels)
    header = "X,Y,Z," + ",".join(f"u{k + 1},v{k + 1}" for k in range(n))
    body = np.column_stack([world] + pixels)
    path.write_text(header + "\n" + "\n".join(",".join(f"{x:.6f}" for x in row) for row in body) + "\n")


def test_65_cameras_are_refused_by_the_csv_reader_as_by_the_json_reader(tmp_path, capsys, default_data):
    world, pixels = _many_cameras(MAX_CAMERAS + 1, default_data)
    path = tmp_path / "65.csv"
    _write_many(path, world, pixels)
    code, _, err = run(["calibrate", path, *SIZE, "--methods", "linear"], capsys)
    one_line_error(code, err, match=f"at most {MAX_CAMERAS} are supported")
    with pytest.raises(Exception, match=f"at most {MAX_CAMERAS}"):
        MultiViewPoints(world, *pixels)


def test_64_cameras_written_by_calibrate_are_read_by_reconstruct(tmp_path, capsys, default_data):
    pts = _many_cameras(MAX_CAMERAS, default_data)
    path = tmp_path / "64.csv"
    _write_many(path, pts.world, list(pts.pixels))
    cal = tmp_path / "64.json"
    code, _, err = run(["calibrate", path, *SIZE, "--methods", "linear", "--folds", "2", "--repeats", "1",
                        "--json", cal], capsys)
    assert code == 0 and err == "", err
    obs = tmp_path / "obs.csv"
    rows = path.read_text().splitlines()
    obs.write_text("\n".join(",".join(r.split(",")[3:]) for r in rows[:6]) + "\n")
    code, text, err = run(["reconstruct", cal, obs, "--method", "linear", "--out", tmp_path / "x.csv"], capsys)
    assert code == 0 and err == "" and "5 of 5 points reconstructed" in text


# item 5: malformed calibration fields refused with file and field

BAD_FIELDS = {
    "M[0][0] true": ("linear", lambda o: _camera(o, "linear")["M"][0].__setitem__(0, True),
                     "cameras[0].M[0][0]: expected a number, got true"),
    "M[0][0] text": ("linear", lambda o: _camera(o, "linear")["M"][0].__setitem__(0, "1.5"),
                     "cameras[0].M[0][0]: expected a number, got the text '1.5'"),
    "tsai f text": ("tsai", lambda o: _camera(o, "tsai").update(f="1.5"), "cameras[0].f: expected a number"),
    "opencv k1 true": ("opencv", lambda o: _camera(o, "opencv")["distortion"].update(k1=True),
                       "distortion.k1: expected a number, got true"),
    "coef true": ("paper", lambda o: _camera(o, "paper")["delta_u"]["coef"].__setitem__(0, True),
                  "delta_u.coef[0]: expected a number, got true"),
    "covariance text": ("linear", lambda o: _uncertainty(o, "linear")["covariance"][0].__setitem__(0, "1"),
                        "covariance[0][0]: expected a number"),
    "covariance not symmetric": ("linear", lambda o: _uncertainty(o, "linear")["covariance"][0].__setitem__(
        1, _uncertainty(o, "linear")["covariance"][0][1] + 1.0 + abs(_uncertainty(o, "linear")["covariance"][0][1])),
        "uncertainty.covariance: not symmetric"),
    "covariance negative definite": ("linear", lambda o: _uncertainty(o, "linear").update(
        covariance=(-np.array(_uncertainty(o, "linear")["covariance"])).tolist()), "not positive semi-definite"),
    "mirrored axis XY": ("tsai", lambda o: o["methods"]["tsai"]["calibration"]["cameras"].__setitem__(
        0, {"model": "mirrored", "mirrored_axis": "XY", "M": _camera(o, "tsai")["M"], "inner": _camera(o, "tsai")}),
        "mirrored_axis: expected 'X', 'Y' or 'Z', got 'XY'"),
    "hull clockwise": ("paper", lambda o: _camera(o, "paper").update(hull=_camera(o, "paper")["hull"][::-1]),
                       "hull: the polygon is clockwise or has no area"),
    "hull self-intersecting": ("paper", lambda o: _camera(o, "paper").update(
        hull=[_camera(o, "paper")["hull"][i] for i in [1, 0] + list(range(2, len(_camera(o, "paper")["hull"])))]),
        "hull: the polygon is not convex"),
    "hull pentagram": ("paper", lambda o: _camera(o, "paper").update(
        hull=[[1500 + 500 * np.cos(a), 1000 + 500 * np.sin(a)] for a in 4 * np.pi / 5 * np.arange(5)]),
        "hull: the polygon is not convex"),
    "hull degenerate": ("paper", lambda o: _camera(o, "paper").update(hull=[[0, 0], [10, 10], [20, 20]]),
                        "hull: the polygon is clockwise or has no area"),
    "distortion overflows": ("opencv", lambda o: _camera(o, "opencv")["distortion"].update(k1=1e300),
                             "beyond any calibration's numbers"),
    "distortion infinite": ("opencv", lambda o: _camera(o, "opencv")["distortion"].update(k1=float("inf")),
                            "k1: expected a finite number"),
}


@pytest.mark.parametrize("name", list(BAD_FIELDS))
def test_a_malformed_field_is_refused_with_file_and_field(files, tmp_path, capsys, name):
    method, change, message = BAD_FIELDS[name]
    bad = _tampered(files, tmp_path, change)
    out = tmp_path / "xyz.csv"
    out.write_text(SENTINEL)
    code, _, err = run(["reconstruct", bad, files["obs"], "--method", method, "--out", out], capsys)
    one_line_error(code, err, match=message)
    assert str(bad) in err and out.read_text() == SENTINEL


def test_a_json_overflowing_a_float_is_named(files, tmp_path, capsys):
    text = files["cal"].read_text()
    obj = json.loads(text)
    k1 = _camera(obj, "opencv")["distortion"]["k1"]
    bad = tmp_path / "k1.json"
    bad.write_text(text.replace(f'"k1": {json.dumps(k1)}', '"k1": 1e400', 1))
    assert "1e400" in bad.read_text()
    code, _, err = run(["reconstruct", bad, files["obs"], "--method", "opencv", "--out", tmp_path / "x.csv"], capsys)
    one_line_error(code, err, match="k1: expected a finite number")


def test_python_readers_refuse_booleans_and_text_too():
    from stereocal.errors import InputError
    from stereocal.methods import camera_from_dict

    M = np.arange(12.0).reshape(3, 4) + np.eye(3, 4)
    for bad in (True, "1.5"):
        d = {"model": "linear", "M": M.tolist()}
        d["M"][1][2] = bad
        with pytest.raises(InputError, match="M: expected numbers"):
            camera_from_dict(d)


# item 6: exit 2, not 1

INTERNAL = {
    "n_polynomial null": lambda o: _uncertainty(o, "paper").update(n_polynomial=None),
    "n_polynomial text": lambda o: _uncertainty(o, "paper").update(n_polynomial=["a", "b"]),
    "n_polynomial wrong": lambda o: _uncertainty(o, "paper").update(n_polynomial=[3, 4]),
    "sigma 1e308": lambda o: _uncertainty(o, "paper").update(sigma=1e308),
}


@pytest.mark.parametrize("name", list(INTERNAL))
def test_what_was_an_internal_error_is_exit_2(files, tmp_path, capsys, name):
    bad = _tampered(files, tmp_path, INTERNAL[name])
    code, _, err = run(["reconstruct", bad, files["obs"], "--method", "paper", "--out", tmp_path / "x.csv"], capsys)
    one_line_error(code, err, match="sigma" if "sigma" in name else "n_polynomial")


def test_an_integer_of_5000_digits_is_exit_2(files, tmp_path, capsys):
    bad = tmp_path / "big.json"
    bad.write_text(files["cal"].read_text().replace('"n_points": ', '"n_points": ' + "9" * 5000 + ", \"x\": ", 1))
    code, _, err = run(["reconstruct", bad, files["obs"], "--method", "linear", "--out", tmp_path / "x.csv"], capsys)
    one_line_error(code, err, match="Exceeds the limit (4300 digits)")


def test_a_pixel_sigma_of_1e308_on_the_command_line_is_exit_2(files, capsys):
    code, _, err = run(["calibrate", files["small"], *SIZE, "--methods", "linear", "--pixel-sigma", "1e308"], capsys)
    one_line_error(code, err, match="--pixel-sigma: expected one positive noise up to")


@pytest.mark.parametrize("where", ["input", "--json", "--out"])
def test_a_symlink_loop_is_exit_2(files, tmp_path, capsys, where):
    loop = tmp_path / "loop"
    (tmp_path / "other").symlink_to(loop)
    loop.symlink_to(tmp_path / "other")
    if where == "input":
        args = ["calibrate", loop, *SIZE]
    elif where == "--json":
        args = ["calibrate", files["small"], *SIZE, "--json", loop]
    else:
        args = ["reconstruct", files["cal"], files["obs"], "--method", "linear", "--out", loop]
    code, text, err = run(args, capsys)
    one_line_error(code, err, match="loop")
    assert text == ""


# item 7: bounded reading

def _cli(args, timeout=120, **kwargs):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-W", "default", "-m", "stereocal", *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout, env=env, **kwargs)


@pytest.mark.parametrize("command", ["calibrate", "reconstruct"])
def test_a_device_or_a_fifo_without_writer_is_refused_at_once(files, tmp_path, command):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for source, message in (("/dev/zero", "is a device or socket"), (fifo, "a pipe that nothing was written to")):
        args = ["calibrate", source, *SIZE] if command == "calibrate" else \
            ["reconstruct", source, files["obs"], "--method", "linear", "--out", tmp_path / "x.csv"]
        done = _cli(args, timeout=60)  # today: /dev/zero grows without bound, the FIFO waits forever
        one_line_error(done.returncode, done.stderr, match=message)


def test_a_pipe_with_a_writer_is_read(files, tmp_path):
    done = subprocess.run(["bash", "-c", f"{sys.executable} -m stereocal calibrate <(cat {files['small']}) "
                           f"{' '.join(SIZE)} --methods linear --folds 2 --repeats 1"], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0 and done.stderr == "" and "linear " in done.stdout


def test_a_json_near_the_size_limit_is_refused_within_bounded_memory(files, tmp_path):
    from stereocal.io import MAX_JSON_BYTES

    bad = tmp_path / "many.json"
    with bad.open("w") as f:  # 60 MB of empty objects: 20 million dicts, some 1.3 GB once parsed
        f.write("[" + "{}," * ((MAX_JSON_BYTES - 4 * 2**20) // 3) + "{}]")
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    done = _cli(["reconstruct", bad, files["obs"], "--method", "linear", "--out", tmp_path / "x.csv"])
    one_line_error(done.returncode, done.stderr, match="objects and arrays")
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    assert peak_kb < 1_000_000 or peak_kb == before, peak_kb  # kB: under 1 GB
    big = tmp_path / "big.json"
    with big.open("w") as f:
        f.write(" " * (MAX_JSON_BYTES + 1))
    done = _cli(["reconstruct", big, files["obs"], "--method", "linear", "--out", tmp_path / "x.csv"])
    one_line_error(done.returncode, done.stderr, match="larger than 64 MB")


# item 8: no RuntimeWarning reaches stderr

def test_no_runtime_warning_from_huge_pixels_or_a_huge_M(files, tmp_path):
    obs = tmp_path / "huge.csv"
    rows = files["obs"].read_text().splitlines()
    obs.write_text("\n".join([rows[0], "h0,1e308,1e308,1e308,1e308", "h1,1e308,-1e308,5,5"] + rows[1:4]) + "\n")
    for method in ("linear", "paper", "tsai", "opencv"):
        done = _cli(["reconstruct", files["cal"], obs, "--method", method, "--out", tmp_path / "x.csv"])
        assert done.returncode == 0 and done.stderr == "", (method, done.stderr)
        assert [r["X"] == "" for r in rows_of(tmp_path / "x.csv")][:2] == [True, True]
    scaled = _tampered(files, tmp_path, lambda o: [c.update(M=(np.array(c["M"]) * 1e90).tolist())
                                                   for c in o["methods"]["linear"]["calibration"]["cameras"]],
                       "scaled.json")
    done = _cli(["reconstruct", scaled, files["obs"], "--method", "linear", "--out", tmp_path / "y.csv"])
    assert done.returncode == 0 and done.stderr == "", done.stderr
    np.testing.assert_allclose([float(r["X"]) for r in rows_of(tmp_path / "y.csv")],
                               [float(r["X"]) for r in _reconstructed(files, tmp_path)], rtol=1e-9)


def _reconstructed(files, tmp_path):
    main(["reconstruct", str(files["cal"]), str(files["obs"]), "--method", "linear", "--out", str(tmp_path / "z.csv")])
    return rows_of(tmp_path / "z.csv")


def test_no_runtime_warning_from_a_degenerate_hull(files, tmp_path):
    bad = _tampered(files, tmp_path, lambda o: _camera(o, "paper").update(hull=[[0, 0], [1e-300, 0], [0, 1e-300]]))
    done = _cli(["reconstruct", bad, files["obs"], "--method", "paper", "--out", tmp_path / "x.csv"])
    one_line_error(done.returncode, done.stderr, match="hull")


# item 9: small things

@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_remove_the_temporary_file(files, tmp_path, capsys, monkeypatch, signum):
    import stereocal.cli as cli
    import stereocal.io as sio

    real = sio.write_json

    def killed_midway(path, obj, **kw):
        with sio.replacing(path) as tmp:
            tmp.write_text('{"half": ')
            os.kill(os.getpid(), signum)
        real(path, obj, **kw)  # not reached

    monkeypatch.setattr(cli, "write_json", killed_midway)
    out = tmp_path / "out.json"
    out.write_text(SENTINEL)
    code, _, err = run(["calibrate", files["small"], *SIZE, "--methods", "linear", "--folds", "2", "--repeats", "1",
                        "--json", out], capsys)
    one_line_error(code, err, expected_code=128 + signum, match="terminated by SIG")
    assert out.read_text() == SENTINEL and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    assert signal.getsignal(signum) is not cli._terminate  # the previous handler is back


def test_a_file_name_with_a_newline_keeps_the_message_on_one_line(tmp_path, capsys):
    code, _, err = run(["calibrate", tmp_path / "two\nlines.csv", *SIZE], capsys)
    one_line_error(code, err, match="two\\nlines.csv: file not found")


@pytest.mark.parametrize("header, message", [("X,Y,Z,u1,v1,u2,v2,v10", "column v10 without u10"),
                                             ("X,Y,Z,u1,v1,u2,v2,u3", "column u3 without v3")])
def test_half_a_numbered_pair_is_named(tmp_path, capsys, header, message):
    path = tmp_path / "cols.csv"
    n = header.count(",") + 1
    path.write_text(header + "\n" + "\n".join(",".join(str(float(i + j)) for j in range(n)) for i in range(10)) + "\n")
    code, _, err = run(["calibrate", path, *SIZE], capsys)
    one_line_error(code, err, match=message)


def test_an_extra_column_v_is_ignored(files, tmp_path, capsys):
    lines = files["small"].read_text().splitlines()
    path = tmp_path / "extra.csv"
    path.write_text("\n".join([lines[0] + ",v"] + [line + ",7" for line in lines[1:]]) + "\n")
    code, text, err = run(["calibrate", path, *SIZE, "--methods", "linear", "--folds", "2", "--repeats", "1"], capsys)
    assert code == 0 and err == "" and "2 camera(s)" in text


@pytest.mark.parametrize("out", ["-", "newdir/"])
def test_out_dash_and_a_folder_path_are_refused(files, tmp_path, capsys, out, monkeypatch):
    monkeypatch.chdir(tmp_path)  # restored after the test: the study's paths are found from the working directory
    code, _, err = run(["reconstruct", files["cal"], files["obs"], "--method", "linear", "--out", out], capsys)
    one_line_error(code, err, match="give a file name")
    assert list(tmp_path.iterdir()) == []


def test_bench_json_folder_is_refused_before_the_work(tmp_path, capsys, monkeypatch):
    import stereocal.bench as bench

    monkeypatch.setattr(bench, "time_methods", lambda *a, **k: pytest.fail("the benchmark ran"))
    code, text, err = run(["bench", "--json", tmp_path, "--sizes", "50", "--repeats", "1"], capsys)
    one_line_error(code, err, match="is a folder")
    assert text == ""


def test_orders_with_a_method_without_orders_says_so(files, capsys):
    code, _, err = run(["calibrate", files["small"], *SIZE, "--methods", "linear,tsai", "--orders", "3", "2", "3",
                        "3"], capsys)
    one_line_error(code, err, match="--orders: only the paper's method has fixed orders")


def test_a_set_too_small_for_the_noise_estimate_says_so(files, tmp_path, capsys):
    pts = files["points"].subset(np.sort(np.random.default_rng(0).choice(len(files["points"]), 21, replace=False)))
    path = tmp_path / "tiny.csv"
    write_points_csv(path, pts)
    code, text, err = run(["calibrate", path, *SIZE, "--methods", "paper", "--orders", "3", "3", "3", "3"], capsys)
    assert code == 0 and err == "", err  # today: the method fails in every fold
    assert "paper: no propagated uncertainty in 21 of 21 folds" in text and "too few points to estimate" in text
    assert "pixel noise  px" not in text


def test_coalesce_streams_joins_split_prints():
    import nbformat

    sys.path.insert(0, str(ROOT / "tools"))
    from run_notebooks import coalesce_streams

    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("print(1); print(2)")
    cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text="a\n"),
                    nbformat.v4.new_output("stream", name="stdout", text="b\n"),
                    nbformat.v4.new_output("stream", name="stderr", text="w\n"),
                    nbformat.v4.new_output("execute_result", data={"text/plain": "3"}, execution_count=1),
                    nbformat.v4.new_output("stream", name="stdout", text="c\n")]
    nb.cells.append(cell)
    coalesce_streams(nb)
    assert [(o.output_type, o.get("name"), o.get("text")) for o in nb.cells[0].outputs] == [
        ("stream", "stdout", "a\nb\n"), ("stream", "stderr", "w\n"), ("execute_result", None, None),
        ("stream", "stdout", "c\n")]


# item 10: the paper's noise estimate on lens-free data

def test_the_papers_noise_estimate_recovers_the_simulated_noise_on_a_lens_free_rig():
    """The simulated noise (0.3 px) is the oracle. The 2N - p count of residual_sigma took the first step's
    error for noise (about 0.47 px, ellipsoids holding 99.6 % of the points); paper_residual_sigma does not."""
    import warnings
    from dataclasses import replace

    from stereocal.experiments import scenario_with
    from stereocal.methods import fit_method
    from stereocal.scene import Scenario, generate
    from stereocal.uncertainty import n_parameters, paper_residual_sigma, residual_sigma, rig_uncertainties

    new, old = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in range(4):
            data = generate(replace(scenario_with(Scenario(n_test=0), "lens", 0.0), seed=seed))
            model = fit_method("paper", data.calibration, image_size=data.scenario.image_size, orders=(4, 4, 4, 4))
            for c, cam in enumerate(model.cameras):
                view = data.calibration.view(c)
                new.append(paper_residual_sigma(cam, *view))
                old.append(residual_sigma(cam, *view, n_parameters(cam)))
            assert [u.sigma for u in rig_uncertainties(model, data.calibration)] == new[-2:]
    assert abs(np.mean(new) / 0.3 - 1) < 0.05 and np.std(new) / 0.3 < 0.1, new
    assert np.mean(old) > 0.4, old  # what the command used before
