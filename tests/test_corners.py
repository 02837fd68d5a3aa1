"""Checkerboard corners of the bailus shoot1 stereo pair: the committed corners.csv and the extractor."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from stereocal.corners import CORNER_COLUMNS, extract_corners, write_corners_csv
from stereocal.errors import DataFileError, InputError
from stereocal.io import read_table_csv

FOLDER = Path(__file__).resolve().parent.parent / "data" / "real" / "bailus_shoot1"
IMAGES = (FOLDER / "left.jpg", FOLDER / "right.jpg")
LABELLED = FOLDER / "points.csv"
SIZE = 3000  # both images are 3000 x 3000 px
SQUARE = 20.0
CROP = (900, 700, 2300, 2000)  # the central part of both walls, with all 18 central labelled points


def read_rows(path) -> np.ndarray:
    cols = read_table_csv(path, CORNER_COLUMNS)
    return np.column_stack([cols[c] for c in CORNER_COLUMNS])


def by_world(rows: np.ndarray) -> dict[tuple, np.ndarray]:
    return {tuple(r[:3]): np.array(r[3:]) for r in rows.tolist()}


def inside(rows: np.ndarray, window) -> np.ndarray:
    """Rows whose pixels lie inside the window ``(u0, v0, u1, v1)`` in both images."""
    u0, v0, u1, v1 = window
    u, v = rows[:, [3, 5]], rows[:, [4, 6]]
    return ((u >= u0) & (u < u1) & (v >= v0) & (v < v1)).all(axis=1)


@pytest.fixture(scope="module")
def committed() -> np.ndarray:
    return read_rows(FOLDER / "corners.csv")


@pytest.fixture(scope="module")
def rerun() -> np.ndarray:
    return extract_corners(*IMAGES, LABELLED)


# --- the committed corners.csv -------------------------------------------------------------------------------

def test_header_and_count(committed):
    assert (FOLDER / "corners.csv").read_text().splitlines()[0] == ",".join(CORNER_COLUMNS)
    assert len(committed) >= 200
    fold = (committed[:, 0] == 0) & (committed[:, 2] == 0)
    assert (committed[:, 2] == 0).sum() - fold.sum() >= 80 and (committed[:, 0] == 0).sum() - fold.sum() >= 80


def test_every_labelled_point_is_extracted_within_2_px(committed):
    labelled, corners = read_rows(LABELLED), by_world(committed)
    assert all(tuple(w) in corners for w in labelled[:, :3].tolist())
    found = np.array([corners[tuple(w)] for w in labelled[:, :3].tolist()])
    distance = np.linalg.norm((found - labelled[:, 3:]).reshape(-1, 2, 2), axis=2)  # (26, left/right)
    assert distance.shape == (26, 2) and distance.max() < 2.0


def test_world_points_are_distinct(committed):
    assert len(np.unique(committed[:, :3], axis=0)) == len(committed)


def test_world_points_form_two_regular_grids(committed):
    X, Y, Z = committed[:, :3].T
    assert np.all((X == 0) | (Z == 0)), "every point lies on the plane X = 0 or Z = 0, exactly"
    steps = committed[:, :3] / SQUARE
    assert np.abs(steps - np.round(steps)).max() < 1e-9
    assert X.min() >= 0 and Z.min() >= 0, "both boards lie on the positive side of the fold"


def test_rows_are_sorted_by_plane_then_world(committed):
    keys = [(z != 0, x, y, z) for x, y, z in committed[:, :3].tolist()]
    assert keys == sorted(keys)


def test_pixels_inside_the_images(committed):
    assert committed[:, 3:].min() >= 0 and committed[:, 3:].max() <= SIZE


def test_epipolar_geometry_has_no_outlier(committed):
    # a pinhole F leaves a few px of lens distortion; a corner misassigned by a square is ~100 px off
    F, _ = cv2.findFundamentalMat(committed[:, 3:5], committed[:, 5:7], cv2.FM_8POINT)
    left, right = (np.column_stack([committed[:, c], np.ones(len(committed))]) for c in ((3, 4), (5, 6)))
    lines = left @ F.T
    distance = np.abs((lines * right).sum(axis=1)) / np.hypot(lines[:, 0], lines[:, 1])
    assert np.median(distance) < 1.0 and distance.max() < 5.0


@pytest.mark.parametrize("cols", [(3, 4), (5, 6)], ids=["left", "right"])
def test_one_camera_with_radial_distortion_fits_every_corner(committed, cols):
    world = committed[:, :3].astype(np.float32)
    pixels = (committed[:, cols] - 0.5).astype(np.float32)  # OpenCV puts pixel centres at integers
    K = np.array([[1500.0, 0, SIZE / 2], [0, 1500.0, SIZE / 2], [0, 0, 1]])
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera([world], [pixels], (SIZE, SIZE), K, None,
                                                     flags=cv2.CALIB_USE_INTRINSIC_GUESS)
    projected, _ = cv2.projectPoints(world, rvecs[0], tvecs[0], K, dist)
    residual = np.linalg.norm(projected.reshape(-1, 2) - pixels, axis=1)
    assert rms < 1.0 and residual.max() < 3.0


# --- the extraction ------------------------------------------------------------------------------------------

def test_rerun_reproduces_the_committed_corners(committed, rerun):
    assert [tuple(r) for r in rerun[:, :3].tolist()] == [tuple(r) for r in committed[:, :3].tolist()]
    assert np.abs(rerun[:, 3:] - committed[:, 3:]).max() < 0.01


def test_crop_reproduces_the_corners_it_covers(committed):
    cropped = extract_corners(*IMAGES, LABELLED, crop=CROP)
    covered, got = by_world(committed[inside(committed, CROP)]), by_world(cropped)
    assert (cropped[:, 2] == 0).sum() >= 30 and (cropped[:, 0] == 0).sum() >= 30
    assert set(got) <= set(covered)
    assert max(np.abs(got[w] - covered[w]).max() for w in got) < 0.01
    # only corners near the crop edge (half a square, about 60 px) may be missed
    edge = (CROP[0] + 60, CROP[1] + 60, CROP[2] - 60, CROP[3] - 60)
    missed = np.array([[*w, *covered[w]] for w in set(covered) - set(got)]).reshape(-1, 7)
    assert not inside(missed, edge).any()


def test_written_file_is_byte_stable(tmp_path, committed):
    write_corners_csv(tmp_path / "a.csv", committed)
    write_corners_csv(tmp_path / "b.csv", committed.copy())
    text = (tmp_path / "a.csv").read_text()
    assert text == (tmp_path / "b.csv").read_text() == (FOLDER / "corners.csv").read_text()
    write_corners_csv(tmp_path / "c.csv", [[-1e-5, 0.0, -0.0, 1.23456, -2.5, 0.00006, 3000.0]])
    assert (tmp_path / "c.csv").read_text().splitlines()[1] == "0.0000,0.0000,0.0000,1.2346,-2.5000,0.0001,3000.0000"


# --- bad input -----------------------------------------------------------------------------------------------

def test_missing_image_is_a_data_file_error(tmp_path):
    with pytest.raises(DataFileError, match="image file not found") as info:
        extract_corners(tmp_path / "nope.jpg", IMAGES[1], LABELLED)
    assert "nope.jpg" in str(info.value)


def test_unreadable_image_is_a_data_file_error(tmp_path):
    path = tmp_path / "left.jpg"
    path.write_bytes(b"\xff\xd8 this is not a JPEG")
    with pytest.raises(DataFileError, match="cannot be decoded as an image") as info:
        extract_corners(path, IMAGES[1], LABELLED)
    assert str(path) in str(info.value)


def test_bad_labelled_csv_is_a_data_file_error(tmp_path):
    path = tmp_path / "points.csv"
    path.write_text("X,Y,Z,uL,vL,uR\n140,20,0,655,759.5,391.5\n")
    with pytest.raises(DataFileError, match="lacks column.*vR"):
        extract_corners(*IMAGES, path)
    path.write_text(LABELLED.read_text().replace("140,20,0,", "140,20,10,", 1))
    with pytest.raises(DataFileError, match=r"row 2: world point \[140.0, 20.0, 10.0\] is not a corner"):
        extract_corners(*IMAGES, path)


@pytest.mark.parametrize("old, new", [("60,-20,0,", "80,-20,0,"), ("60,-20,0,", "80,0,0,")],
                         ids=["one square along X", "one square diagonally"])
def test_label_on_the_wrong_corner_is_refused(tmp_path, old, new):
    # a label one square off must not seed a grid shifted by a square
    path = tmp_path / "points.csv"
    path.write_text(LABELLED.read_text().replace(old, new, 1))
    with pytest.raises(DataFileError, match=r"labelled point \[80.0, (-20|0).0, 0.0\] \(row 6\)"):
        extract_corners(*IMAGES, path)


def test_bad_crop_is_an_input_error():
    with pytest.raises(InputError, match="u0 < u1"):
        extract_corners(*IMAGES, LABELLED, crop=(2000, 700, 1000, 2000))
    with pytest.raises(InputError, match="no plane has four labelled points"):
        extract_corners(*IMAGES, LABELLED, crop=(0, 0, 500, 500))
