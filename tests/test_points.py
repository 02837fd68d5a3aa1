import numpy as np
import pytest

from stereocal.errors import InputError
from stereocal.io import read_points_csv, write_points_csv
from stereocal.points import MultiViewPoints, default_camera_names


def sample(n=8, cameras=3):
    rng = np.random.default_rng(0)
    pixels = [rng.uniform(0, 100, (n, 2)) for _ in range(cameras)]
    pixels[1][2] = np.nan
    return MultiViewPoints(rng.uniform(0, 10, (n, 3)), *pixels)


def test_names_and_views():
    assert default_camera_names(1) == ("",) and default_camera_names(2) == ("L", "R")
    assert default_camera_names(3) == ("1", "2", "3")
    pts = sample()
    assert pts.n_cameras == 3 and len(pts) == 8 and not pts.complete
    assert pts.seen.sum(axis=1).tolist() == [8, 7, 8]
    world, uv = pts.view(1)
    assert len(world) == 7 and np.isfinite(uv).all()
    assert pts.columns() == ["X", "Y", "Z", "u1", "v1", "u2", "v2", "u3", "v3"]
    pair = pts.cameras([2, 1])
    assert pair.names == ("3", "2") and np.array_equal(pair.left, pts.pixels[2])
    sub = pts.subset([0, 2])
    assert len(sub) == 2 and np.isnan(sub.pixels[1][1]).all() and sub.names == pts.names


def test_csv_round_trip_keeps_unseen_points(tmp_path):
    pts = sample()
    path = tmp_path / "p.csv"
    write_points_csv(path, pts)
    assert path.read_text().splitlines()[3].split(",")[5:7] == ["", ""]
    back = read_points_csv(path)
    assert back.names == pts.names
    for a, b in zip(back.pixels, pts.pixels):
        np.testing.assert_allclose(a, b, atol=1e-6)
        assert np.array_equal(np.isnan(a), np.isnan(b))


@pytest.mark.parametrize("change, message", [
    (lambda w, p: (w, [p[0][:, :1]]), r"shape \(N, 2\)"),
    (lambda w, p: (w, [p[0][:-1]]), "world has 8, camera 1 has 7"),
    (lambda w, p: (w, [np.where(np.arange(16).reshape(8, 2) == 3, np.nan, p[0])]), "one pixel coordinate"),
    (lambda w, p: (w, [np.where(np.arange(16).reshape(8, 2) == 3, np.inf, p[0])]), "infinite"),
    (lambda w, p: (np.where(np.arange(24).reshape(8, 3) == 4, np.nan, w), p), "NaN or infinite"),
    (lambda w, p: (w, []), "at least one camera"),
])
def test_bad_point_sets_are_refused(change, message):
    rng = np.random.default_rng(1)
    world, pixels = change(rng.uniform(0, 10, (8, 3)), [rng.uniform(0, 100, (8, 2))])
    with pytest.raises(InputError, match=message):
        MultiViewPoints(world, *pixels)


def test_names_must_match_the_cameras():
    with pytest.raises(InputError, match="2 distinct camera names"):
        MultiViewPoints(np.zeros((3, 3)), np.zeros((3, 2)), np.zeros((3, 2)), names=("a", "a"))
    with pytest.raises(InputError, match="single camera"):
        MultiViewPoints(np.zeros((3, 3)), np.zeros((3, 2))).right
