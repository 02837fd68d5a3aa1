"""What the Tsai and OpenCV fitters share: input checks, the reprojection RMS, the
Levenberg-Marquardt call, and reading their cameras back from ``to_dict``."""

from __future__ import annotations

import numpy as np
import scipy.optimize

from ..errors import ConvergenceError, DegenerateConfigurationError, InputError
from ..validation import (as_image_size, as_matrix, as_points, check_duplicates, check_not_coplanar,
                          check_numbers, check_same_length)

__all__ = ["check_image_size", "calibration_points", "reprojection_rms", "require_fields", "number_field",
           "string_field", "image_size_field", "check_stored_M", "as_pixel_size", "least_squares", "require_numbers",
           "MAX_FIELD"]


def check_image_size(image_size) -> tuple[int, int]:
    return as_image_size(image_size)


def calibration_points(world, image, *, min_count: int, who: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate a one-view calibration set of non-coplanar 3-D points."""
    world = as_points(world, "world", 3)
    image = as_points(image, "image", 2)
    check_same_length(world=world, image=image)
    if len(world) < min_count:
        raise DegenerateConfigurationError(
            f"world: {who} needs at least {min_count} non-coplanar points, got {len(world)}"
        )
    check_duplicates(world, "world")
    try:
        check_not_coplanar(world, "world")
    except DegenerateConfigurationError as exc:
        raise DegenerateConfigurationError(
            f"{exc}; {who} is implemented for non-coplanar calibration points only"
        ) from None
    return world, image


def reprojection_rms(predicted: np.ndarray, observed: np.ndarray) -> float:
    """``sqrt(sum |predicted - observed|^2 / N)``, the RMS ``cv2.calibrateCamera`` returns."""
    return float(np.sqrt(np.mean(np.sum((predicted - observed) ** 2, axis=1))))


# --------------------------------------------------------------------------------------
# Reading back the output of to_dict
# --------------------------------------------------------------------------------------

def require_fields(d, keys: tuple[str, ...], name: str, what: str) -> None:
    """Raise :class:`InputError` unless ``d`` is a dict holding every key of ``keys``.

    Parameters
    ----------
    d : object
        What should be (part of) the output of a ``to_dict``, possibly read from JSON.
    keys : tuple of str
        The fields ``from_dict`` needs.
    name : str
        The argument or field ``d`` is, for the message.
    what : str
        What ``d`` should describe, for the message.
    """
    if not isinstance(d, dict):
        raise InputError(f"{name}: expected a dict ({what}), got {type(d).__name__}")
    missing = [key for key in keys if key not in d]
    if missing:
        raise InputError(f"{', '.join(missing)}: missing field(s) of {what}")


#: Largest magnitude :func:`number_field` accepts: far beyond any focal length (px or mm), pixel pitch or
#: lens coefficient, and small enough that the projection of a point in any world unit cannot overflow.
MAX_FIELD = 1e100


def require_numbers(d: dict, keys: tuple[str, ...]) -> None:
    """Refuse a boolean or a string among the numbers of the fields ``keys`` (NumPy would read them)."""
    for key in keys:
        check_numbers(d[key], key)


def number_field(d: dict, key: str, *, required: bool = True) -> float:
    """``d[key]`` as a float; an optional field that is absent or ``None`` (JSON's NaN) gives NaN.

    Parameters
    ----------
    d : dict
        The fields.
    key : str
        The field to read.
    required : bool
        Whether a missing or null value is an error.

    Raises
    ------
    InputError
        The field is not a number (or is missing while required).
    """
    value = d.get(key)
    if not required and (value is None or (isinstance(value, float) and np.isnan(value))):
        return float("nan")  # absent, null, or not yet written (an imported camera's unknown RMS)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{key}: expected a number, got {value!r:.40}")
    try:
        value = float(value)
    except OverflowError:
        value = float("inf")
    if not np.isfinite(value) or abs(value) > MAX_FIELD:
        raise InputError(f"{key}: expected a finite number of magnitude below {MAX_FIELD:g}, got {value!r}")
    return value


def string_field(d: dict, key: str, choices: tuple[str, ...], default: str) -> str:
    """``d[key]`` (``default`` if absent), which must be one of ``choices``."""
    value = d.get(key, default)
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{key}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def image_size_field(d: dict) -> tuple[int, int]:
    """``d["image_size"]``: positive ``(width, height)``, or ``(0, 0)`` (unknown) if absent or zero."""
    value = d.get("image_size", (0, 0))
    if isinstance(value, (list, tuple)) and list(value) == [0, 0]:
        return (0, 0)
    return as_image_size(value)


def check_stored_M(d: dict, M: np.ndarray) -> None:
    """Raise :class:`InputError` if ``d`` stores an ``M`` that the rebuilt camera does not reproduce.

    ``M`` is derived from the other fields; a mismatch means they were edited
    or corrupted. The tolerance admits the 12 significant digits of
    :func:`stereocal.io.write_json`.
    """
    if "M" not in d:
        return
    stored = as_matrix(d["M"], "M", (3, 4))
    if not np.allclose(stored, M, rtol=1e-9, atol=1e-9 * np.abs(M).max()):
        raise InputError("M: does not match the projection matrix of the other fields "
                         f"(largest difference {np.abs(stored - M).max():.3g})")


def as_pixel_size(values) -> tuple[float, float]:
    """The pixel pitch ``(dx, dy)``: two positive finite numbers, or :class:`InputError`."""
    pixel_size = tuple(float(p) for p in as_matrix(np.ravel(values), "pixel_size", (2,)))
    if min(pixel_size) <= 0:
        raise InputError(f"pixel_size: must be positive, got {pixel_size}")
    return pixel_size


def least_squares(fun, x0: np.ndarray, what: str, *, jac="2-point", method: str = "lm") -> np.ndarray:
    """Minimise ``|fun(x)|^2`` from ``x0``; the solution, or :class:`ConvergenceError` naming ``what``.

    Parameters
    ----------
    fun : callable
        The residual vector of the parameters.
    x0 : ndarray
        The start.
    what : str
        The problem, for the error message.
    jac : callable or str
        Its Jacobian, or scipy's finite-difference scheme.
    method : {"lm", "trf"}
        ``"lm"`` needs at least as many residuals as parameters; ``"trf"`` does not.
    """
    # MINPACK's Levenberg-Marquardt, as in Tsai's and Willson's implementations;
    # x_scale="jac" copes with kappa1 being ~1e-8 when f is ~1e3.
    result = scipy.optimize.least_squares(fun, x0, jac=jac, method=method, x_scale="jac",
                                          ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=2000)
    if result.status <= 0 or not np.all(np.isfinite(result.x)):
        raise ConvergenceError(f"world/image: {what} did not converge ({result.message})")
    return result.x
