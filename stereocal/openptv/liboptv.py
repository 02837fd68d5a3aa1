"""The only door to OpenPTV's library (``optv``, the Python bindings of liboptv): imported on first
use, with its traps handled here once.

Traps of ``optv`` 0.3.2, measured (the numbers are in the package's docstring):

* The defaults are not air: a default ``Calibration`` has a zero glass vector, and every
  projection is then NaN; a default ``ControlParams`` has no wall and ``n2 = 0``, which
  ``image_coordinates`` treats as air but ``point_positions`` turns into NaN rays (its ray tracing
  divides by ``n2``). :func:`control_params` always sets every medium (air is ``n1 = n2 = n3 = 1``
  with one wall of thickness 0) and every camera built here has a non-zero glass vector.
* ``external_calibration`` (liboptv's ``raw_orient``) kills the process with a segmentation fault
  for 6 or more points (4 and 5 work); nothing in this package calls it.
* ``full_calibration`` (liboptv's ``orient()``) on exact data from ``image_coordinates``, started at
  the true camera with ``k1 = -1e-4`` (mm^-2; 1280 x 1024 px of 0.01 mm, cc = 12 mm) and only the
  exterior free, ends 0.063 px RMS and 0.24 mm from the truth (0.63 px and 2.4 mm with
  ``k1 = -1e-3``: it compares a corrected point with a distorted projection); with ``k1`` or every
  lens term free it fails ("Orientation iteration failed") even from the truth. The ``openptv``
  method does not use it.
* ``correct_brown_affine_exact`` (``distorted_to_flat``, and so ``MatchedCoords``) inverts the
  affine step of older liboptv, not 0.3.2's: with ``scx = 1.01, she = 0.02`` it is off by 0.045 mm
  (4.5 px of 0.01 mm). :func:`stereocal.openptv.model.undistort_sensor` is the exact inverse.
* ``point_positions`` through media other than air stops liboptv's refraction iteration at 1e-3
  (world units): on exact data of a water tank it is 4e-4 mm off.
* ``Calibration.from_file`` on a malformed ``.ori`` keeps a NULL pointer, and the next access
  kills the process: files are read by :func:`stereocal.openptv.files.read_openptv`, which
  validates them, and only a validated file ever reaches liboptv.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["OPTV_REQUIREMENT", "require_optv", "optv_available", "calibration", "control_params",
           "metric_image_coordinates", "metric_to_pixel", "point_positions"]

#: What to install for the ``openptv`` method (pinned in environment.txt).
OPTV_REQUIREMENT = "optv==0.3.2"


def require_optv():
    """The ``optv`` modules this package uses, or :class:`InputError` saying what to install.

    Returns
    -------
    types.SimpleNamespace
        ``calibration``, ``parameters``, ``imgcoord``, ``transforms`` and ``orientation``.
    """
    try:
        import optv.calibration
        import optv.imgcoord
        import optv.orientation
        import optv.parameters
        import optv.transforms
    except ImportError:
        raise InputError(f"openptv: needs OpenPTV's library, not installed here: pip install {OPTV_REQUIREMENT}") \
            from None
    from types import SimpleNamespace

    return SimpleNamespace(calibration=optv.calibration, parameters=optv.parameters, imgcoord=optv.imgcoord,
                           transforms=optv.transforms, orientation=optv.orientation)


def optv_available() -> bool:
    """Whether ``optv`` can be imported."""
    try:
        require_optv()
    except InputError:
        return False
    return True


def calibration(camera):
    """An ``optv.calibration.Calibration`` holding the orientation of ``camera`` (an :class:`OpenPTVCamera`)."""
    optv = require_optv()
    return optv.calibration.Calibration(
        pos=np.asarray(camera.position, dtype=float), angs=np.asarray(camera.angles, dtype=float),
        prim_point=np.array([camera.xh, camera.yh, camera.cc]), rad_dist=np.asarray(camera.radial, dtype=float),
        decent=np.asarray(camera.decentering, dtype=float), affine=np.array([camera.scale, camera.shear]),
        glass=np.asarray(camera.glass, dtype=float))


def control_params(image_sizes, pixel_size, media):
    """``optv.parameters.ControlParams`` for cameras of these image sizes, with every medium set.

    Parameters
    ----------
    image_sizes : sequence of (int, int)
        One ``(width, height)`` per camera; liboptv holds one size for all, so they must agree.
    pixel_size : (float, float)
        Sensor pitch in mm (x, y).
    media : Media
        Refractive indices and wall thicknesses (:class:`~stereocal.openptv.model.Media`).
    """
    optv = require_optv()
    sizes = {tuple(int(v) for v in s) for s in image_sizes}
    if len(sizes) != 1:
        raise InputError(f"image_size: OpenPTV holds one image size for all cameras, got {sorted(sizes)}")
    return optv.parameters.ControlParams(
        len(image_sizes), image_size=sizes.pop(), pixel_size=tuple(float(p) for p in pixel_size),
        cam_side_n=float(media.n1), wall_ns=[float(n) for n in media.n2], wall_thicks=[float(d) for d in media.d],
        object_side_n=float(media.n3))


def metric_image_coordinates(cal, cpar, world: np.ndarray) -> np.ndarray:
    """OpenPTV's forward projection, ``optv.imgcoord.image_coordinates``: distorted metric sensor coordinates (mm)."""
    optv = require_optv()
    return optv.imgcoord.image_coordinates(np.ascontiguousarray(world, dtype=float), cal,
                                           cpar.get_multimedia_params())


def metric_to_pixel(cpar, metric: np.ndarray) -> np.ndarray:
    """``optv.transforms.convert_arr_metric_to_pixel``: OpenPTV's pixels of metric sensor coordinates."""
    optv = require_optv()
    return optv.transforms.convert_arr_metric_to_pixel(np.ascontiguousarray(metric, dtype=float), cpar)


def point_positions(flat: np.ndarray, cpar, cals) -> tuple[np.ndarray, np.ndarray]:
    """``optv.orientation.point_positions``: 3-D points of flat (undistorted, unshifted) metric coordinates.

    Parameters
    ----------
    flat : ndarray, shape (N, C, 2)
        Each point's flat image coordinates in each of the C >= 2 cameras (mm).
    cpar : ControlParams
        For the media the rays cross.
    cals : list of Calibration
        The C cameras.

    Returns
    -------
    points : ndarray, shape (N, 3)
    rcm : ndarray, shape (N,)
        liboptv's ray convergence measure (the mean distance between the rays).
    """
    optv = require_optv()
    volume = optv.parameters.VolumeParams()  # read by the single-camera case only, never reached here
    return optv.orientation.point_positions(np.ascontiguousarray(flat, dtype=float), cpar, list(cals), volume)
