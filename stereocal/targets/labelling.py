"""Labelling detections with the target's ids, from a few anchors, by the paper's model.

Recipe (one camera; its images may show the target at several known positions):

1. **Anchors.** Each anchor is left out in turn and predicted by the DLT (eq. 5) of the others:
   one farther than :data:`MAX_ANCHOR_RESIDUAL` px, allowing for how well the others fix its
   prediction (:func:`anchor_residuals`), is refused by name (a wrong id or a misplaced pixel).
2. **Grow.** Every target point is projected by the current model; those within
   :data:`GROWTH` local spacings of a labelled point are matched to the nearest detection within
   :data:`RADIUS` of the local spacing (the distance between neighbouring projections). A
   point whose second-nearest detection is less than :data:`AMBIGUITY` times as far as the
   nearest, or whose detection another point also claims, is left out (ambiguous), never guessed.
   The model is refitted on the labelled set and the step repeats until nothing is added: the
   DLT while there are fewer than :data:`MIN_PAPER_POINTS` points, then the paper's method
   (Section 4 steps 1-3, :func:`~stereocal.correction.fit_paper_camera`), whose correction of
   eq. (7) follows the lens as the labelled set grows outward.
3. **Final pass.** Every target point is matched again with the final model, and the model
   refitted on the result; its in-sample reprojection RMS is the fit residual reported.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..camera import project
from ..correction import PaperOptions, fit_paper_camera
from ..errors import DataFileError, StereocalError
from ..linear import fit_dlt

__all__ = ["MAX_ANCHOR_RESIDUAL", "RADIUS", "AMBIGUITY", "GROWTH", "MIN_PAPER_POINTS", "ViewLabels",
           "CameraLabels", "anchor_residuals", "check_anchors", "label_camera"]

MAX_ANCHOR_RESIDUAL = 3.0  # px: an anchor this far from the DLT of the others is refused
RADIUS = 0.35              # of the local spacing: a detection farther from a projection is not its point
AMBIGUITY = 2.0            # a second detection closer than this many times the nearest: ambiguous
GROWTH = 1.6               # local spacings: how far beyond the labelled set one step reaches
MIN_PAPER_POINTS = 40      # labelled points before the paper's correction replaces the DLT
_PASSES = 100              # growth steps at most (each adds a ring of points)


@dataclass(frozen=True)
class ViewLabels:
    """One image's labels: pixels ``(T, 2)`` (NaN: not found) and counts."""

    pixels: np.ndarray
    predicted: np.ndarray
    ambiguous: np.ndarray
    expected: int

    @property
    def found(self) -> int:
        return int(np.isfinite(self.pixels[:, 0]).sum())


@dataclass(frozen=True)
class CameraLabels:
    """A camera's labels in each of its images, the final model's name and fit residual (px)."""

    views: tuple[ViewLabels, ...]
    model: str
    rms: float
    passes: int


def _dlt_projector(world, pixels):
    M = fit_dlt(world, pixels)
    return lambda X: project(M, X)


def _normalised_m34_system(world: np.ndarray, pixels: np.ndarray):
    """Eq. (5) (``m34 = 1``) in centred, RMS-scaled coordinates: ``A (2N, 11)``, ``b (2N,)`` and the
    pixel scale (px per normalised unit)."""
    Xn = world - world.mean(axis=0)
    Xn /= np.sqrt((Xn ** 2).sum(axis=1).mean() / 3) or 1.0
    un = pixels - pixels.mean(axis=0)
    scale = np.sqrt((un ** 2).sum(axis=1).mean() / 2) or 1.0
    un /= scale
    n = len(world)
    A, b = np.zeros((2 * n, 11)), un.reshape(-1)
    A[0::2, :3], A[0::2, 3], A[0::2, 8:] = Xn, 1.0, -un[:, :1] * Xn
    A[1::2, 4:7], A[1::2, 7], A[1::2, 8:] = Xn, 1.0, -un[:, 1:] * Xn
    return A, b, scale


def anchor_residuals(world: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """Each anchor's leave-one-out DLT residual (px), allowing for the geometry of the others.

    The DLT of the other anchors (eq. 5, linear least squares) predicts the left-out one; its
    residual ``e`` (two equations) is weighed by the prediction's own uncertainty,
    ``sqrt(e^T (I + H)^-1 e)`` with ``H = a (A^T A)^-1 a^T`` the leverage of its equations ``a``
    on the others' system ``A`` (the standard regression diagnostic). A well-spread set of good
    anchors has ``H`` near 0, and the value is the plain residual; where the others barely fix the
    camera (seven anchors of a nearly affine camera, one depth held by two of them), an honest
    anchor's raw residual can reach 9 px and this one stays near a pixel (MyPTV's cameras).
    """
    A, b, scale = _normalised_m34_system(world, pixels)
    out = np.zeros(len(world))
    for k in range(len(world)):
        keep = np.ones(len(b), bool)
        keep[2 * k:2 * k + 2] = False
        p = np.linalg.lstsq(A[keep], b[keep], rcond=None)[0]
        a = A[2 * k:2 * k + 2]
        e = a @ p - b[2 * k:2 * k + 2]
        H = a @ np.linalg.pinv(A[keep].T @ A[keep]) @ a.T
        out[k] = np.sqrt(max(float(e @ np.linalg.solve(np.eye(2) + H, e)), 0.0)) * scale
    return out


def _rms(world: np.ndarray, pixels: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((_dlt_projector(world, pixels)(world) - pixels) ** 2, axis=1))))


def check_anchors(world: np.ndarray, pixels: np.ndarray, names, *,
                  tolerance: float = MAX_ANCHOR_RESIDUAL) -> np.ndarray:
    """:func:`anchor_residuals` of one image's anchors; if one is over ``tolerance`` px, the anchor
    without which the others fit their own DLT best is named in a :class:`DataFileError` (of two
    anchors that alone hold one depth, either may be named: no fit can tell which is wrong)."""
    try:
        for k in range(len(world)):
            _dlt_projector(np.delete(world, k, axis=0), np.delete(pixels, k, axis=0))
    except StereocalError as exc:
        raise DataFileError(f"{names[k]}: the other anchors of its image do not determine a camera ({exc}); "
                            "spread the anchors over the target's depth") from None
    residual = anchor_residuals(world, pixels)
    if residual.max() <= tolerance:
        return residual
    # one anchor is wrong: the one whose removal leaves the others most consistent (their own DLT's RMS)
    rest = [_rms(np.delete(world, k, axis=0), np.delete(pixels, k, axis=0)) for k in range(len(world))]
    worst = int(np.argmin(rest))
    raise DataFileError(f"{names[worst]}: {residual[worst]:.1f} px from the DLT of the other anchors (over "
                        f"{tolerance:g} px): a wrong id or a misplaced pixel (a strong lens: raise "
                        "--anchor-tolerance)")


def _fit(world, pixels, image_size):
    """The projector of the current model: DLT, or the paper's method once there are enough points."""
    dlt = _dlt_projector(world, pixels)
    if len(world) < MIN_PAPER_POINTS:
        return dlt, "linear"
    order = 2 if len(world) < 3 * MIN_PAPER_POINTS else 3
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cam = fit_paper_camera(world, pixels, image_size=image_size, orders=(order, order),
                                   options=PaperOptions(formulation="normalized"))
    except StereocalError:
        return dlt, "linear"

    def paper(X):
        p = cam.project(X)
        bad = ~np.isfinite(p).all(axis=1)
        if bad.any():
            p[bad] = dlt(X[bad])  # where the correction does not invert (far outside): the DLT's guess
        return p
    return paper, f"paper ({order}, {order})"


def _spacing(pred: np.ndarray, view: np.ndarray) -> np.ndarray:
    """Distance from each projection to the nearest other projection of the same image."""
    out = np.full(len(pred), np.nan)
    for v in np.unique(view):
        rows = np.flatnonzero((view == v) & np.isfinite(pred).all(axis=1))
        if len(rows) > 1:
            out[rows] = cKDTree(pred[rows]).query(pred[rows], k=2)[0][:, 1]
    return out


def _match(rows, pred, spacing, pool: np.ndarray, taken: set):
    """Nearest pool detection of each row's projection: ``{row: detection}``, and the ambiguous rows."""
    if len(rows) == 0 or len(pool) == 0:
        return {}, set()
    d, i = cKDTree(pool).query(pred[rows], k=min(2, len(pool)))
    d, i = d.reshape(len(rows), -1), i.reshape(len(rows), -1)
    claims, ambiguous = {}, set()
    for r, dist, idx in zip(rows, d, i):
        if not dist[0] <= RADIUS * spacing[r]:
            continue
        if len(dist) > 1 and dist[1] <= RADIUS * spacing[r] and dist[1] < AMBIGUITY * dist[0]:
            ambiguous.add(r)
        elif int(idx[0]) in taken:
            ambiguous.add(r)
        else:
            claims.setdefault(int(idx[0]), []).append(r)
    matches = {}
    for det, who in claims.items():
        if len(who) == 1:
            matches[who[0]] = det
        else:
            ambiguous.update(who)
    return matches, ambiguous


def label_camera(worlds, pools, anchors, image_size, *, tolerance: float = MAX_ANCHOR_RESIDUAL) -> CameraLabels:
    """Label one camera's images.

    Parameters
    ----------
    worlds : list of ndarray (T_i, 3)
        The target's world points as each image shows them.
    pools : list of callable
        ``pools[i](predicted (N, 2), spacing (N,)) -> detections (D, 2)`` of image ``i`` (dots:
        every detection; corners: the saddles refined from those predictions).
    anchors : list of :class:`~stereocal.targets.files.Anchors`
        Per image.
    image_size : (int, int)
        Width and height of the images (predictions outside are not expected).
    tolerance : float
        Largest leave-one-out residual of an anchor (px, :func:`check_anchors`). A DLT leaves a
        strong lens's distortion in it: the bailus anchors reach 19 px, a wrong id there ~100 px.
    """
    view = np.concatenate([np.full(len(w), k) for k, w in enumerate(worlds)])
    world = np.concatenate(worlds)
    offset = np.cumsum([0] + [len(w) for w in worlds])
    labelled = {int(offset[k] + i): px for k, a in enumerate(anchors) for i, px in zip(a.index, a.pixels)}
    names = {int(offset[k] + i): n for k, a in enumerate(anchors) for i, n in zip(a.index, a.names)}
    rows = np.array(sorted(labelled))
    check_anchors(world[rows], np.array([labelled[r] for r in rows]), [names[r] for r in rows], tolerance=tolerance)
    W, H = image_size
    for passes in range(1, _PASSES + 1):
        keys = np.array(sorted(labelled))
        projector, _ = _fit(world[keys], np.array([labelled[r] for r in keys]), image_size)
        pred = projector(world)
        spacing = _spacing(pred, view)
        added = 0
        for k in range(len(worlds)):
            own = [r for r in keys if view[r] == k]
            mine = np.flatnonzero(view == k)
            near = cKDTree(np.array([labelled[r] for r in own])).query(pred[mine])[0] if own else np.full(len(mine), np.inf)
            front = mine[(near <= GROWTH * spacing[mine]) & ~np.isin(mine, keys)]
            pool = _pool(pools[k], pred, spacing, front, own, labelled)
            matches, _ = _match(front, pred, spacing, pool, set(range(len(own))))
            for r, det in matches.items():
                labelled[int(r)] = pool[det]
                added += 1
        if not added:
            break
    return _final(world, view, worlds, pools, labelled, image_size, passes)


def _pool(pool_of, pred, spacing, rows, own, labelled) -> np.ndarray:
    """The labelled pixels of the image first (taken), then the new detections for ``rows``."""
    fresh = np.asarray(pool_of(pred[rows], spacing[rows]), dtype=float).reshape(-1, 2)
    fresh = fresh[np.isfinite(fresh).all(axis=1)]
    taken = np.array([labelled[r] for r in own]).reshape(-1, 2)
    if len(taken) and len(fresh):  # a detection already labelled is the labelled one, not a new candidate
        fresh = fresh[cKDTree(taken).query(fresh)[0] > 0.5]
    return np.concatenate([taken, fresh])


def _final(world, view, worlds, pools, labelled, image_size, passes) -> CameraLabels:
    """Match every point again with the model of everything labelled; refit; report."""
    W, H = image_size
    for _ in range(2):
        keys = np.array(sorted(labelled))
        projector, name = _fit(world[keys], np.array([labelled[r] for r in keys]), image_size)
        pred = projector(world)
        spacing = _spacing(pred, view)
        new, ambiguous = {}, set()
        for k in range(len(worlds)):
            mine = np.flatnonzero(view == k)
            pool = _pool(pools[k], pred, spacing, mine, [], {})
            matches, amb = _match(mine, pred, spacing, pool, set())
            new.update({int(r): pool[d] for r, d in matches.items()})
            ambiguous |= amb
        labelled = new
    keys = np.array(sorted(labelled))
    projector, name = _fit(world[keys], np.array([labelled[r] for r in keys]), image_size)
    fitted = projector(world)
    pixels = np.full((len(world), 2), np.nan)
    pixels[keys] = [labelled[r] for r in keys]
    rms = float(np.sqrt(np.mean(np.sum((pixels[keys] - fitted[keys]) ** 2, axis=1))))
    inside = np.isfinite(fitted).all(axis=1) & (fitted[:, 0] >= 0) & (fitted[:, 0] <= W - 1) & (
        fitted[:, 1] >= 0) & (fitted[:, 1] <= H - 1)
    amb = np.isin(np.arange(len(world)), sorted(ambiguous))
    views = tuple(ViewLabels(pixels[view == k], fitted[view == k], amb[view == k], int(inside[view == k].sum()))
                  for k in range(len(worlds)))
    return CameraLabels(views, name, rms, passes)
