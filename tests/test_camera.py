import cv2
import numpy as np
import pytest
from hypothesis import given, settings

from stereocal.camera import (Camera, Distortion, Intrinsics, distort_pixels, project,
                              rotation_from_axis_angle, undistort_pixels)
from stereocal.errors import ConvergenceError, InputError, StereocalError

from helpers import camera_and_points


@settings(max_examples=40, deadline=None)
@given(camera_and_points(n=60))
def test_projection_matches_opencv(rig):
    cam, world = rig
    rvec, _ = cv2.Rodrigues(cam.R)
    ref, _ = cv2.projectPoints(world, rvec, cam.t, cam.K, cam.distortion.as_opencv())
    assert np.abs(cam.project(world) - ref[:, 0]).max() < 1e-6


@settings(max_examples=40, deadline=None)
@given(camera_and_points(n=60))
def test_undistortion_matches_opencv_and_round_trips(rig):
    cam, world = rig
    observed = cam.project(world)
    ideal = cam.project(world, distort=False)
    ours = cam.undistort(observed)
    # converged inverse: 1e-9 px of the ideal pixels, and distort(undistort(u)) = u
    assert np.abs(ours - ideal).max() < 1e-9
    assert np.abs(distort_pixels(ours, cam.K, cam.distortion) - observed).max() < 1e-9
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 500, 1e-15)
    ref = cv2.undistortPointsIter(observed.reshape(-1, 1, 2), cam.K, cam.distortion.as_opencv(),
                                  None, cam.K, crit)[:, 0]
    assert np.abs(ours - ref).max() < 1e-6


def test_undistortion_of_the_default_rig_over_the_whole_image(default_data):
    cam = default_data.left
    w, h = cam.image_size
    u, v = np.meshgrid(np.linspace(0, w - 1, 41), np.linspace(0, h - 1, 31))
    pix = np.column_stack([u.ravel(), v.ravel()])
    back = distort_pixels(undistort_pixels(pix, cam.K, cam.distortion), cam.K, cam.distortion)
    assert np.abs(back - pix).max() < 1e-9


def test_projection_matrix_is_K_R_t(default_data):
    cam = default_data.left
    w = default_data.calibration.world
    assert np.allclose(project(cam.M, w), cam.project(w, distort=False), atol=1e-9)
    assert np.isclose(np.linalg.norm(cam.M[2, :3]), 1.0)


def test_rodrigues_matches_opencv():
    rvec = np.array([0.3, -0.2, 0.9])
    assert np.allclose(rotation_from_axis_angle(rvec), cv2.Rodrigues(rvec)[0], atol=1e-14)


def test_camera_dict_round_trip(default_data):
    cam = default_data.right
    back = Camera.from_dict(cam.to_dict())
    assert np.array_equal(back.M, cam.M) and back.distortion == cam.distortion


def test_bad_rotation_is_refused():
    with pytest.raises(InputError, match="R: must be a proper rotation"):
        Camera(Intrinsics(1, 1, 0, 0), -np.eye(3), np.zeros(3))


def test_undistortion_reports_non_convergence():
    # A strongly barrel lens folds over beyond r ~ 0.8: far points have no inverse.
    dist = Distortion(k1=-0.8)
    K = np.array([[1000.0, 0, 500], [0, 1000, 500], [0, 0, 1]])
    with pytest.raises(ConvergenceError, match="did not converge"):
        undistort_pixels([[500 + 5000.0, 500.0]], K, dist)


@pytest.mark.parametrize("bad, match", [
    (np.zeros((4, 3)), r"shape \(N, 2\)"),
    ([[1.0, np.nan]], "NaN"),
    ("abc", "numeric"),
])
def test_bad_pixels_are_refused(bad, match):
    K = np.eye(3)
    with pytest.raises(StereocalError, match=match):
        undistort_pixels(bad, K, Distortion(k1=0.1))
