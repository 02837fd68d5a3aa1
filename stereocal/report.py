"""Calibrate a rig with several methods and report how well each does, as a user would.

:func:`calibration_report` is what ``python -m stereocal calibrate`` runs: every
method is fitted on all the points (the calibration a user keeps), judged on
points it did not use (k-fold cross-validation, or a separate test set), and
described by its in-sample reprojection RMS per camera. A method that fails is
reported as failed, with its reason, and the others still run. The result is a
JSON-ready dict (format :data:`FORMAT`) that also holds every method's
calibration, so that :mod:`stereocal.saved` can apply it again.
"""

from __future__ import annotations

import functools

import numpy as np

from .camera import project
from .correction import central_outlier
from .errors import DegenerateConfigurationError, InputError, StereocalError
from .evaluation import (FIT_FAILURES, errors_on_test_set, evaluation_scheme, held_out_errors, outlier_threshold,
                         reprojection_residuals)
from .linear import decompose_projection, fit_dlt, skew_angle_deg
from .methods import ROTATION_METHODS, RigModel, method_fitter
from .uncertainty import MAX_PIXEL_SIGMA, mahalanobis_squared, point_covariances, rig_uncertainties, supports
from .validation import DuplicatePointsError, as_image_sizes

__all__ = ["FORMAT", "DEFAULT_METHODS", "OPTIONAL_METHODS", "FIT_COST", "calibration_report", "format_report",
           "origin_distance", "ORIGIN_DEPENDENT", "FAR_ORIGIN",
           "linear_diagnostics", "check_pixels_inside", "outside_calibrated_region", "error_text"]

FORMAT = "stereocal-calibration/1"
DEFAULT_METHODS = ("linear", "paper", "tsai", "opencv")
#: Accepted besides the defaults (slower, or for special lenses).
OPTIONAL_METHODS = ("improved", "radial", "tsai_full", "opencv_k1", "opencv_tilted", "soloff", "openptv")
#: Relative cost of one fit of each method (measured on the study's sets), by which a progress bar
#: weighs its steps: the cheap linear fits come first and would make an unweighted bar's estimate far off.
FIT_COST = {"linear": 1, "paper": 25, "improved": 60, "radial": 30, "tsai": 6, "tsai_full": 20, "opencv": 25, "opencv_k1": 15,
            "opencv_tilted": 35, "soloff": 2, "openptv": 25}
#: Methods whose results depend on where the world origin lies (m34 = 1, eq. 5), and the origin's distance from the
#: calibration points (in target sizes, :func:`origin_distance`) beyond which the report warns: on the study's rig
#: the paper's held-out error grows by 17 % at 0.25, 42 % at 0.5, 2.1 times at 1 and 16 times at 3 (4 seeds; the
#: improved variant's by 2 % at 1, 16 % at 10, 2.1 times at 100).
ORIGIN_DEPENDENT = ("paper", "improved")
FAR_ORIGIN = 0.5
#: Why OpenPTV's model may end above the DLT (its pixel height is fitted: the aspect is not the cause).
_OPENPTV_ASPECT = ("a tilted sensor or a view through a window, or a lens beyond k1-k3 and decentering, which OpenPTV's model cannot represent")
#: In-sample RMS above the DLT's by more than this (relative) is flagged.
_WORSE_THAN_DLT = 1e-6


def check_pixels_inside(points, sizes, source: str = "points") -> None:
    """Refuse pixels outside their camera's image (a wrong ``--image-size`` or swapped columns)."""
    for c, (uv, size) in enumerate(zip(points.pixels, sizes)):
        outside = ((uv < 0) | (uv > np.array(size) - 1 + 0.5)).any(axis=1)
        if outside.any():
            row = int(points.rows[np.flatnonzero(outside)[0]])
            raise InputError(f"{source}: row {row}: the pixel of camera {points.names[c] or 1} lies outside "
                             f"the {size[0]}x{size[1]} image given by --image-size")


def linear_diagnostics(points) -> list[dict]:
    """Per camera: the normalised DLT's reprojection RMS, skew angle, principal point and handedness.

    Raises the DLT's error, naming the camera, when a camera's points cannot
    determine even the linear model (too few, coplanar, identical pixels):
    then no method can calibrate it, and the input is at fault.
    """
    out = []
    for c in range(points.n_cameras):
        world, image = points.view(c)
        try:
            M = fit_dlt(world, image)
        except DuplicatePointsError as exc:
            a, b = (points.row_of(c, k) for k in exc.pair)
            raise DegenerateConfigurationError(f"camera {points.names[c] or 1}: rows {a} and {b} have the same world "
                                               f"point {world[exc.pair[0]].tolist()}; each calibration point must "
                                               "be distinct") from None
        except StereocalError as exc:
            raise type(exc)(f"camera {points.names[c] or 1}: {exc}") from None
        residual = image - project(M, world)
        d = decompose_projection(M, method="rq")
        out.append({"camera": points.names[c] or "1", "n_points": int(len(world)),
                    "rms_px": float(np.sqrt((residual**2).sum(axis=1).mean())), "skew_deg": skew_angle_deg(d.K),
                    "principal_point": [d.cx, d.cy], "left_handed": bool(np.linalg.det(M[:, :3]) < 0)})
    return out


def _reprojection(model: RigModel, points) -> dict:
    """In-sample reprojection RMS (px) per camera, in the observed image (every method alike)."""
    rms = {}
    for c, cam in enumerate(model.cameras):
        world, image = points.view(c)
        r = reprojection_residuals(cam, world, image)
        rms[points.names[c] or "1"] = float(np.sqrt(np.nanmean((r**2).sum(axis=1))))
    return {"reprojection_rms_px": rms}


def _flags(name: str, entry: dict, diagnostics: list[dict], model: RigModel, points, sizes) -> list[str]:
    """What the in-sample fit says is wrong.

    A model with a lens correction that ends above the DLT's in-sample RMS
    (both in the observed image) is flagged, with the DLT's skew. The paper's
    method (and the improved variant) is also flagged when leaving one central
    point out makes the linear fit of step 1 far better for the others
    (:func:`~stereocal.correction.central_outlier`): every later step trusts
    those few points, so one gross error among them corrupts the whole calibration.
    """
    if name == "linear":
        return []
    flags = []
    for c, d in enumerate(diagnostics):
        flags += [f"camera {d['camera']}: {w}" for w in getattr(model.cameras[c], "warnings", ())]
        if name in ("paper", "improved"):
            flag = _central_outlier(model.cameras[c], points, c, sizes[c])
            flags += [flag] if flag else []
        rms = entry["reprojection_rms_px"][d["camera"]]
        if not rms > d["rms_px"] * (1 + _WORSE_THAN_DLT):
            continue
        why = ("the correction makes the points consistent with the camera of its first step, fitted to the central "
               "points only (too few or too clustered, or a gross error among them)" if name in ("paper", "improved")
               else "a perspective over the volume that a cubic polynomial cannot follow, or terms the target does "
               "not determine" if name == "soloff"
               else _OPENPTV_ASPECT if name == "openptv"
               else "a tilted sensor or a view through a window, which this lens model cannot represent")
        flags.append(f"camera {d['camera']}: in-sample reprojection RMS {rms:.3f} px is larger than the linear "
                     f"DLT's {d['rms_px']:.3f} px; the DLT's skew angle is {d['skew_deg']:.3f} deg ({why})")
    return flags


def _central_outlier(camera, points, c: int, size) -> str | None:
    """The flag of a central point of step 1 whose error corrupts the paper's calibration
    (:func:`~stereocal.correction.central_outlier`), or None."""
    world, image = points.view(c)
    found = central_outlier(world, image, camera.central, center=np.asarray(size, dtype=float) / 2.0)
    if found is None:
        return None
    k, with_it, without = found
    row = points.row_of(c, camera.central[k])
    return (f"camera {points.names[c] or 1}: row {row} looks grossly wrong: the linear model of step 1 is "
            f"fitted to {len(camera.central)} central points, and without that row the others' median residual "
            f"falls from {with_it:.3g} px to {without:.3g} px; every later step trusts those points, so one "
            "gross error among them corrupts the whole calibration: check that point")


def _errors_entry(result, points, key: str) -> dict:
    d = result.distances
    stats = result.statistics()
    entry = {key: stats, "per_point": [None if not np.isfinite(x) else float(x) for x in d]}
    if result.failed:
        entry[key]["failures"] = list(result.failed)
    if result.uncertainty_failed:
        entry[key]["uncertainty_failures"] = list(result.uncertainty_failed)
    stats["without_error"] = int(np.isnan(d).sum())
    if stats["n"] >= 5:
        threshold = outlier_threshold(d)
        entry["outliers"] = {"threshold": threshold,
                             "rows": [int(points.rows[i]) for i in np.flatnonzero(np.nan_to_num(d, nan=-1.0) > threshold)]}
    return entry


def _covariance_of(sigma):
    """``covariance(model, training, held)`` of :func:`~stereocal.evaluation.held_out_errors`: each held-out
    point's propagated 3-D covariance, the noise ``sigma`` given or estimated from the training residuals."""
    def covariance(model, train, held):
        return point_covariances(model, rig_uncertainties(model, train, sigma), held.pixels)[1]
    return covariance


def _uncertainty_entry(model, points, sigma) -> dict | None:
    """What ``reconstruct`` needs to give every point its covariance: each camera's parameter covariance
    and the pixel noise it assumes (estimated from the residuals unless given)."""
    try:
        uncs = rig_uncertainties(model, points, sigma)
    except (StereocalError, np.linalg.LinAlgError) as exc:
        return {"unavailable": str(exc)}
    return {"source": "given (--pixel-sigma)" if sigma is not None else
            "estimated from the calibration residuals, degrees of freedom counted (includes any misfit of the model)",
            "cameras": [u.to_dict() for u in uncs]}


def _method_entry(name, points, *, sizes, scheme, test, options, diagnostics, progress, sigma=None) -> dict:
    if progress is not None:  # each step weighed by its method's cost
        progress = functools.partial(progress, FIT_COST.get(name, 1))
    fit = method_fitter(name, image_size=sizes, **options)
    try:
        model = fit(points)
    except FIT_FAILURES as exc:
        return {"error": str(exc)}
    finally:
        if progress:
            progress()
    propagated = supports(model) and points.n_cameras >= 2
    if test is not None:
        result = errors_on_test_set(model, test)
        if propagated:
            try:
                cov = point_covariances(model, rig_uncertainties(model, points, sigma), test.pixels)[1]
                result = type(result)(result.draws, result.scheme, result.failed,
                                      mahalanobis_squared(result.draws[0], cov)[None])
            except (StereocalError, np.linalg.LinAlgError) as exc:
                result = type(result)(result.draws, result.scheme, result.failed, None, (str(exc),))
        entry = _errors_entry(result, test, "test")
        if entry["test"]["n"] == 0:
            return {"error": "no test point could be evaluated (none is seen by two cameras, or the model cannot "
                             "project any)"}
        outside = outside_calibrated_region(model, test)
        if outside is not None:
            entry["test"]["outside_calibrated_region"] = int(outside.sum())
    else:
        result = held_out_errors(fit, points, scheme=scheme, progress=progress,
                                 covariance=_covariance_of(sigma) if propagated else None)
        if len(result.failed) == result.n_folds:
            return {"error": f"no cross-validation fold could be fitted ({result.failed[0]})"}
        entry = _errors_entry(result, points, "held_out")
        if entry["held_out"]["n"] == 0:
            return {"error": "no point could be evaluated (none is seen by two cameras, or the model cannot "
                             "project any held-out point)"}
    entry.update(_reprojection(model, points))
    entry["flags"] = _flags(name, entry, diagnostics, model, points, sizes)
    entry["orders"] = model.orders_text(points.names) or None
    entry["notes"] = list(model.notes)
    entry["calibration"] = model.to_dict()
    if supports(model):
        uncertainty = _uncertainty_entry(model, points, sigma)
        if "unavailable" in uncertainty and points.n_cameras >= 2:
            entry["uncertainty_unavailable"] = uncertainty["unavailable"]
        elif "unavailable" not in uncertainty:
            entry["calibration"]["uncertainty"] = uncertainty
            entry["pixel_sigma"] = {n or "1": u["sigma"] for n, u in zip(points.names, uncertainty["cameras"])}
    return entry


def outside_calibrated_region(model: RigModel, points) -> np.ndarray | None:
    """Points whose pixel lies outside the calibrated image region of some camera that sees it,
    for models with that notion (the paper's polynomial); None for the others."""
    if not all(hasattr(c, "outside") for c in model.cameras):
        return None
    out = np.zeros(len(points), dtype=bool)
    for cam, uv in zip(model.cameras, points.pixels):
        seen = ~np.isnan(uv[:, 0])
        out[seen] |= cam.outside(uv[seen])
    return out


def calibration_report(points, *, image_size, methods=DEFAULT_METHODS, folds=None, repeats=None, seed: int = 0,
                       test=None, orders=None, source: str = "points", progress=None, pixel_sigma=None) -> dict:
    """Fit each method, judge it on held-out points, and describe the result (JSON-ready).

    Parameters
    ----------
    points : MultiViewPoints
        Calibration points (every method is fitted on all of them).
    image_size : (int, int) or one pair per camera
    methods : sequence of str
    folds, repeats : int, optional
        Folds and fold draws of the held-out evaluation (default
        :func:`~stereocal.evaluation.evaluation_scheme`: 5-fold, 10 draws up to
        2,000 points, leave-one-out for small sets); not with ``test``.
    seed : int
        Seed of the fold draws.
    test : MultiViewPoints, optional
        A separate test set (same cameras): its errors replace cross-validation.
    orders : sequence of int, optional
        Fixed orders of the paper's method, ``P, Q`` per camera.
    pixel_sigma : float or sequence of float, optional
        The pixel noise (px) of the calibration points, one value or one per
        camera, for the propagated uncertainty of the linear model, the paper's
        method and the improved variant (:mod:`stereocal.uncertainty`); by default
        estimated per camera from each calibration's residuals.
    progress : callable, optional
        Called after each fit (one per method, plus one per fold of every draw) with its
        weight, the method's :data:`FIT_COST`.
    """
    sizes = as_image_sizes(image_size, points.n_cameras)
    if test is not None and (folds is not None or repeats is not None):
        raise InputError("--folds/--repeats: a test set replaces the cross-validation; give one or the other")
    if test is not None and test.names != points.names:
        raise InputError(f"test: its cameras {test.names} differ from the calibration points' {points.names}")
    try:
        scheme = None if test is not None else evaluation_scheme(len(points), folds=folds, repeats=repeats, seed=seed)
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    if pixel_sigma is not None:
        values = np.atleast_1d(np.asarray(pixel_sigma, dtype=float))
        if values.ndim != 1 or len(values) not in (1, points.n_cameras) or not ((values <= MAX_PIXEL_SIGMA).all()
                                                                              and (values > 0).all()):
            raise InputError(f"--pixel-sigma: expected one positive noise up to {MAX_PIXEL_SIGMA:g} px, or one per "
                             f"camera ({points.n_cameras}), got {pixel_sigma!r}")
        pixel_sigma = list(np.broadcast_to(values, points.n_cameras))
    diagnostics = linear_diagnostics(points)
    result = {"format": FORMAT, "input": str(source), "n_points": len(points), "n_cameras": points.n_cameras,
              "cameras": list(points.names), "image_size": [list(s) for s in sizes],
              "world_box": [points.world.min(axis=0).tolist(), points.world.max(axis=0).tolist()],
              "unit": "px" if points.n_cameras == 1 else "world",
              "evaluation": {"scheme": "test set", "n_test": len(test)} if test is not None else scheme.to_dict(),
              "linear_diagnostics": diagnostics, "notes": [], "methods": {}, "pixel_sigma_given": pixel_sigma is not None,
              "origin_distance": origin_distance(points.world)}
    for name in methods:
        opts = {"orders": tuple(orders)} if orders is not None and name == "paper" else {}
        result["methods"][name] = _method_entry(name, points, sizes=sizes, scheme=scheme, test=test,
                                                options=opts, diagnostics=diagnostics, progress=progress, sigma=pixel_sigma)
    result["notes"] = _notes(result, points)
    return result


def _notes(result: dict, points) -> list[str]:
    notes = []
    if points.n_cameras == 1:
        notes.append("one camera: errors are reprojection residuals in pixels, in the observed image for every "
                     "method (the paper's correction is inverted to project a world point)")
    reason = result["evaluation"].get("reason")
    if reason:
        notes.append(reason)
    mirrored = [d["camera"] for d in result["linear_diagnostics"] if d["left_handed"]]
    rotation = [m for m in result["methods"] if m in ROTATION_METHODS]
    if mirrored and rotation:
        notes.append(f"the world frame is left-handed relative to the image of camera(s) {', '.join(mirrored)}: "
                     f"{', '.join(rotation)} fitted with Z mirrored (Z -> -Z) and mapped back")
    exempt = [m for m in result["methods"] if m in ORIGIN_DEPENDENT]
    distance = result["origin_distance"]
    if exempt and distance > FAR_ORIGIN:
        notes.append(f"the world origin lies {distance:.3g} target sizes from the calibration points' centroid (the "
                     f"size: their bounding box's diagonal); {', '.join(exempt)} fix m34 = 1, the origin's depth (eq. 5), "
                     "so their results depend on where it lies (on the study's rig the paper's held-out error grows "
                     "1.4 times at 0.5 target sizes, 2.1 times at 1 and 16 times at 3; the improved variant's 1.02 "
                     "times at 1 and 1.16 at 10): move the origin into the target, or use radial, which does not "
                     "depend on it")
    return notes


def origin_distance(world) -> float:
    """How far the world origin lies from the points: ``|centroid| / diagonal of their bounding box``."""
    world = np.asarray(world, dtype=float)
    return float(np.linalg.norm(world.mean(axis=0)) / np.linalg.norm(np.ptp(world, axis=0)))


def error_text(value: float) -> str:
    """An error as the report prints it, with at least 3 significant digits in any unit: 4 decimals from
    0.01 to 10^6 (``0.3039``, the study's millimetres), else 4 significant digits (``2.012e-06`` for
    the same errors in kilometres); at most 9 characters either way."""
    if value is None or not np.isfinite(value):
        return "nan"
    if value == 0 or 0.01 <= abs(value) < 1e6:
        return f"{value:.4f}"
    return f"{value:.4g}"


def format_report(result: dict) -> list[str]:
    """The report as lines of text: a header, one row per method, then flags and outliers."""
    unit = "px" if result["unit"] == "px" else "world units"
    ev = result["evaluation"]
    what = "reprojection error" if result["unit"] == "px" else "3-D error"
    lines = [f"{result['n_points']} points, {result['n_cameras']} camera(s) from {result['input']}; "
             f"held-out {what} ({ev['scheme']}), {unit}"]
    lines += [f"note: {n}" for n in result["notes"]]
    names = result["cameras"]
    cams = " ".join(f"{'rms ' + (n or '1'):>9}" for n in names)
    ranges = ev.get("repeats", 1) > 1
    spread = f" {'rms range over draws':>21}" if ranges else ""
    lines.append(f"{'method':<13} {'mean':>9} {'median':>9} {'rms':>9}{spread} {'max':>9} {'n':>5}  {cams}  orders")
    tail = []
    for name, e in result["methods"].items():
        if "error" in e:
            lines.append(f"{name:<13} failed: {e['error']}")
            continue
        s = e.get("held_out") or e["test"]
        rms = " ".join(f"{e['reprojection_rms_px'][n or '1']:>9.3f}" for n in names)
        span = f" {error_text(s['rms_range'][0]):>10}-{error_text(s['rms_range'][1]):<10}" if ranges and \
            "rms_range" in s else (f" {'':>21}" if ranges else "")
        lines.append(f"{name:<13} {error_text(s['mean']):>9} {error_text(s['median']):>9} {error_text(s['rms']):>9}"
                     f"{span} {error_text(s['max']):>9} {s['n']:>5}  {rms}  {e['orders'] or ''}")
        if s.get("without_error"):
            tail.append(f"{name}: {s['without_error']} point(s) have no error (seen by fewer than two cameras, in "
                        "folds that could not be fitted, or not projectable by the model)")
        if s.get("outside_calibrated_region"):
            tail.append(f"{name}: {s['outside_calibrated_region']} of {s['n']} test point(s) lie outside the image "
                        "region the calibration points cover: the polynomial correction extrapolates there")
        if "coverage95" in s:
            sig = ", ".join(f"{k} {v:.3g}" for k, v in e.get("pixel_sigma", {}).items())
            tail.append(f"{name}: the propagated 95 % ellipsoids hold {100 * s['coverage95']:.1f} % of the "
                        f"{'test' if 'test' in e else 'held-out'} points ("
                        + (f"pixel noise {sig} px{'' if result.get('pixel_sigma_given') else ', from the residuals'}"
                           if sig else "pixel noise of the folds; the whole set gives no noise estimate") + ")")
        if s.get("uncertainty_failures"):
            tail.append(f"{name}: no propagated uncertainty in {len(s['uncertainty_failures'])} of {s['folds']} "
                        f"folds (their errors count, their coverage does not); first: {s['uncertainty_failures'][0]}"
                        "; --pixel-sigma gives the noise instead")
        elif e.get("uncertainty_unavailable"):
            tail.append(f"{name}: no propagated uncertainty ({e['uncertainty_unavailable']}); --pixel-sigma gives the "
                        "noise instead")
        if s.get("failed_folds"):
            tail.append(f"{name}: {s['failed_folds']} of {s['folds']} folds could not be fitted (statistics over "
                        f"the rest); first: {s['failures'][0]}")
        tail += [f"{name}: {f}" for f in e["flags"]]
        if e.get("outliers", {}).get("rows"):
            rows = e["outliers"]["rows"]
            tail.append(f"{name}: {len(rows)} point(s) above the outlier threshold "
                        f"{e['outliers']['threshold']:.4g}: row(s) {', '.join(map(str, rows[:12]))}"
                        f"{' ...' if len(rows) > 12 else ''}")
    lines.append("(rms <camera>: in-sample reprojection RMS in px, in the observed image"
                 + ("; held-out statistics of each point's error averaged over the draws" if ranges else "") + ")")
    return lines + tail
