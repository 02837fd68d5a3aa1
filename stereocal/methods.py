"""One interface for every calibration method of the study.

A *camera model* is anything with a 3x4 projection matrix ``M`` and a method
``correct(pixels)`` that maps observed pixels to the ideal pinhole pixels of that
``M`` (identity for the linear model, the polynomial of eq. 7 for the paper's
method, lens undistortion for Tsai, OpenCV and the true cameras), plus
``to_dict()`` for JSON. A :class:`StereoModel` pairs two of them and reconstructs
3-D points by correcting both images and triangulating (eq. 9).

Methods are fitted by name with :func:`fit_method`:

=============  ================================================================
``linear``     DLT on all calibration points (eq. 5), no correction
``paper``      the paper's polynomial correction (Section 4), see :mod:`.correction`
``improved``   the same, with central points and orders (up to 6) chosen by cross-validation
``tsai``       Tsai's two-step calibration with kappa1, see :mod:`.baselines`
``tsai_full``  the same followed by a full refinement of all parameters
``opencv``     ``cv2.calibrateCamera``, full Brown-Conrady model
``opencv_k1``  ``cv2.calibrateCamera`` with k1 only (a Tsai-like reference)
``oracle``     the true cameras (synthetic data only): the noise floor
=============  ================================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from .camera import Camera
from .errors import InputError
from .linear import fit_dlt
from .points import StereoPoints
from .triangulation import triangulate

__all__ = ["CameraModel", "LinearCamera", "StereoModel", "fit_method", "METHOD_NAMES",
           "per_camera_method"]


class CameraModel(Protocol):
    M: np.ndarray

    def correct(self, pixels) -> np.ndarray: ...

    def to_dict(self) -> dict: ...


@dataclass(frozen=True, eq=False)
class LinearCamera:
    """The linear model: ``M`` from the DLT, observed pixels taken as ideal."""

    M: np.ndarray

    def correct(self, pixels) -> np.ndarray:
        return np.asarray(pixels, dtype=float)

    def to_dict(self) -> dict:
        return {"M": np.asarray(self.M).tolist()}


def fit_linear_camera(world, image, *, image_size=None, dlt: str = "normalized") -> LinearCamera:
    """DLT on all points (eq. 5)."""
    return LinearCamera(fit_dlt(world, image, method=dlt))


@dataclass(frozen=True, eq=False)
class StereoModel:
    """A calibrated stereo pair: two camera models and how they were obtained."""

    name: str
    left: Any
    right: Any
    info: dict = field(default_factory=dict)

    def reconstruct(self, uv_left, uv_right) -> np.ndarray:
        """3-D points from pixels of both cameras: correct each image, then eq. (9)."""
        return triangulate(self.left.M, self.right.M,
                           self.left.correct(uv_left), self.right.correct(uv_right))

    def reconstruct_points(self, points: StereoPoints) -> np.ndarray:
        return self.reconstruct(points.left, points.right)

    def to_dict(self) -> dict:
        return {"left": self.left.to_dict(), "right": self.right.to_dict(), **self.info}


def per_camera_method(fit_camera: Callable) -> Callable:
    """Turn a per-camera fitter ``(world, image, image_size=..., **opts)`` into a stereo one."""

    def fit(calibration: StereoPoints, *, image_size, **options):
        left = fit_camera(calibration.world, calibration.left, image_size=image_size, **options)
        right = fit_camera(calibration.world, calibration.right, image_size=image_size, **options)
        return left, right, {}

    fit.__doc__ = fit_camera.__doc__
    return fit


#: The improved variant of notebook 07: the paper's method with the number of
#: central points and the orders (up to 6) both chosen by cross-validation.
IMPROVED_DEFAULTS = {"orders": "cv", "n_central": "cv", "candidate_orders": (4, 5, 6),
                     "candidate_n_central": (21, 50, 100, 200)}


def _improved(fit_paper_stereo: Callable) -> Callable:
    def fit(calibration, *, image_size, **options):
        return fit_paper_stereo(calibration, image_size=image_size, **{**IMPROVED_DEFAULTS, **options})

    return fit


def _registry() -> dict[str, Callable]:
    from . import baselines, correction  # imported lazily: they import this module

    return {
        "linear": per_camera_method(fit_linear_camera),
        "paper": correction.fit_paper_stereo,
        "improved": _improved(correction.fit_paper_stereo),
        "tsai": per_camera_method(baselines.fit_tsai_camera),
        "tsai_full": per_camera_method(lambda w, i, **kw: baselines.fit_tsai_camera(w, i, refine="full", **kw)),
        "opencv": per_camera_method(baselines.fit_opencv_camera),
        "opencv_k1": per_camera_method(lambda w, i, **kw: baselines.fit_opencv_camera(w, i, model="k1", **kw)),
    }


METHOD_NAMES = ("linear", "paper", "improved", "tsai", "tsai_full", "opencv", "opencv_k1", "oracle")


def fit_method(name: str, calibration: StereoPoints, *, image_size, truth=None, **options) -> StereoModel:
    """Fit the named method on calibration points.

    Parameters
    ----------
    name : str
        One of :data:`METHOD_NAMES`.
    calibration : StereoPoints
        World points and their pixels in both cameras.
    image_size : (int, int)
        Width and height in pixels.
    truth : (Camera, Camera), optional
        The true cameras; required by ``"oracle"`` and ignored by the others.
    **options
        Passed to the method's fitter.
    """
    if name == "oracle":
        if truth is None or not all(isinstance(c, Camera) for c in truth):
            raise InputError("truth: the oracle needs the true (left, right) cameras")
        return StereoModel("oracle", truth[0], truth[1])
    fitters = _registry()
    if name not in fitters:
        raise InputError(f"method: unknown method {name!r}; choose from {', '.join(METHOD_NAMES)}")
    left, right, info = fitters[name](calibration, image_size=image_size, **options)
    return StereoModel(name, left, right, info)
