import json
import subprocess
import sys

import numpy as np
import pytest

from stereocal.cli import main
from stereocal.io import read_points_csv, write_points_csv
from stereocal.scene import write_scenario

SIZE = ["--image-size", "3026", "2166"]


@pytest.fixture(scope="module")
def scenario_csv(tmp_path_factory, default_data):
    folder = tmp_path_factory.mktemp("scenario")
    return write_scenario(default_data, folder)[0]


def test_calibrate_small_subset_with_loo(tmp_path, scenario_csv, capsys):
    pts = read_points_csv(scenario_csv)
    subset = pts.subset(np.random.default_rng(1).choice(len(pts), 26, replace=False))
    path = tmp_path / "small.csv"
    write_points_csv(path, subset)
    out = tmp_path / "out.json"
    assert main(["calibrate", str(path), *SIZE, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "leave-one-out" in text and "paper" in text
    res = json.loads(out.read_text())
    assert res["held_out"]["folds"] == 26
    for name in ("linear", "paper", "tsai", "opencv"):
        loo = res["methods"][name]["loo"]
        assert set(loo) >= {"mean", "median", "rms", "max"}
        assert 0 < loo["mean"] <= loo["rms"] <= loo["max"]
    paper = res["methods"]["paper"]["calibration"]
    assert max(paper["left"]["orders"].values()) <= 3  # order 4 cannot be fitted on ~20 points
    assert len(paper["left"]["M"]) == 3


def test_calibrate_full_scenario_with_fixed_orders(tmp_path, scenario_csv, capsys):
    out = tmp_path / "out.json"
    assert main(["calibrate", str(scenario_csv), *SIZE, "--orders", "3", "2", "3", "3",
                 "--methods", "linear,paper", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["held_out"]["scheme"] == "10-fold cross-validation"
    assert res["methods"]["paper"]["calibration"]["orders"] == {"left": {"P": 3, "Q": 2}, "right": {"P": 3, "Q": 3}}


@pytest.mark.parametrize("content, args, message", [
    ("X,Y,Z,uL,vL,uR,vR\n1,2,x,4,5,6,7\n", [], "row 2, column Z"),
    ("X,Y,Z,uL\n1,2,3,4\n", [], "lacks column"),
    (None, [], "file not found"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "1,2,3,4,5,6,7\n" * 3, [], "at least 6 points"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,3,4,5,6,7\n", ["--methods", "magic"], "unknown method"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,3,4,5,6,7\n", ["--image-size", "0", "5"], "positive integer"),
    ("X,Y,Z,uL,vL,uR,vR\n1,2,3,4000,5,6,7\n", [], "outside the 3026x2166 image"),
    ("X,Y,Z,uL,vL,uR,vR\n" + "".join(f"{x},{x * x % 7},{x % 3},100,100,200,200\n" for x in range(12)), [],
     "all identical"),
])
def test_bad_input_gives_one_line_and_exit_2(tmp_path, content, args, message):
    path = tmp_path / "p.csv"
    if content is not None:
        path.write_text(content)
    cmd = [sys.executable, "-m", "stereocal", "calibrate", str(path), *SIZE, *args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stereocal: error:") and message in lines[0], proc.stderr


def test_coplanar_points_are_refused(tmp_path, capsys):
    rng = np.random.default_rng(0)
    rows = ["X,Y,Z,uL,vL,uR,vR"] + [
        f"{x},{y},0,{100 + x},{100 + y},{110 + x},{100 + y}" for x, y in rng.uniform(0, 50, (30, 2))]
    path = tmp_path / "flat.csv"
    path.write_text("\n".join(rows) + "\n")
    assert main(["calibrate", str(path), *SIZE]) == 2
    assert "coplanar" in capsys.readouterr().err


def test_fold_failures_name_the_training_set(tmp_path, scenario_csv, capsys):
    pts = read_points_csv(scenario_csv)
    path = tmp_path / "six.csv"
    write_points_csv(path, pts.subset([0, 40, 200, 400, 600, 800]))
    assert main(["calibrate", str(path), *SIZE, "--methods", "linear"]) == 2
    err = capsys.readouterr().err
    assert "calibrates on 5 of the 6 points" in err and len(err.strip().splitlines()) == 1
