import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings

from stereocal.errors import DegenerateConfigurationError, InputError
from stereocal.linear import normalize_projection
from stereocal.triangulation import triangulate

from conftest import random_camera, seeds, world_cloud


@pytest.mark.parametrize("method", ["homogeneous", "inhomogeneous"])
def test_exact_at_zero_noise(pinhole_data, method):
    d = pinhole_data
    X = triangulate(d.left.P, d.right.P, d.calibration.left, d.calibration.right, method=method)
    w = d.calibration.world
    assert np.abs(X - w).max() / np.abs(w).max() < 1e-9


def test_agrees_with_opencv_on_noisy_points(default_data):
    d = default_data
    Ml, Mr = 2.5 * d.left.P, -0.1 * d.right.P  # arbitrary scales: ours normalises
    ours = triangulate(Ml, Mr, d.calibration.left, d.calibration.right)
    ref = cv2.triangulatePoints(normalize_projection(Ml), normalize_projection(Mr),
                                d.calibration.left.T, d.calibration.right.T)
    ref = (ref[:3] / ref[3]).T
    assert np.abs(ours - ref).max() < 1e-8


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_random_stereo_pairs(seed):
    rng = np.random.default_rng(seed)
    a, b = random_camera(rng), random_camera(rng)
    world = world_cloud(rng, a, 40)
    assume(np.linalg.norm(a.center - b.center) > 50)  # a usable baseline
    X = triangulate(a.P, b.P, a.project(world, distort=False), b.project(world, distort=False))
    assert np.abs(X - world).max() / np.abs(world).max() < 1e-7


def test_mismatched_inputs_are_refused(default_data):
    d = default_data
    with pytest.raises(InputError, match="same number of rows"):
        triangulate(d.left.P, d.right.P, d.calibration.left[:5], d.calibration.right[:6])
    with pytest.raises(InputError, match=r"M_right: expected shape \(3, 4\)"):
        triangulate(d.left.P, d.right.P[:, :3], d.calibration.left, d.calibration.right)


def test_coincident_cameras_are_refused(default_data):
    d = default_data
    with pytest.raises(DegenerateConfigurationError, match="same ray"):
        triangulate(d.left.P, d.left.P, d.calibration.left, d.calibration.left)
