"""The order sweep of Section 4, step 2: 3^4 = 81 combinations of (P_L, Q_L, P_R, Q_R).

For every combination the calibration points are corrected, both M are refitted
(eq. 8) and a point set is reconstructed (eq. 9); the error of the
reconstruction in X, Y and Z is tabulated.

Work is shared between combinations: a camera's ``delta_u`` depends only on P,
its ``delta_v`` only on Q, and its refitted M on (P, Q), so the 81 combinations
need 3 + 3 polynomial fits and 9 refitted matrices per camera, not 162 camera
calibrations.

Two selection rules:

``"paper"``
    The paper keeps "the combination with the smallest mean error and variance
    in the three directions". A mean and a variance are combined here as the
    mean squared error, ``sum over X, Y, Z of (mean^2 + variance)``, which is the
    mean squared 3-D distance: the squared RMS error. The paper applies it to
    the points it reconstructs, the same points it calibrated on; choosing on
    the evaluation points is optimistic.
``"cv"``
    The same criterion on held-out points: k-fold cross-validation over the
    calibration points (each fold's points reconstructed by calibrations that
    did not use them).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pandas as pd

from .correction import MAX_CONDITION, _fit_family, _validate
from .errors import IllConditionedError, InputError
from .points import StereoPoints
from .triangulation import triangulate

__all__ = ["error_statistics", "sweep_orders", "cross_validate_orders", "select_orders",
           "choose_orders", "choose_orders_and_central", "kfold_indices", "ORDER_COLUMNS"]

ORDER_COLUMNS = ["P_L", "Q_L", "P_R", "Q_R"]
AXES = "XYZ"


def error_statistics(estimated, truth) -> dict:
    """Signed per-axis and 3-D distance statistics of a reconstruction.

    Returns a dict with ``mean_X``, ``var_X``, ``rms_X`` (and Y, Z),
    ``mean_dist``, ``median_dist``, ``rms_dist``, ``max_dist`` and
    ``mean_abs`` (mean absolute per-axis error), in world units; variances in
    squared world units (population variance).
    """
    e = np.asarray(estimated, dtype=float) - np.asarray(truth, dtype=float)
    return _stats_from_errors(e)


def _stats_from_errors(e: np.ndarray) -> dict:
    out = {}
    for j, a in enumerate(AXES):
        out[f"mean_{a}"] = float(e[:, j].mean())
        out[f"var_{a}"] = float(e[:, j].var())
        out[f"rms_{a}"] = float(np.sqrt((e[:, j] ** 2).mean()))
    d = np.linalg.norm(e, axis=1)
    out.update(mean_dist=float(d.mean()), median_dist=float(np.median(d)),
               rms_dist=float(np.sqrt((d**2).mean())), max_dist=float(d.max()),
               mean_abs=float(np.abs(e).mean()))
    return out


def _combination_errors(fam_l, fam_r, points: StereoPoints, orders) -> dict:
    """Signed 3-D errors of ``points`` for every fittable combination."""
    corr_l = {P: fam_l.du[P](points.left) for P in fam_l.du}
    corr_l_v = {Q: fam_l.dv[Q](points.left) for Q in fam_l.dv}
    corr_r = {P: fam_r.du[P](points.right) for P in fam_r.du}
    corr_r_v = {Q: fam_r.dv[Q](points.right) for Q in fam_r.dv}
    out = {}
    for PL, QL, PR, QR in itertools.product(orders, repeat=4):
        if (PL, QL) not in fam_l.M or (PR, QR) not in fam_r.M:
            continue
        uv_l = points.left + np.column_stack([corr_l[PL], corr_l_v[QL]])
        uv_r = points.right + np.column_stack([corr_r[PR], corr_r_v[QR]])
        X = triangulate(fam_l.M[(PL, QL)], fam_r.M[(PR, QR)], uv_l, uv_r)
        out[(PL, QL, PR, QR)] = X - points.world
    return out


def _table(errors: dict) -> pd.DataFrame:
    rows = [dict(zip(ORDER_COLUMNS, combo), **_stats_from_errors(e)) for combo, e in errors.items()]
    return pd.DataFrame(rows, columns=ORDER_COLUMNS + list(_stats_from_errors(np.zeros((1, 3)))))


def _families(calibration: StereoPoints, orders, strict: bool, **fit_opts):
    world, left = _validate(calibration.world, calibration.left, "left")
    _, right = _validate(calibration.world, calibration.right, "right")
    fam_l = _fit_family(world, left, orders, orders, strict=strict, **fit_opts)
    fam_r = _fit_family(world, right, orders, orders, strict=strict, **fit_opts)
    return fam_l, fam_r


def sweep_orders(calibration: StereoPoints, evaluation: StereoPoints | None = None, *,
                 candidate_orders=(2, 3, 4), image_size=None, n_central: int | None = 21,
                 basis: str = "tensor", scaling: str = "image", dlt: str = "paper",
                 max_condition: float = MAX_CONDITION, strict: bool = True) -> pd.DataFrame:
    """Reconstruction error of every order combination (Section 4, step 2).

    Parameters
    ----------
    calibration : StereoPoints
        Points the cameras are calibrated on.
    evaluation : StereoPoints, optional
        Points to reconstruct; the calibration points if not given (as the paper).
    candidate_orders : sequence of int
        Orders each of P_L, Q_L, P_R, Q_R takes (the paper: 2, 3, 4).
    strict : bool
        If False, orders that cannot be fitted are left out with a warning.

    Returns
    -------
    pandas.DataFrame
        One row per combination: the orders and :func:`error_statistics`.
    """
    orders = _check_orders(candidate_orders)
    fam_l, fam_r = _families(calibration, orders, strict, image_size=image_size, n_central=n_central,
                             basis=basis, scaling=scaling, dlt=dlt, max_condition=max_condition)
    _warn_failures(fam_l.failures, "left", fam_r.failures, "right")
    table = _table(_combination_errors(fam_l, fam_r, evaluation or calibration, orders))
    if table.empty:
        raise IllConditionedError("candidate_orders: no order combination can be fitted to these points")
    return table


def _check_orders(candidate_orders) -> list[int]:
    try:
        orders = sorted({int(o) for o in candidate_orders})
    except (TypeError, ValueError):
        raise InputError(f"candidate_orders: expected integers, got {candidate_orders!r}") from None
    if not orders or orders[0] < 0:
        raise InputError(f"candidate_orders: expected non-negative orders, got {candidate_orders!r}")
    return orders


def _warn_failures(*pairs) -> None:
    for failures, side in zip(pairs[::2], pairs[1::2]):
        for (axis, order), msg in failures.items():
            warnings.warn(f"{side} camera: delta_{axis} of order {order} left out: {msg}", stacklevel=3)


def kfold_indices(n: int, folds: int, seed: int) -> list[np.ndarray]:
    """Shuffled k-fold split of ``range(n)`` from an explicit seed."""
    if not 2 <= folds <= n:
        raise InputError(f"folds: need 2 <= folds <= number of points ({n}), got {folds}")
    perm = np.random.default_rng(seed).permutation(n)
    return [np.sort(f) for f in np.array_split(perm, folds)]


def cross_validate_orders(calibration: StereoPoints, *, folds: int = 5, seed: int = 0,
                          candidate_orders=(2, 3, 4), image_size=None, n_central: int | None = 21,
                          basis: str = "tensor", scaling: str = "image", dlt: str = "paper",
                          max_condition: float = MAX_CONDITION) -> pd.DataFrame:
    """Held-out reconstruction error of every combination by k-fold cross-validation.

    Each fold's points are reconstructed by cameras calibrated (and their
    central points chosen) on the other folds only; the statistics pool every
    held-out point. A combination that cannot be fitted in some fold is left
    out, with a warning.
    """
    orders = _check_orders(candidate_orders)
    pooled: dict = {}
    skipped: set = set()
    n_combos = len(orders) ** 4
    for held in kfold_indices(len(calibration), folds, seed):
        train = np.setdiff1d(np.arange(len(calibration)), held)
        fam_l, fam_r = _families(calibration.subset(train), orders, False, image_size=image_size,
                                 n_central=n_central, basis=basis, scaling=scaling, dlt=dlt,
                                 max_condition=max_condition)
        errs = _combination_errors(fam_l, fam_r, calibration.subset(held), orders)
        skipped |= set(itertools.product(orders, repeat=4)) - set(errs)
        for combo, e in errs.items():
            pooled.setdefault(combo, []).append(e)
    complete = {c: np.vstack(v) for c, v in pooled.items() if c not in skipped}
    if skipped:
        warnings.warn(f"{len(skipped)} of {n_combos} order combinations cannot be fitted in every fold "
                      f"(too few points for their coefficients) and were left out", stacklevel=2)
    if not complete:
        raise IllConditionedError("candidate_orders: no order combination can be fitted in every "
                                  "cross-validation fold; lower the orders or add points")
    return _table(complete)


def select_orders(table: pd.DataFrame, criterion: str = "rms_dist") -> tuple[int, int, int, int]:
    """The combination with the smallest ``criterion`` (ties: lowest orders first).

    With the default ``rms_dist`` this is the paper's rule read as the smallest
    ``sum(mean^2 + variance)`` over X, Y and Z (see the module docstring).
    """
    if criterion not in table.columns:
        raise InputError(f"criterion: not a column of the table: {criterion!r}")
    t = table.assign(_total=table[ORDER_COLUMNS].sum(axis=1))
    best = t.sort_values([criterion, "_total"] + ORDER_COLUMNS, kind="stable").iloc[0]
    return tuple(int(best[c]) for c in ORDER_COLUMNS)


def _lowered(candidate_orders) -> list[int] | None:
    """The candidate orders shifted down by one, or None below order 1."""
    orders = _check_orders(candidate_orders)
    return None if orders[0] <= 1 else [o - 1 for o in orders]


def _with_lowering(select, candidate_orders):
    """Run ``select(orders)``; if no combination can be fitted, lower the orders with a warning."""
    orders = _check_orders(candidate_orders)
    while True:
        try:
            return select(orders), orders
        except IllConditionedError:
            lower = _lowered(orders)
            if lower is None:
                raise
            warnings.warn(f"candidate_orders: no combination of orders {orders} can be fitted to these "
                          f"points; trying {lower}", stacklevel=3)
            orders = lower


def choose_orders(calibration: StereoPoints, *, rule: str = "cv", folds: int = 5, seed: int = 0,
                  candidate_orders=(2, 3, 4), **opts) -> tuple[tuple[int, int, int, int], dict]:
    """Choose (P_L, Q_L, P_R, Q_R) by ``rule`` ("cv" or "paper"); returns the orders and a summary.

    Automatic choice: if no combination of the candidate orders can be fitted
    (more coefficients than points), the candidates are lowered by one, with a
    warning, until some can.
    """
    if rule == "cv":
        def select(orders):
            return cross_validate_orders(calibration, folds=folds, seed=seed, candidate_orders=orders, **opts)
    elif rule == "paper":
        def select(orders):
            return sweep_orders(calibration, strict=False, candidate_orders=orders, **opts)
    else:
        raise InputError(f"orders: the selection rule must be 'cv' or 'paper', got {rule!r}")
    table, used = _with_lowering(select, candidate_orders)
    chosen = select_orders(table)
    best = table.set_index(ORDER_COLUMNS).loc[chosen]
    how = {"rule": rule, "criterion": "rms_dist", "criterion_value": float(best["rms_dist"]),
           "n_combinations": int(len(table)), "candidate_orders": used}
    if rule == "cv":
        how.update(folds=folds, seed=seed)
    return chosen, how


def choose_orders_and_central(calibration: StereoPoints, *, candidate_n_central=(21, 50, 100, 200),
                              candidate_orders=(2, 3, 4), folds: int = 5, seed: int = 0, **opts):
    """Choose the number of central points of step 1 *and* the orders, by cross-validation.

    For each candidate ``n_central`` the order combinations are cross-validated
    with the same folds; the pair with the smallest held-out RMS 3-D error wins.
    Candidates that a small point set reduces to the same effective number are
    tried once; orders are lowered as in :func:`choose_orders` when none fits.
    Returns ``(n_central, orders, summary)``.
    """
    from .correction import effective_n_central

    n_train = len(calibration) - len(calibration) // folds
    distinct = {}
    for n_central in candidate_n_central:
        distinct.setdefault(effective_n_central(n_train, n_central), n_central)
    best = None
    tried = {}
    for n_central in distinct.values():
        table, used = _with_lowering(
            lambda orders: cross_validate_orders(calibration, folds=folds, seed=seed, n_central=n_central,
                                                 candidate_orders=orders, **opts), candidate_orders)
        orders = select_orders(table)
        value = float(table.set_index(ORDER_COLUMNS).loc[orders, "rms_dist"])
        tried[str(n_central)] = {"orders": list(orders), "criterion_value": value, "candidate_orders": used}
        if best is None or value < best[0]:
            best = (value, n_central, orders)
    value, n_central, orders = best
    return n_central, orders, {"rule": "cv", "criterion": "rms_dist", "criterion_value": value,
                               "folds": folds, "seed": seed, "n_central": n_central, "tried": tried}
