"""Tsai (1987): the two-step calibration the paper compares itself with.

The paper claims (Section 4) to match or beat "the first-order two-step model"
of its ref. [11], Tsai's calibration with one radial distortion coefficient,
implemented here from Tsai's paper: the radial alignment constraint (RAC) gives
the rotation and ``Tx, Ty`` by linear least squares (step 1); ``f``, ``Tz`` and
``kappa1`` follow along the optical axis (step 2), optionally refined.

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

import numpy as np
from scipy.spatial.transform import Rotation

from ..camera import projection_matrix
from ..errors import ConvergenceError, DegenerateConfigurationError, IllConditionedError, InputError
from ..validation import as_matrix, as_points, as_rotation
from .common import (as_pixel_size, calibration_points, check_image_size, check_stored_M, image_size_field,
                     least_squares, number_field, reprojection_rms, require_fields, require_numbers,
                     string_field)

__all__ = ["TsaiCamera", "fit_tsai_camera", "TSAI_REFINEMENTS", "MIN_TSAI_POINTS"]

#: Unknowns of Tsai's radial alignment system (stage 1), hence the fewest points.
MIN_TSAI_POINTS = 7
TSAI_REFINEMENTS = ("standard", "full")
#: Condition number of the (column-scaled) stage-1 system above which the fit is refused.
MAX_TSAI_CONDITION = 1e10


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
        object.__setattr__(self, "pixel_size", as_pixel_size(self.pixel_size))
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
        require_fields(d, ("model", "f", "kappa1", "sx", "R", "T", "center", "pixel_size"), "d",
                        "the output of TsaiCamera.to_dict")
        require_numbers(d, ("R", "T", "center", "pixel_size"))
        if d["model"] != "tsai":
            raise InputError(f"model: expected 'tsai', got {d['model']!r}")
        camera = cls(f=number_field(d, "f"), kappa1=number_field(d, "kappa1"), sx=number_field(d, "sx"),
                     R=d["R"], T=d["T"], center=d["center"], pixel_size=d["pixel_size"],
                     image_size=image_size_field(d),
                     refine=string_field(d, "refine", TSAI_REFINEMENTS, "standard"),
                     rms=number_field(d, "rms", required=False))
        check_stored_M(d, camera.M)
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
    world, image = calibration_points(world, image, min_count=MIN_TSAI_POINTS,
                                       who="Tsai's stage 1 (radial alignment constraint, 7 unknowns)")
    size = check_image_size(image_size)
    if center is None:
        center = (size[0] / 2.0, size[1] / 2.0)
    center = tuple(float(c) for c in as_matrix(np.ravel(center), "center", (2,)))
    pixel_size = as_pixel_size(pixel_size)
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

    f, Tz, kappa1 = least_squares(stage2, np.array([f, Tz, 0.0]), "Tsai's stage 2 (f, Tz, kappa1)")
    T = np.array([Tx, Ty, Tz])

    if refine == "full":
        def full(p):
            return _tsai_residuals(shifted, image, R=Rotation.from_rotvec(p[:3]).as_matrix(),
                                   T=p[3:6], f=p[6], kappa1=p[7], sx=p[8], center=(p[9], p[10]),
                                   pixel_size=pixel_size)

        x0 = np.concatenate([Rotation.from_matrix(R).as_rotvec(), T, [f, kappa1, sx, cx, cy]])
        p = least_squares(full, x0, "Tsai's full refinement")
        R, T, f, kappa1, sx = Rotation.from_rotvec(p[:3]).as_matrix(), p[3:6], p[6], p[7], p[8]
        center = (float(p[9]), float(p[10]))

    if not _sees_points(shifted, R, f, T[2]):
        raise ConvergenceError("world/image: Tsai's refinement put calibration points behind the "
                               "camera or made f negative")
    camera = TsaiCamera(f=f, kappa1=kappa1, sx=sx, R=R, T=T - R @ origin, center=center,
                        pixel_size=pixel_size, image_size=size, refine=refine)
    try:
        rms = reprojection_rms(camera.project(world), image)
    except (ConvergenceError, InputError):
        rms = float("nan")
    return replace(camera, rms=rms)
