"""The ``openptv`` method: OpenPTV's camera fitted by least squares on OpenPTV's own projection.

:func:`fit_openptv_camera` starts from the project's DLT (eq. 5) decomposed by RQ
(:func:`camera_from_projection`, exact for every camera OpenPTV's model holds) and minimises the
reprojection error of ``optv.imgcoord.image_coordinates`` + ``convert_arr_metric_to_pixel``
(Levenberg-Marquardt; in air with the model's Jacobian written out, through media by finite
differences), freeing the parameters in three stages:
exterior (``X0``, the angles), then interior (``cc, xh, yh`` and the shear), then the lens
(``k1, k2, k3, p1, p2``). The scale stays 1: in ``optv`` 0.3.2 it is redundant (see
:meth:`~stereocal.openptv.model.OpenPTVCamera.canonical`). This is how OpenPTV's maintainers fit
it in their published comparison with proPTV and MyPTV (a minimiser over the parameters of
``image_coordinates``), without liboptv's own ``orient()`` (``full_calibration``), which on
exact data moves a camera away from the truth once it has a radial term and fails when one is
freed, nor ``external_calibration``, which kills the process with more than 5 points.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.optimize
from scipy.spatial.transform import Rotation

from ..baselines.common import calibration_points, check_image_size, reprojection_rms
from ..camera import project as project_pinhole
from ..errors import ConvergenceError, DegenerateConfigurationError, InputError
from ..linear import decompose_projection, fit_dlt
from ..validation import as_matrix, as_points
from .liboptv import calibration, control_params, metric_image_coordinates, metric_to_pixel, require_optv
from .model import (AIR, PIXEL_OFFSET, Media, OpenPTVCamera, angles_from_rotation, camera_frame,
                    rotation_from_angles)

__all__ = ["fit_openptv_camera", "camera_from_projection", "openptv_from_model", "as_pixel_pitch", "STAGES",
           "MIN_OPENPTV_POINTS"]

#: 15 free parameters: at least 8 points (16 residuals).
MIN_OPENPTV_POINTS = 8
#: The fit's stages, in order: the parameters each frees (cumulative).
STAGES = (("exterior", ("x0", "y0", "z0", "omega", "phi", "kappa")),
          ("interior", ("cc", "xh", "yh", "shear", "aspect")),
          ("lens", ("k1", "k2", "k3", "p1", "p2")))
#: The fit's parameter vector: a rotation increment (3), X0 (3), cc, xh, yh, shear, the lens
#: terms made dimensionless by the half sensor diagonal r0 (k1 r0^2, k2 r0^4, k3 r0^6, p1 r0, p2 r0),
#: and the pixel height's factor (fitted only with ``fit_pixel_aspect``).
_PARAMETERS = ("rot0", "rot1", "rot2", "x0", "y0", "z0", "cc", "xh", "yh", "shear", "k1", "k2", "k3", "p1", "p2",
               "aspect")


def as_pixel_pitch(pixel_size) -> tuple[float, float]:
    """``(dx, dy)`` in mm from one positive number or two."""
    values = np.ravel(np.asarray(pixel_size, dtype=float)) if np.ndim(pixel_size) else np.array([pixel_size] * 2,
                                                                                                dtype=float)
    if values.shape != (2,) or not np.isfinite(values).all() or values.min() <= 0:
        raise InputError(f"pixel_size: expected one or two positive pixel pitches in mm, got {pixel_size!r}")
    return float(values[0]), float(values[1])


def _glass(media: Media, Dm: np.ndarray) -> np.ndarray:
    """The media's glass vector, or in air the camera's backward axis (any wall the rays cross works)."""
    return np.asarray(media.glass, dtype=float) if media.glass is not None else Dm[:, 2].copy()


def camera_from_projection(M, *, image_size, pixel_size=0.01, media: Media | None = None) -> OpenPTVCamera:
    """OpenPTV's camera without lens distortion closest to the pinhole ``M`` (study pixels).

    ``M ~ K [R | t]`` by RQ (:func:`~stereocal.linear.decompose_projection`); OpenPTV's ``K`` is
    ``scx cc [[1/dx, sin(she)/dx], [0, cos(she)/dy]]`` plus the principal point, so ``she`` is
    the angle of ``K``'s second column and ``cc`` the geometric mean of its two column lengths
    (equal, and the result exact, when ``K`` is an OpenPTV camera's), ``xh, yh`` from the
    principal point, ``Dm = R^T diag(1, -1, -1)`` and ``X0 = -R^T t``.

    Raises
    ------
    DegenerateConfigurationError
        ``M`` is not a finite camera.
    """
    size = check_image_size(image_size)
    dx, dy = as_pixel_pitch(pixel_size)
    media = AIR if media is None else media
    dec = decompose_projection(as_matrix(M, "M", (3, 4)), method="rq")
    K = dec.K
    col1, col2 = K[0, 0] * dx, np.hypot(K[0, 1] * dx, K[1, 1] * dy)
    shear = float(np.arctan2(K[0, 1] * dx, K[1, 1] * dy))
    cc = float(np.sqrt(col1 * col2))
    s, c = np.sin(shear), np.cos(shear)
    yh = (size[1] / 2 - PIXEL_OFFSET - K[1, 2]) * dy / c
    xh = (K[0, 2] - size[0] / 2 + PIXEL_OFFSET) * dx + s * yh
    Dm = dec.R.T @ np.diag([1.0, -1.0, -1.0])
    return OpenPTVCamera(position=tuple(-dec.R.T @ dec.t), angles=tuple(angles_from_rotation(Dm)), cc=cc, xh=xh, yh=yh,
                         radial=(0.0, 0.0, 0.0), decentering=(0.0, 0.0), scale=1.0, shear=shear,
                         glass=tuple(_glass(media, Dm)), image_size=size, pixel_size=(dx, dy), media=media)


class _Problem:
    """The reprojection residuals of OpenPTV's own projection, as a function of the :data:`_PARAMETERS`."""

    def __init__(self, start: OpenPTVCamera, world: np.ndarray, image: np.ndarray):
        self.start, self.world, self.target = start, world, image + PIXEL_OFFSET  # OpenPTV's pixels
        self.Dm0 = start.rotation
        self.r0 = 0.5 * float(np.hypot(start.image_size[0] * start.pixel_size[0],
                                       start.image_size[1] * start.pixel_size[1]))
        self.cpar = control_params([start.image_size], start.pixel_size, start.media)
        self.cal = calibration(start)

    def x0(self) -> np.ndarray:
        s, r0 = self.start, self.r0
        k1, k2, k3 = s.radial
        p1, p2 = s.decentering
        return np.array([0.0, 0.0, 0.0, *s.position, s.cc, s.xh, s.yh, s.shear,
                         k1 * r0**2, k2 * r0**4, k3 * r0**6, p1 * r0, p2 * r0, 1.0])

    def fields(self, x: np.ndarray) -> dict:
        Dm = Rotation.from_rotvec(x[:3]).as_matrix() @ self.Dm0
        r0 = self.r0
        return {"position": x[3:6], "angles": angles_from_rotation(Dm), "cc": x[6], "xh": x[7], "yh": x[8],
                "shear": x[9], "radial": (x[10] / r0**2, x[11] / r0**4, x[12] / r0**6),
                "decentering": (x[13] / r0, x[14] / r0),
                "pixel_size": (self.start.pixel_size[0], self.start.pixel_size[1] * x[15])}

    def residuals(self, x: np.ndarray) -> np.ndarray:
        f, cal = self.fields(x), self.cal
        cal.set_pos(np.asarray(f["position"], dtype=float))
        cal.set_angles(np.asarray(f["angles"], dtype=float))
        cal.set_primary_point(np.array([f["xh"], f["yh"], f["cc"]]))
        cal.set_radial_distortion(np.array(f["radial"]))
        cal.set_decentering(np.array(f["decentering"]))
        cal.set_affine_trans(np.array([self.start.scale, f["shear"]]))
        self.cpar.set_pixel_size(f["pixel_size"])
        metric = metric_image_coordinates(cal, self.cpar, self.world)
        r = (metric_to_pixel(self.cpar, metric) - self.target).ravel()
        return np.where(np.isfinite(r), r, 1e6)  # a step that sends a point to infinity is refused

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """d residuals / d x of the model's formulas (:mod:`stereocal.openptv.model`, steps 1-5), whose
        values equal liboptv's projection to round-off in air; a search direction only (the residuals
        stay liboptv's), and only in air (the fit takes finite differences through media)."""
        f, W = self.fields(x), self.world
        Dm = rotation_from_angles(f["angles"])
        d = W - np.asarray(f["position"])
        Xc = d @ Dm  # Dm^T d, row by row
        cc, scx, she = f["cc"], self.start.scale, f["shear"]
        inv = 1.0 / Xc[:, 2]
        xf, yf = -cc * Xc[:, 0] * inv, -cc * Xc[:, 1] * inv
        gx = np.column_stack([-cc * inv, np.zeros_like(inv), -xf * inv])  # d xf / d Xc
        gy = np.column_stack([np.zeros_like(inv), -cc * inv, -yf * inv])
        # d Xc / d w = Dm^T [d]x J_l(w); d Xc / d X0 = -Dm^T
        w = x[:3]
        theta = float(np.linalg.norm(w))
        Wx = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        Jl = np.eye(3) if theta < 1e-12 else (np.eye(3) + (1 - np.cos(theta)) / theta**2 * Wx
                                              + (theta - np.sin(theta)) / theta**3 * Wx @ Wx)
        dx_ = np.einsum("ij,njk->nik", Dm.T, _cross_matrices(d)) @ Jl  # (N, 3, 3)
        geo = np.concatenate([dx_, np.broadcast_to(-Dm.T, dx_.shape)], axis=2)  # d Xc / d (w, X0)
        x_, y_ = xf + f["xh"], yf + f["yh"]
        (k1, k2, k3), (p1, p2), r0 = f["radial"], f["decentering"], self.r0
        r2 = x_ * x_ + y_ * y_
        fr = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        g = k1 + r2 * (2 * k2 + 3 * k3 * r2)
        jxx, jyy = fr + 2 * x_ * x_ * g + 6 * p1 * x_ + 2 * p2 * y_, fr + 2 * y_ * y_ * g + 6 * p2 * y_ + 2 * p1 * x_
        jxy = 2 * x_ * y_ * g + 2 * p1 * y_ + 2 * p2 * x_
        # d (xd, yd) / d (x, y) times d (x, y) / d (w, X0, cc, xh, yh)
        dxy = np.stack([np.einsum("nk,nkj->nj", gx, geo), np.einsum("nk,nkj->nj", gy, geo)], axis=1)  # (N, 2, 6)
        dxy = np.concatenate([dxy, np.stack([np.column_stack([xf / cc, np.ones_like(xf), np.zeros_like(xf)]),
                                             np.column_stack([yf / cc, np.zeros_like(yf), np.ones_like(yf)])],
                                            axis=1)], axis=2)  # (N, 2, 9)
        dd = np.stack([jxx[:, None] * dxy[:, 0] + jxy[:, None] * dxy[:, 1],
                       jxy[:, None] * dxy[:, 0] + jyy[:, None] * dxy[:, 1]], axis=1)
        lens = np.stack([np.column_stack([x_ * r2 / r0**2, x_ * r2**2 / r0**4, x_ * r2**3 / r0**6,
                                          (r2 + 2 * x_ * x_) / r0, 2 * x_ * y_ / r0]),
                         np.column_stack([y_ * r2 / r0**2, y_ * r2**2 / r0**4, y_ * r2**3 / r0**6,
                                          2 * x_ * y_ / r0, (r2 + 2 * y_ * y_) / r0])], axis=1)  # (N, 2, 5)
        xd = x_ * fr + p1 * (r2 + 2 * x_ * x_) + 2 * p2 * x_ * y_
        yd = y_ * fr + p2 * (r2 + 2 * y_ * y_) + 2 * p1 * x_ * y_
        sh, ch = np.sin(she), np.cos(she)
        dshe = np.stack([-scx * ch * yd, -scx * sh * yd], axis=1)[:, :, None]  # d (x1, y1) / d she
        dd = np.concatenate([dd[:, :, :9], np.zeros_like(dshe), lens], axis=2)  # (N, 2, 15) before the affine step
        affine = scx * np.array([[1.0, -sh], [0.0, ch]])
        d1 = np.einsum("ij,njk->nik", affine, dd)
        d1[:, :, 9:10] = dshe
        dx, dy = f["pixel_size"]
        J = np.empty((len(W), 2, 16))
        J[:, 0, :15], J[:, 1, :15] = d1[:, 0] / dx, -d1[:, 1] / dy
        J[:, 0, 15], J[:, 1, 15] = 0.0, scx * ch * yd / (dy * x[15])  # v = H/2 - y1 / (dy0 a)
        return J.reshape(-1, 16)

    def camera(self, x: np.ndarray, rms: float) -> OpenPTVCamera:
        f = self.fields(x)
        glass = _glass(self.start.media, rotation_from_angles(f["angles"]))
        return replace(self.start, **{k: (tuple(v) if np.ndim(v) else float(v)) for k, v in f.items()},
                       glass=tuple(glass), rms=rms)


def _cross_matrices(v: np.ndarray) -> np.ndarray:
    """``[v]x`` of each row of ``v``: shape (N, 3, 3)."""
    out = np.zeros((len(v), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


def _solve(fun, x0: np.ndarray, what: str, jac="2-point") -> np.ndarray:
    """Levenberg-Marquardt (MINPACK) with the tolerances of :func:`~stereocal.baselines.common.least_squares`,
    and room for the finite-difference Jacobian (16 evaluations each) of a strong lens: up to 20,000
    evaluations, where the real sets need at most about 2,000 per stage."""
    result = scipy.optimize.least_squares(fun, x0, jac=jac, method="lm", x_scale="jac", ftol=1e-14, xtol=1e-14,
                                          gtol=1e-14, max_nfev=20000)
    if result.status <= 0 or not np.all(np.isfinite(result.x)):
        raise ConvergenceError(f"world/image: {what} did not converge ({result.message})")
    return result.x


def _free_mask(stage: int, fit_pixel_aspect: bool) -> np.ndarray:
    names = {n for _, group in STAGES[: stage + 1] for n in group} - (set() if fit_pixel_aspect else {"aspect"})
    angles = {"omega", "phi", "kappa"}
    return np.array([(n in names) or (n.startswith("rot") and bool(angles & names)) for n in _PARAMETERS])


def fit_openptv_camera(world, image, *, image_size, pixel_size=0.01, media: Media | None = None,
                       fit_pixel_aspect: bool = False) -> OpenPTVCamera:
    """Calibrate one camera in OpenPTV's model from one view of a 3-D target.

    Parameters
    ----------
    world : array_like, shape (N, 3)
        World points, not coplanar, N >= :data:`MIN_OPENPTV_POINTS`.
    image : array_like, shape (N, 2)
        Their observed pixels (the study's convention: the top-left pixel's centre at (0, 0)).
    image_size : (int, int)
        Width and height in pixels.
    pixel_size : float or (float, float)
        The sensor's pitch in mm (nominal: it sets OpenPTV's metric units, not the fit's quality).
    media : Media, optional
        What the rays cross (air by default).
    fit_pixel_aspect : bool
        Also fit the pixel height (``ptv.par``'s ``pix_y``) with ``pix_x`` held: ``optv`` 0.3.2's
        model has no aspect ratio of its own (its scale multiplies both axes), so a camera whose
        ``fy / fx`` is not ``cos(she) pix_x / pix_y`` cannot be held with the nominal pitch. Off by
        default: OpenPTV's users give the pitch; the study's synthetic cameras (``fy / fx`` 0.955
        and 0.949) need it.

    Returns
    -------
    OpenPTVCamera
        Its ``rms`` is the in-sample reprojection RMS (px).

    Raises
    ------
    InputError
        ``optv`` is not installed, or bad arguments.
    DegenerateConfigurationError
        Too few, coplanar or duplicated points, or the points lie behind the DLT's camera.
    ConvergenceError
        A stage of the fit did not converge.

    Notes
    -----
    The start is :func:`camera_from_projection` of the normalised DLT of all the points; the
    stages of :data:`STAGES` each run Levenberg-Marquardt from the previous one's result, which
    never ends above its start (the DLT camera with its aspect made OpenPTV's).
    """
    require_optv()
    world, image = calibration_points(world, image, min_count=MIN_OPENPTV_POINTS, who="OpenPTV's model")
    media = AIR if media is None else media
    if not isinstance(media, Media):
        raise InputError(f"media: expected a stereocal.openptv.Media, got {type(media).__name__}")
    start = camera_from_projection(fit_dlt(world, image), image_size=image_size, pixel_size=pixel_size, media=media)
    R, t = camera_frame(start.rotation, np.asarray(start.position))
    if np.median(world @ R[2] + t[2]) <= 0:
        raise DegenerateConfigurationError("world: the points lie behind the DLT's camera (a left-handed world "
                                           "frame, which OpenPTV's rotation cannot represent)")
    problem = _Problem(start, world, image)
    x = problem.x0()
    for stage in range(len(STAGES)):
        free = _free_mask(stage, bool(fit_pixel_aspect))

        def residuals(y, free=free):
            full = x.copy()
            full[free] = y
            return problem.residuals(full)

        def jacobian(y, free=free):
            full = x.copy()
            full[free] = y
            return problem.jacobian(full)[:, free]

        x = x.copy()
        x[free] = _solve(residuals, x[free], f"OpenPTV's model ({STAGES[stage][0]} stage)",
                         jac=jacobian if media.is_air else "2-point")
    rms = reprojection_rms(problem.residuals(x).reshape(-1, 2), np.zeros((len(world), 2)))
    return problem.camera(x, rms)


def _box_points(world_box, n: int) -> np.ndarray:
    box = as_matrix(world_box, "world_box", (2, 3))
    if not (box[1] > box[0]).all():
        raise InputError(f"world_box: expected the lowest and the highest corner, (2, 3), got {box.tolist()}")
    axes = [np.linspace(box[0, k], box[1, k], n) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def _in_image(uv: np.ndarray, size) -> np.ndarray:
    """Which pixels (the study's convention) lie on the image."""
    return np.isfinite(uv).all(axis=1) & (uv >= -0.5).all(axis=1) & (uv <= np.subtract(size, 0.5)).all(axis=1)


def openptv_from_model(camera_model, *, image_size, pixel_size=0.01, world_box, media: Media | None = None,
                       fit_pixel_aspect: bool = False):
    """A camera of another method in OpenPTV's model, and the largest deviation of its projection (px).

    Parameters
    ----------
    camera_model
        A camera model of :mod:`stereocal.methods` with ``M`` (and ``project``, for a lens).
    image_size : (int, int)
    pixel_size : float or (float, float)
        The pitch OpenPTV's files will use (mm).
    world_box : array_like, shape (2, 3)
        The lowest and highest corner of the calibrated volume (world units).
    fit_pixel_aspect : bool
        Fit the pixel height too (``pixel_size`` gives the width): the height this camera needs.

    Returns
    -------
    (OpenPTVCamera, float)
        The camera, and the largest distance (px) between its projection and ``camera_model``'s
        over a 9 x 9 x 9 grid of the box and the 8 x 8 x 8 grid of its cells' centres (the points
        in front of the camera whose pinhole and lens projections both fall inside the image): 0
        up to round-off where OpenPTV holds the camera exactly (a DLT with OpenPTV's aspect, an
        OpenPTV camera), else the fit's misfit over the volume, which includes how the source
        model extrapolates where no calibration point was (a box much larger than the points
        judges that too).

    Raises
    ------
    InputError
        The camera was fitted with its world frame mirrored (a left-handed frame: OpenPTV's
        rotation is proper, and a file in the mirrored frame would silently put every point at
        ``-Z``); it has no projection; or too few grid points fall in the image.

    Notes
    -----
    Exact first: :func:`camera_from_projection` of ``M``, kept if it reproduces the camera's
    projection to 1e-6 px. Otherwise OpenPTV's model is fitted (:func:`fit_openptv_camera`) to the
    camera's projection of the 9 x 9 x 9 grid. The pixel convention is converted on the way
    (OpenPTV's pixel centres are at half-integers).
    """
    media = AIR if media is None else media
    if hasattr(camera_model, "inner") and hasattr(camera_model, "axis"):
        raise InputError("camera: fitted with the world frame mirrored (left-handed relative to the image); "
                         "OpenPTV's rotation is proper and cannot hold it: negate one world axis of the points "
                         "and recalibrate")
    if not hasattr(camera_model, "M"):
        raise InputError(f"camera: a {type(camera_model).__name__} has no projection matrix; OpenPTV's model "
                         "is a pinhole camera with a lens")
    pitch = as_pixel_pitch(pixel_size)
    if isinstance(camera_model, OpenPTVCamera) and camera_model.media == media and \
            camera_model.image_size == check_image_size(image_size) and (
            camera_model.pixel_size == pitch or (fit_pixel_aspect and camera_model.pixel_size[0] == pitch[0])):
        return camera_model, 0.0
    project = getattr(camera_model, "project", None)
    if project is None:
        raise InputError(f"camera: a {type(camera_model).__name__} cannot project world points")
    fit_grid, check_grid = _box_points(world_box, 9), _box_points(world_box, 17)[1::2]
    size = check_image_size(image_size)
    M = np.asarray(camera_model.M, dtype=float)
    front = np.sign(np.median(np.c_[fit_grid, np.ones(len(fit_grid))] @ M[2]))
    if np.linalg.det(front * M[:, :3]) < 0:
        raise InputError("camera: world_box lies behind the camera of its projection matrix: its world frame is "
                         "left-handed relative to the image (OpenPTV's rotation is proper and cannot hold it: negate "
                         "one world axis of the points and recalibrate), or world_box is not the calibrated volume")
    candidate = camera_from_projection(M, image_size=size, pixel_size=pixel_size, media=media)
    grid = np.vstack([fit_grid, check_grid])
    target = as_points(project(grid), "projection", 2)
    # seen: in front, and inside the image both ideally (M) and through the lens, which outside the
    # calibrated field can fold points from far outside the view back into the image
    ideal = project_pinhole(M, grid)
    inside = (np.c_[grid, np.ones(len(grid))] @ (front * M[2]) > 0) & _in_image(target, size) & _in_image(ideal, size)
    if inside[: len(fit_grid)].sum() < MIN_OPENPTV_POINTS:
        raise InputError("world_box: fewer than 8 points of its grid project inside the image")
    deviation = float(np.linalg.norm(candidate.project(grid[inside]) - target[inside], axis=1).max())
    if deviation > 1e-6:
        fit_inside = inside[: len(fit_grid)]
        candidate = fit_openptv_camera(fit_grid[fit_inside], target[: len(fit_grid)][fit_inside], image_size=size,
                                       pixel_size=pixel_size, media=media, fit_pixel_aspect=fit_pixel_aspect)
        deviation = float(np.linalg.norm(candidate.project(grid[inside]) - target[inside], axis=1).max())
    return candidate, deviation
