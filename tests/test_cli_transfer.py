"""The command line's export and import as a user meets them: round trips into reconstruct, and bad arguments."""

import json

import numpy as np
import pytest

from stereocal.cli import main
from helpers import run
from stereocal.io import read_points_csv

SIZE = ["--image-size", "3026", "2166"]


@pytest.fixture(scope="module")
def calib_json(tmp_path_factory):
    """calibrate --json on the study's scenario with the linear, OpenCV and Soloff models (2 folds, fast)."""
    path = tmp_path_factory.mktemp("calib") / "calib.json"
    code = main(["calibrate", "data/scenario_calibration.csv", *SIZE, "--methods", "linear,opencv,soloff",
                 "--folds", "2", "--repeats", "1", "--json", str(path), "--quiet"])
    assert code == 0
    return path


def _xyz(path):
    import csv

    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r[a]) for a in "XYZ"] for r in rows])


@pytest.mark.parametrize("fmt, method", [("opencv", "opencv"), ("soloff", "soloff")])
def test_export_import_reconstruct_round_trip(calib_json, tmp_path, capsys, fmt, method):
    folder = tmp_path / "peer"
    code, out, err = run(["export", calib_json, "--method", method, "--format", fmt, "--out", folder], capsys)
    assert code == 0 and not err and "exact" in out
    files = sorted(p for p in folder.iterdir())
    extra = SIZE if fmt == "soloff" else []
    code, out, err = run(["import", "--format", fmt, *files, "--out", tmp_path / "back.json", *extra], capsys)
    assert code == 0 and not err and "2 camera(s) imported" in out
    assert json.loads((tmp_path / "back.json").read_text())["format"] == "stereocal-calibration/1"
    for calib, name in ((calib_json, "a.csv"), (tmp_path / "back.json", "b.csv")):
        code, out, err = run(["reconstruct", calib, "data/scenario_test.csv", "--method", method, "--out",
                              tmp_path / name], capsys)
        assert code == 0, err
        # a Soloff fit without XYZ (the cube's faces do not determine it) says so wherever it is used
        assert ("did not determine are 0" in out and "camera L: XYZ" in out) == (method == "soloff")
    a, b = _xyz(tmp_path / "a.csv"), _xyz(tmp_path / "b.csv")
    assert np.abs(a - b).max() < 1e-6
    truth = read_points_csv("data/scenario_test.csv").world
    assert np.sqrt(((a - truth) ** 2).sum(axis=1).mean()) < 2.0  # a working calibration, not only a copy


def test_export_names_a_fitted_model_and_its_deviation(calib_json, tmp_path, capsys):
    code, out, err = run(["export", calib_json, "--method", "soloff", "--format", "opencv", "--out", tmp_path],
                         capsys)
    assert code == 0
    assert out.count("soloff is not OpenCV's model") == 2 and "largest deviation" in out


def _one_line_error(code, out, err, *needles):
    assert code == 2 and not out
    assert err.startswith("stereocal: error: ") and err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, err


@pytest.mark.parametrize("args, needles", [
    (["export", "{calib}", "--method", "opencv", "--format", "ptv", "--out", "{tmp}/o"], ["invalid choice: 'ptv'"]),
    (["export", "{calib}", "--method", "tsai", "--format", "opencv", "--out", "{tmp}/o"], ["'tsai' is not in the"]),
    (["export", "{calib}", "--method", "opencv", "--format", "opencv", "--out", "{calib}"], ["is a file; give a folder"]),
    (["export", "{calib}", "--method", "opencv", "--format", "opencv", "--out", "{tmp}/o", "--pixel-size", "0.01"],
     ["--pixel-size: only OpenPTV's files"]),
    (["export", "{calib}", "--method", "opencv", "--format", "opencv"], ["--out"]),
    (["export", "{tmp}/missing.json", "--method", "opencv", "--format", "opencv", "--out", "{tmp}/o"], ["missing.json"]),
    (["import", "--format", "opencv", "{tmp}/o/cam1.yml", "--out", "{tmp}/o/cam1.yml"], ["is the input file"]),
    (["import", "--format", "opencv", "{tmp}/o/cam1.yml", "--out", "{tmp}/x.json", *SIZE],
     ["--image-size: OpenCV's files give their image size"]),
    (["import", "--format", "opencv", "{tmp}/nothing.yml", "--out", "{tmp}/x.json"], ["nothing.yml"]),
    (["import", "--format", "soloff", "{tmp}/o/cam1.yml", "--out", "{tmp}/x.json"], ["not a proPTV Soloff file"]),
    (["import", "--format", "opencv", "--out", "{tmp}/x.json"], ["files"]),
])
def test_bad_arguments_exit_2_with_one_line(calib_json, tmp_path, capsys, args, needles):
    main(["export", str(calib_json), "--method", "opencv", "--format", "opencv", "--out", str(tmp_path / "o")])
    capsys.readouterr()
    filled = [a.format(calib=calib_json, tmp=tmp_path) for a in args]
    _one_line_error(*run(filled, capsys), *needles)
    assert not (tmp_path / "x.json").exists()


def test_a_malformed_peer_file_is_one_line_naming_it(calib_json, tmp_path, capsys):
    main(["export", str(calib_json), "--method", "opencv", "--format", "opencv", "--out", str(tmp_path)])
    capsys.readouterr()
    path = tmp_path / "cam2.yml"
    path.write_text(path.read_text().replace("image_height", "image_heigth"))
    _one_line_error(*run(["import", "--format", "opencv", tmp_path / "cam1.yml", path, "--out", tmp_path / "x.json"],
                         capsys), f"{path}: key 'image_height' is missing")
    assert not (tmp_path / "x.json").exists()


def test_export_writes_nothing_when_a_camera_is_refused(tmp_path, capsys):
    calib = tmp_path / "bailus.json"
    assert main(["calibrate", "data/real/bailus_shoot1/corners.csv", "--image-size", "3000", "3000", "--methods",
                 "linear", "--folds", "2", "--repeats", "1", "--json", str(calib), "--quiet"]) == 0
    capsys.readouterr()
    _one_line_error(*run(["export", calib, "--method", "linear", "--format", "opencv", "--out", tmp_path / "o"],
                         capsys), "left-handed")
    assert not (tmp_path / "o").exists()
