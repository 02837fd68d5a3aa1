"""The command line against hostile input: every argument bounded, no output written over an input,
no traceback from a malformed calibration, row numbers that are the file's lines, and no output
touched by a run that fails. Each case: the exit code, one line on stderr, no traceback, and the
inputs and any existing output unchanged."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stereocal.cli import main
from stereocal.io import write_points_csv
from helpers import SIZE, calibrated_files, one_line_error, run

SENTINEL = "sentinel: must survive\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory, default_data):
    """A small stereo point file, a calibration of it (linear and paper), and observations."""
    return calibrated_files(tmp_path_factory.mktemp("hostile"), default_data, every=8, methods="linear,paper")


def snapshot(*paths):
    return {p: Path(p).read_bytes() for p in paths if Path(p).exists()}


# 1. sizes bounded before anything is allocated

@pytest.mark.parametrize("orders", [["100", "100", "100", "100"], ["13", "2", "3", "3"], ["100000"] * 4])
def test_orders_beyond_the_bound_are_refused_at_once(files, capsys, orders):
    code, _, err = run(["calibrate", files["small"], *SIZE, "--orders", *orders], capsys)
    one_line_error(code, err, match="expected an order from 0 to 12")


def _tampered(files, tmp_path, change) -> Path:
    obj = json.loads(files["cal"].read_text())
    change(obj)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(obj))
    return path


def _paper_camera(obj):
    return obj["methods"]["paper"]["calibration"]["cameras"][0]


BAD_CALIBRATIONS = {
    "order 1e9": (lambda o: _paper_camera(o)["delta_u"].update(order=10**9), "order: expected an integer from 0 to 12"),
    "huge hull": (lambda o: _paper_camera(o).update(hull=[[float(i), float(i % 7)] for i in range(100_000)]),
                  "hull: expected a list of 3 to 10000 vertices"),
    "methods a list": (lambda o: o.update(methods=["linear"]), "methods: expected an object of methods"),
    "methods a number": (lambda o: o.update(methods=3), "methods: expected an object of methods"),
    "entry a string": (lambda o: o["methods"].update(linear="x"), "methods.linear: expected an object"),
    "calibration null": (lambda o: o["methods"]["linear"].update(calibration=None),
                         "methods.linear.calibration.cameras: expected a list of 2 camera objects"),
    "no cameras": (lambda o: o["methods"]["linear"].update(calibration={}),
                   "methods.linear.calibration.cameras: expected a list of 2 camera objects"),
    "top cameras a number": (lambda o: o.update(cameras=3), "cameras: expected a list of 1 to 64 camera names"),
    "same names": (lambda o: o.update(cameras=["L", "L"]), "the same camera name twice"),
    "iterations 1e400": (lambda o: _paper_camera(o).update(iterations=float("inf")),
                         "iterations: expected an integer from 1 to 10000"),
    "central 1e30": (lambda o: _paper_camera(o).update(central=[1e30]), "central: expected non-negative integer"),
    "identical cameras": (lambda o: o["methods"]["linear"]["calibration"]["cameras"].__setitem__(
        1, o["methods"]["linear"]["calibration"]["cameras"][0]), "the same projection matrix"),
    "model a number": (lambda o: o["methods"]["linear"]["calibration"]["cameras"][0].update(model=5),
                       "'model' must be a string"),
}


@pytest.mark.parametrize("name", list(BAD_CALIBRATIONS))
def test_a_malformed_calibration_is_named_in_one_line(files, tmp_path, capsys, name):
    change, message = BAD_CALIBRATIONS[name]
    bad = _tampered(files, tmp_path, change)
    out = tmp_path / "xyz.csv"
    out.write_text(SENTINEL)
    method = "paper" if "hull" in name or "order" in name or "iterations" in name or "central" in name else "linear"
    code, _, err = run(["reconstruct", bad, files["obs"], "--method", method, "--out", out], capsys)
    one_line_error(code, err, match=message)
    assert out.read_text() == SENTINEL


def test_a_json_nested_too_deeply_is_refused(files, tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    code, _, err = run(["reconstruct", deep, files["obs"], "--method", "linear", "--out", tmp_path / "x.csv"], capsys)
    one_line_error(code, err, match="nested too deeply")


def test_an_order_beyond_the_bound_in_a_fitted_method_is_refused():
    from stereocal.errors import InputError
    from stereocal.polynomial import monomial_exponents, n_terms

    assert n_terms(12, "tensor") == 169 and n_terms(12, "total") == 91
    with pytest.raises(InputError, match="from 0 to 12"):
        monomial_exponents(13)


# 2. no output over an input

@pytest.mark.parametrize("which", ["json is the input", "json through a symlink", "out is the calibration",
                                   "out is the observations"])
def test_an_output_that_is_an_input_is_refused_before_any_work(files, tmp_path, capsys, which):
    if which.startswith("json"):
        src = tmp_path / "p.csv"
        src.write_bytes(files["small"].read_bytes())
        target = src
        if "symlink" in which:
            target = tmp_path / "link.json"
            target.symlink_to(src)
        before = snapshot(src)
        code, _, err = run(["calibrate", src, *SIZE, "--json", target], capsys)
        one_line_error(code, err, match="is the input file")
        assert snapshot(src) == before
        return
    cal, obs = tmp_path / "c.json", tmp_path / "o.csv"
    cal.write_bytes(files["cal"].read_bytes())
    obs.write_bytes(files["obs"].read_bytes())
    before = snapshot(cal, obs)
    out = cal if "calibration" in which else obs
    code, _, err = run(["reconstruct", cal, obs, "--method", "linear", "--out", out], capsys)
    one_line_error(code, err, match="is the input file")
    assert snapshot(cal, obs) == before


# 3. no traceback

def test_no_point_seen_by_both_cameras_fails_the_methods_not_the_run(tmp_path, capsys, default_data):
    pts = default_data.calibration
    left, right = pts.left.copy(), pts.right.copy()
    half = len(pts) // 2
    left[half:] = np.nan
    right[:half] = np.nan
    path = tmp_path / "apart.csv"
    write_points_csv(path, type(pts)(pts.world, left, right))
    code, text, err = run(["calibrate", path, *SIZE, "--methods", "linear,paper", "--repeats", "1"], capsys)
    assert code == 3 and err == "" and "Traceback" not in text
    assert "paper         failed: orders: no point is seen by two cameras" in text
    assert "linear        failed: no point could be evaluated" in text


def test_a_negative_seed_is_a_usage_error(files, capsys):
    code, _, err = run(["calibrate", files["small"], *SIZE, "--seed", "-1"], capsys)
    one_line_error(code, err, match="--seed")


def test_an_unexpected_error_is_one_line_and_exit_1(files, capsys, monkeypatch):
    import stereocal.cli as cli

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "calibration_report", broken)
    code, _, err = run(["calibrate", files["small"], *SIZE], capsys)
    one_line_error(code, err, expected_code=1, match="internal error (ZeroDivisionError: a bug)")
    monkeypatch.setenv("STEREOCAL_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        main(["calibrate", str(files["small"]), *SIZE])


@pytest.mark.parametrize("exc, message, code", [(KeyboardInterrupt, "interrupted", 130),
                                                 (MemoryError, "out of memory", 2)])
def test_an_interrupted_run_writes_no_output(files, tmp_path, capsys, monkeypatch, exc, message, code):
    import stereocal.cli as cli

    def stop(*args, **kwargs):
        raise exc

    monkeypatch.setattr(cli, "calibration_report", stop)
    out = tmp_path / "out.json"
    out.write_text(SENTINEL)
    got, _, err = run(["calibrate", files["small"], *SIZE, "--json", out], capsys)
    one_line_error(got, err, expected_code=code, match=message)
    assert out.read_text() == SENTINEL


# 4. a camera without points, a point that cannot be reconstructed

def test_a_test_set_that_one_camera_does_not_see(files, tmp_path, capsys, default_data):
    test = default_data.test
    right = np.full_like(test.right, np.nan)
    path = tmp_path / "test.csv"
    write_points_csv(path, type(test)(test.world, test.left, right))
    code, text, err = run(["calibrate", files["small"], *SIZE, "--methods", "linear,paper", "--orders", "3", "2",
                           "3", "3", "--test", path], capsys)
    assert code == 3 and err == ""  # nothing to evaluate in 3-D, said per method
    assert text.count("failed: no test point could be evaluated") == 2


def test_reconstruct_with_a_camera_that_sees_nothing_and_a_wild_pixel(files, tmp_path, capsys):
    rows = files["obs"].read_text().splitlines()
    blind = [rows[0]] + [",".join(r.split(",")[:3] + ["", ""]) for r in rows[1:]]
    obs = tmp_path / "blind.csv"
    obs.write_text("\n".join(blind) + "\n")
    out = tmp_path / "xyz.csv"
    code, text, err = run(["reconstruct", files["cal"], obs, "--method", "paper", "--out", out], capsys)
    assert code == 0 and err == "" and "0 of 40 points reconstructed" in text
    wild = rows[:]
    cells = wild[5].split(",")
    cells[1] = "1000000"
    wild[5] = ",".join(cells)
    obs.write_text("\n".join(wild) + "\n")
    code, text, err = run(["reconstruct", files["cal"], obs, "--method", "paper", "--out", out], capsys)
    assert code == 0 and err == ""
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    row = dict(zip(header, lines[5].split(",")))
    assert row["X"] == "" and row["not_reconstructed_because"] != ""
    assert sum(1 for r in lines[1:] if dict(zip(header, r.split(",")))["X"] != "") == 39


# 5. an unwritable output is found before the work

@pytest.mark.parametrize("where", ["a folder", "under a file", "a read-only folder"])
def test_an_unwritable_json_is_refused_before_the_work(files, tmp_path, capsys, where):
    if where == "a folder":
        target = tmp_path
    elif where == "under a file":
        (tmp_path / "afile").write_text("x")
        target = tmp_path / "afile" / "out.json"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = ro / "out.json"
        probe = ro / ".probe"
        try:
            probe.write_text("")  # root writes anywhere: then a read-only folder cannot be made here
            probe.unlink()
            ro.chmod(0o700)
            pytest.skip("this user can write into a read-only folder (root): nothing to refuse")
        except OSError:
            pass
    code, text, err = run(["calibrate", files["small"], *SIZE, "--json", target], capsys)
    try:
        one_line_error(code, err, match=str(target))
        assert text == ""  # nothing was computed or printed
    finally:
        if where == "a read-only folder":
            (tmp_path / "ro").chmod(0o700)


def test_a_closed_stdout_still_gets_the_json_written(files, tmp_path):
    out = tmp_path / "out.json"
    cmd = f"{sys.executable} -m stereocal calibrate {files['small']} {' '.join(SIZE)} --methods linear " \
          f"--repeats 1 --json {out} | head -1"
    done = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert done.stderr == "" and done.stdout.count("\n") == 1
    assert json.loads(out.read_text())["methods"]["linear"]["held_out"]["n"] > 0


# 6. row numbers are the file's lines

def test_row_numbers_are_the_lines_of_the_file(tmp_path, capsys):
    lines = ["X,Y,Z,uL,vL,uR,vR,note"]
    rng = np.random.default_rng(0)
    for i in range(12):
        lines.append(",".join(f"{x:.3f}" for x in rng.uniform(0, 100, 7)) + f",n{i}")
        if i == 3:
            lines.append("")  # a blank line
    lines[2] = lines[2][:-2] + '"two\nlines"'  # a quoted field over two lines
    lines[9] = lines[9].replace(lines[9].split(",")[3], "bad", 1)
    path = tmp_path / "rows.csv"
    path.write_text("\n".join(lines) + "\n")
    bad_line = 1 + next(k for k, text in enumerate("\n".join(lines).split("\n")) if ",bad," in text)
    code, _, err = run(["calibrate", path, *SIZE], capsys)
    one_line_error(code, err, match=f"row {bad_line}, column uL")


def test_a_duplicated_point_names_its_two_rows(tmp_path, capsys, default_data):
    pts = default_data.calibration.subset(np.arange(0, 808, 10))
    path = tmp_path / "dup.csv"
    write_points_csv(path, pts)
    lines = path.read_text().splitlines()
    lines[6] = lines[5]  # file rows 6 and 7 now hold the same point
    path.write_text("\n".join(lines) + "\n")
    code, _, err = run(["calibrate", path, *SIZE], capsys)
    one_line_error(code, err, match="rows 6 and 7 have the same world point")


# 7. silent misreads

@pytest.mark.parametrize("header, message", [("X,Y,Z,u1,v1,u3,v3", "without a gap; camera(s) 2 missing"),
                                             ("X,Y,Z,u0,v0,u1,v1", "numbered from 0")])
def test_camera_columns_are_numbered_one_to_n(tmp_path, capsys, header, message):
    path = tmp_path / "cols.csv"
    path.write_text(header + "\n" + "\n".join(",".join(str(float(i + j)) for j in range(7)) for i in range(10)) + "\n")
    code, _, err = run(["calibrate", path, *SIZE], capsys)
    one_line_error(code, err, match=message)


@pytest.mark.parametrize("text", ["1_2.5", "\u0661\u0662", "0x1f", "1e", "--3"])
def test_only_csv_decimals_are_numbers(files, tmp_path, capsys, text):
    lines = files["small"].read_text().splitlines()
    cells = lines[3].split(",")
    cells[0] = text
    lines[3] = ",".join(cells)
    path = tmp_path / "num.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    code, _, err = run(["calibrate", path, *SIZE], capsys)
    one_line_error(code, err, match="row 4, column X")


def test_reconstruct_renames_the_input_columns_it_would_overwrite(files, tmp_path, capsys):
    rows = files["obs"].read_text().splitlines()
    obs = tmp_path / "with_truth.csv"
    obs.write_text("\n".join([rows[0] + ",X,Y,Z"] + [r + ",1,2,3" for r in rows[1:]]) + "\n")
    out = tmp_path / "xyz.csv"
    code, text, err = run(["reconstruct", files["cal"], obs, "--method", "linear", "--out", out], capsys)
    assert code == 0 and err == "" and "renamed: X -> X_input, Y -> Y_input, Z -> Z_input" in text
    header = out.read_text().splitlines()[0].split(",")
    assert header[:7] == ["id", "X_input", "Y_input", "Z_input", "X", "Y", "Z"]


def test_no_runtime_warning_reaches_the_user(files, tmp_path):
    out = tmp_path / "xyz.csv"
    done = subprocess.run([sys.executable, "-W", "default", "-m", "stereocal", "reconstruct", str(files["cal"]),
                           str(files["obs"]), "--method", "paper", "--out", str(out)],
                          capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert done.returncode == 0 and done.stderr == ""


@pytest.mark.parametrize("args, message", [(["--image-size", "2000000", "2166"], "larger than any sensor"),
                                           (["--repeats", "100000"], "from 1 to 1000"),
                                           (["--folds", "100000"], "--folds: need 2 <= folds")])
def test_image_sizes_folds_and_repeats_are_bounded(files, capsys, args, message):
    size = [] if args[0] == "--image-size" else SIZE
    code, _, err = run(["calibrate", files["small"], *size, *args], capsys)
    one_line_error(code, err, match=message)


def test_a_calibration_at_the_largest_order_loads_again(tmp_path, capsys, default_data):
    """What calibrate writes at the documented maximum (orders 12) is read back by reconstruct."""
    path = tmp_path / "cal.csv"
    write_points_csv(path, default_data.calibration)
    out = tmp_path / "cal12.json"
    code, text, err = run(["calibrate", path, *SIZE, "--methods", "paper", "--orders", *["12"] * 4,
                           "--repeats", "1", "--json", out], capsys)
    assert code in (0, 3) and err == ""
    saved = json.loads(out.read_text())
    assert "calibration" in saved["methods"]["paper"] or "error" in saved["methods"]["paper"]
    obs = tmp_path / "obs.csv"
    obs.write_text("uL,vL,uR,vR\n" + "".join(f"{a},{b},{c},{d}\n" for a, b, c, d in
                                           np.column_stack([default_data.test.left, default_data.test.right])))
    if "calibration" in saved["methods"]["paper"]:
        code, text, err = run(["reconstruct", out, obs, "--method", "paper", "--out", tmp_path / "x.csv"], capsys)
        assert code == 0 and err == ""
