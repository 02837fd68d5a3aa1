import numpy as np

from stereocal.linear import decompose_projection
from stereocal.scene import (PAPER_INTRINSICS_LEFT, PAPER_M_LEFT, PAPER_M_RIGHT, Scenario, cube_points,
                             generate, paper_rig)


def test_rig_follows_the_printed_values():
    left, right = paper_rig()
    assert left.intrinsics == PAPER_INTRINSICS_LEFT
    for cam, M in ((left, PAPER_M_LEFT), (right, PAPER_M_RIGHT)):
        # viewing direction = printed third row, working distance = printed m34
        assert np.allclose(cam.R[2], M[2, :3] / np.linalg.norm(M[2, :3]), atol=1e-12)
        assert abs(cam.t[2] - M[2, 3] / np.linalg.norm(M[2, :3])) < 1e-9
        assert 420 < np.linalg.norm(cam.center) < 440
        # the decomposition of our P gives back the printed intrinsics exactly
        d = decompose_projection(cam.M)
        assert np.allclose([d.fx, d.fy, d.cx, d.cy],
                           [cam.intrinsics.fx, cam.intrinsics.fy, cam.intrinsics.cx, cam.intrinsics.cy])


def test_cube_points_are_on_three_faces_without_duplicates():
    pts, normals = cube_points(100.0, 10.0)
    assert len(pts) == 3 * 11 * 11 - 3 * 11 + 1
    assert np.all((pts == 0).any(axis=1))
    assert len(np.unique(pts, axis=0)) == len(pts)
    assert np.allclose(np.abs(normals).sum(axis=1), 1)


def test_generated_points_are_visible_and_seeded():
    a, b = generate(Scenario()), generate(Scenario())
    assert np.array_equal(a.calibration.left, b.calibration.left)
    c = generate(Scenario(seed=1))
    assert not np.array_equal(a.calibration.left, c.calibration.left)
    for cam, uv in ((a.left, a.calibration.left), (a.right, a.calibration.right)):
        w, h = cam.image_size
        assert np.all((uv >= 0) & (uv <= [w - 1, h - 1]))
        assert np.all(cam.depth(a.calibration.world) > 0)
    assert len(a.test) == 21
    # test points interleave the calibration grid: none is a calibration point
    d = np.linalg.norm(a.test.world[:, None] - a.calibration.world[None], axis=2)
    assert d.min() > 1.0


def test_noise_has_the_requested_sigma():
    d = generate(Scenario(noise_sigma=0.5))
    resid = np.vstack([d.calibration.left - d.calibration_true.left,
                       d.calibration.right - d.calibration_true.right])
    assert abs(resid.std() - 0.5) < 0.03
