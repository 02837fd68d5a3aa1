"""A saved calibration read back and applied: what ``python -m stereocal reconstruct`` does.

The JSON that ``calibrate --json`` writes (format :data:`~stereocal.report.FORMAT`)
is validated as a whole when it is read (:func:`read_calibration`): its
structure, the type, shape and range of every field ``reconstruct`` uses, every
method's cameras rebuilt (a malformed field is named, never a traceback), and
sizes bounded before anything is allocated. :func:`reconstruct_observations`
then turns pixel observations into 3-D points, row by row: a row that cannot be
reconstructed is left empty with its reason, and the other rows still count.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .errors import InputError, StereocalError
from .evaluation import reprojection_residuals
from .linear import normalize_projection
from .triangulation import point_depths
from .methods import RigModel, camera_from_dict
from .points import MAX_CAMERAS
from .report import FORMAT
from .validation import as_image_size, as_world_box, number

__all__ = ["SavedCalibration", "read_calibration", "reconstruct_observations", "MAX_CAMERAS", "COVARIANCE_COLUMNS",
           "covariance_columns"]

#: Cameras whose matrices agree to this (relative, up to scale) are the same camera.
_SAME_CAMERA = 1e-9


@dataclass(frozen=True)
class SavedCalibration:
    """A validated calibration file: camera names and, per method, its rig (and its cameras'
    parameter covariances, where the method has them) or why it failed."""

    names: tuple
    models: dict
    failures: dict
    source: str
    uncertainties: dict = None
    image_sizes: tuple | None = None
    world_box: np.ndarray | None = None
    origin_distance: float | None = None

    def model(self, method: str) -> RigModel:
        """The rig of ``method``, or :class:`InputError` saying why there is none."""
        if method in self.models:
            return self.models[method]
        if method in self.failures:
            raise InputError(f"--method: {method} failed in that calibration ({self.failures[method]})")
        have = ", ".join(list(self.models) + list(self.failures)) or "none"
        raise InputError(f"--method: {method!r} is not in the calibration; it has {have}")


def _fail(source: str, where: str, what: str):
    raise InputError(f"{source}: {where}: {what}; not a calibration written by calibrate --json")


def _names(obj: dict, source: str) -> tuple:
    names = obj.get("cameras")
    if not isinstance(names, list) or not 1 <= len(names) <= MAX_CAMERAS:
        _fail(source, "cameras", f"expected a list of 1 to {MAX_CAMERAS} camera names")
    if not all(isinstance(n, str) and len(n) <= 64 for n in names):
        _fail(source, "cameras", "expected camera names as short strings")
    if len(set(names)) != len(names):
        _fail(source, "cameras", f"the same camera name twice ({', '.join(names)})")
    return tuple(names)


#: The fields of a saved camera or uncertainty that hold text; every other leaf is a number (or null).
_TEXT_FIELDS = frozenset({"model", "basis", "refine", "start", "mirrored_axis", "source", "formulation", "first_step",
                          "rule", "criterion", "scope", "dropped", "terms"})
#: Largest magnitude of a saved number (:data:`~stereocal.baselines.common.MAX_FIELD`).
_MAX_NUMBER = 1e100


def _check_leaves(obj, where: str, source: str) -> None:
    """Refuse, anywhere in a method's saved cameras and uncertainty, a boolean, a text outside the
    :data:`_TEXT_FIELDS`, or a number beyond :data:`_MAX_NUMBER`, naming the field: NumPy would read
    ``true`` as 1 and ``"1.5"`` as 1.5. (Infinite numbers, which ``1e400`` reads as, are refused by
    each field's reader with its own bounds.)"""
    stack = [(obj, where, None)]
    while stack:
        item, at, key = stack.pop()
        if isinstance(item, dict):
            stack.extend((v, f"{at}.{k}", k) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((v, f"{at}[{i}]", key) for i, v in enumerate(item))
        elif isinstance(item, str):
            if key not in _TEXT_FIELDS:
                _fail(source, at, f"expected a number, got the text {item[:40]!r}")
        elif isinstance(item, bool):
            _fail(source, at, f"expected a number, got {str(item).lower()}")
        elif isinstance(item, int) and abs(item) > _MAX_NUMBER:
            _fail(source, at, f"an integer of {len(str(abs(item)))} digits is beyond any calibration's numbers")
        elif isinstance(item, float) and np.isfinite(item) and abs(item) > _MAX_NUMBER:
            _fail(source, at, f"{item!r} is beyond any calibration's numbers (at most {_MAX_NUMBER:g})")


def _rig(method: str, entry: dict, names: tuple, source: str) -> RigModel:
    calibration = entry.get("calibration")
    cams = calibration.get("cameras") if isinstance(calibration, dict) else None
    if not isinstance(cams, list) or len(cams) != len(names):
        _fail(source, f"methods.{method}.calibration.cameras", f"expected a list of {len(names)} camera objects")
    cameras = []
    for name, d in zip(names, cams):
        try:
            cameras.append(camera_from_dict(d))
        except StereocalError as exc:
            raise InputError(f"{source}: methods.{method}, camera {name or 1}: {exc}") from None
    Ms = [normalize_projection(c.M) for c in cameras]
    for i in range(len(Ms)):
        for j in range(i):
            gap = min(np.abs(Ms[i] - Ms[j]).max(), np.abs(Ms[i] + Ms[j]).max()) / np.abs(Ms[j]).max()
            if gap < _SAME_CAMERA:
                raise InputError(f"{source}: methods.{method}: cameras {names[j] or 1} and {names[i] or 1} have the "
                                 "same projection matrix: the same camera twice cannot triangulate")
    return RigModel(method, tuple(cameras))


def read_calibration(obj, source: str = "calibration") -> SavedCalibration:
    """Validate a calibration read from JSON (:func:`~stereocal.io.read_json`) and rebuild every method's rig.

    Raises :class:`InputError` with a one-line message naming the first bad field.
    """
    if not isinstance(obj, dict):
        _fail(source, "top level", f"expected an object, got {type(obj).__name__}")
    if obj.get("format") != FORMAT:
        _fail(source, "format", f"expected {FORMAT!r}, got {obj.get('format')!r}")
    names = _names(obj, source)
    methods = obj.get("methods")
    if not isinstance(methods, dict) or not methods:
        _fail(source, "methods", "expected an object of methods")
    models, failures, uncertainties = {}, {}, {}
    for method, entry in methods.items():
        if not isinstance(entry, dict):
            _fail(source, f"methods.{method}", f"expected an object, got {type(entry).__name__}")
        if "calibration" not in entry:
            failures[method] = str(entry.get("error", "no result"))[:500]
            continue
        if isinstance(entry["calibration"], dict):
            for part in ("cameras", "uncertainty"):
                _check_leaves(entry["calibration"].get(part), f"methods.{method}.calibration.{part}", source)
        models[method] = _rig(method, entry, names, source)
        if entry["calibration"].get("uncertainty") is not None:
            uncertainties[method] = _uncertainties(method, entry["calibration"]["uncertainty"], models[method], source)
    sizes, box = _optional_geometry(obj, len(names), source)
    distance = obj.get("origin_distance")
    if distance is not None:
        try:
            distance = number(distance, "origin_distance")
        except StereocalError as exc:
            _fail(source, "origin_distance", str(exc))
    return SavedCalibration(names, models, failures, source, uncertainties, sizes, box, distance)


def _optional_geometry(obj: dict, n: int, source: str) -> tuple:
    """The image sizes (one per camera) and the calibrated box, where the file has them (``export`` needs them)."""
    sizes = box = None
    if obj.get("image_size") is not None:
        try:
            sizes = tuple(as_image_size(s) for s in obj["image_size"]) if isinstance(obj["image_size"], list) else ()
        except StereocalError as exc:
            _fail(source, "image_size", str(exc))
        if len(sizes) != n:
            _fail(source, "image_size", f"expected one [width, height] per camera ({n})")
    if obj.get("world_box") is not None:
        try:
            box = as_world_box(obj["world_box"])
        except StereocalError as exc:
            _fail(source, "world_box", str(exc))
    return sizes, box


def _uncertainties(method: str, d, model: RigModel, source: str) -> list:
    """The cameras' parameter covariances of a method, validated against its cameras' parameter counts."""
    from .uncertainty import CameraUncertainty, supports

    cams = d.get("cameras") if isinstance(d, dict) else None
    if not supports(model) or not isinstance(cams, list) or len(cams) != len(model.cameras):
        _fail(source, f"methods.{method}.calibration.uncertainty", "expected one entry per camera of a method "
              "with a propagation (linear, paper, improved)")
    out = []
    for k, (cam, entry) in enumerate(zip(model.cameras, cams)):
        n = 12 + (len(cam.error_model.du.coef) + len(cam.error_model.dv.coef) if hasattr(cam, "error_model") else 0)
        try:
            out.append(CameraUncertainty.from_dict(entry, n))
        except InputError as exc:
            raise InputError(f"{source}: methods.{method}.calibration.uncertainty, camera {k + 1}: {exc}") from None
    return out


#: The columns ``reconstruct`` writes for each point's covariance (world units squared) and ``sigma``,
#: the square root of its largest eigenvalue (world units).
COVARIANCE_COLUMNS = ("cov_XX", "cov_XY", "cov_XZ", "cov_YY", "cov_YZ", "cov_ZZ", "sigma")


def covariance_columns(cov, n: int) -> dict:
    """The :data:`COVARIANCE_COLUMNS` of ``(N, 3, 3)`` covariances (empty fields without them)."""
    if cov is None:
        return {name: np.full(n, np.nan) for name in COVARIANCE_COLUMNS}
    out = {f"cov_{'XYZ'[i]}{'XYZ'[j]}": cov[:, i, j] for i in range(3) for j in range(i, 3)}
    finite = np.isfinite(cov).all(axis=(1, 2))
    sigma = np.full(n, np.nan)
    if finite.any():
        sigma[finite] = np.sqrt(np.maximum(np.linalg.eigvalsh(cov[finite])[:, -1], 0.0))
    out["sigma"] = sigma
    return out


def _behind(names, cameras, X, seen) -> np.ndarray:
    """Per row, why its triangulated point is no answer because it lies behind a camera that sees it
    (depth <= 0, :func:`~stereocal.triangulation.point_depths`), or "": the algebraic solution of
    eq. (9) exists for any rays, but no camera sees a point behind it."""
    out = np.full(len(X), "", dtype=object)
    which = [[] for _ in range(len(X))]
    for name, cam, s in zip(names, cameras, seen):
        for k in np.flatnonzero(s & (point_depths(cam.M, X) <= 0)):
            which[k].append(name or "1")
    for k, w in enumerate(which):
        if w:
            out[k] = (f"the rays meet behind camera(s) {', '.join(w)} (negative depth): the pixels do not belong "
                      "to one point in front of the cameras")
    return out


def reconstruct_observations(saved: SavedCalibration, method: str, pixels) -> dict:
    """3-D points of observations with one method of a saved calibration, row by row.

    ``pixels``: one ``(N, 2)`` array per camera, NaN where a camera does not
    see a point. Returns ``X`` ``(N, 3)``, ``residuals`` (per camera name, the
    reprojection residual in px, in the observed image), ``outside`` (per row,
    outside the image region a camera's polynomial was fitted on; None for
    models without one), ``why`` (per row, why it has no point, or "") and
    ``covariance`` (per row, the propagated ``(3, 3)`` covariance; None for a
    method without propagation).
    """
    model = saved.model(method)
    if len(model.cameras) < 2:
        raise InputError("calibration: a single camera cannot reconstruct 3-D points")
    n = len(pixels[0])
    seen = np.array([np.isfinite(uv).all(axis=1) for uv in pixels])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        X = model.reconstruct(*pixels, degenerate="nan")
        behind = _behind(saved.names, model.cameras, X, seen)
        X[behind != ""] = np.nan
        residuals = {}
        for name, cam, uv, s in zip(saved.names, model.cameras, pixels, seen):
            r = np.full(n, np.nan)
            ok = s & np.isfinite(X).all(axis=1)
            if ok.any():
                r[ok] = np.linalg.norm(reprojection_residuals(cam, X[ok], uv[ok]), axis=1)
            residuals[name or "1"] = r
    outside = None
    if all(hasattr(c, "outside") for c in model.cameras):
        outside = np.zeros(n, dtype=bool)
        for cam, uv, s in zip(model.cameras, pixels, seen):
            outside[s] |= cam.outside(uv[s])
    why = np.full(n, "", dtype=object)
    why[~np.isfinite(X).all(axis=1)] = "the rays do not meet at one point (coincident rays, or a correction that "\
                                       "does not hold there)"
    why[behind != ""] = behind[behind != ""]
    why[seen.sum(axis=0) < 2] = "seen by fewer than two cameras"
    covariance = None
    if (saved.uncertainties or {}).get(method) is not None:
        from .uncertainty import point_covariances

        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            _, covariance = point_covariances(model, saved.uncertainties[method], pixels)
        covariance[~np.isfinite(X).all(axis=1)] = np.nan
    return {"X": X, "residuals": residuals, "outside": outside, "why": why, "covariance": covariance}
