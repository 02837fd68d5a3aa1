"""OpenCV's ``calibrateCamera`` as the modern reference: Brown-Conrady lens, or the tilted sensor.

``cv2.calibrateCamera`` initialises the intrinsics itself only for planar
targets; for a 3-D rig it needs a guess. :func:`fit_opencv_camera` starts from
the DLT (eq. 5) in several ways and keeps the best fit; :func:`opencv_guesses`
and :func:`calibrate_camera_call` expose one start and one call (the benchmark
times exactly that call).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..camera import Camera, Distortion, Intrinsics, projection_matrix
from ..camera import project as project_pinhole
from ..errors import ConvergenceError, InputError
from ..linear import decompose_projection, fit_dlt, skew_angle_deg
from ..validation import as_matrix, as_points, as_rotation
from .common import (calibration_points, check_image_size, check_stored_M, image_size_field, least_squares,
                     number_field, reprojection_rms, require_fields, require_numbers, string_field)

__all__ = ["OpenCVCamera", "fit_opencv_camera", "opencv_guesses", "calibrate_camera_call", "OPENCV_MODELS",
           "OPENCV_STARTS", "CV_CRITERIA_CALIB"]

OPENCV_MODELS = ("full", "k1", "tilted")
#: The starts of :func:`fit_opencv_camera`, in the order they are tried.
OPENCV_STARTS = ("dlt_K", "centred_K", "dlt_camera")
# Stricter than OpenCV's default (30 iterations, machine epsilon); 200 iterations and 1e-12 gave
# the same fits on every real and synthetic camera of the study at twice the cost on long lenses.
CV_CRITERIA_CALIB = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)
_CV_CRITERIA_UNDISTORT = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)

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
        require_fields(d, ("model", "K", "distortion", "R", "t"), "d", "the output of OpenCVCamera.to_dict")
        require_numbers(d, ("K", "R", "t"))
        models = tuple(f"opencv_{m}" for m in OPENCV_MODELS)
        model = string_field(d, "model", models, "")[len("opencv_"):]
        lens, names = d["distortion"], _OPENCV_SPECS[model].coefficients
        require_fields(lens, names, "distortion", f"the lens of an {d['model']!r} camera")
        extra = sorted(set(lens) - set(names))
        if extra:
            raise InputError(f"distortion: unknown coefficient(s) {', '.join(map(repr, extra))} "
                             f"for model {d['model']!r}")
        camera = cls(K=d["K"], dist=[number_field(lens, name) for name in names],
                     R=d["R"], t=d["t"], rms=number_field(d, "rms", required=False), model=model,
                     image_size=image_size_field(d),
                     start=string_field(d, "start", ("",) + OPENCV_STARTS, ""),
                     dlt_rms=number_field(d, "dlt_rms", required=False),
                     dlt_skew_deg=number_field(d, "dlt_skew_deg", required=False))
        check_stored_M(d, camera.M)
        return camera


def _guesses(K_dlt: np.ndarray, size) -> dict:
    """The intrinsic starts of :func:`fit_opencv_camera` from the DLT's ``K`` (its skew dropped)."""
    K0 = K_dlt.copy()
    K0[0, 1] = 0.0  # OpenCV's model has no skew
    inside, centred = K0.copy(), K0.copy()
    # calibrateCamera refuses a guess outside the image, and long focal lengths
    # put the DLT's principal point there (MyPTV's cameras 2 and 3)
    inside[:2, 2] = np.clip(K0[:2, 2], 0.0, np.subtract(size, 1.0))
    centred[:2, 2] = size[0] / 2.0, size[1] / 2.0
    return {"dlt_K": inside, "centred_K": centred, "dlt_camera": K0}


def opencv_guesses(world, image, *, image_size) -> dict:
    """The intrinsic matrices :func:`fit_opencv_camera` starts ``cv2.calibrateCamera`` from.

    ``{"dlt_K": ..., "centred_K": ...}``: the normalised DLT decomposed by RQ,
    its skew dropped and its principal point clipped into the image, and the
    same with the principal point at the image centre (see the Notes of
    :func:`fit_opencv_camera`). With :func:`calibrate_camera_call` this is one
    start of the fit, which the benchmark times on its own.
    """
    world, image = calibration_points(world, image, min_count=6, who="cv2.calibrateCamera")
    size = check_image_size(image_size)
    guesses = _guesses(decompose_projection(fit_dlt(world, image), method="rq").K, size)
    return {k: guesses[k] for k in ("dlt_K", "centred_K")}


def calibrate_camera_call(world: np.ndarray, image: np.ndarray, size, K0: np.ndarray, *,
                          model: str = "full") -> tuple:
    """One ``cv2.calibrateCamera`` call from the intrinsic guess ``K0``, with the flags and
    termination criteria of :func:`fit_opencv_camera`: ``(K, dist, R, t)``.

    ``world``, ``image`` must already be valid (N, 3) and (N, 2) float arrays.
    """
    return _calibrate_from(world, image, tuple(size), _opencv_model(model), K0)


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
            flags=cv2.CALIB_USE_INTRINSIC_GUESS | spec.flags, criteria=CV_CRITERIA_CALIB)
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
    rvec, tvec, K, dist = unpack(least_squares(residuals, start[free], "OpenCV's model refined from the DLT",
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
    world, image = calibration_points(world, image, min_count=6, who="cv2.calibrateCamera")
    size = check_image_size(image_size)
    spec = _opencv_model(model)
    # Fitted in a well-conditioned world frame, X' = (X - c) / s (c the centroid, s the RMS distance from
    # it), and mapped back (R unchanged, t = s t' - R c): calibrateCamera works in float32, so survey
    # coordinates far from the origin would otherwise lose every digit of the target's own extent.
    c = world.mean(axis=0)
    s = float(np.sqrt(((world - c) ** 2).sum(axis=1).mean()))
    best = _fit_opencv_starts((world - c) / s, image, size, spec, model)
    best = replace(best, t=s * best.t - best.R @ c)
    M = fit_dlt(world, image)
    dlt = decompose_projection(M, method="rq")
    return replace(best, rms=reprojection_rms(best.project(world), image),
                   dlt_rms=reprojection_rms(project_pinhole(M, world), image), dlt_skew_deg=skew_angle_deg(dlt.K))


def _fit_opencv_starts(world: np.ndarray, image: np.ndarray, size, spec: _OpenCVModel, model: str) -> OpenCVCamera:
    """Every start of :func:`fit_opencv_camera` on (normalised) world points; the one of smallest RMS."""
    M = fit_dlt(world, image)
    dlt = decompose_projection(M, method="rq")
    guesses = _guesses(dlt.K, size)
    starts = {
        "dlt_K": lambda: _calibrate_from(world, image, size, spec, guesses["dlt_K"]),
        "centred_K": lambda: _calibrate_from(world, image, size, spec, guesses["centred_K"]),
        "dlt_camera": lambda: _refine_opencv(world, image, spec, guesses["dlt_camera"],
                                             np.zeros(len(spec.coefficients)), dlt.R, dlt.t),
    }
    best, failures = None, []
    for name, run in starts.items():
        try:
            camera = OpenCVCamera(*run(), rms=float("nan"), model=model, image_size=size, start=name)
        except ConvergenceError as exc:
            failures.append(f"{name}: {exc}")
            continue
        camera = replace(camera, rms=reprojection_rms(camera.project(world), image))
        if best is None or camera.rms < best.rms:
            best = camera
    if best is None:
        raise ConvergenceError(f"world/image: every start of the OpenCV fit failed ({'; '.join(failures)})")
    return best
