"""Reference calibrations the paper's method is compared with: Tsai (1987), OpenCV and the Soloff polynomial.

The paper claims (Section 4) to match or beat "the first-order two-step model"
of its ref. [11], Tsai's calibration with one radial distortion coefficient.
This package implements that baseline (:mod:`.tsai`) from Tsai's paper, and wraps
``cv2.calibrateCamera`` (:mod:`.opencv`) as the modern reference with the full Brown-Conrady
lens of :mod:`stereocal.camera` (or OpenCV's tilted-sensor model).

Both fitters return a camera model in the interface of :mod:`stereocal.methods`:
a 3x4 projection matrix ``M`` of the ideal pinhole camera, ``correct(pixels)``
mapping observed (distorted) pixels to ideal ones, and ``to_dict()``, whose
output ``from_dict`` turns back into the camera.

Tsai's model, in his notation and units, is given in :mod:`.tsai`. The Soloff
volume polynomial (:mod:`.soloff`), the model of proPTV and of commercial PIV
software, has no pinhole: its ``M`` is only the DLT that starts its
triangulation, and its rig reconstructs points itself (``reconstruct_rig``).
"""

from .opencv import (OPENCV_MODELS, OPENCV_STARTS, OpenCVCamera, calibrate_camera_call, fit_opencv_camera,
                     opencv_guesses)
from .soloff import MIN_SOLOFF_POINTS, SoloffCamera, fit_soloff_camera
from .tsai import MIN_TSAI_POINTS, TSAI_REFINEMENTS, TsaiCamera, fit_tsai_camera

__all__ = ["TsaiCamera", "fit_tsai_camera", "OpenCVCamera", "fit_opencv_camera", "opencv_guesses",
           "calibrate_camera_call",
           "SoloffCamera", "fit_soloff_camera", "MIN_SOLOFF_POINTS",
           "TSAI_REFINEMENTS", "OPENCV_MODELS", "OPENCV_STARTS", "MIN_TSAI_POINTS"]
