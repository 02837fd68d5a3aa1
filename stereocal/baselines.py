"""Reference calibrations the paper's method is compared with: Tsai (1987) and OpenCV.

The paper claims (Section 4) to match or beat "the first-order two-step model"
of its ref. [11], Tsai's calibration with one radial distortion coefficient.
This module implements that baseline from Tsai's paper, and wraps
``cv2.calibrateCamera`` as the modern reference with the full Brown-Conrady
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

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
import scipy.optimize
from scipy.spatial.transform import Rotation

from .camera import Camera, Distortion, Intrinsics, projection_matrix
from .camera import project as project_pinhole
from .errors import (ConvergenceError, DegenerateConfigurationError, IllConditionedError,
                     InputError)
from .linear import decompose_projection, fit_dlt, skew_angle_deg
from .validation import (as_image_size, as_matrix, as_rotation, as_points, check_duplicates, check_not_coplanar,
                         check_same_length)

__all__ = ["TsaiCamera", "fit_tsai_camera", "OpenCVCamera", "fit_opencv_camera",
           "TSAI_REFINEMENTS", "OPENCV_MODELS", "OPENCV_STARTS", "MIN_TSAI_POINTS"]

#: Unknowns of Tsai's radial alignment system (stage 1), hence the fewest points.
MIN_TSAI_POINTS = 7
TSAI_REFINEMENTS = ("standard", "full")
OPENCV_MODELS = ("full", "k1", "tilted")
#: The starts of :func:`fit_opencv_camera`, in the order they are tried.
OPENCV_STARTS = ("dlt_K", "centred_K", "dlt_camera")
#: Condition number of the (column-scaled) stage-1 system above which the fit is refused.
MAX_TSAI_CONDITION = 1e10

# Stricter than OpenCV's default (30 iterations, machine epsilon); 200 iterations and 1e-12 gave
# the same fits on every real and synthetic camera of the study at twice the cost on long lenses.
_CV_CRITERIA_CALIB = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)
_CV_CRITERIA_UNDISTORT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)


# --------------------------------------------------------------------------------------
# Input checks shared by both fitters
# --------------------------------------------------------------------------------------

def _check_image_size(image_size) -> tuple[int, int]:
    return as_image_size(image_size)


def _calibration_points(world, image, *, min_count: int, who: str) -> tuple[np.ndarray, np.ndarray]:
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


def _reprojection_rms(predicted: np.ndarray, observed: np.ndarray) -> float:
    """``sqrt(sum |predicted - observed|^2 / N)``, the RMS ``cv2.calibrateCamera`` returns."""
    return float(np.sqrt(np.mean(np.sum((predicted - observed) ** 2, axis=1))))


# --------------------------------------------------------------------------------------
# Reading back the output of to_dict
# --------------------------------------------------------------------------------------

def _require_fields(d, keys: tuple[str, ...], name: str, what: str) -> None:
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


def _number_field(d: dict, key: str, *, required: bool = True) -> float:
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
    if value is None and not required:
        return float("nan")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{key}: expected a number, got {value!r}")
    return float(value)


def _string_field(d: dict, key: str, choices: tuple[str, ...], default: str) -> str:
    """``d[key]`` (``default`` if absent), which must be one of ``choices``."""
    value = d.get(key, default)
    if value not in choices:
        raise InputError(f"{key}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _image_size_field(d: dict) -> tuple[int, int]:
    """``d["image_size"]``: positive ``(width, height)``, or ``(0, 0)`` (unknown) if absent or zero."""
    value = d.get("image_size", (0, 0))
    if isinstance(value, (list, tuple)) and list(value) == [0, 0]:
        return (0, 0)
    return as_image_size(value)


def _check_stored_M(d: dict, M: np.ndarray) -> None:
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


# --------------------------------------------------------------------------------------
# Tsai (1987)
# --------------------------------------------------------------------------------------

def _undistortion_factor(kappa1: float, Xd: np.ndarray, Yd: np.ndarray) -> np.ndarray:
    """``1 + kappa1 r_d^2``: Tsai's map from distorted to undistorted sensor coordinates."""
    return 1.0 + kappa1 * (Xd * Xd + Yd * Yd)


def _distortion_factor(kappa1: float, Xu: np.ndarray, Yu: np.ndarray, *, tol: float = 1e-15,
                       max_iter: int = 50) -> np.ndarray:
    """The factor ``s = r_d / r_u`` with ``Xd = s Xu``: root of ``s + kappa1 r_u^2 s^3 = 1``.

    Tsai's cubic, written for the ratio so that ``r_u = 0`` needs no special case.
    Newton's method from ``s = 1`` converges monotonically: ``g(s) = s + c s^3 - 1``
    is increasing and convex for ``c = kappa1 r_u^2 > 0`` (the iterates decrease to
    the root) and concave for ``c < 0`` (they increase to it, never passing the
    maximum of ``g``). For ``c < -4/27`` (pincushion, far from the centre) there is
    no root: the point lies outside the image of the lens model.
    """
    c = kappa1 * (Xu * Xu + Yu * Yu)
    if np.any(c < -4.0 / 27.0):
        n = int(np.count_nonzero(c < -4.0 / 27.0))
        raise ConvergenceError(
            f"world: {n} point(s) project outside the region where Tsai's distortion "
            f"(kappa1 = {kappa1:.3e}) can be inverted"
        )
    s = np.ones_like(c)
    for _ in range(max_iter):
        step = (s + c * s**3 - 1.0) / (1.0 + 3.0 * c * s * s)
        s = s - step
        if np.abs(step).max(initial=0.0) <= tol:
            break
    else:
        raise ConvergenceError("world: Tsai's distortion cubic did not converge")
    return s


def _as_pixel_size(values) -> tuple[float, float]:
    """The pixel pitch ``(dx, dy)``: two positive finite numbers, or :class:`InputError`."""
    pixel_size = tuple(float(p) for p in as_matrix(np.ravel(values), "pixel_size", (2,)))
    if min(pixel_size) <= 0:
        raise InputError(f"pixel_size: must be positive, got {pixel_size}")
    return pixel_size


@dataclass(frozen=True, eq=False)
class TsaiCamera:
    """A camera calibrated with Tsai's two-step method (first-order radial distortion).

    Attributes
    ----------
    f : float
        Effective focal length, in the units of ``pixel_size``.
    kappa1 : float
        First-order radial distortion, Tsai's convention
        ``undistorted = distorted * (1 + kappa1 r_d^2)`` in sensor units.
    sx : float
        Horizontal scale factor (1 for square pixels of pitch ``pixel_size``).
    R, T : ndarray, shapes (3, 3) and (3,)
        World to camera, ``Xc = R Xw + T``.
    center : (float, float)
        Principal point and centre of distortion ``(cx, cy)`` in pixels: the
        given one for ``refine="standard"``, the refined one for ``"full"``.
    pixel_size : (float, float)
        Pixel pitch ``(dx, dy)`` in sensor units.
    image_size : (int, int)
        Width and height in pixels.
    refine : str
        How it was fitted: ``"standard"`` or ``"full"`` (see :func:`fit_tsai_camera`).
    rms : float
        Root-mean-square reprojection error on the calibration points, in pixels
        (``nan`` if not fitted).
    """

    f: float
    kappa1: float
    sx: float
    R: np.ndarray
    T: np.ndarray
    center: tuple[float, float]
    pixel_size: tuple[float, float] = (1.0, 1.0)
    image_size: tuple[int, int] = (0, 0)
    refine: str = "standard"
    rms: float = float("nan")

    def __post_init__(self) -> None:
        object.__setattr__(self, "R", as_rotation(self.R))
        object.__setattr__(self, "T", as_matrix(np.ravel(self.T), "T", (3,)))
        object.__setattr__(self, "center", tuple(float(c) for c in as_matrix(self.center, "center", (2,))))
        object.__setattr__(self, "pixel_size", _as_pixel_size(self.pixel_size))
        for name in ("f", "kappa1", "sx"):
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise InputError(f"{name}: must be finite, got {value}")
            object.__setattr__(self, name, value)

    @property
    def K(self) -> np.ndarray:
        """``[[f sx/dx, 0, cx], [0, f/dy, cy], [0, 0, 1]]``."""
        (cx, cy), (dx, dy) = self.center, self.pixel_size
        return np.array([[self.f * self.sx / dx, 0.0, cx], [0.0, self.f / dy, cy], [0.0, 0.0, 1.0]])

    @property
    def M(self) -> np.ndarray:
        """The ideal pinhole projection ``K [R | T]`` (the paper's eq. 4)."""
        return projection_matrix(self.K, self.R, self.T)

    def _to_sensor(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        (cx, cy), (dx, dy) = self.center, self.pixel_size
        return dx * (pixels[:, 0] - cx) / self.sx, dy * (pixels[:, 1] - cy)

    def _to_pixels(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        (cx, cy), (dx, dy) = self.center, self.pixel_size
        return np.column_stack([self.sx * X / dx + cx, Y / dy + cy])

    def correct(self, pixels) -> np.ndarray:
        """Ideal pinhole pixels of observed ones (closed form: ``Xu = Xd (1 + kappa1 r_d^2)``)."""
        pixels = as_points(pixels, "pixels", 2)
        Xd, Yd = self._to_sensor(pixels)
        g = _undistortion_factor(self.kappa1, Xd, Yd)
        return self._to_pixels(Xd * g, Yd * g)

    def project(self, world, *, distort: bool = True) -> np.ndarray:
        """Observed (distorted) pixels of world points, or ideal ones if ``distort=False``.

        Distorting inverts Tsai's model, a cubic in ``r_d`` per point, by a
        vectorised Newton iteration.

        Raises
        ------
        InputError
            A point is not in front of the camera.
        ConvergenceError
            A point lies where the distortion cannot be inverted (``kappa1 < 0``).
        """
        world = as_points(world, "world", 3)
        cam = world @ self.R.T + self.T
        if np.any(cam[:, 2] <= 0):
            raise InputError(f"world: {int(np.count_nonzero(cam[:, 2] <= 0))} point(s) are not "
                             "in front of the camera (zc <= 0)")
        Xu = self.f * cam[:, 0] / cam[:, 2]
        Yu = self.f * cam[:, 1] / cam[:, 2]
        if distort:
            s = _distortion_factor(self.kappa1, Xu, Yu)
            Xu, Yu = Xu * s, Yu * s
        return self._to_pixels(Xu, Yu)

    def to_dict(self) -> dict:
        return {
            "model": "tsai",
            "f": self.f,
            "kappa1": self.kappa1,
            "sx": self.sx,
            "R": self.R.tolist(),
            "T": self.T.tolist(),
            "center": list(self.center),
            "pixel_size": list(self.pixel_size),
            "image_size": [int(x) for x in self.image_size],
            "refine": self.refine,
            "rms": float(self.rms),
            "M": self.M.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "TsaiCamera":
        """The camera :meth:`to_dict` described, e.g. read back from JSON.

        Parameters
        ----------
        d : dict
            The output of :meth:`to_dict`. ``model``, ``f``, ``kappa1``, ``sx``,
            ``R``, ``T``, ``center`` and ``pixel_size`` are required;
            ``image_size``, ``refine`` and ``rms`` are optional; a stored ``M``
            must agree with the other fields.

        Returns
        -------
        TsaiCamera

        Raises
        ------
        InputError
            A field is missing, of the wrong type or shape, not finite, or
            inconsistent (``R`` not a rotation, ``M`` not the camera's).
        """
        _require_fields(d, ("model", "f", "kappa1", "sx", "R", "T", "center", "pixel_size"), "d",
                        "the output of TsaiCamera.to_dict")
        if d["model"] != "tsai":
            raise InputError(f"model: expected 'tsai', got {d['model']!r}")
        camera = cls(f=_number_field(d, "f"), kappa1=_number_field(d, "kappa1"), sx=_number_field(d, "sx"),
                     R=d["R"], T=d["T"], center=d["center"], pixel_size=d["pixel_size"],
                     image_size=_image_size_field(d),
                     refine=_string_field(d, "refine", TSAI_REFINEMENTS, "standard"),
                     rms=_number_field(d, "rms", required=False))
        _check_stored_M(d, camera.M)
        return camera


def _nearest_rotation(A: np.ndarray) -> np.ndarray:
    """The rotation closest to ``A`` in the Frobenius norm (SVD, ``det = +1``)."""
    U, _, Vt = np.linalg.svd(A)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def _tsai_radial_alignment(world: np.ndarray, Xd: np.ndarray, Yd: np.ndarray):
    """Stage 1: ``R``, ``Tx``, ``Ty`` and ``sx`` from the radial alignment constraint.

    With ``Xd`` computed for ``sx = 1``, each point gives one linear equation
    ``Yd [Xw Yw Zw 1] . (sx r1/Ty, sx r2/Ty, sx r3/Ty, sx Tx/Ty)
    - Xd [Xw Yw Zw] . (r4/Ty, r5/Ty, r6/Ty) = Xd`` (Tsai 1987, stage 1 for
    non-coplanar points).
    """
    A = np.column_stack([Yd[:, None] * world, Yd, -Xd[:, None] * world])
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    As = A / scale
    s = np.linalg.svd(As, compute_uv=False)
    if s[-1] <= s[0] / MAX_TSAI_CONDITION:
        raise IllConditionedError(
            "world/image: Tsai's radial alignment system is rank deficient (condition "
            f"{s[0] / max(s[-1], 1e-300):.2e}); the points do not determine the rotation"
        )
    a = np.linalg.lstsq(As, Xd, rcond=None)[0] / scale

    Ty_abs = 1.0 / np.linalg.norm(a[4:7])
    sx = Ty_abs * np.linalg.norm(a[0:3])
    # Sign of Ty: with Ty > 0 assumed, a point far from the image centre must
    # have (xc, yc) pointing the way (Xd, Yd) does (Tsai 1987, stage 1). Tsai
    # compares the two signs separately; their dot product is the same test, and
    # does not fail when the far point lies near an image axis.
    far = int(np.argmax(Xd * Xd + Yd * Yd))
    Ty = Ty_abs
    xc = Ty / sx * (a[0:3] @ world[far] + a[3])
    yc = Ty * (a[4:7] @ world[far]) + Ty
    if xc * Xd[far] + yc * Yd[far] < 0:
        Ty = -Ty
    r1 = a[0:3] * Ty / sx
    r2 = a[4:7] * Ty
    R = _nearest_rotation(np.vstack([r1, r2, np.cross(r1, r2)]))
    return R, float(a[3] * Ty / sx), float(Ty), float(sx)


def _tsai_f_tz(world: np.ndarray, R: np.ndarray, Tx: float, Ty: float,
               Xd: np.ndarray, Yd: np.ndarray) -> tuple[float, float]:
    """Stage 2, linear: ``f`` and ``Tz`` ignoring distortion, from the x and y equations.

    ``f xc - Xd Tz = Xd w`` and ``f yc - Yd Tz = Yd w`` with ``w = r3 . Xw``
    (Tsai 1987, stage 2 with ``kappa1 = 0``), stacked for both axes.
    """
    xc = world @ R[0] + Tx
    yc = world @ R[1] + Ty
    w = world @ R[2]
    A = np.vstack([np.column_stack([xc, -Xd]), np.column_stack([yc, -Yd])])
    b = np.concatenate([Xd * w, Yd * w])
    f, Tz = np.linalg.lstsq(A, b, rcond=None)[0]
    return float(f), float(Tz)


def _sees_points(world: np.ndarray, R: np.ndarray, f: float, Tz: float) -> bool:
    """A valid solution has ``f > 0`` and every calibration point in front (``zc > 0``)."""
    return bool(f > 0 and np.all(world @ R[2] + Tz > 0))


def _tsai_residuals(world, pixels, *, R, T, f, kappa1, sx, center, pixel_size) -> np.ndarray:
    """Tsai's image-plane residuals ``f xc/zc - Xd (1 + kappa1 r_d^2)``, in pixels.

    The pinhole projection is compared with the *undistorted* observation, both
    on the image (sensor) plane, as in Tsai's stage 2; expressed in pixels
    (``x sx/dx``, ``y/dy``) so that both axes weigh like pixel errors.
    """
    (cx, cy), (dx, dy) = center, pixel_size
    cam = world @ R.T + T
    Xd = dx * (pixels[:, 0] - cx) / sx
    Yd = dy * (pixels[:, 1] - cy)
    g = _undistortion_factor(kappa1, Xd, Yd)
    ex = (f * cam[:, 0] / cam[:, 2] - Xd * g) * sx / dx
    ey = (f * cam[:, 1] / cam[:, 2] - Yd * g) / dy
    return np.concatenate([ex, ey])


def _least_squares(fun, x0: np.ndarray, what: str, *, jac="2-point", method: str = "lm") -> np.ndarray:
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


def fit_tsai_camera(world, image, *, image_size, center=None, pixel_size=(1.0, 1.0),
                    refine: str = "standard") -> TsaiCamera:
    """Tsai's two-step calibration from non-coplanar points, first-order radial distortion.

    Parameters
    ----------
    world : array_like, shape (N, 3)
        World coordinates of the calibration points, not coplanar, N >= 7.
    image : array_like, shape (N, 2)
        Their observed (distorted) pixel coordinates ``(u, v)``.
    image_size : (int, int)
        Width ``W`` and height ``H`` in pixels.
    center : (float, float), optional
        The principal point ``(cx, cy)``, which Tsai's two-step method takes as
        known (it is also the centre of distortion); the starting value of the
        full refinement, which refines it. Default ``(W/2, H/2)``: the centre of
        the image when pixel ``(0, 0)`` is read as the square ``[0, 1)^2`` (the
        centre of the pixel grid would be ``((W-1)/2, (H-1)/2)``, half a pixel away).
    pixel_size : (float, float)
        Pixel pitch ``(dx, dy)``; ``f`` and ``1/sqrt(kappa1)`` come out in its units.
        The default, one pixel, gives ``f`` in pixels.
    refine : {"standard", "full"}
        ``"standard"`` is Tsai's two-step method: stage 1 gives ``R``, ``Tx``,
        ``Ty`` and ``sx`` linearly from the radial alignment constraint; stage 2
        gives ``f`` and ``Tz`` linearly (distortion ignored) and then refines
        ``f``, ``Tz`` and ``kappa1`` by Levenberg-Marquardt; the principal point
        stays where ``center`` puts it. ``"full"`` then refines all parameters
        together, starting from the two-step solution: rotation vector, ``T``,
        ``f``, ``kappa1``, ``sx`` and the principal point ``(cx, cy)``, as
        Willson's full optimisation does (same residuals as stage 2, on the
        undistorted image plane); ``TsaiCamera.center`` is then the refined point.

    Returns
    -------
    TsaiCamera

    Raises
    ------
    DegenerateConfigurationError
        Fewer than 7 points (stage 1 has 7 unknowns), coplanar or duplicated
        points, or no solution with positive focal length and the points in
        front of the camera (a left-handed world frame).
    IllConditionedError
        The radial alignment system does not determine the rotation.
    ConvergenceError
        The non-linear refinement failed, or left points behind the camera.
    InputError
        Wrong shapes, non-finite values, or a bad ``image_size``, ``center``,
        ``pixel_size`` or ``refine``.

    Notes
    -----
    Tsai asks that the world origin be away from the camera's ``y = 0`` plane
    (``Ty`` is a divisor in stage 1). The paper's cube has its origin near the
    centre of the view, so the fit works in world coordinates translated to the
    calibration point farthest from the image centre's row and translates back
    (``T = T' - R c``); this changes nothing in exact arithmetic.

    If the linear ``f`` is negative, the rotation is replaced by the other
    solution Tsai's method admits, with ``r13, r23, r31, r32`` negated, and
    ``f, Tz`` are recomputed (as Willson's reference implementation does). That
    flip only rescues coplanar data (``Zw = 0`` hides ``r13, r23``); for
    non-coplanar points the rows ``r1, r2`` are determined and a negative ``f``
    means a left-handed world frame, so the flipped solution is accepted only if
    its ``f`` is positive and every calibration point is in front of the camera.

    A principal point away from the assumed ``center`` biases every two-step
    parameter (Tsai's stage 1 measures radial directions from it); only the full
    refinement can correct that. Where the data hardly determine the principal
    point (a long focal length, a shallow target), the full refinement may move
    it far, trading it against the rotation.

    Every step is vectorised over the points.

    References
    ----------
    R. Y. Tsai (1987), "A versatile camera calibration technique for high-accuracy
    3D machine vision metrology using off-the-shelf TV cameras and lenses", IEEE J.
    Robotics and Automation 3(4):323-344. R. Willson, Tsai camera calibration
    software (1995), ``ncc_three_parm_optimization`` and ``ncc_full_optimization``.
    """
    world, image = _calibration_points(world, image, min_count=MIN_TSAI_POINTS,
                                       who="Tsai's stage 1 (radial alignment constraint, 7 unknowns)")
    size = _check_image_size(image_size)
    if center is None:
        center = (size[0] / 2.0, size[1] / 2.0)
    center = tuple(float(c) for c in as_matrix(np.ravel(center), "center", (2,)))
    pixel_size = _as_pixel_size(pixel_size)
    if refine not in TSAI_REFINEMENTS:
        raise InputError(f"refine: expected one of {', '.join(map(repr, TSAI_REFINEMENTS))}, got {refine!r}")
    (cx, cy), (dx, dy) = center, pixel_size

    # Stage 1, in world coordinates whose origin is well off the camera's y = 0 plane.
    origin = world[int(np.argmax(np.abs(image[:, 1] - cy)))]
    shifted = world - origin
    Xd1, Yd = dx * (image[:, 0] - cx), dy * (image[:, 1] - cy)
    R, Tx, Ty, sx = _tsai_radial_alignment(shifted, Xd1, Yd)
    Xd = Xd1 / sx

    # Stage 2, linear part; f < 0 calls for the other orientation of R.
    f, Tz = _tsai_f_tz(shifted, R, Tx, Ty, Xd, Yd)
    if not _sees_points(shifted, R, f, Tz):
        R = R * np.array([[1.0, 1.0, -1.0], [1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]])
        f, Tz = _tsai_f_tz(shifted, R, Tx, Ty, Xd, Yd)
        if not _sees_points(shifted, R, f, Tz):
            raise DegenerateConfigurationError(
                "world/image: Tsai's focal length comes out negative (or points behind the "
                "camera) for both orientations of the rotation; the world frame is probably "
                "left-handed relative to the image"
            )

    def stage2(p):
        return _tsai_residuals(shifted, image, R=R, T=np.array([Tx, Ty, p[1]]), f=p[0],
                               kappa1=p[2], sx=sx, center=center, pixel_size=pixel_size)

    f, Tz, kappa1 = _least_squares(stage2, np.array([f, Tz, 0.0]), "Tsai's stage 2 (f, Tz, kappa1)")
    T = np.array([Tx, Ty, Tz])

    if refine == "full":
        def full(p):
            return _tsai_residuals(shifted, image, R=Rotation.from_rotvec(p[:3]).as_matrix(),
                                   T=p[3:6], f=p[6], kappa1=p[7], sx=p[8], center=(p[9], p[10]),
                                   pixel_size=pixel_size)

        x0 = np.concatenate([Rotation.from_matrix(R).as_rotvec(), T, [f, kappa1, sx, cx, cy]])
        p = _least_squares(full, x0, "Tsai's full refinement")
        R, T, f, kappa1, sx = Rotation.from_rotvec(p[:3]).as_matrix(), p[3:6], p[6], p[7], p[8]
        center = (float(p[9]), float(p[10]))

    if not _sees_points(shifted, R, f, T[2]):
        raise ConvergenceError("world/image: Tsai's refinement put calibration points behind the "
                               "camera or made f negative")
    camera = TsaiCamera(f=f, kappa1=kappa1, sx=sx, R=R, T=T - R @ origin, center=center,
                        pixel_size=pixel_size, image_size=size, refine=refine)
    try:
        rms = _reprojection_rms(camera.project(world), image)
    except (ConvergenceError, InputError):
        rms = float("nan")
    return replace(camera, rms=rms)


# --------------------------------------------------------------------------------------
# OpenCV
# --------------------------------------------------------------------------------------

#: OpenCV's Brown-Conrady coefficients, the 5-vector of :mod:`stereocal.camera`.
_BROWN_CONRADY = ("k1", "k2", "p1", "p2", "k3")
#: OpenCV's 14-coefficient vector (rational, thin-prism and tilted-sensor terms).
_OPENCV_14 = _BROWN_CONRADY + ("k4", "k5", "k6", "s1", "s2", "s3", "s4", "tauX", "tauY")


@dataclass(frozen=True)
class _OpenCVModel:
    """A lens model of :func:`fit_opencv_camera`: its distortion vector and what is fitted."""

    coefficients: tuple[str, ...]  # names of OpenCV's distortion vector, in order
    free: tuple[str, ...]  # the fitted ones; the others stay zero
    flags: int  # cv2.calibrateCamera flags that fix exactly the others

    @property
    def free_mask(self) -> np.ndarray:
        """Which entries of the distortion vector are fitted."""
        return np.isin(self.coefficients, self.free)


_OPENCV_SPECS = {
    "full": _OpenCVModel(_BROWN_CONRADY, _BROWN_CONRADY, 0),
    "k1": _OpenCVModel(_BROWN_CONRADY, ("k1",),
                       cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST),
    # CALIB_TILTED_MODEL alone already keeps k4-k6 and s1-s4 at their initial
    # values (OpenCV 4.13 frees them only with the rational and thin-prism
    # flags); fixing them explicitly does not depend on that default.
    "tilted": _OpenCVModel(_OPENCV_14, _BROWN_CONRADY + ("tauX", "tauY"),
                           cv2.CALIB_TILTED_MODEL | cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5
                           | cv2.CALIB_FIX_K6 | cv2.CALIB_FIX_S1_S2_S3_S4),
}


def _opencv_model(model: str) -> _OpenCVModel:
    """The lens model named ``model``, or :class:`InputError` naming the choices."""
    if model not in OPENCV_MODELS:
        raise InputError(f"model: expected one of {', '.join(map(repr, OPENCV_MODELS))}, got {model!r}")
    return _OPENCV_SPECS[model]


@dataclass(frozen=True, eq=False)
class OpenCVCamera:
    """A camera in OpenCV's model, fitted by :func:`fit_opencv_camera`.

    Attributes
    ----------
    K : ndarray, shape (3, 3)
        Zero-skew calibration matrix.
    dist : ndarray, shape (5,) or (14,)
        ``(k1, k2, p1, p2, k3)``, the convention of :mod:`stereocal.camera`; for
        the ``"tilted"`` model OpenCV's 14-vector ``(k1, k2, p1, p2, k3, k4, k5,
        k6, s1, s2, s3, s4, tauX, tauY)`` (``tauX``, ``tauY`` in radians).
    R, t : ndarray, shapes (3, 3) and (3,)
        World to camera, ``Xc = R Xw + t``.
    rms : float
        Root-mean-square reprojection error on the calibration points, pixels
        (computed in double precision by ``cv2.projectPoints``).
    model : str
        One of :data:`OPENCV_MODELS` (see :func:`fit_opencv_camera`).
    image_size : (int, int)
        Width and height in pixels.
    start : str
        Which start of :func:`fit_opencv_camera` gave this camera (one of
        :data:`OPENCV_STARTS`), empty if it was not fitted.
    dlt_rms : float
        Reprojection RMS of the linear camera (the DLT) on the same points,
        pixels: a fit that ends above it has failed to use its extra terms.
    dlt_skew_deg : float
        Skew angle of the DLT, ``atan(K[0, 1] / K[0, 0])`` of its RQ
        decomposition, in degrees. OpenCV's model has no skew: with a clear one
        the DLT camera is not a point of the model, and a fit may end above it.
    """

    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    rms: float
    model: str
    image_size: tuple[int, int] = (0, 0)
    start: str = ""
    dlt_rms: float = float("nan")
    dlt_skew_deg: float = float("nan")

    def __post_init__(self) -> None:
        n_coefficients = len(_opencv_model(self.model).coefficients)
        object.__setattr__(self, "K", as_matrix(self.K, "K", (3, 3)))
        object.__setattr__(self, "dist", as_matrix(np.ravel(self.dist), "dist", (n_coefficients,)))
        object.__setattr__(self, "R", as_rotation(self.R))
        object.__setattr__(self, "t", as_matrix(np.ravel(self.t), "t", (3,)))

    @property
    def M(self) -> np.ndarray:
        """The ideal pinhole projection ``K [R | t]``."""
        return projection_matrix(self.K, self.R, self.t)

    def correct(self, pixels) -> np.ndarray:
        """Ideal pixels of observed ones: ``cv2.undistortPointsIter`` run to convergence."""
        pixels = as_points(pixels, "pixels", 2)
        out = cv2.undistortPointsIter(pixels.reshape(-1, 1, 2), self.K, self.dist, np.eye(3),
                                      self.K, _CV_CRITERIA_UNDISTORT)
        return out.reshape(-1, 2).astype(float)

    def project(self, world) -> np.ndarray:
        """Observed (distorted) pixels of world points, by ``cv2.projectPoints``."""
        world = as_points(world, "world", 3)
        rvec = cv2.Rodrigues(self.R)[0]
        uv, _ = cv2.projectPoints(world.reshape(-1, 1, 3), rvec, self.t, self.K, self.dist)
        return uv.reshape(-1, 2)

    def as_camera(self) -> Camera:
        """The same camera as a :class:`stereocal.camera.Camera` (same lens convention).

        Raises
        ------
        InputError
            The camera has the tilted model's 14 coefficients, which
            :class:`~stereocal.camera.Distortion` cannot hold.
        """
        if self.dist.size != len(_BROWN_CONRADY):
            raise InputError(f"dist: as_camera needs the 5 Brown-Conrady coefficients, this {self.model!r} "
                             f"camera has {self.dist.size}")
        return Camera(Intrinsics.from_K(self.K), self.R, self.t, Distortion.from_opencv(self.dist),
                      tuple(self.image_size))

    def to_dict(self) -> dict:
        return {
            "model": f"opencv_{self.model}",
            "K": self.K.tolist(),
            "distortion": dict(zip(_OPENCV_SPECS[self.model].coefficients, self.dist.tolist())),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
            "rms": float(self.rms),
            "image_size": [int(x) for x in self.image_size],
            "start": self.start,
            "dlt_rms": float(self.dlt_rms),
            "dlt_skew_deg": float(self.dlt_skew_deg),
            "M": self.M.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "OpenCVCamera":
        """The camera :meth:`to_dict` described, e.g. read back from JSON.

        Parameters
        ----------
        d : dict
            The output of :meth:`to_dict`. ``model``, ``K``, ``distortion``
            (every coefficient of the model, by name), ``R`` and ``t`` are
            required; ``rms``, ``image_size``, ``start``, ``dlt_rms`` and
            ``dlt_skew_deg`` are optional; a stored ``M`` must agree with the
            other fields.

        Returns
        -------
        OpenCVCamera

        Raises
        ------
        InputError
            A field is missing, of the wrong type or shape, not finite, or
            inconsistent (``R`` not a rotation, ``M`` not the camera's).
        """
        _require_fields(d, ("model", "K", "distortion", "R", "t"), "d", "the output of OpenCVCamera.to_dict")
        models = tuple(f"opencv_{m}" for m in OPENCV_MODELS)
        model = _string_field(d, "model", models, "")[len("opencv_"):]
        lens, names = d["distortion"], _OPENCV_SPECS[model].coefficients
        _require_fields(lens, names, "distortion", f"the lens of an {d['model']!r} camera")
        extra = sorted(set(lens) - set(names))
        if extra:
            raise InputError(f"distortion: unknown coefficient(s) {', '.join(map(repr, extra))} "
                             f"for model {d['model']!r}")
        camera = cls(K=d["K"], dist=[_number_field(lens, name) for name in names],
                     R=d["R"], t=d["t"], rms=_number_field(d, "rms", required=False), model=model,
                     image_size=_image_size_field(d),
                     start=_string_field(d, "start", ("",) + OPENCV_STARTS, ""),
                     dlt_rms=_number_field(d, "dlt_rms", required=False),
                     dlt_skew_deg=_number_field(d, "dlt_skew_deg", required=False))
        _check_stored_M(d, camera.M)
        return camera


def _calibrate_from(world: np.ndarray, image: np.ndarray, size: tuple[int, int], spec: _OpenCVModel,
                    K0: np.ndarray) -> tuple:
    """``cv2.calibrateCamera`` from the intrinsic guess ``K0`` and zero distortion.

    Parameters
    ----------
    world, image : ndarray, shapes (N, 3) and (N, 2)
        The calibration points.
    size : (int, int)
        Width and height in pixels.
    spec : _OpenCVModel
        The lens model.
    K0 : ndarray, shape (3, 3)
        The guess; OpenCV computes the pose itself, and refuses a principal
        point outside the image.

    Returns
    -------
    K, dist, R, t

    Raises
    ------
    ConvergenceError
        OpenCV refused the problem or failed.
    """
    obj = [world.reshape(-1, 1, 3).astype(np.float32)]
    img = [image.reshape(-1, 1, 2).astype(np.float32)]
    try:
        _, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            obj, img, size, K0.copy(), np.zeros(len(spec.coefficients)),
            flags=cv2.CALIB_USE_INTRINSIC_GUESS | spec.flags, criteria=_CV_CRITERIA_CALIB)
    except cv2.error as exc:
        raise ConvergenceError(f"world/image: cv2.calibrateCamera failed ({exc.msg.strip()})") from None
    if not all(np.isfinite(a).all() for a in (K, dist, rvecs[0], tvecs[0])):
        raise ConvergenceError("world/image: cv2.calibrateCamera returned non-finite parameters")
    return K, np.ravel(dist), cv2.Rodrigues(rvecs[0])[0], np.ravel(tvecs[0])


def _refine_opencv(world: np.ndarray, image: np.ndarray, spec: _OpenCVModel, K: np.ndarray,
                   dist: np.ndarray, R: np.ndarray, t: np.ndarray) -> tuple:
    """Least-squares reprojection fit of OpenCV's model, in double precision, from a given camera.

    The residuals and their analytic Jacobian (with respect to the rotation
    vector, ``t``, the focal lengths, the principal point and the distortion
    vector, in that order) are ``cv2.projectPoints``'s; the model's fixed
    coefficients keep their values. Levenberg-Marquardt only takes steps that
    lower the cost, so the result never reprojects worse than the start.

    Parameters
    ----------
    world, image : ndarray, shapes (N, 3) and (N, 2)
        The calibration points.
    spec : _OpenCVModel
        The lens model.
    K, dist, R, t
        The start: zero-skew ``K``, OpenCV's distortion vector, world-to-camera pose.

    Returns
    -------
    K, dist, R, t

    Raises
    ------
    ConvergenceError
        The optimiser did not converge.
    """
    obj = world.reshape(-1, 1, 3)
    free = np.concatenate([np.ones(10, dtype=bool), spec.free_mask])
    start = np.concatenate([cv2.Rodrigues(R)[0].ravel(), t, [K[0, 0], K[1, 1], K[0, 2], K[1, 2]], dist])

    def unpack(x):
        p = start.copy()
        p[free] = x
        return p[:3], p[3:6], np.array([[p[6], 0.0, p[8]], [0.0, p[7], p[9]], [0.0, 0.0, 1.0]]), p[10:]

    def residuals(x):
        return (cv2.projectPoints(obj, *unpack(x))[0].reshape(-1, 2) - image).ravel()

    def jacobian(x):
        return cv2.projectPoints(obj, *unpack(x))[1][:, free]

    # MINPACK's LM needs as many residuals as unknowns; few points leave trf.
    method = "lm" if image.size >= np.count_nonzero(free) else "trf"
    rvec, tvec, K, dist = unpack(_least_squares(residuals, start[free], "OpenCV's model refined from the DLT",
                                                jac=jacobian, method=method))
    return K, dist, cv2.Rodrigues(rvec)[0], tvec


def fit_opencv_camera(world, image, *, image_size, model: str = "full") -> OpenCVCamera:
    """Calibrate one camera in OpenCV's model from one view of a 3-D rig.

    Parameters
    ----------
    world : array_like, shape (N, 3)
        World coordinates of the calibration points, not coplanar, N >= 6.
    image : array_like, shape (N, 2)
        Their observed pixels.
    image_size : (int, int)
        Width and height in pixels.
    model : {"full", "k1", "tilted"}
        ``"full"``: ``k1, k2, p1, p2, k3`` free. ``"k1"``: only ``k1`` (``k2 = k3 = 0``,
        no tangential terms), a Tsai-like lens. ``"tilted"``: OpenCV's
        tilted-sensor model (``cv2.CALIB_TILTED_MODEL``), the five terms of
        ``"full"`` and the sensor tilts ``tauX``, ``tauY`` free, ``k4``-``k6``
        and ``s1``-``s4`` fixed at zero.

    Returns
    -------
    OpenCVCamera
        The camera of the start that ends with the smallest reprojection RMS;
        its ``start``, ``dlt_rms`` and ``dlt_skew_deg`` say which start that was
        and how the linear camera did.

    Raises
    ------
    DegenerateConfigurationError
        Fewer than 6 points, coplanar or duplicated points.
    ConvergenceError
        Every start failed.
    InputError
        Wrong shapes, non-finite values, bad ``image_size`` or unknown ``model``.

    Notes
    -----
    Every start comes from the linear camera: the normalised DLT (eq. 5)
    decomposed by RQ into ``K``, ``R`` and ``t``, with the skew ``K[0, 1]``
    dropped (OpenCV's model has none). Three are tried (:data:`OPENCV_STARTS`):

    ``"dlt_K"``
        ``cv2.calibrateCamera`` from the DLT's ``K`` (``CALIB_USE_INTRINSIC_GUESS``),
        its principal point clipped into the image, where OpenCV requires it;
    ``"centred_K"``
        the same with the principal point at the image centre ``(W/2, H/2)``:
        under strong distortion the DLT's can be hundreds of pixels off, and the
        ``"k1"`` model then ends in a wrong local minimum;
    ``"dlt_camera"``
        Levenberg-Marquardt on OpenCV's model, in double precision, started
        from the DLT camera itself (its pose too, which ``calibrateCamera``
        would recompute) with zero distortion.

    The camera with the smallest reprojection RMS (recomputed in double
    precision for every start) is kept. Levenberg-Marquardt only descends, so
    the fit never ends above the RMS of the DLT camera with its skew dropped,
    the point ``"dlt_camera"`` starts from. That is the DLT's own RMS when the
    skew is negligible in pixels (``K[0, 1]`` times the spread of ``Yc/Zc``
    over the view well below the noise): then the fit never ends above the
    DLT. A clear skew (on real cameras, e.g. a view through a window) is a
    linear shear that no distortion term of OpenCV can reproduce (they are all
    of second order or higher); dropping it can cost more than the lens terms
    gain, and the fit may end above the DLT: compare ``rms`` with ``dlt_rms``.
    OpenCV's tilt does not help there: without distortion, ``K`` times the tilt
    is again a zero-skew ``K`` times a rotation, so the tilt acts only through
    the distortion (it tilts the lens axis against the sensor).

    ``cv2.calibrateCamera`` converts the points to float32, which limits the
    recovery of its two starts at zero noise to about 1e-7 relative on K and a
    few 1e-5 pixels; ``"dlt_camera"`` works in double precision.
    """
    world, image = _calibration_points(world, image, min_count=6, who="cv2.calibrateCamera")
    size = _check_image_size(image_size)
    spec = _opencv_model(model)
    M = fit_dlt(world, image)
    dlt = decompose_projection(M, method="rq")
    K0 = dlt.K.copy()
    K0[0, 1] = 0.0  # OpenCV's model has no skew
    inside, centred = K0.copy(), K0.copy()
    # calibrateCamera refuses a guess outside the image, and long focal lengths
    # put the DLT's principal point there (MyPTV's cameras 2 and 3)
    inside[:2, 2] = np.clip(K0[:2, 2], 0.0, np.subtract(size, 1.0))
    centred[:2, 2] = size[0] / 2.0, size[1] / 2.0
    starts = {
        "dlt_K": lambda: _calibrate_from(world, image, size, spec, inside),
        "centred_K": lambda: _calibrate_from(world, image, size, spec, centred),
        "dlt_camera": lambda: _refine_opencv(world, image, spec, K0, np.zeros(len(spec.coefficients)),
                                             dlt.R, dlt.t),
    }
    best, failures = None, []
    for name, run in starts.items():
        try:
            camera = OpenCVCamera(*run(), rms=float("nan"), model=model, image_size=size, start=name)
        except ConvergenceError as exc:
            failures.append(f"{name}: {exc}")
            continue
        camera = replace(camera, rms=_reprojection_rms(camera.project(world), image))
        if best is None or camera.rms < best.rms:
            best = camera
    if best is None:
        raise ConvergenceError(f"world/image: every start of the OpenCV fit failed ({'; '.join(failures)})")
    return replace(best, dlt_rms=_reprojection_rms(project_pinhole(M, world), image),
                   dlt_skew_deg=skew_angle_deg(dlt.K))
