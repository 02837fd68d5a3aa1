"""Test helpers shared by several test files: random but valid cameras and scenes."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from stereocal.camera import Camera, Distortion, Intrinsics, rotation_from_axis_angle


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


seeds = st.integers(min_value=0, max_value=2**32 - 1)
