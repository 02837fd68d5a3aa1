"""A calibrated camera in a peer's model that cannot hold it exactly: fitted over the calibrated volume.

A file format holds one camera model: OpenCV's YAML a zero-skew pinhole with
OpenCV's lens, proPTV's files the Soloff polynomial. A camera of another model
(the paper's polynomial correction, a skewed DLT, Tsai's lens, a Soloff camera
in OpenCV's form) is written in the format's model fitted to the camera's own
projection of a grid over the calibrated box (``world_box``: the bounding box of
the calibration points, which ``calibrate --json`` records), and the largest
pixel deviation between the two on that grid is reported beside it, never
hidden. Both functions return ``(camera, max_deviation_px)``, as
``openptv.openptv_from_model`` does for OpenPTV's model.
"""

from __future__ import annotations

import numpy as np

from .baselines import OpenCVCamera, fit_opencv_camera
from .baselines.soloff import fit_soloff_camera
from .errors import DegenerateConfigurationError, InputError
from .linear import left_handed
from .validation import as_world_box

__all__ = ["box_grid", "box_samples", "max_deviation", "opencv_from_model", "soloff_from_model", "GRID_STEPS"]

#: Grid points per axis over the calibrated box.
GRID_STEPS = 11


def box_grid(world_box, steps: int = GRID_STEPS) -> np.ndarray:
    """``steps^3`` points on a regular grid over the box, corners included."""
    box = as_world_box(world_box)
    axes = [np.linspace(box[0, a], box[1, a], steps) for a in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def box_samples(camera, world_box, image_size=None) -> tuple[np.ndarray, np.ndarray]:
    """The grid points the camera projects (finite, inside the image when its size is known), and their pixels."""
    world = box_grid(world_box)
    with np.errstate(all="ignore"):
        uv = camera.project(world)
    ok = np.isfinite(uv).all(axis=1)
    if image_size is not None and min(image_size) > 0:
        ok &= ((uv >= -0.5) & (uv <= np.asarray(image_size, dtype=float) - 0.5)).all(axis=1)
    if ok.sum() < 30:
        raise DegenerateConfigurationError(f"world_box: only {int(ok.sum())} of the {len(world)} grid points over "
                                           "the calibrated box project into the image; cannot fit another model")
    return world[ok], uv[ok]


def max_deviation(project, world, uv) -> float:
    """The largest pixel distance between ``project(world)`` and ``uv``."""
    with np.errstate(all="ignore"):
        d = np.linalg.norm(project(world) - uv, axis=1)
    return float(np.nanmax(d)) if np.isfinite(d).all() else float("inf")


def opencv_from_model(camera, *, image_size, world_box) -> tuple[OpenCVCamera, float]:
    """OpenCV's full model (``k1, k2, p1, p2, k3``, zero skew) fitted to a camera's projection over the box.

    Raises
    ------
    InputError
        The world frame is left-handed relative to the camera's image: OpenCV's
        ``R`` must be a rotation, and no rotation maps such a frame.
    """
    world, uv = box_samples(camera, world_box, image_size)
    if left_handed(world, uv):
        raise InputError("the world frame is left-handed relative to this camera's image: OpenCV's R must be a "
                         "rotation and no rotation maps it (negate Z of the world points and calibrate again)")
    fitted = fit_opencv_camera(world, uv, image_size=image_size)
    return fitted, max_deviation(fitted.project, world, uv)


def soloff_from_model(camera, *, image_size, world_box):
    """The Soloff polynomial (all 19 terms: the grid determines them) fitted to a camera's projection over the box."""
    world, uv = box_samples(camera, world_box, image_size)
    fitted = fit_soloff_camera(world, uv, image_size=tuple(image_size) if image_size is not None else (0, 0))
    return fitted, max_deviation(fitted.project, world, uv)
