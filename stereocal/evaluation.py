"""Error statistics, fold splitting and held-out evaluation of calibrations.

A calibration is judged on points it did not use: by k-fold cross-validation
(each fold's points reconstructed by a calibration fitted on the other folds)
or on a separate test set. With two or more cameras the error of a point is its
3-D reconstruction error (world units); with one camera it is the reprojection
residual in pixels (:func:`reprojection_residuals`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import ConvergenceError, InputError, StereocalError
from .numeric import CHI2_95, mahalanobis_squared, median_last_axis

__all__ = ["error_statistics", "distance_statistics", "kfold_indices", "Scheme", "evaluation_scheme",
           "DEFAULT_FOLDS", "DEFAULT_REPEATS", "MANY_POINTS", "MIN_TRAINING_POINTS", "MAX_REPEATS", "reprojection_residuals",
           "residual_dimension", "point_errors", "HeldOut", "held_out_errors", "errors_on_test_set", "outlier_threshold",
           "paired_bootstrap", "decomposition_table", "rotation_angle_deg", "FIT_FAILURES"]

#: What a calibration that cannot be fitted raises (numerical failures included).
FIT_FAILURES = (StereocalError, np.linalg.LinAlgError)


def distance_statistics(d) -> dict:
    """Mean, median, RMS and max of error magnitudes, ignoring NaN; ``n`` counts the finite ones."""
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d)]
    if not d.size:
        return {"mean": np.nan, "median": np.nan, "rms": np.nan, "max": np.nan, "n": 0}
    return {"mean": float(d.mean()), "median": float(np.median(d)), "rms": float(np.sqrt((d**2).mean())),
            "max": float(d.max()), "n": int(d.size)}


def error_statistics(estimated, truth) -> dict:
    """Signed per-axis and distance statistics of estimated minus true coordinates.

    For 3-D points (axes X, Y, Z) or pixels (axes u, v): ``mean_<a>``,
    ``var_<a>`` (population variance), ``rms_<a>`` per axis, then ``mean_dist``,
    ``median_dist``, ``rms_dist``, ``max_dist`` of the distances and ``mean_abs``
    (mean absolute per-axis error). Rows with NaN (points that could not be
    reconstructed) are left out.

    A batch of error sets ``(..., N, dim)`` (the order sweep's combinations)
    gives arrays over the batch; a row is then left out if it has NaN in any
    set of the batch.
    """
    e = np.asarray(estimated, dtype=float)
    if not (np.ndim(truth) == 0 and truth == 0):  # (the sweep passes its errors with truth 0)
        e = e - np.asarray(truth, dtype=float)
    if not np.isfinite(e).all():
        finite = np.isfinite(e).all(axis=tuple(range(e.ndim - 2)) + (e.ndim - 1,))
        e = e[..., finite, :]
    axes = "XYZ" if e.shape[-1] == 3 else "uv"
    n = e.shape[-2]
    # (..., dim, N): reductions along contiguous rows (no copy if e is a view of that layout)
    by_axis = np.ascontiguousarray(np.moveaxis(e, -1, -2))
    mean = by_axis.mean(axis=-1)
    mean_square = np.einsum("...i,...i->...", by_axis, by_axis) / n
    d2 = np.einsum("...ij,...ij->...j", by_axis, by_axis)
    scratch = np.abs(by_axis)
    mean_abs = scratch.sum(axis=(-2, -1)) / (n * e.shape[-1])
    dev = np.subtract(by_axis, mean[..., None], out=scratch)
    var = np.einsum("...i,...i->...", dev, dev) / n
    out = {}
    for j, a in enumerate(axes):
        out[f"mean_{a}"], out[f"var_{a}"] = mean[..., j], var[..., j]
        out[f"rms_{a}"] = np.sqrt(mean_square[..., j])
    d = np.sqrt(d2)
    out.update(mean_dist=d.mean(axis=-1), median_dist=median_last_axis(d), rms_dist=np.sqrt(d2.mean(axis=-1)),
               max_dist=d.max(axis=-1), mean_abs=mean_abs)
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}


def kfold_indices(n: int, folds: int, seed) -> list[np.ndarray]:
    """Shuffled k-fold split of ``range(n)`` from an explicit seed (an int, or a sequence of ints
    such as ``(seed, draw)`` for the draws of a repeated k-fold)."""
    if not 2 <= folds <= n:
        raise InputError(f"folds: need 2 <= folds <= number of points ({n}), got {folds}")
    perm = np.random.default_rng(seed).permutation(n)
    return [np.sort(f) for f in np.array_split(perm, folds)]


#: Folds of the default held-out evaluation (repeated k-fold).
DEFAULT_FOLDS = 5
#: Fold draws of the default evaluation up to :data:`MANY_POINTS` points (one draw beyond: each
#: draw costs a calibration per fold, and with that many points one draw varies little).
DEFAULT_REPEATS = 10
MANY_POINTS = 2000
#: Fewest training points a fold may leave before the default becomes leave-one-out: twice the
#: 25 coefficients of the largest polynomial the paper's sweep tries (order 4, tensor basis).
MIN_TRAINING_POINTS = 50
#: Most fold draws accepted (each costs a calibration per fold).
MAX_REPEATS = 1000


@dataclass(frozen=True)
class Scheme:
    """How held-out errors are obtained (:func:`evaluation_scheme`).

    ``folds`` folds drawn ``repeats`` times (draw ``r`` from the seed ``(seed, r)``);
    ``folds == n_points`` is leave-one-out, which has one draw. ``reason`` says why
    the default was changed, if it was.
    """

    folds: int
    repeats: int
    seed: int
    n_points: int
    reason: str = ""

    @property
    def leave_one_out(self) -> bool:
        return self.folds == self.n_points

    @property
    def name(self) -> str:
        """``"leave-one-out"``, ``"5-fold"`` or ``"5-fold x 10"``."""
        if self.leave_one_out:
            return "leave-one-out"
        return f"{self.folds}-fold" + (f" x {self.repeats}" if self.repeats > 1 else "")

    @property
    def kind(self) -> str:
        """The ``scheme`` of a findings row: ``"loo"``, ``"repeated k-fold"`` or ``"k-fold"``."""
        return "loo" if self.leave_one_out else "repeated k-fold" if self.repeats > 1 else "k-fold"

    def splits(self):
        """``(draw, held-out indices)`` of every fold of every draw."""
        for r in range(self.repeats):
            for held in kfold_indices(self.n_points, self.folds, (self.seed, r)):
                yield r, held

    def to_dict(self) -> dict:
        out = {"scheme": self.name, "folds": self.folds, "repeats": self.repeats, "seed": self.seed}
        if self.reason:
            out["reason"] = self.reason
        return out


def evaluation_scheme(n_points: int, *, folds: int | None = None, repeats: int | None = None,
                      seed: int = 0) -> Scheme:
    """The held-out evaluation of a calibration on ``n_points`` points.

    Default: repeated ``DEFAULT_FOLDS``-fold cross-validation, ``DEFAULT_REPEATS``
    draws of the folds up to ``MANY_POINTS`` points and one draw beyond;
    leave-one-out where the folds would leave fewer than ``MIN_TRAINING_POINTS``
    training points (the reason is kept). ``folds`` and ``repeats`` override
    the defaults; leave-one-out (``folds == n_points``) has a single draw.
    """
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
    if repeats is not None and (isinstance(repeats, bool) or int(repeats) != repeats or not 1 <= repeats <= MAX_REPEATS):
        raise InputError(f"repeats: expected an integer from 1 to {MAX_REPEATS}, got {repeats!r}")
    reason = ""
    if folds is None:
        folds = DEFAULT_FOLDS
        if n_points - -(-n_points // folds) < MIN_TRAINING_POINTS:
            folds = n_points
            reason = (f"{DEFAULT_FOLDS} folds would leave fewer than {MIN_TRAINING_POINTS} training points: "
                      "leave-one-out instead")
    if not 2 <= folds <= n_points:
        raise InputError(f"folds: need 2 <= folds <= {n_points} (the number of points), got {folds}")
    if repeats is None:
        repeats = DEFAULT_REPEATS if n_points <= MANY_POINTS else 1
    if folds == n_points and repeats > 1:
        repeats = 1  # leave-one-out has one split
    return Scheme(int(folds), int(repeats), int(seed), int(n_points), reason)


def residual_dimension(points) -> int:
    """2 (pixels) for one camera, 3 (world units) for two or more."""
    return 2 if points.n_cameras == 1 else 3


def reprojection_residuals(model, world, pixels) -> np.ndarray:
    """Observed minus predicted pixels of one camera, shape ``(N, 2)``.

    Every model projects world points into the observed image
    (``model.project``: the lens model of Tsai, OpenCV and the true cameras,
    the inverse of the polynomial correction for the paper's method,
    :meth:`~stereocal.correction.PaperCamera.project`), so the residuals of all
    methods are measured alike. NaN where a model cannot project a point (the
    paper's correction does not invert there).
    """
    return np.asarray(pixels, dtype=float) - model.project(world)


def point_errors(model, points) -> np.ndarray:
    """Each point's error under a fitted model: 3-D (``(N, 3)``, world units) with two or
    more cameras, NaN where fewer than two cameras see the point; the reprojection
    residual (``(N, 2)``, px) with one."""
    if points.n_cameras == 1:
        return reprojection_residuals(model.cameras[0], points.world, points.pixels[0])
    return model.reconstruct_points(points) - points.world


@dataclass(frozen=True, eq=False)
class HeldOut:
    """Held-out errors of one method on a point set, over one or several draws of the folds.

    Attributes
    ----------
    draws : ndarray, shape (R, N, 3) or (R, N, 2)
        Each point's error (:func:`point_errors`) in each draw, from a
        calibration that did not use it; NaN for points in folds that could not
        be fitted, that fewer than two cameras see, or that the model cannot
        project (one camera).
    scheme : Scheme or str
        How the draws were made (a :class:`Scheme`), or ``"test set"``.
    failed : tuple of str
        One message per fold that could not be fitted.
    mahalanobis : ndarray (R, N), optional
        Each error's squared Mahalanobis distance, if propagated.
    uncertainty_failed : tuple of str
        One message per fold fitted whose uncertainty could not be propagated (too few points to
        estimate the pixel noise from its residuals): its errors count, its coverage does not.
    """

    draws: np.ndarray
    scheme: object
    failed: tuple = ()
    mahalanobis: np.ndarray | None = None
    uncertainty_failed: tuple = ()

    @property
    def name(self) -> str:
        return self.scheme if isinstance(self.scheme, str) else self.scheme.name

    @property
    def n_folds(self) -> int:
        """Folds fitted in all (folds times draws; 1 for a test set)."""
        return 1 if isinstance(self.scheme, str) else self.scheme.folds * self.scheme.repeats

    @property
    def distances(self) -> np.ndarray:
        """Each point's error magnitude, averaged over the draws as a quadratic mean (so that the RMS
        over points is the RMS over every point of every draw); NaN where no draw has it."""
        d2 = np.einsum("rni,rni->rn", self.draws, self.draws)
        finite = np.isfinite(d2)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(np.where(finite, d2, 0.0).sum(axis=0) / finite.sum(axis=0))

    @property
    def errors(self) -> np.ndarray:
        """The signed errors ``(N, dim)`` averaged over the draws (NaN where no draw has them)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a point no draw has: NaN
            return np.nanmean(self.draws, axis=0)

    @property
    def rms_by_draw(self) -> np.ndarray:
        """The RMS error of each draw over its points, shape ``(R,)``."""
        d2 = np.einsum("rni,rni->rn", self.draws, self.draws)
        finite = np.isfinite(d2)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(np.where(finite, d2, 0.0).sum(axis=1) / finite.sum(axis=1))

    def statistics(self) -> dict:
        """:func:`distance_statistics` of the distances, with the scheme, the failed folds and,
        over several draws, the range of the RMS over the draws."""
        out = {**distance_statistics(self.distances), "scheme": self.name, "folds": self.n_folds,
               "failed_folds": len(self.failed)}
        if len(self.draws) > 1:
            rms = self.rms_by_draw
            out["rms_by_draw"] = [float(x) for x in rms]
            out["rms_range"] = [float(np.nanmin(rms)), float(np.nanmax(rms))]
        if self.mahalanobis is not None and np.isfinite(self.mahalanobis).any():
            d2 = self.mahalanobis[np.isfinite(self.mahalanobis)]
            out["coverage95"] = float(np.mean(d2 <= CHI2_95[self.draws.shape[2]]))
        return out


def held_out_errors(fit: Callable, points, *, folds: int | None = None, repeats: int | None = None,
                    seed: int = 0, scheme: Scheme | None = None, quiet: bool = True,
                    progress: Callable | None = None, covariance: Callable | None = None) -> HeldOut:
    """Every point's error from calibrations fitted on the other folds, over repeated fold draws.

    Parameters
    ----------
    fit : callable
        ``fit(training_points) -> model`` (a fitted rig: ``reconstruct_points``
        and ``cameras``), e.g. :func:`stereocal.methods.method_fitter`. Any
        choice the method makes on its own (orders by cross-validation) runs on
        the training points of each fold only (nested cross-validation), so no
        held-out point influences its own error.
    points : MultiViewPoints
    folds, repeats, seed : optional
        The :func:`evaluation_scheme` (or pass ``scheme`` itself).
    progress : callable, optional
        Called after each fold.
    covariance : callable, optional
        ``covariance(model, training_points, held_points) -> (N_held, 3, 3)``: each
        held-out point's propagated covariance (:mod:`stereocal.uncertainty`); the
        squared Mahalanobis distance of its error is then kept (``HeldOut.mahalanobis``).

    A fold that cannot be fitted is recorded in ``failed`` and its points get
    NaN errors in that draw; the others still count.
    """
    n = len(points)
    scheme = scheme or evaluation_scheme(n, folds=folds, repeats=repeats, seed=seed)
    draws = np.full((scheme.repeats, n, residual_dimension(points)), np.nan)
    d2 = np.full((scheme.repeats, n), np.nan) if covariance is not None else None
    failed, no_uncertainty = [], []
    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore")
        for r, held in scheme.splits():
            train = np.setdiff1d(np.arange(n), held)
            try:
                model = fit(points.subset(train))
                draws[r, held] = point_errors(model, points.subset(held))
            except FIT_FAILURES as exc:
                draws[r, held] = np.nan
                failed.append(f"calibrating on {len(train)} of the {n} points: {exc}")
            else:
                if covariance is not None:
                    try:
                        cov = covariance(model, points.subset(train), points.subset(held))
                        d2[r, held] = mahalanobis_squared(draws[r, held], cov)
                    except FIT_FAILURES as exc:
                        no_uncertainty.append(f"calibrating on {len(train)} of the {n} points: {exc}")
            if progress is not None:
                progress()
    return HeldOut(draws, scheme, tuple(failed), d2, tuple(no_uncertainty))


def errors_on_test_set(model, test) -> HeldOut:
    """The errors of a separate test set under a model fitted on other points."""
    try:
        errors = point_errors(model, test)
    except ConvergenceError as exc:
        raise ConvergenceError(f"test set: {exc}") from None
    return HeldOut(errors[None], "test set")


def outlier_threshold(d, *, k: float = 5.0) -> float:
    """A robust outlier threshold for error magnitudes: median + ``k`` x 1.4826 MAD.

    1.4826 MAD estimates the standard deviation of normally distributed values;
    with ``k = 5`` a point is flagged only when its error is far outside the
    bulk, whatever the unit.
    """
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d)]
    med = float(np.median(d))
    return med + k * 1.4826 * float(np.median(np.abs(d - med)))


def paired_bootstrap(a, b, *, n_boot: int = 2000, seed: int = 0, stat: str = "rms") -> dict:
    """Ratio of an error statistic of ``a`` to that of ``b`` on the same points, with a 95 % interval.

    ``a`` and ``b`` are the error magnitudes of two methods on the same points
    (NaN where either has none). Points are resampled with replacement, the
    same points for both methods (a paired bootstrap); the interval is the 2.5
    and 97.5 percentiles of the resampled ratios. ``ratio < 1``: ``a`` is better.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if len(a) < 2:
        raise InputError("a/b: a bootstrap needs at least two points with both errors")

    def value(x, axis=-1):
        return np.sqrt((x**2).mean(axis=axis)) if stat == "rms" else x.mean(axis=axis)

    idx = np.random.default_rng(seed).integers(0, len(a), size=(n_boot, len(a)))
    ratios = value(a[idx]) / value(b[idx])
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    return {"ratio": float(value(a) / value(b)), "low": float(lo), "high": float(hi), "n": int(len(a))}


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of the rotation ``R_a R_b^T`` in degrees (0 when equal)."""
    c = (np.trace(R_a @ R_b.T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _intrinsic_rows(fx, fy, cx, cy) -> dict:
    return {"alpha_x (px)": fx, "alpha_y (px)": fy, "u0 (px)": cx, "v0 (px)": cy}


def decomposition_table(matrices: dict, truth=None, *, method: str = "rq"):
    """Intrinsics and pose decomposed from each named M, beside the truth if given.

    Rows: the paper's symbols ``alpha_x, alpha_y, u0, v0`` (eq. 4; ``Intrinsics.fx, fy,
    cx, cy`` in code) and ``skew`` (px), ``rotation error (deg)`` and ``centre error (mm)``
    against ``truth`` (a :class:`~stereocal.camera.Camera`).
    """
    import pandas as pd

    from .linear import decompose_projection

    cols = {}
    if truth is not None:
        i = truth.intrinsics
        cols["truth"] = {**_intrinsic_rows(i.fx, i.fy, i.cx, i.cy), "skew (px)": 0.0,
                         "rotation error (deg)": 0.0, "centre error (mm)": 0.0}
    for name, M in matrices.items():
        d = decompose_projection(M, method=method)
        row = {**_intrinsic_rows(d.fx, d.fy, d.cx, d.cy), "skew (px)": d.skew}
        if truth is not None:
            row["rotation error (deg)"] = rotation_angle_deg(d.R, truth.R)
            row["centre error (mm)"] = float(np.linalg.norm(d.center - truth.center))
        cols[name] = row
    return pd.DataFrame(cols)
