"""Held-out evaluation of calibration methods: test sets and cross-validation."""

from __future__ import annotations

import warnings

import numpy as np

from .errors import StereocalError
from .methods import fit_method
from .points import StereoPoints
from .sweep import error_statistics, kfold_indices

__all__ = ["held_out_errors", "held_out_statistics", "summary_statistics", "default_folds",
           "test_set_statistics", "decomposition_table", "rotation_angle_deg"]


def default_folds(n_points: int, *, loo_limit: int = 100) -> int:
    """Leave-one-out (``n_points`` folds) up to ``loo_limit`` points, 10-fold beyond."""
    return n_points if n_points <= loo_limit else 10


def held_out_errors(name: str, points: StereoPoints, *, image_size, folds: int | None = None,
                    seed: int = 0, truth=None, quiet: bool = True, **options) -> np.ndarray:
    """Signed 3-D errors of every point, each reconstructed by calibrations that did not use it.

    ``folds = len(points)`` is leave-one-out; the default is :func:`default_folds`.
    Any order selection inside the method (``orders="cv"``) runs on the training
    points of each fold only (nested cross-validation), so no held-out point
    influences its own reconstruction.
    """
    n = len(points)
    folds = default_folds(n) if folds is None else folds
    errors = np.empty((n, 3))
    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore")
        for held in kfold_indices(n, folds, seed):
            train = np.setdiff1d(np.arange(n), held)
            try:
                model = fit_method(name, points.subset(train), image_size=image_size, truth=truth, **options)
            except StereocalError as exc:
                raise type(exc)(f"{name}: the held-out evaluation ({folds} folds) calibrates on "
                                f"{len(train)} of the {n} points, and that fails: {exc}") from None
            test = points.subset(held)
            errors[held] = model.reconstruct_points(test) - test.world
    return errors


def summary_statistics(errors: np.ndarray) -> dict:
    """Mean, median, RMS and max of the 3-D error distances (world units)."""
    d = np.linalg.norm(errors, axis=1)
    return {"mean": float(d.mean()), "median": float(np.median(d)),
            "rms": float(np.sqrt((d**2).mean())), "max": float(d.max())}


def held_out_statistics(name: str, points: StereoPoints, **kwargs) -> dict:
    """:func:`summary_statistics` of :func:`held_out_errors`."""
    return summary_statistics(held_out_errors(name, points, **kwargs))


def test_set_statistics(model, test: StereoPoints) -> dict:
    """:func:`~stereocal.sweep.error_statistics` of a fitted model on a test set."""
    return error_statistics(model.reconstruct_points(test), test.world)


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of the rotation ``R_a R_b^T`` in degrees (0 when equal)."""
    c = (np.trace(R_a @ R_b.T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def decomposition_table(matrices: dict, truth=None, *, method: str = "rq"):
    """Intrinsics and pose decomposed from each named M, beside the truth if given.

    Rows: ``fx, fy, cx, cy, skew`` (px), ``rotation error (deg)`` and
    ``centre error (mm)`` against ``truth`` (a :class:`~stereocal.camera.Camera`).
    """
    import pandas as pd

    from .linear import decompose_projection

    cols = {}
    if truth is not None:
        i = truth.intrinsics
        cols["truth"] = {"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "skew": 0.0,
                         "rotation error (deg)": 0.0, "centre error (mm)": 0.0}
    for name, M in matrices.items():
        d = decompose_projection(M, method=method)
        row = {"fx": d.fx, "fy": d.fy, "cx": d.cx, "cy": d.cy, "skew": d.skew}
        if truth is not None:
            row["rotation error (deg)"] = rotation_angle_deg(d.R, truth.R)
            row["centre error (mm)"] = float(np.linalg.norm(d.center - truth.center))
        cols[name] = row
    return pd.DataFrame(cols)
