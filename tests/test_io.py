import numpy as np
import pandas as pd
import pytest

from stereocal.errors import DataFileError, StereocalError
from stereocal.io import read_cameras_json, read_points_csv
from stereocal.scene import write_scenario

HEADER = "X,Y,Z,uL,vL,uR,vR\n"


def write(tmp_path, text, name="p.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_scenario_round_trip(tmp_path, default_data):
    paths = write_scenario(default_data, tmp_path)
    pts = read_points_csv(paths[0])
    assert len(pts) == len(default_data.calibration)
    assert np.abs(pts.left - default_data.calibration.left).max() < 1e-6
    cams = read_cameras_json(paths[2])
    assert np.allclose(cams["left"].M, default_data.left.M, rtol=1e-11)
    assert cams["right"].distortion == default_data.right.distortion or np.allclose(
        cams["right"].distortion.as_opencv(), default_data.right.distortion.as_opencv())


def test_writing_twice_gives_identical_bytes(tmp_path, default_data):
    a = write_scenario(default_data, tmp_path / "a")
    b = write_scenario(default_data, tmp_path / "b")
    assert all(x.read_bytes() == y.read_bytes() for x, y in zip(a, b))


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("1,2,3,4,5,6,7\n", "numbers, not a header"),
    ("X,Y,Z,uL,vL,uR\n1,2,3,4,5,6\n", "lacks column.*vR"),
    (HEADER, "no data rows"),
    (HEADER + "1,2,3,4,5,6,7\n1,2,3,4,5,6\n", "row 3 has 6 fields"),
    (HEADER + "1,2,3,4,5,6,7\n1,2,abc,4,5,6,7\n", "row 3, column Z: 'abc' is not a number"),
    (HEADER + "1,2,3,4,5,nan,7\n", "row 2, column uR: 'nan' is not a finite"),
    (HEADER + "1,2,3,4,5,,7\n", "row 2: uR, vR: one pixel coordinate is empty"),
])
def test_bad_csv_names_file_row_and_column(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(DataFileError, match=match) as info:
        read_points_csv(path)
    assert str(path) in str(info.value)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(DataFileError, match="file not found"):
        read_points_csv(tmp_path / "nope.csv")
    path = tmp_path / "bin.csv"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(DataFileError, match="cannot be read"):
        read_points_csv(path)


def test_extra_columns_are_ignored(tmp_path):
    path = write(tmp_path, "id,X,Y,Z,uL,vL,uR,vR\nA,1,2,3,4,5,6,7\n")
    pts = read_points_csv(path)
    assert pts.world.tolist() == [[1, 2, 3]]


def test_bad_json(tmp_path):
    path = write(tmp_path, "{not json", "c.json")
    with pytest.raises(DataFileError, match="not valid JSON"):
        read_cameras_json(path)
    path = write(tmp_path, '{"cameras": {"left": {"R": [[1]]}}}', "d.json")
    with pytest.raises(DataFileError, match="camera 'left' is malformed"):
        read_cameras_json(path)


def test_errors_are_value_errors():
    assert issubclass(DataFileError, StereocalError) and issubclass(StereocalError, ValueError)


def test_json_has_no_nan(tmp_path):
    from stereocal.io import read_json, write_json

    write_json(tmp_path / "x.json", {"a": float("nan"), "b": [1.0, float("inf")]})
    assert read_json(tmp_path / "x.json") == {"a": None, "b": [1.0, None]}


def test_an_outlier_is_not_taken_for_duplicates():
    from stereocal.validation import check_duplicates

    pts = np.column_stack([np.arange(20.0), np.arange(20.0) ** 2, np.ones(20)])
    pts[3, 0] = 1e300
    check_duplicates(pts, "world")  # no error: the other points are distinct


def test_replacing_writes_whole_files_or_nothing(tmp_path):
    from stereocal.io import replacing, write_table
    path = tmp_path / "t.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError):
        with replacing(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("the writer fails")
    assert path.read_text() == "old\n" and list(tmp_path.iterdir()) == [path]  # old file kept, no temporary left
    write_table(pd.DataFrame({"a": [1.0]}), "t", folder=tmp_path)
    assert path.read_text() == "a\n1.00000\n" and list(tmp_path.iterdir()) == [path]
