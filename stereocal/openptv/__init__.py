"""OpenPTV's camera model, run by OpenPTV's own code (``optv``, imported on first use), and its files.

* :mod:`.model`: :class:`OpenPTVCamera`, a camera model of :mod:`stereocal.methods` whose
  projection is liboptv's ``image_coordinates`` and whose rigs reconstruct by liboptv's
  ``point_positions``; :class:`Media`, OpenPTV's multimedia parameters (air by default).
* :mod:`.fit`: the ``openptv`` method (:func:`fit_openptv_camera`) and the conversion of another
  method's camera (:func:`openptv_from_model`).
* :mod:`.files`: OpenPTV's ``.ori``/``.addpar`` camera files and ``ptv.par``, read with a
  one-line error naming the file and line, written at full precision.
* :mod:`.liboptv`: the only module that imports ``optv``, with its traps (measured on 0.3.2).

Importing this package does not need ``optv``; fitting and projecting do, and say what to install.
"""

from .files import read_openptv, read_ptv_par, write_openptv, write_ptv_par
from .fit import MIN_OPENPTV_POINTS, STAGES, camera_from_projection, fit_openptv_camera, openptv_from_model
from .liboptv import OPTV_REQUIREMENT, optv_available, require_optv
from .model import AIR, PIXEL_OFFSET, Media, OpenPTVCamera

__all__ = ["OpenPTVCamera", "Media", "AIR", "PIXEL_OFFSET", "fit_openptv_camera", "camera_from_projection",
           "openptv_from_model", "write_openptv", "read_openptv", "write_ptv_par", "read_ptv_par",
           "OPTV_REQUIREMENT", "optv_available", "require_optv", "MIN_OPENPTV_POINTS", "STAGES"]
