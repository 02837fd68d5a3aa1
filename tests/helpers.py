"""Test helpers shared by several test files: random but valid cameras and scenes, and the command line run
in-process (its exit code and streams, a small calibrated point file)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stereocal.camera import Camera, Distortion, Intrinsics, rotation_from_axis_angle
from stereocal.cli import main
from stereocal.io import read_points_csv, write_points_csv
from stereocal.scene import write_scenario

#: The image size of the study's synthetic rig, as command-line arguments.
SIZE = ["--image-size", "3026", "2166"]


def random_camera(rng: np.random.Generator, *, distortion_scale: float = 1.0) -> Camera:
    """A camera looking at the origin from about 500 units, with a random lens."""
    f = rng.uniform(800, 4000)
    intr = Intrinsics(f * rng.uniform(0.9, 1.1), f, rng.uniform(600, 1000), rng.uniform(400, 700))
    R = rotation_from_axis_angle(rng.normal(size=3) * 0.5)
    t = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(400, 600)])
    dist = Distortion(k1=rng.uniform(-0.3, 0.1), k2=rng.uniform(-0.05, 0.1), p1=rng.uniform(-1e-3, 1e-3),
                      p2=rng.uniform(-1e-3, 1e-3), k3=rng.uniform(-0.01, 0.01)).scaled(distortion_scale)
    return Camera(intr, R, t, dist, (1600, 1200))


def world_cloud(rng: np.random.Generator, camera: Camera, n: int = 60) -> np.ndarray:
    """Random 3-D points in a box in front of ``camera`` (general position)."""
    cam = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.25, 0.25, n), np.ones(n)])
    cam *= rng.uniform(400, 700, n)[:, None]
    return (cam - camera.t) @ camera.R




def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def cameras(draw, *, distortion_scale: float = 1.0) -> Camera:
    """A Hypothesis strategy: a camera about 500 units from the origin with a random lens.

    Every parameter is drawn by Hypothesis (so a failing example shrinks to a
    simple camera), in the ranges of :func:`random_camera`.
    """
    f = draw(_floats(800, 4000))
    intr = Intrinsics(f * draw(_floats(0.9, 1.1)), f, draw(_floats(600, 1000)), draw(_floats(400, 700)))
    R = rotation_from_axis_angle([draw(_floats(-1.0, 1.0)) for _ in range(3)])
    t = np.array([draw(_floats(-20, 20)), draw(_floats(-20, 20)), draw(_floats(400, 600))])
    dist = Distortion(k1=draw(_floats(-0.3, 0.1)), k2=draw(_floats(-0.05, 0.1)), p1=draw(_floats(-1e-3, 1e-3)),
                      p2=draw(_floats(-1e-3, 1e-3)), k3=draw(_floats(-0.01, 0.01))).scaled(distortion_scale)
    return Camera(intr, R, t, dist, (1600, 1200))


@st.composite
def camera_and_points(draw, *, n: int = 40, distortion_scale: float = 1.0) -> tuple[Camera, np.ndarray]:
    """A camera (:func:`cameras`) and ``n`` world points in general position in a box in front of it,
    all drawn by Hypothesis (degenerate clouds, nearly coplanar or with points closer than 1 unit,
    are rejected: no calibration can use them)."""
    camera = draw(cameras(distortion_scale=distortion_scale))
    unit = draw(arrays(np.float64, (n, 3), elements=st.floats(0.0, 1.0, allow_nan=False), fill=st.nothing()))
    cam = np.column_stack([0.6 * unit[:, 0] - 0.3, 0.5 * unit[:, 1] - 0.25, np.ones(n)]) * (400 + 300 * unit[:, 2:])
    world = (cam - camera.t) @ camera.R
    spread = np.linalg.svd(world - world.mean(axis=0), compute_uv=False)
    gaps = np.linalg.norm(world[:, None] - world[None], axis=2) + np.eye(n) * 1e9
    assume(spread[-1] > 0.05 * spread[0] and gaps.min() > 1.0)
    return camera, world


def run(args, capsys):
    """``stereocal`` with ``args`` (any objects, as text): its exit code, stdout and stderr."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, expected_code=2, match=None):
    """A refusal as the command line must give it: the exit code, one line on stderr, no traceback."""
    assert code == expected_code, err
    assert err.count("\n") == 1 and err.startswith("stereocal: error: ") and "Traceback" not in err, err
    if match:
        assert match in err, err


def calibrated_files(folder, data, *, every: int, methods: str, extra=(), observed=None) -> dict:
    """``data`` written to ``folder``, every ``every``-th calibration point as ``small.csv``, its calibration by
    ``methods`` (paper at orders 3/2, 3/3, one fold draw, ``extra`` arguments) as ``cal.json``, and ``observed``
    (a :class:`~stereocal.points.MultiViewPoints`, by default the first 40 calibration points) as ``obs.csv``."""
    write_scenario(data, folder)
    pts = read_points_csv(folder / "scenario_calibration.csv")
    small, cal, obs = folder / "small.csv", folder / "cal.json", folder / "obs.csv"
    write_points_csv(small, pts.subset(np.arange(0, len(pts), every)))
    assert main(["calibrate", str(small), *SIZE, "--methods", methods, "--orders", "3", "2", "3", "3", *extra,
                 "--repeats", "1", "--json", str(cal)]) == 0
    left, right = (pts.left[:40], pts.right[:40]) if observed is None else (observed.left, observed.right)
    obs.write_text("id,uL,vL,uR,vR\n" + "".join(f"p{i},{a},{b},{c},{d}\n" for i, (a, b, c, d) in
                                               enumerate(np.column_stack([left, right]))))
    return {"folder": folder, "small": small, "cal": cal, "obs": obs, "points": pts}

