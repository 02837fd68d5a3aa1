"""Reference calibrations the paper's method is compared with: Tsai (1987) and OpenCV.

The paper claims (Section 4) to match or beat "the first-order two-step model"
of its ref. [11], Tsai's calibration with one radial distortion coefficient.
This package implements that baseline (:mod:`.tsai`) from Tsai's paper, and wraps
``cv2.calibrateCamera`` (:mod:`.opencv`) as the modern reference with the full Brown-Conrady
lens of :mod:`stereocal.camera` (or OpenCV's tilted-sensor model).

Both fitters return a camera model in the interface of :mod:`stereocal.methods`:
a 3x4 projection matrix ``M`` of the ideal pinhole camera, ``correct(pixels)``
mapping observed (distorted) pixels to ideal ones, and ``to_dict()``, whose
output ``from_dict`` turns back into the camera.

Tsai's model (Tsai 1987), in his notation and units:

* world to camera, ``[xc, yc, zc] = R [Xw, Yw, Zw] + T`` (the paper's eq. 1);
* ideal sensor coordinates ``Xu = f xc / zc``, ``Yu = f yc / zc`` (eq. 2);
* first-order radial distortion, written from the *distorted* side:
  ``Xu = Xd (1 + kappa1 r^2)``, ``Yu = Yd (1 + kappa1 r^2)``, ``r^2 = Xd^2 + Yd^2``;
* pixels ``u = sx Xd / dx + cx``, ``v = Yd / dy + cy`` (eq. 3 with the horizontal
  scale factor ``sx``).

Sensor units are those of the pixel pitch ``(dx, dy)``; with the default pitch of
one pixel, ``f`` is in pixels and ``kappa1`` in pixel^-2. Note that ``kappa1 > 0``
is barrel distortion, the opposite sign of OpenCV's ``k1``.
"""

from .opencv import (OPENCV_MODELS, OPENCV_STARTS, OpenCVCamera, calibrate_camera_call, fit_opencv_camera,
                     opencv_guesses)
from .tsai import MIN_TSAI_POINTS, TSAI_REFINEMENTS, TsaiCamera, fit_tsai_camera

__all__ = ["TsaiCamera", "fit_tsai_camera", "OpenCVCamera", "fit_opencv_camera", "opencv_guesses",
           "calibrate_camera_call",
           "TSAI_REFINEMENTS", "OPENCV_MODELS", "OPENCV_STARTS", "MIN_TSAI_POINTS"]
