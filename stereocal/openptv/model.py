"""OpenPTV's camera (liboptv's ``Calibration``) as a camera model of :mod:`stereocal.methods`.

OpenPTV's model, as ``optv`` 0.3.2 computes it (``imgcoord.c``, ``trafo.c``, ``calibration.c``;
the affine step as measured on the wheel, see below):

1. *exterior*: the projection centre ``X0 = (x0, y0, z0)`` and the angles ``omega, phi, kappa``
   of ``Dm = Rx(omega) Ry(phi) Rz(kappa)`` (liboptv's ``rotation_matrix``), camera to world; the
   camera looks along its ``-z`` axis, ``Xc = Dm^T (X - X0)``;
2. *interior*: flat coordinates ``x_f = -cc Xc_x / Xc_z``, ``y_f = -cc Xc_y / Xc_z`` (mm, ``cc`` the
   principal distance), shifted to the sensor centre, ``x = x_f + xh``, ``y = y_f + yh``;
3. *distortion* about the sensor centre (Brown): ``r^2 = x^2 + y^2``,
   ``x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 x^2) + 2 p2 x y`` and
   ``y_d = y (1 + ...) + p2 (r^2 + 2 y^2) + 2 p1 x y``;
4. *affine*: ``x1 = scx (x_d - sin(she) y_d)``, ``y1 = scx cos(she) y_d``. In ``optv`` 0.3.2 the
   scale multiplies both axes (older liboptv scaled x only): it is then exactly redundant with
   ``cc, xh, yh, k, p`` (:meth:`OpenPTVCamera.canonical`), and no OpenPTV camera has an aspect
   ratio other than ``cos(she) dx / dy``;
5. *pixels* (``metric_to_pixel``): ``u' = x1 / dx + W / 2``, ``v' = H / 2 - y1 / dy``, with the
   centre of the top-left pixel at ``(0.5, 0.5)`` (liboptv's target centroids add 0.5 to the
   pixel index, ``segmentation.c``). The study's pixels put that centre at ``(0, 0)`` (OpenCV's
   convention): ``u = u' - 0.5``, ``v = v' - 0.5`` (:data:`PIXEL_OFFSET`).

Refraction through flat walls (``multimed.c``) happens before step 2 when the media are not air.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..baselines.common import check_stored_M, number_field, require_fields
from ..errors import DegenerateConfigurationError, InputError
from ..validation import as_image_size, as_points
from .liboptv import calibration, control_params, metric_image_coordinates, metric_to_pixel, point_positions

__all__ = ["OpenPTVCamera", "Media", "AIR", "PIXEL_OFFSET", "rotation_from_angles", "angles_from_rotation",
           "distort_sensor", "undistort_sensor", "camera_frame"]

#: OpenPTV's pixel minus the study's: liboptv puts the centre of the top-left pixel at (0.5, 0.5),
#: the study (OpenCV) at (0, 0).
PIXEL_OFFSET = 0.5
#: OpenPTV's camera frame (looking along -z, y up on the sensor) to OpenCV's (along +z, y down).
_FLIP = np.diag([1.0, -1.0, -1.0])


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not np.isfinite(value):
        raise InputError(f"{name}: expected a finite number, got {value!r}")
    return float(value)


def _vector(value, name: str, n: int) -> tuple:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected {n} numbers, got {value!r}"[:200]) from None
    if arr.shape != (n,) or not np.isfinite(arr).all():
        raise InputError(f"{name}: expected {n} finite numbers, got {value!r}"[:200])
    return tuple(float(v) for v in arr)


def _numbers(value, name: str) -> tuple:
    """One finite number or a sequence of them, as a tuple."""
    return _vector(value, name, int(np.size(value))) if np.ndim(value) else (_number(value, name),)


@dataclass(frozen=True)
class Media:
    """OpenPTV's multimedia parameters: camera-side index ``n1``, the walls' indices ``n2`` and
    thicknesses ``d`` (world units, up to 3 layers), object-side index ``n3``, and the glass
    vector (from the world origin to the wall, normal to it; world units).

    Air (:data:`AIR`) has every index 1; its glass vector is then optically irrelevant and each
    camera gets its own backward axis (liboptv's ray tracing needs a wall the rays cross from the
    camera's side, and a non-zero vector).
    """

    n1: float = 1.0
    n2: tuple = (1.0,)
    d: tuple = (0.0,)
    n3: float = 1.0
    glass: tuple | None = None

    def __post_init__(self) -> None:
        n2, d = _numbers(self.n2, "media.n2"), _numbers(self.d, "media.d")
        if not 1 <= len(n2) <= 3 or len(d) != len(n2):
            raise InputError(f"media: expected 1 to 3 walls, one index and one thickness each; got n2 {n2}, d {d}")
        indices = {"media.n1": _number(self.n1, "media.n1"), "media.n3": _number(self.n3, "media.n3")}
        indices.update({f"media.n2[{i}]": n for i, n in enumerate(n2)})
        for name, n in indices.items():
            if n < 1.0:
                raise InputError(f"{name}: a refractive index must be >= 1, got {n}")
        if min(d) < 0:
            raise InputError(f"media.d: wall thicknesses must be >= 0, got {d}")
        object.__setattr__(self, "n1", indices["media.n1"])
        object.__setattr__(self, "n3", indices["media.n3"])
        object.__setattr__(self, "n2", n2)
        object.__setattr__(self, "d", d)
        if self.glass is not None:
            glass = _vector(self.glass, "media.glass", 3)
            if not np.linalg.norm(glass) > 0:
                raise InputError("media.glass: the glass vector must not be zero")
            object.__setattr__(self, "glass", glass)
        elif not self.is_air:
            raise InputError("media.glass: media other than air need the glass vector (world origin to the wall)")

    @property
    def is_air(self) -> bool:
        return self.n1 == 1.0 and self.n3 == 1.0 and all(n == 1.0 for n in self.n2)

    def to_dict(self) -> dict:
        return {"n1": self.n1, "n2": list(self.n2), "d": list(self.d), "n3": self.n3,
                "glass": None if self.glass is None else list(self.glass)}

    @classmethod
    def from_dict(cls, d) -> "Media":
        if not isinstance(d, dict) or set(d) - {"n1", "n2", "d", "n3", "glass"}:
            raise InputError("media: expected an object with n1, n2, d, n3 and glass")
        return cls(**d)


AIR = Media()


def rotation_from_angles(angles) -> np.ndarray:
    """liboptv's ``rotation_matrix``: ``Dm`` (camera to world) of ``(omega, phi, kappa)``."""
    omega, phi, kappa = (float(a) for a in angles)
    co, so, cp, sp, ck, sk = np.cos(omega), np.sin(omega), np.cos(phi), np.sin(phi), np.cos(kappa), np.sin(kappa)
    return np.array([[cp * ck, -cp * sk, sp],
                     [co * sk + so * sp * ck, co * ck - so * sp * sk, -so * cp],
                     [so * sk - co * sp * ck, so * ck + co * sp * sk, co * cp]])


def angles_from_rotation(Dm) -> np.ndarray:
    """``(omega, phi, kappa)`` whose :func:`rotation_from_angles` is ``Dm`` (a proper rotation).

    ``phi = atan2(Dm[0, 2], hypot(Dm[0, 0], Dm[0, 1]))`` in ``[-pi/2, pi/2]`` (well conditioned
    even near ``|phi| = pi/2``, where OpenPTV's angles have their gimbal lock; ``kappa = 0`` there).
    """
    Dm = np.asarray(Dm, dtype=float)
    cos_phi = np.hypot(Dm[0, 0], Dm[0, 1])
    phi = np.arctan2(Dm[0, 2], cos_phi)
    if cos_phi > 1e-12:
        return np.array([np.arctan2(-Dm[1, 2], Dm[2, 2]), phi, np.arctan2(-Dm[0, 1], Dm[0, 0])])
    return np.array([np.arctan2(Dm[2, 1], Dm[1, 1]), phi, 0.0])


def distort_sensor(xy: np.ndarray, radial, decentering, scale: float, shear: float) -> np.ndarray:
    """Steps 3-4 of the model (liboptv's ``distort_brown_affin``): sensor-centred metric ``(N, 2)`` in, observed out."""
    x, y = xy[:, 0], xy[:, 1]
    k1, k2, k3 = radial
    p1, p2 = decentering
    r2 = x * x + y * y
    radial_factor = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial_factor + p1 * (r2 + 2 * x * x) + 2 * p2 * x * y
    yd = y * radial_factor + p2 * (r2 + 2 * y * y) + 2 * p1 * x * y
    return np.column_stack([scale * (xd - np.sin(shear) * yd), scale * np.cos(shear) * yd])


def undistort_sensor(observed: np.ndarray, radial, decentering, scale: float, shear: float, *,
                     max_iter: int = 50) -> np.ndarray:
    """The exact inverse of :func:`distort_sensor`, by Newton's method (NaN where it does not converge).

    The affine step is inverted in closed form; the Brown step by Newton from the affine-corrected
    point, with its analytic 2x2 Jacobian, to machine precision. liboptv's own inverse
    (``correct_brown_affin``, damped fixed-point iterations stopped at a relative change of 1e-8)
    agrees with it to about 1e-8 mm; its ``correct_brown_affine_exact`` (``distorted_to_flat``)
    inverts the older affine step, not 0.3.2's, and is off by ``|scx - 1| r`` and ``she r``.
    """
    a = observed[:, 0] / scale + np.tan(shear) * observed[:, 1] / scale
    b = observed[:, 1] / (scale * np.cos(shear))
    k1, k2, k3 = radial
    p1, p2 = decentering
    x, y = a.copy(), b.copy()
    tol = 1e-15 * max(1.0, float(np.max(np.abs(np.concatenate([a, b])), initial=0.0)))
    for _ in range(max_iter):
        r2 = x * x + y * y
        f = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        g = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d f / d(r^2)
        ex = x * f + p1 * (r2 + 2 * x * x) + 2 * p2 * x * y - a
        ey = y * f + p2 * (r2 + 2 * y * y) + 2 * p1 * x * y - b
        jxx = f + 2 * x * x * g + 6 * p1 * x + 2 * p2 * y
        jyy = f + 2 * y * y * g + 6 * p2 * y + 2 * p1 * x
        jxy = 2 * x * y * g + 2 * p1 * y + 2 * p2 * x
        det = jxx * jyy - jxy * jxy
        with np.errstate(divide="ignore", invalid="ignore"):
            dx, dy = (jyy * ex - jxy * ey) / det, (jxx * ey - jxy * ex) / det
        x, y = x - dx, y - dy
        step = np.nanmax(np.abs(np.concatenate([dx, dy])), initial=0.0)
        if not np.isfinite(step) or step <= tol:
            break
    out = np.column_stack([x, y])
    check = distort_sensor(out, radial, decentering, scale, shear) - observed
    with np.errstate(invalid="ignore"):
        out[~(np.abs(check).max(axis=1) <= 1e-9 * max(1.0, float(np.abs(observed).max(initial=0.0))))] = np.nan
    return out


def camera_frame(Dm: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` of OpenCV's camera frame (``x_c = R X + t``, looking along +z) of OpenPTV's ``Dm`` and ``X0``."""
    R = _FLIP @ Dm.T
    return R, -R @ position


@dataclass(frozen=True, eq=False)
class OpenPTVCamera:
    """One camera in OpenPTV's model (see the module docstring), in OpenPTV's units (mm on the sensor).

    Attributes
    ----------
    position : (3,) tuple
        Projection centre ``X0`` in world units.
    angles : (3,) tuple
        ``omega, phi, kappa`` in radians (:func:`rotation_from_angles`).
    cc, xh, yh : float
        Principal distance and principal point (mm).
    radial : (3,) tuple
        ``k1, k2, k3`` (mm^-2, mm^-4, mm^-6).
    decentering : (2,) tuple
        ``p1, p2`` (mm^-1).
    scale, shear : float
        The affine step (``scx``, ``she`` in radians).
    glass : (3,) tuple
        The glass vector (world units), non-zero.
    image_size : (int, int)
        Width and height in pixels.
    pixel_size : (float, float)
        Sensor pitch (mm).
    media : Media
        What the rays cross (:data:`AIR` by default).
    rms : float
        In-sample reprojection RMS of the fit (px); NaN if not fitted.
    """

    position: tuple
    angles: tuple
    cc: float
    xh: float
    yh: float
    radial: tuple
    decentering: tuple
    scale: float
    shear: float
    glass: tuple
    image_size: tuple
    pixel_size: tuple = (0.01, 0.01)
    media: Media = field(default=AIR)
    rms: float = float("nan")

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "position", _vector(self.position, "position", 3))
        set_(self, "angles", _vector(self.angles, "angles", 3))
        for name in ("cc", "xh", "yh", "scale", "shear"):
            set_(self, name, _number(getattr(self, name), name))
        set_(self, "radial", _vector(self.radial, "radial", 3))
        set_(self, "decentering", _vector(self.decentering, "decentering", 2))
        set_(self, "glass", _vector(self.glass, "glass", 3))
        set_(self, "image_size", as_image_size(self.image_size))
        set_(self, "pixel_size", _vector(np.broadcast_to(np.ravel(self.pixel_size), 2)
                                         if np.size(self.pixel_size) == 1 else self.pixel_size, "pixel_size", 2))
        if not isinstance(self.media, Media):
            raise InputError(f"media: expected a Media, got {type(self.media).__name__}")
        if self.cc <= 0:
            raise InputError(f"cc: the principal distance must be positive, got {self.cc}")
        if self.scale <= 0 or not abs(self.shear) < np.pi / 2:
            raise InputError(f"scale/shear: expected scale > 0 and |shear| < pi/2, got {self.scale}, {self.shear}")
        if min(self.pixel_size) <= 0:
            raise InputError(f"pixel_size: must be positive, got {self.pixel_size}")
        if not np.linalg.norm(self.glass) > 0:
            raise InputError("glass: the glass vector must not be zero (liboptv then projects NaN)")
        set_(self, "rms", float(self.rms) if self.rms is not None else float("nan"))

    # ---- geometry ------------------------------------------------------------------------------
    @property
    def rotation(self) -> np.ndarray:
        """``Dm``, camera to world (liboptv's ``ext_par.dm``)."""
        return rotation_from_angles(self.angles)

    @property
    def K(self) -> np.ndarray:
        """The ideal camera's calibration matrix in the study's pixels: steps 2, 4 and 5 without step 3."""
        (dx, dy), (W, H) = self.pixel_size, self.image_size
        s, c = np.sin(self.shear), np.cos(self.shear)
        f = self.scale * self.cc
        return np.array([[f / dx, f * s / dx, W / 2 - PIXEL_OFFSET + self.scale * (self.xh - s * self.yh) / dx],
                         [0.0, f * c / dy, H / 2 - PIXEL_OFFSET - self.scale * c * self.yh / dy],
                         [0.0, 0.0, 1.0]])

    @property
    def M(self) -> np.ndarray:
        """``K [R | t]``: the camera without lens distortion, in air (a seed only when the media are not)."""
        R, t = camera_frame(self.rotation, np.asarray(self.position))
        return self.K @ np.column_stack([R, t])

    def _sensor(self, pixels) -> np.ndarray:
        """Observed metric sensor coordinates (mm) of the study's pixels (``pixel_to_metric``)."""
        uv = as_points(pixels, "pixels", 2) + PIXEL_OFFSET
        (dx, dy), (W, H) = self.pixel_size, self.image_size
        return np.column_stack([(uv[:, 0] - W / 2) * dx, (H / 2 - uv[:, 1]) * dy])

    def flat(self, pixels) -> np.ndarray:
        """Flat image coordinates (mm; step 2 before the shift) of observed pixels: what
        ``point_positions`` traces rays from. NaN where the distortion cannot be inverted."""
        sensor = undistort_sensor(self._sensor(pixels), self.radial, self.decentering, self.scale, self.shear)
        return sensor - [self.xh, self.yh]

    def correct(self, pixels) -> np.ndarray:
        """Ideal pixels of ``M`` of observed ones: step 5 and 4 undone, step 3 inverted exactly
        (:func:`undistort_sensor`), step 4 and 5 redone."""
        sensor = undistort_sensor(self._sensor(pixels), self.radial, self.decentering, self.scale, self.shear)
        ideal = distort_sensor(sensor, (0.0, 0.0, 0.0), (0.0, 0.0), self.scale, self.shear)
        (dx, dy), (W, H) = self.pixel_size, self.image_size
        return np.column_stack([ideal[:, 0] / dx + W / 2, H / 2 - ideal[:, 1] / dy]) - PIXEL_OFFSET

    def project(self, world) -> np.ndarray:
        """Observed pixels of world points by OpenPTV's own projection: ``optv.imgcoord.image_coordinates``
        then ``optv.transforms.convert_arr_metric_to_pixel``, in the study's pixel convention."""
        world = as_points(world, "world", 3)
        cpar = control_params([self.image_size], self.pixel_size, self.media)
        metric = metric_image_coordinates(calibration(self), cpar, world)
        return metric_to_pixel(cpar, metric) - PIXEL_OFFSET

    def canonical(self) -> "OpenPTVCamera":
        """The same camera with ``scale = 1``: in ``optv`` 0.3.2 the scale multiplies both sensor axes,
        so ``(cc, xh, yh, k1, k2, k3, p1, p2, scx)`` and ``(s cc, s xh, s yh, k1 / s^2, k2 / s^4,
        k3 / s^6, p1 / s, p2 / s, scx / s)`` project every point alike; this is ``s = scx``."""
        s = self.scale
        k1, k2, k3 = self.radial
        p1, p2 = self.decentering
        return replace(self, cc=self.cc * s, xh=self.xh * s, yh=self.yh * s, radial=(k1 / s**2, k2 / s**4, k3 / s**6),
                       decentering=(p1 / s, p2 / s), scale=1.0)

    # ---- a rig of them -------------------------------------------------------------------------
    @staticmethod
    def reconstruct_rig(cameras, pixels, *, degenerate: str = "raise") -> np.ndarray:
        """3-D points by OpenPTV's own ``point_positions`` (rays traced through the media), for
        :meth:`stereocal.methods.RigModel.reconstruct`: each point from the cameras that see it.

        Pixels are turned into flat coordinates by :meth:`flat` (not by liboptv's
        ``distorted_to_flat``, whose affine inverse is not 0.3.2's); a point seen by fewer than two
        cameras is NaN; one whose rays do not meet gives NaN (``degenerate="nan"``) or
        :class:`DegenerateConfigurationError`.
        """
        if degenerate not in ("raise", "nan"):
            raise InputError(f"degenerate: expected 'raise' or 'nan', got {degenerate!r}")
        if len({c.media for c in cameras}) != 1:
            raise InputError("cameras: OpenPTV traces every camera's rays through the same media; these differ")
        n = len(pixels[0])
        flat = np.full((n, len(cameras), 2), np.nan)
        for c, (cam, uv) in enumerate(zip(cameras, pixels)):
            uv = np.asarray(uv, dtype=float)
            seen = np.isfinite(uv).all(axis=1)
            if seen.any():
                with np.errstate(over="ignore", invalid="ignore"):
                    flat[seen, c] = cam.flat(uv[seen])
        out = np.full((n, 3), np.nan)
        visible = np.isfinite(flat).all(axis=2)
        for pattern in np.unique(visible, axis=0):
            if pattern.sum() < 2:
                continue
            rows = np.flatnonzero((visible == pattern).all(axis=1))
            cams = [cameras[c] for c in np.flatnonzero(pattern)]
            cpar = control_params([cams[0].image_size] * len(cams), cams[0].pixel_size, cams[0].media)
            with np.errstate(all="ignore"):
                out[rows] = point_positions(flat[rows][:, pattern], cpar,
                                                    [calibration(c) for c in cams])[0]
        bad = (visible.sum(axis=1) >= 2) & ~np.isfinite(out).all(axis=1)
        if bad.any() and degenerate == "raise":
            raise DegenerateConfigurationError(f"pixels: the rays of {int(bad.sum())} point(s) do not meet "
                                               f"(first row {int(np.flatnonzero(bad)[0])})")
        out[bad] = np.nan
        return out

    # ---- JSON ----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        k1, k2, k3 = self.radial
        p1, p2 = self.decentering
        return {"model": "openptv", "position": list(self.position), "angles": list(self.angles),
                "cc": self.cc, "xh": self.xh, "yh": self.yh, "k1": k1, "k2": k2, "k3": k3, "p1": p1, "p2": p2,
                "scale": self.scale, "shear": self.shear, "glass": list(self.glass),
                "image_size": list(self.image_size), "pixel_size": list(self.pixel_size),
                "media": self.media.to_dict(), "rms": self.rms, "M": self.M.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "OpenPTVCamera":
        """The camera :meth:`to_dict` described; every field checked, a one-line
        :class:`InputError` naming the first bad one (a stored ``M`` must be the camera's)."""
        keys = ("model", "position", "angles", "cc", "xh", "yh", "k1", "k2", "k3", "p1", "p2", "scale", "shear",
                "glass", "image_size", "pixel_size")
        require_fields(d, keys, "d", "the output of OpenPTVCamera.to_dict")
        if d["model"] != "openptv":
            raise InputError(f"model: expected 'openptv', got {d['model']!r}")
        num = {k: number_field(d, k) for k in ("cc", "xh", "yh", "k1", "k2", "k3", "p1", "p2", "scale", "shear")}
        camera = cls(position=_vector(d["position"], "position", 3), angles=_vector(d["angles"], "angles", 3),
                     cc=num["cc"], xh=num["xh"], yh=num["yh"], radial=(num["k1"], num["k2"], num["k3"]),
                     decentering=(num["p1"], num["p2"]), scale=num["scale"], shear=num["shear"],
                     glass=_vector(d["glass"], "glass", 3), image_size=d["image_size"],
                     pixel_size=_vector(d["pixel_size"], "pixel_size", 2),
                     media=Media.from_dict(d["media"]) if d.get("media") is not None else AIR,
                     rms=number_field(d, "rms", required=False))
        check_stored_M(d, camera.M)
        return camera
