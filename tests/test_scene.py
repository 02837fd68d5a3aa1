import numpy as np
import pytest

from stereocal import audit
from stereocal.errors import InputError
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


def test_audited_rig_is_the_camera_the_printed_rows_imply():
    printed, audited = paper_rig(), paper_rig(reading="audited")
    values = audit.load_paper_values()
    hypothesis = audit.focal_length_hypothesis(values).set_index(["camera", "axis"])
    for cam, M in zip(audited, (PAPER_M_LEFT, PAPER_M_RIGHT)):
        m = cam.M / np.linalg.norm(cam.M[2, :3])
        # rows 2 and 3 of the printed M do not involve m13: the audited camera reproduces their directions
        for row in (1, 2):
            assert np.allclose(m[row, :3] / np.linalg.norm(m[row, :3]), M[row, :3] / np.linalg.norm(M[row, :3]),
                               atol=2e-3)
        # the closed form of the audited M (ref. [9]) gives back the printed principal point
        d = decompose_projection(cam.M, method="closed_form")
        assert abs(d.cx - cam.intrinsics.cx) < 1e-6 and abs(d.cy - cam.intrinsics.cy) < 1e-6
    # the focal lengths are the audit's sqrt(alpha^2 - c^2), and the right camera keeps its orientation
    assert audited[0].intrinsics.fx == pytest.approx(hypothesis.loc[("left", "x"), "sqrt(alpha^2 - c^2)"], abs=1e-3)
    assert np.allclose(audited[1].R, printed[1].R, atol=1e-6)
    assert not np.allclose(audited[0].R, printed[0].R, atol=1e-2)  # the printed m13 rolls the left camera
    with pytest.raises(InputError, match="reading"):
        paper_rig(reading="measured")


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
