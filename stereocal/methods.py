"""One interface for every calibration method of the study.

A *camera model* is anything with a 3x4 projection matrix ``M`` and a method
``correct(pixels)`` that maps observed pixels to the ideal pinhole pixels of that
``M`` (identity for the linear model, the polynomial of eq. 7 for the paper's
method, lens undistortion for Tsai, OpenCV and the true cameras), plus
``to_dict()`` for JSON; models with a forward lens model also have
``project(world)``. A :class:`RigModel` holds one per camera and reconstructs
3-D points by correcting every image and triangulating (eq. 9), unless the
cameras' class reconstructs a rig itself (a classmethod ``reconstruct_rig(cameras,
pixels, degenerate=...)``: the Soloff polynomial, which has no ideal image, and
whose ``M`` only starts its triangulation; OpenPTV's ``point_positions`` for
:class:`~stereocal.openptv.OpenPTVCamera`).

Methods are fitted by name with :func:`fit_method`:

=================  ============================================================
``linear``         DLT (eq. 5) on all or on ``n_central`` points; no correction
``paper``          the paper's polynomial correction (Section 4), see :mod:`.correction`
``improved``       the same, with central points and orders (up to 6) chosen by cross-validation
``radial``         the same steps 2-3 after a first step from every point: the radial alignment
                   constraint in linear form (:mod:`.radial`); orders (up to 6) by cross-validation
``tsai``           Tsai's two-step calibration with kappa1, see :mod:`.baselines`
``tsai_full``      the same followed by a full refinement (principal point included)
``opencv``         ``cv2.calibrateCamera``, full Brown-Conrady model
``opencv_k1``      ``cv2.calibrateCamera`` with k1 only (a Tsai-like reference)
``opencv_tilted``  ``cv2.calibrateCamera`` with the tilted-sensor model
``soloff``         the Soloff volume polynomial (proPTV's 19 terms), see :mod:`.baselines.soloff`
``openptv``        OpenPTV's model, projected by OpenPTV's own code (``optv``), see :mod:`.openptv`
``oracle``         the true cameras (synthetic data only): the noise floor
=================  ============================================================

Each camera is calibrated on the points it sees. Methods that need a proper
rotation (Tsai, OpenCV, OpenPTV) cannot represent a world frame that is left-handed
relative to the image; for them such a frame is mirrored (Z to -Z) before the
fit and mapped back after it (:class:`MirroredCamera`), and the model's
``notes`` say so.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, Protocol

import numpy as np

from . import baselines
from .camera import Camera, project
from .correction import PaperCamera, PaperOptions, central_points
from .errors import InputError, StereocalError
from .linear import fit_dlt, left_handed
from .openptv import OpenPTVCamera, fit_openptv_camera
from .sweep import OrderSelection, fit_paper_rig
from .triangulation import triangulate
from .validation import as_image_sizes, as_matrix, as_points

__all__ = ["CameraModel", "LinearCamera", "MirroredCamera", "RigModel", "fit_method", "method_fitter",
           "corrected_triangulation", "camera_from_dict", "METHOD_NAMES", "IMPROVED_DEFAULTS", "RADIAL_DEFAULTS",
           "OPENPTV_DEFAULTS", "ROTATION_METHODS"]


class CameraModel(Protocol):
    M: np.ndarray

    def correct(self, pixels) -> np.ndarray: ...

    def to_dict(self) -> dict: ...


@dataclass(frozen=True, eq=False)
class LinearCamera:
    """The linear model: ``M`` from the DLT, observed pixels taken as ideal."""

    M: np.ndarray

    def correct(self, pixels) -> np.ndarray:
        return as_points(pixels, "pixels", 2)

    def project(self, world) -> np.ndarray:
        return project(self.M, world)

    def to_dict(self) -> dict:
        return {"model": "linear", "M": np.asarray(self.M).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "LinearCamera":
        return cls(as_matrix(d["M"], "M", (3, 4)))


@dataclass(frozen=True, eq=False)
class MirroredCamera:
    """A camera model fitted in a world frame with one axis negated, mapped back to the caller's.

    If ``inner`` was fitted to world points ``X D`` (``D`` the identity with
    ``-1`` at ``axis``), then ``M = M_inner diag(D, 1)`` projects the caller's
    points, and the image side (``correct``) is unchanged.
    """

    inner: object
    axis: int = 2

    @property
    def _flip(self) -> np.ndarray:
        d = np.ones(3)
        d[self.axis] = -1.0
        return d

    @property
    def M(self) -> np.ndarray:
        return self.inner.M * np.append(self._flip, 1.0)

    def correct(self, pixels) -> np.ndarray:
        return self.inner.correct(pixels)

    def project(self, world) -> np.ndarray:
        return self.inner.project(as_points(world, "world", 3) * self._flip)

    @staticmethod
    def reconstruct_rig(cameras, pixels, *, degenerate: str = "raise") -> np.ndarray:
        """The inner cameras' own rig reconstruction (``reconstruct_rig`` of their class) in the mirrored
        frame, mapped back; without one, each image corrected and eq. (9), as for any rig."""
        kinds = {type(c.inner) for c in cameras}
        own = getattr(kinds.pop(), "reconstruct_rig", None) if len(kinds) == 1 else None
        if own is None or len({c.axis for c in cameras}) != 1:
            return corrected_triangulation(cameras, pixels, degenerate=degenerate)
        return own([c.inner for c in cameras], pixels, degenerate=degenerate) * cameras[0]._flip

    def to_dict(self) -> dict:
        return {"model": "mirrored", "mirrored_axis": "XYZ"[self.axis], "M": self.M.tolist(),
                "inner": self.inner.to_dict()}


def camera_from_dict(d: dict):
    """Rebuild a camera model from its ``to_dict()`` (the ``"model"`` field says which)."""
    if not isinstance(d, dict) or "model" not in d:
        raise InputError("camera: expected an object with a 'model' field")
    kind = d["model"]
    if not isinstance(kind, str):
        raise InputError(f"camera: 'model' must be a string, got {type(kind).__name__}")
    try:
        if kind == "mirrored":
            if not isinstance(d["inner"], dict) or d["inner"].get("model") == "mirrored":
                raise InputError("camera (mirrored): 'inner' must be the object of a camera that is not mirrored")
            axis = d["mirrored_axis"]
            if axis not in ("X", "Y", "Z"):
                raise InputError(f"camera (mirrored): mirrored_axis: expected 'X', 'Y' or 'Z', got {axis!r:.40}")
            return MirroredCamera(camera_from_dict(d["inner"]), "XYZ".index(axis))
        if kind == "linear":
            return LinearCamera.from_dict(d)
        if kind == "paper":
            return PaperCamera.from_dict(d)
        if kind == "tsai":
            return baselines.TsaiCamera.from_dict(d)
        if kind == "soloff":
            return baselines.SoloffCamera.from_dict(d)
        if str(kind).startswith("opencv"):
            return baselines.OpenCVCamera.from_dict(d)
        if kind == "openptv":
            return OpenPTVCamera.from_dict(d)
        if kind == "camera":
            return Camera.from_dict(d)
    except StereocalError:
        raise
    except (KeyError, TypeError, ValueError, OverflowError, AttributeError, IndexError) as exc:
        raise InputError(f"camera ({kind}): missing or malformed field ({exc.__class__.__name__}: {exc})") from None
    raise InputError(f"camera: unknown model {str(kind)[:40]!r}")


def corrected_triangulation(cameras, pixels, *, degenerate: str = "raise") -> np.ndarray:
    """3-D points of every camera's pixels (NaN: not seen): each image corrected (``correct``), then eq. (9)."""
    corrected = []
    for cam, uv in zip(cameras, pixels):
        uv = np.asarray(uv, dtype=float)
        seen = ~np.isnan(uv).any(axis=1)
        out = np.full(uv.shape, np.nan)
        if seen.any():
            with np.errstate(over="ignore", invalid="ignore"):
                out[seen] = cam.correct(uv[seen])
        if degenerate == "nan":
            out[~np.isfinite(out).all(axis=1)] = np.nan
        corrected.append(out)
    return triangulate([c.M for c in cameras], corrected, degenerate=degenerate)


@dataclass(frozen=True, eq=False)
class RigModel:
    """A calibrated rig: one camera model per camera, and how they were obtained.

    Attributes
    ----------
    name : str
        The method.
    cameras : tuple
        One camera model per camera (:class:`CameraModel`).
    selection : dict, optional
        How the paper's method chose its orders (and central points).
    notes : tuple of str
        Remarks for the user (e.g. a mirrored world frame).
    """

    name: str
    cameras: tuple
    selection: dict | None = None
    notes: tuple = ()

    @property
    def left(self):
        return self.cameras[0]

    @property
    def right(self):
        return self.cameras[1]

    @property
    def orders(self) -> tuple[int, ...] | None:
        """``(P_1, Q_1, ..., P_C, Q_C)`` of the paper's method, else None."""
        if not all(isinstance(c, PaperCamera) for c in self.cameras):
            return None
        return tuple(o for c in self.cameras for o in c.orders)

    def orders_text(self, names=None) -> str:
        """``"4/4, 4/4"`` (or ``"L 4/4, R 4/4"`` with camera names); else the cameras' own ``describe()``
        (the Soloff terms fitted), or empty."""
        names = names or [""] * len(self.cameras)
        if self.orders is None:
            if not all(hasattr(c, "describe") for c in self.cameras):
                return ""
            return ", ".join(f"{n} {c.describe()}".strip() for n, c in zip(names, self.cameras))
        return ", ".join(f"{n} {c.orders[0]}/{c.orders[1]}".strip() for n, c in zip(names, self.cameras))

    def reconstruct(self, *pixels, degenerate: str = "raise") -> np.ndarray:
        """3-D points from every camera's pixels (NaN: not seen): correct each image, then eq. (9).

        ``degenerate="nan"`` leaves a point empty where its rays do not meet (or its correction
        overflows) instead of refusing the batch (:func:`~stereocal.triangulation.triangulate`).
        """
        if len(pixels) != len(self.cameras):
            raise InputError(f"pixels: {len(pixels)} pixel arrays for {len(self.cameras)} cameras")
        kinds = {type(c) for c in self.cameras}
        own = getattr(kinds.pop(), "reconstruct_rig", None) if len(kinds) == 1 else None
        if own is not None:  # a model that reconstructs a rig itself (Soloff's polynomial, OpenPTV's point_positions)
            return own(self.cameras, [np.asarray(uv, dtype=float) for uv in pixels], degenerate=degenerate)
        return corrected_triangulation(self.cameras, pixels, degenerate=degenerate)

    def reconstruct_points(self, points) -> np.ndarray:
        return self.reconstruct(*points.pixels)

    def to_dict(self) -> dict:
        out = {"cameras": [c.to_dict() for c in self.cameras]}
        if self.selection is not None:
            out["selection"] = self.selection
        return out


def fit_linear_camera(world, image, *, image_size=None, formulation: str = "normalized",
                      n_central: int | None = None) -> LinearCamera:
    """DLT (eq. 5) on all points, or with ``n_central`` on the points nearest the image
    centre only (:func:`~stereocal.correction.central_points`, the linear fit of the
    paper's step 1; the centre of ``image_size``, else of the points' bounding box)."""
    if n_central is not None:
        image = np.asarray(image, dtype=float)
        centre = (np.asarray(image_size, dtype=float) / 2.0 if image_size is not None
                  else (np.nanmin(image, axis=0) + np.nanmax(image, axis=0)) / 2.0)
        idx = central_points(image, int(n_central), centre, np.asarray(world, dtype=float))
        world, image = np.asarray(world, dtype=float)[idx], image[idx]
    return LinearCamera(fit_dlt(world, image, formulation=formulation))


#: Methods whose lens model needs a proper rotation (a right-handed world frame).
ROTATION_METHODS = ("tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted", "openptv")


def _per_camera(fit_camera: Callable, *, rotation: bool) -> Callable:
    """A rig fitter from a per-camera fitter ``(world, image, image_size=..., **opts)``.

    With ``rotation=True`` a world frame that is left-handed relative to a
    camera's image is mirrored for that camera (:class:`MirroredCamera`).
    """

    def fit(points, *, image_size, name, **options):
        sizes = as_image_sizes(image_size, points.n_cameras)
        cameras, mirrored = [], []
        for c in range(points.n_cameras):
            world, image = points.view(c)
            if rotation and left_handed(world, image):
                flip = np.array([1.0, 1.0, -1.0])
                cameras.append(MirroredCamera(fit_camera(world * flip, image, image_size=sizes[c], **options)))
                mirrored.append(points.names[c] or "1")
            else:
                cameras.append(fit_camera(world, image, image_size=sizes[c], **options))
        notes = ()
        if mirrored:
            notes = (f"the world frame is left-handed relative to the image of camera(s) {', '.join(mirrored)}; "
                     "methods that need a rotation are fitted with Z mirrored (Z -> -Z) and mapped back",)
        return RigModel(name, tuple(cameras), notes=notes)

    return fit


#: The improved variant of notebook 06: the paper's method with the number of
#: central points and the orders (up to 6) both chosen by cross-validation.
IMPROVED_DEFAULTS = {"candidate_orders": (4, 5, 6), "candidate_n_central": (21, 50, 100, 200), "scope": "per-camera",
                     "min_points_per_term": 2.0}
#: The radial first step (:mod:`.radial`, issue 28): every point in step 1, Hartley's normalised DLT in
#: step 3 (so nothing depends on where the world origin lies), orders up to 6 by cross-validation per camera.
RADIAL_DEFAULTS = {"first_step": "radial", "formulation": "normalized", "candidate_orders": (2, 3, 4, 5, 6),
                   "scope": "per-camera", "min_points_per_term": 2.0}
#: The openptv method's options: the pixel height fitted with the nominal pitch's width held
#: (:func:`~stereocal.openptv.fit_openptv_camera`'s ``fit_pixel_aspect``): calibrate has no pitch to
#: give, and optv 0.3.2 has no aspect ratio of its own (myptv's three cameras, in-sample: 0.24, 0.63,
#: 0.79 px with square pixels, above the DLT's 0.23, 0.50, 0.54; 0.21, 0.49, 0.52 with it, OpenCV's
#: 0.22, 0.49, 0.52).
OPENPTV_DEFAULTS = {"fit_pixel_aspect": True}
_DEFAULTS = {"improved": IMPROVED_DEFAULTS, "radial": RADIAL_DEFAULTS}

_PAPER_OPTIONS = {f.name for f in fields(PaperOptions)}
_SELECTION_OPTIONS = {f.name for f in fields(OrderSelection)}


def _fit_paper(points, *, image_size, name, orders=None, **options):
    """The paper's method (or the improved variant) from flat options (see :func:`fit_method`)."""
    options = {**_DEFAULTS.get(name, {}), **options}
    unknown = set(options) - _PAPER_OPTIONS - _SELECTION_OPTIONS
    if unknown:
        raise InputError(f"{name}: unknown option(s) {', '.join(sorted(unknown))}; expected orders, "
                         f"{', '.join(sorted(_PAPER_OPTIONS | _SELECTION_OPTIONS))}")
    paper = PaperOptions(**{k: v for k, v in options.items() if k in _PAPER_OPTIONS})
    selection = OrderSelection(**{k: v for k, v in options.items() if k in _SELECTION_OPTIONS})
    cameras, choice = fit_paper_rig(points, image_size=image_size, options=paper, orders=orders,
                                    selection=selection)
    return RigModel(name, tuple(cameras), None if choice is None else choice.summary)


def _registry() -> dict[str, Callable]:
    tsai, opencv = baselines.fit_tsai_camera, baselines.fit_opencv_camera
    return {
        "linear": _per_camera(fit_linear_camera, rotation=False),
        "paper": _fit_paper,
        "improved": _fit_paper,
        "radial": _fit_paper,
        "tsai": _per_camera(tsai, rotation=True),
        "tsai_full": _per_camera(lambda w, i, **kw: tsai(w, i, refine="full", **kw), rotation=True),
        "opencv": _per_camera(opencv, rotation=True),
        "opencv_k1": _per_camera(lambda w, i, **kw: opencv(w, i, model="k1", **kw), rotation=True),
        "opencv_tilted": _per_camera(lambda w, i, **kw: opencv(w, i, model="tilted", **kw), rotation=True),
        "soloff": _per_camera(baselines.fit_soloff_camera, rotation=False),
        "openptv": _per_camera(lambda w, i, **kw: fit_openptv_camera(w, i, **{**OPENPTV_DEFAULTS, **kw}),
                               rotation=True),
    }


METHOD_NAMES = ("linear", "paper", "improved", "radial", "tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted",
                "soloff", "openptv", "oracle")


def fit_method(name: str, points, *, image_size, truth=None, **options) -> RigModel:
    """Fit the named method on calibration points.

    Parameters
    ----------
    name : str
        One of :data:`METHOD_NAMES`.
    points : MultiViewPoints
        World points and their pixels in every camera.
    image_size : (int, int) or sequence of them
        Width and height in pixels, for every camera or one per camera.
    truth : sequence of Camera, optional
        The true cameras; required by ``"oracle"`` and ignored by the others.
    **options
        Passed to the method's fitter. For ``paper`` and ``improved``: ``orders``
        (fixed, ``(P_1, Q_1, ..., P_C, Q_C)``), the fields of
        :class:`~stereocal.correction.PaperOptions` and of
        :class:`~stereocal.sweep.OrderSelection`; for ``linear``: ``formulation`` and ``n_central``; for
        ``openptv``: ``pixel_size`` (mm) and ``media`` (:class:`~stereocal.openptv.Media`).
    """
    if name == "oracle":
        if truth is None or not all(isinstance(c, Camera) for c in truth) or len(truth) != points.n_cameras:
            raise InputError("truth: the oracle needs the true cameras, one per camera of the point set")
        return RigModel("oracle", tuple(truth))
    fitters = _registry()
    if name not in fitters:
        raise InputError(f"method: unknown method {name!r}; choose from {', '.join(METHOD_NAMES)}")
    return fitters[name](points, image_size=image_size, name=name, **options)


def method_fitter(name: str, *, image_size, truth=None, **options) -> Callable:
    """``fit(points) -> RigModel`` for :func:`fit_method` with these arguments (for held-out loops)."""
    if name not in METHOD_NAMES:
        raise InputError(f"method: unknown method {name!r}; choose from {', '.join(METHOD_NAMES)}")

    def fit(points):
        return fit_method(name, points, image_size=image_size, truth=truth, **options)

    return fit
