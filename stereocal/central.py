"""The central points of the paper's step 1 (Section 4): the calibration points nearest the image centre,
grown until the DLT of eq. (5) on them is well conditioned, and the test that names a grossly wrong one.

Step 1 fits the linear model to these few points, where distortion is smallest; every later step
trusts that camera (:mod:`stereocal.correction`).
"""

from __future__ import annotations

import numpy as np

from .camera import project
from .errors import DegenerateConfigurationError, InputError, StereocalError
from .linear import (MIN_DLT_POINTS, dlt_conditioning, dlt_normal_equations, fit_dlt, hartley_transforms,
                     inverse_conditions)

__all__ = ["central_points", "central_search", "effective_n_central", "central_outlier", "MIN_CENTRAL_CONDITIONING",
           "MIN_CENTRAL_RIG_CONDITIONING", "CENTRAL_OUTLIER_FACTOR", "MAX_OUTLIER_CANDIDATES"]

#: Smallest inverse condition of the normalised DLT on the central points used for
#: the initial linear fit; see :func:`central_points`.
MIN_CENTRAL_CONDITIONING = 1e-2
#: The same, with the normalisation of all the calibration points (the rig's scale).
MIN_CENTRAL_RIG_CONDITIONING = 1e-3
#: Counts searched one by one (beyond: bisection) when growing the central points.
_LINEAR_SEARCH = 32
#: :func:`central_outlier` names a central point when the fit without it has a median residual
#: this many times smaller than the fit with it.
CENTRAL_OUTLIER_FACTOR = 3.0
#: :func:`central_outlier` leaves out at most this many central points, those the fit of all
#: of them leaves largest (every one up to this count).
MAX_OUTLIER_CANDIDATES = 100


def effective_n_central(n_points: int, n_central: int | None) -> int:
    """The number of central points actually used for the initial linear fit.

    The paper uses 21. On a small point set (fewer than twice ``n_central``
    points) that would make the "central" fit use most points, central or not,
    so it is lowered to half the points, never below 8 (the DLT's minimum of 6
    plus two for redundancy). ``None`` means every point (the initial fit is then
    the linear model itself).
    """
    if n_points < MIN_DLT_POINTS:
        raise DegenerateConfigurationError(f"world: needs at least {MIN_DLT_POINTS} points, got {n_points}")
    if n_central is None:
        return n_points
    if int(n_central) != n_central or n_central < MIN_DLT_POINTS:
        raise InputError(f"n_central: the linear fit needs an integer of at least {MIN_DLT_POINTS} points, "
                         f"got {n_central!r}")
    if 2 * n_central <= n_points:
        return int(n_central)
    return max(min(MIN_DLT_POINTS + 2, n_points), n_points // 2)


def central_points(image: np.ndarray, n: int, center, world: np.ndarray | None = None, *,
                   min_conditioning: float = MIN_CENTRAL_CONDITIONING,
                   min_rig_conditioning: float = MIN_CENTRAL_RIG_CONDITIONING) -> np.ndarray:
    """Indices of the ``n`` observed points nearest ``center`` (step 1), sorted.

    The paper takes the 21 points nearest the image centre. If ``world`` is
    given and those points leave the linear fit ill-posed, the next nearest
    points are added until it is well-posed, by two tests of the normalised
    DLT's inverse condition (:func:`~stereocal.linear.dlt_conditioning`):

    * at the points' own scale, ``>= min_conditioning``: fails when the image
      centre falls on one face of the block (the nearest points are coplanar,
      or a plane plus a few points on a line);
    * at the scale of all the calibration points, ``>= min_rig_conditioning``:
      fails when many points crowd the image centre (a dense grid, or repeated
      measurements of the same targets), so that the nearest ``n`` cover a patch
      too small to fix a camera for the whole rig, however well spread they are
      at their own scale.

    The count doubles until it passes (or reaches every point); between the last
    failing count and that one, up to 32 counts are tried one by one (the
    conditioning is not monotone in the count), a longer range is bisected down
    to that: a passing count above a failing one, not always the smallest
    (``stereocal.reference.central_points`` tries every count; the two agree at
    the study's image centres). Every point if no count tried passes.
    """
    return central_search(image, n, center, world, min_conditioning=min_conditioning,
                           min_rig_conditioning=min_rig_conditioning)[0]


def central_search(image, n, center, world, transforms=None, *, min_conditioning=MIN_CENTRAL_CONDITIONING,
                    min_rig_conditioning=MIN_CENTRAL_RIG_CONDITIONING):
    """:func:`central_points`, and the normal equations of the chosen points at their own
    scale (``None`` if not tested), which the central fit reuses. ``transforms``: the
    :func:`~stereocal.linear.hartley_transforms` of all the points, if the caller has them."""
    d2 = ((image - np.asarray(center, dtype=float)) ** 2).sum(axis=1)
    order = np.argsort(d2, kind="stable")
    if world is None or n >= len(order):
        return np.sort(order[:n]), None

    transforms = hartley_transforms(world, image) if transforms is None else transforms
    tested = {}

    def well_posed(k: int) -> bool:  # both conditionings from normal matrices (their eigenvalues)
        sub = np.sort(order[:k])
        own = tested[k] = dlt_normal_equations(world[sub], image[sub][None])
        ratio_own, ratio_rig = inverse_conditions(own, dlt_normal_equations(world[sub], image[sub][None],
                                                                           transforms=transforms))
        return bool(ratio_own[0] >= min_conditioning and ratio_rig[0] >= min_rig_conditioning)

    lo, hi = n, n  # lo fails (or is the start), hi is the candidate
    passed = well_posed(hi)
    while not passed and hi < len(order):
        lo, hi = hi, min(2 * hi, len(order))
        passed = well_posed(hi)
    if not passed and hi - lo > _LINEAR_SEARCH:
        return np.sort(order), None  # no count tried passes, too many between to try each
    while passed and hi - lo > _LINEAR_SEARCH and hi > n:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if well_posed(mid) else (mid, hi)
    # The conditioning is not monotone in the count: over a short range, take
    # the smallest count that passes, not just some boundary (also below a
    # doubling to every point that failed).
    k = next((k for k in range(lo + 1, hi) if well_posed(k)), hi if passed else len(order))
    return np.sort(order[:k]), (tested[k] if k < len(order) else None)


def central_outlier(world, image, central, *, center=None, factor: float = CENTRAL_OUTLIER_FACTOR,
                    min_conditioning: float = MIN_CENTRAL_CONDITIONING):
    """The central point (step 1) whose removal most improves the linear fit of the others, if it
    improves it ``factor``-fold or more; else None.

    The paper's method trusts its few central points: their linear model
    (step 1) defines the errors every polynomial is fitted to, so a gross error
    in one of them (a mislabelled or mismeasured target) corrupts the whole
    calibration, and, pulled by it, the fit can misplace every central point.
    That point's own residual therefore need not be the largest. What marks it
    is that the normalised DLT of the others fits them far better than the fit
    with it: each central point is left out in turn and the median residual
    (px) of the remaining central points under the fit without it compared
    with their median residual under the fit of all of them.

    Without the left-out point the others may not determine a camera (the
    points nearest the image centre of a block are nearly a plane and a line,
    which is why step 1 added points until its fit was well-posed). They are
    then completed as step 1 would complete them: with the next points nearest
    ``center`` (default: the central pixels' centroid), until the normalised
    DLT's inverse condition reaches ``min_conditioning``
    (:func:`central_points`); the medians are still those of the same
    remaining central points. With fewer than twice as many equations as the
    DLT's 11 unknowns once a point is left out (fewer than 12 central points)
    the test cannot tell one bad point from a poor fit, and says nothing. Beyond
    :data:`MAX_OUTLIER_CANDIDATES` central points (a dense set, whose central
    fit the conditioning tests grew) only that many are left out: those with
    the largest residuals under the fit of all, where one gross error among
    so many must be.

    Returns ``(k, with_it, without_it)``: the position of that point in
    ``central``, and the two median residuals.
    """
    world, image = np.asarray(world, dtype=float), np.asarray(image, dtype=float)
    central = np.asarray(central)
    if 2 * (len(central) - 1) < 2 * 11:
        return None
    W, U = world[central], image[central]
    center = U.mean(axis=0) if center is None else np.asarray(center, dtype=float)
    rest = np.setdiff1d(np.arange(len(world)), central)
    rest = rest[np.argsort(((image[rest] - center) ** 2).sum(axis=1), kind="stable")]

    def residuals(M, rows):
        return np.hypot(*(U[rows] - project(M, W[rows])).T)

    def completed(others):  # the others, plus the nearest points step 1 would add to make them well-posed
        extra = 0
        while True:
            idx = np.concatenate([central[others], rest[:extra]])
            if dlt_conditioning(world[idx], image[idx]) >= min_conditioning or extra >= len(rest):
                return idx
            extra = min(len(rest), max(1, 2 * extra))

    every = np.arange(len(central))
    with_all = residuals(fit_dlt(W, U), every)
    candidates = every
    if len(central) > MAX_OUTLIER_CANDIDATES:
        # Among many central points one gross error cannot drag the fit far enough to hide: it is among
        # those the fit of all leaves largest. Testing only those keeps the test to a few seconds at any size.
        candidates = np.sort(np.argsort(-with_all, kind="stable")[:MAX_OUTLIER_CANDIDATES])
    best = None
    for k in candidates:
        others = np.delete(every, k)
        idx = completed(others)
        try:
            without = float(np.median(residuals(fit_dlt(world[idx], image[idx]), others)))
        except (StereocalError, np.linalg.LinAlgError):  # the others do not determine a camera (or put a
            continue                                     # point on its focal plane): no evidence either way
        with_it = float(np.median(with_all[others]))
        if without * factor <= with_it and (best is None or without / with_it < best[2] / best[1]):
            best = (int(k), with_it, without)
    return best
