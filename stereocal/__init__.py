"""stereocal: polynomial image-error correction for linear stereo calibration.

A reproduction of Guo, Jiang & Wu (2008), "A New Method of Calibration for
Non-Linear Camera Model", Journal of Huaqiao University (Natural Science) 29(4).
"""

from .errors import (ConvergenceError, DataFileError, DegenerateConfigurationError,
                     IllConditionedError, InputError, StereocalError)

__all__ = ["StereocalError", "InputError", "DegenerateConfigurationError", "IllConditionedError",
           "ConvergenceError", "DataFileError"]

__version__ = "0.1.0"
