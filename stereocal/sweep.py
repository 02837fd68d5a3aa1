"""The order sweep of Section 4, step 2, order selection, and the paper's method on a rig.

Every camera's orders ``(P, Q)`` take values in the candidate orders (the paper:
2, 3, 4); a combination fixes them for every camera: 3^4 = 81 for a stereo
pair. For every combination the calibration points are corrected, every M is
refitted (eq. 8) and a point set is reconstructed (eq. 9); the error of the
reconstruction in X, Y and Z is tabulated.

Work is shared between combinations: a camera's ``delta_u`` depends only on P,
its ``delta_v`` only on Q, and its refitted M on (P, Q)
(:class:`~stereocal.correction.OrderFamily`), so the 81 combinations need 3 + 3
polynomial fits and 9 refitted matrices per camera, not 162 camera calibrations.

Two selection rules (:class:`OrderSelection`):

``"in-sample"``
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

and two scopes: ``"joint"`` scores every combination of every camera by the 3-D
error (the paper's sweep; 3^(2C) combinations for C cameras), ``"per-camera"``
chooses each camera's orders on its own, by its reprojection error (in the
corrected image, :func:`~stereocal.evaluation.reprojection_residuals`): 9
combinations per camera, and the only choice with one camera.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from .camera import project
from .correction import (PaperOptions, check_calibration_points, effective_n_central, fit_order_family,
                         fit_paper_camera)
from .polynomial import MAX_ORDER, check_order, n_terms
from .errors import IllConditionedError, InputError
from .evaluation import error_statistics, kfold_indices
from .triangulation import CHUNK, camera_normal_terms, solve_normal_terms
from .validation import as_image_sizes

__all__ = ["order_columns", "ORDER_COLUMNS", "sweep_orders", "cross_validate_orders", "camera_order_table",
           "select_orders", "OrderSelection", "SELECTION_RULES", "SELECTION_SCOPES", "Choice", "choose",
           "fit_paper_rig", "terms_curve"]

SELECTION_RULES = ("cv", "in-sample")
SELECTION_SCOPES = ("auto", "joint", "per-camera")


def order_columns(names) -> list[str]:
    """``P_<name>, Q_<name>`` for each camera (``P, Q`` for a camera without a name)."""
    return [f"{a}_{n}" if n else a for n in names for a in "PQ"]


#: The order columns of a stereo pair's sweep: ``P_L, Q_L, P_R, Q_R``.
ORDER_COLUMNS = order_columns(("L", "R"))


@dataclass(frozen=True)
class OrderSelection:
    """How the orders (and optionally the central points) are chosen.

    Attributes
    ----------
    rule : {"cv", "in-sample"}
        k-fold cross-validation, or the paper's rule on the calibration points.
    candidate_orders : tuple of int
        Values each of P and Q can take (the paper: 2, 3, 4).
    folds, seed : int
        Cross-validation folds and the seed of their assignment.
    scope : {"auto", "joint", "per-camera"}
        ``"auto"``: joint for two cameras (the paper's 81 combinations), per
        camera otherwise.
    candidate_n_central : tuple of int, optional
        Also choose the number of central points of step 1 among these (by
        cross-validation; not in the paper, see notebook 06).
    min_points_per_term : float
        Candidate orders whose polynomial has more coefficients than the
        smallest training set's points divided by this are not tried (the
        candidates are lowered, with a warning, if none is left). 1 (the
        paper's method) only refuses what cannot be fitted at all; the improved
        variant asks for 2, because a polynomial that nearly interpolates its
        points extrapolates wildly to the held-out points beyond them.
    """

    rule: str = "cv"
    candidate_orders: tuple = (2, 3, 4)
    folds: int = 5
    seed: int = 0
    scope: str = "auto"
    candidate_n_central: tuple | None = None
    min_points_per_term: float = 1.0

    def __post_init__(self) -> None:
        if self.rule not in SELECTION_RULES:
            raise InputError(f"rule: expected one of {SELECTION_RULES}, got {self.rule!r}")
        if self.scope not in SELECTION_SCOPES:
            raise InputError(f"scope: expected one of {SELECTION_SCOPES}, got {self.scope!r}")
        object.__setattr__(self, "candidate_orders", tuple(_check_orders(self.candidate_orders)))
        if self.candidate_n_central is not None:
            if self.rule != "cv":
                raise InputError("candidate_n_central: the central points are chosen by cross-validation only")
            object.__setattr__(self, "candidate_n_central", tuple(self.candidate_n_central))
        if isinstance(self.folds, bool) or int(self.folds) != self.folds or self.folds < 2:
            raise InputError(f"folds: expected an integer >= 2, got {self.folds!r}")
        if not self.min_points_per_term >= 1:
            raise InputError(f"min_points_per_term: expected a number >= 1, got {self.min_points_per_term!r}")

    def scope_for(self, n_cameras: int) -> str:
        if self.scope == "auto":
            return "joint" if n_cameras == 2 else "per-camera"
        if self.scope == "joint" and n_cameras < 2:
            raise InputError("scope: a joint choice by 3-D error needs at least two cameras")
        return self.scope


def _check_orders(candidate_orders) -> list[int]:
    try:
        orders = sorted({check_order(o) for o in candidate_orders})
    except (TypeError, InputError):
        raise InputError(f"candidate_orders: expected integers from 0 to {MAX_ORDER}, got {candidate_orders!r}") from None
    if not orders:
        raise InputError(f"candidate_orders: expected at least one order, got {candidate_orders!r}")
    return orders


def _families(points, orders, options: PaperOptions, image_size, strict: bool, checked: bool = True) -> list:
    sizes = as_image_sizes(image_size, points.n_cameras)
    return [fit_order_family(*points.view(c), orders, orders, image_size=sizes[c], options=options, strict=strict,
                             checked=checked)
            for c in range(points.n_cameras)]


def _check_cameras(points) -> None:
    """The checks of every camera's points, once, before a loop over subsets of them."""
    for c in range(points.n_cameras):
        check_calibration_points(*points.view(c))


def _combination_errors(families, points, orders, *, calibration: bool = False) -> tuple[list, np.ndarray]:
    """Signed 3-D errors of ``points`` for every fittable combination (NaN where < 2 cameras see).

    Returns the combinations and their errors ``(n_combinations, N, 3)``.
    Each camera's normal-equation terms (eq. 9) are computed once per fitted
    ``(P, Q)``; a combination's are their sum, and every combination and point
    is solved at once (:mod:`~stereocal.triangulation`). ``calibration=True``
    says that ``points`` are the families' own calibration points, whose
    corrections the fits kept (:attr:`~stereocal.correction.OrderFamily.at_points`).
    """
    seen = points.seen
    per_camera = []
    for fam, uv, s in zip(families, points.pixels, seen):
        pairs = [pq for pq in itertools.product(orders, orders) if pq in fam.M_by_orders]
        if not pairs:
            return [], np.empty((0, len(points), 3))
        du_values, dv_values = fam.at_points if calibration else fam.errors_at(uv[s])
        where = slice(None) if s.all() else s
        corrected = np.repeat(uv[None], len(pairs), axis=0)
        corrected[:, where, 0] += np.stack([du_values[P] for P, _ in pairs])
        corrected[:, where, 1] += np.stack([dv_values[Q] for _, Q in pairs])
        per_camera.append((pairs, camera_normal_terms(np.stack([fam.M_by_orders[pq] for pq in pairs]), corrected)))
    combos = [sum(pqs, ()) for pqs in itertools.product(*(pairs for pairs, _ in per_camera))]
    ok = seen.sum(axis=0) >= 2
    every = bool(ok.all())
    # Coordinates first, (combination, axis, point), as the solve returns them and the statistics
    # reduce them; returned as the (combination, point, axis) view.
    errors = np.empty((len(combos), 3, len(points))) if every else np.full((len(combos), 3, len(points)), np.nan)
    ok = np.flatnonzero(ok)
    step = max(1, _COMBINED_POINTS // len(combos))  # a few million combined terms at a time
    for start in range(0, len(ok), step):
        idx = slice(start, start + step) if every else ok[start:start + step]
        rest = per_camera[-1][1][:, :, idx]
        for _, terms in per_camera[-2:0:-1]:  # the other cameras' combinations: sums of their terms
            part = terms[:, :, idx]
            out = np.empty((10, part.shape[1], rest.shape[1], part.shape[2]))
            rest = np.add(part[:, :, None], rest[:, None], out=out).reshape(10, -1, part.shape[2])
        first = per_camera[0][1][:, :, idx]
        # The first camera's pairs a few at a time: each block's sums are built where they are solved,
        # in the processor's cache, rather than all written out and read back.
        block = max(1, CHUNK // (rest.shape[1] * rest.shape[2]))
        for b in range(0, first.shape[1], block):
            part = first[:, b:b + block]
            total = np.add(part[:, :, None], rest[:, None], out=np.empty((10, part.shape[1]) + rest.shape[1:]))
            rows = slice(b * rest.shape[1], (b + part.shape[1]) * rest.shape[1])
            X = solve_normal_terms(total.reshape(10, -1, rest.shape[2]), coordinates_first=True)
            errors[rows, :, idx] = X.transpose(1, 0, 2) - points.world[idx].T
    return combos, errors.transpose(0, 2, 1)


#: Points times combinations solved together by :func:`_combination_errors`.
_COMBINED_POINTS = 250_000


def _table(combos: list, errors: np.ndarray, columns: list[str]) -> pd.DataFrame:
    if not combos:
        return pd.DataFrame(columns=columns)
    # the statistics of a few combinations at a time: their work arrays stay small on many points
    block = max(1, _COMBINED_POINTS * 4 // max(1, errors.shape[1]))
    parts = [error_statistics(errors[k:k + block], 0.0) for k in range(0, len(combos), block)]
    stats = {key: np.concatenate([np.atleast_1d(p[key]) for p in parts]) for key in parts[0]}
    combos = np.array(combos, dtype=int)
    return pd.DataFrame({**{c: combos[:, k] for k, c in enumerate(columns)}, **stats})


def _warn_failures(families, names) -> None:
    for fam, name in zip(families, names):
        for (axis, order), msg in fam.failures.items():
            warnings.warn(f"camera {name or 1}: delta_{axis} of order {order} left out: {msg}", stacklevel=3)


def sweep_orders(calibration, evaluation=None, *, image_size=None, options: PaperOptions = PaperOptions(),
                 candidate_orders=(2, 3, 4), strict: bool = True) -> pd.DataFrame:
    """Reconstruction error of every order combination (Section 4, step 2).

    Parameters
    ----------
    calibration : MultiViewPoints
        Points the cameras are calibrated on (two or more cameras).
    evaluation : MultiViewPoints, optional
        Points to reconstruct; the calibration points if not given (as the paper).
    candidate_orders : sequence of int
        Orders each of P and Q takes (the paper: 2, 3, 4).
    strict : bool
        If False, orders that cannot be fitted are left out with a warning.

    Returns
    -------
    pandas.DataFrame
        One row per combination: the orders (:func:`order_columns`) and
        :func:`~stereocal.evaluation.error_statistics`.
    """
    orders = _check_orders(candidate_orders)
    families = _families(calibration, orders, options, image_size, strict)
    _warn_failures(families, calibration.names)
    table = _table(*_combination_errors(families, evaluation or calibration, orders, calibration=evaluation is None),
                   order_columns(calibration.names))
    if table.empty:
        raise IllConditionedError("candidate_orders: no order combination can be fitted to these points")
    return table


def cross_validate_orders(calibration, *, image_size=None, options: PaperOptions = PaperOptions(),
                          candidate_orders=(2, 3, 4), folds: int = 5, seed: int = 0) -> pd.DataFrame:
    """Held-out reconstruction error of every combination by k-fold cross-validation.

    Each fold's points are reconstructed by cameras calibrated (and their
    central points chosen) on the other folds only; the statistics pool every
    held-out point. A combination that cannot be fitted in some fold is left
    out, with a warning.
    """
    orders = _check_orders(candidate_orders)
    _check_cameras(calibration)
    combos = list(itertools.product(orders, repeat=2 * calibration.n_cameras))
    position = {c: k for k, c in enumerate(combos)}
    n = len(calibration)
    # every combination's held-out errors in one array, coordinates first (combination, axis, point), filled fold by
    # fold: no per-fold copies to stack, whatever the number of points
    by_axis = np.full((len(combos), 3, n), np.nan)
    fitted = np.zeros(len(combos), dtype=int)
    for held in kfold_indices(n, folds, seed):
        train = np.setdiff1d(np.arange(n), held)
        families = _families(calibration.subset(train), orders, options, image_size, False, checked=False)
        done, errors = _combination_errors(families, calibration.subset(held), orders)
        for combo, e in zip(done, errors):
            by_axis[position[combo]][:, held] = e.T
            fitted[position[combo]] += 1
    keep = np.flatnonzero(fitted == len(kfold_indices(n, folds, seed)))
    if len(keep) < len(combos):
        warnings.warn(f"{len(combos) - len(keep)} of {len(combos)} order combinations cannot be fitted in every "
                      f"fold (too few points for their coefficients) and were left out", stacklevel=2)
    if not len(keep):
        raise IllConditionedError("candidate_orders: no order combination can be fitted in every "
                                  "cross-validation fold; lower the orders or add points")
    if len(keep) < len(combos):
        by_axis = by_axis[keep]
    return _table([combos[k] for k in keep], by_axis.transpose(0, 2, 1), order_columns(calibration.names))


def camera_order_table(world, image, *, image_size=None, options: PaperOptions = PaperOptions(),
                       candidate_orders=(2, 3, 4), rule: str = "cv", folds: int = 5,
                       seed: int = 0) -> pd.DataFrame:
    """Reprojection error (px, in the corrected image) of every ``(P, Q)`` of one camera.

    ``rule="cv"``: each fold's points by a calibration on the other folds;
    ``"in-sample"``: the calibration points themselves. Columns ``P, Q`` and
    :func:`~stereocal.evaluation.error_statistics` of the residuals (axes u, v).
    """
    orders = _check_orders(candidate_orders)
    n = len(world)
    splits = ([(np.arange(n), np.arange(n))] if rule == "in-sample" else
              [(np.setdiff1d(np.arange(n), held), held) for held in kfold_indices(n, folds, seed)])
    check_calibration_points(world, image)
    pooled: dict = {}
    skipped: set = set()
    for train, held in splits:
        fam = fit_order_family(world[train], image[train], orders, orders, image_size=image_size,
                               options=options, strict=False, checked=False)
        uv = image[held]
        du_values, dv_values = fam.errors_at(uv)
        skipped |= set(itertools.product(orders, orders)) - set(fam.M_by_orders)
        for (P, Q), M in fam.M_by_orders.items():
            residual = uv + np.column_stack([du_values[P], dv_values[Q]]) - project(M, world[held])
            pooled.setdefault((P, Q), []).append(residual)
    complete = {pq: np.vstack(v) for pq, v in pooled.items() if pq not in skipped}
    if not complete:
        raise IllConditionedError("candidate_orders: no (P, Q) can be fitted in every cross-validation fold; "
                                  "lower the orders or add points")
    return _table(list(complete), np.stack(list(complete.values())), ["P", "Q"])


def terms_curve(views, *, image_size, candidate_orders=(2, 3, 4, 5, 6, 7), options: PaperOptions = PaperOptions(),
                folds: int = 5, seed: int = 0) -> pd.DataFrame:
    """In-sample and cross-validated reprojection RMS of one camera against its polynomials' number of
    terms, ``P = Q``: the figure a student draws first (the in-sample error falls with every term; the
    held-out one turns up where the terms start fitting the noise of too few points).

    ``views`` maps a label (a seed) to one camera's ``(world, image)``. Returns columns ``view, rule,
    order, terms`` (coefficients of both axes, ``2 n_terms(order)``) and ``rms`` (px), one row per view,
    rule and order (:func:`camera_order_table`, its folds drawn from ``seed``).
    """
    rows = []
    for label, (world, image) in views.items():
        for rule in SELECTION_RULES[::-1]:
            table = camera_order_table(world, image, image_size=image_size, options=options,
                                       candidate_orders=candidate_orders, rule=rule, folds=folds, seed=seed)
            for _, r in table[table["P"] == table["Q"]].iterrows():
                order = int(r["P"])
                rows.append({"view": label, "rule": rule, "order": order, "terms": 2 * n_terms(order),
                             "rms": float(r["rms_dist"])})
    return pd.DataFrame(rows)


def select_orders(table: pd.DataFrame, criterion: str = "rms_dist") -> tuple[int, ...]:
    """The combination with the smallest ``criterion`` (ties: lowest orders first).

    With the default ``rms_dist`` this is the paper's rule read as the smallest
    ``sum(mean^2 + variance)`` over X, Y and Z (see the module docstring).
    """
    if criterion not in table.columns:
        raise InputError(f"criterion: not a column of the table: {criterion!r}")
    columns = [c for c in table.columns if c in ("P", "Q") or c[:2] in ("P_", "Q_")]
    orders = table[columns].to_numpy()
    keys = [orders[:, k] for k in reversed(range(len(columns)))] + [orders.sum(axis=1), table[criterion].to_numpy()]
    return tuple(int(o) for o in orders[np.lexsort(keys)[0]])


def _value(table: pd.DataFrame, orders, columns, criterion: str = "rms_dist") -> float:
    """``criterion`` of the row of ``orders``."""
    row = (table[columns].to_numpy() == np.asarray(orders)).all(axis=1)
    return float(table[criterion].to_numpy()[row][0])


def _affordable(candidate_orders, n_points: int, basis: str, per_term: float) -> list[int]:
    """The candidates whose coefficient count times ``per_term`` fits in ``n_points``, lowered
    (with a warning) until some do."""
    orders = _check_orders(candidate_orders)
    while True:
        ok = [o for o in orders if n_terms(o, basis) * per_term <= n_points]
        if ok or orders[0] == 0:
            if ok != _check_orders(candidate_orders):
                warnings.warn(f"candidate_orders: {_check_orders(candidate_orders)} need more than the {n_points} "
                              f"training points at {per_term:g} point(s) per coefficient; trying {ok or orders}",
                              stacklevel=4)
            return ok or orders
        orders = sorted({max(o - 1, 0) for o in orders})


def _smallest_training_set(n: int, selection: OrderSelection) -> int:
    return n - -(-n // selection.folds) if selection.rule == "cv" else n


def _with_lowering(select, candidate_orders):
    """Run ``select(orders)``; if no combination can be fitted, lower the orders with a warning."""
    orders = _check_orders(candidate_orders)
    while True:
        try:
            return select(orders), orders
        except IllConditionedError:
            if orders[0] <= 1:
                raise
            lower = [o - 1 for o in orders]
            warnings.warn(f"candidate_orders: no combination of orders {orders} can be fitted to these "
                          f"points; trying {lower}", stacklevel=3)
            orders = lower


@dataclass(frozen=True)
class Choice:
    """What :func:`choose` chose: flat orders ``(P_1, Q_1, ..., P_C, Q_C)``, each camera's
    ``n_central`` (as requested, before :func:`~stereocal.correction.effective_n_central`)
    and a JSON-ready summary of how."""

    orders: tuple
    n_central: tuple
    summary: dict


def _n_central_candidates(n_train: int, options: PaperOptions, selection: OrderSelection) -> list:
    """Distinct candidates for n_central (those a small set reduces to the same number tried once)."""
    if selection.candidate_n_central is None:
        return [options.n_central]
    distinct: dict = {}
    for n_central in selection.candidate_n_central:
        distinct.setdefault(effective_n_central(n_train, n_central), n_central)
    return list(distinct.values())


def _choose_joint(points, image_size, options: PaperOptions, selection: OrderSelection) -> Choice:
    n_train = len(points) - len(points) // selection.folds if selection.rule == "cv" else len(points)
    best, tried = None, {}
    for n_central in _n_central_candidates(n_train, options, selection):
        opts = replace(options, n_central=n_central)
        if selection.rule == "cv":
            def table_of(orders):
                return cross_validate_orders(points, image_size=image_size, options=opts, candidate_orders=orders,
                                             folds=selection.folds, seed=selection.seed)
        else:
            def table_of(orders):
                return sweep_orders(points, image_size=image_size, options=opts, candidate_orders=orders,
                                    strict=False)
        candidates = _affordable(selection.candidate_orders, _smallest_training_set(len(points), selection),
                                 options.basis, selection.min_points_per_term)
        table, used = _with_lowering(table_of, candidates)
        orders = select_orders(table)
        value = _value(table, orders, order_columns(points.names))
        tried[str(n_central)] = {"orders": list(orders), "criterion_value": value, "candidate_orders": used,
                                 "n_combinations": int(len(table))}
        if best is None or value < best[0]:
            best = (value, n_central, orders)
    value, n_central, orders = best
    return Choice(tuple(orders), (n_central,) * points.n_cameras, _summary(selection, "joint", value, tried))


def _summary(selection: OrderSelection, scope: str, value, tried) -> dict:
    out = {"rule": selection.rule, "scope": scope, "criterion": "rms_dist", "criterion_value": value,
           "tried": tried}
    if selection.rule == "cv":
        out.update(folds=selection.folds, seed=selection.seed)
    return out


def _choose_camera(world, image, image_size, options: PaperOptions, selection: OrderSelection):
    folds = min(selection.folds, len(world))
    n_train = len(world) - len(world) // folds if selection.rule == "cv" else len(world)
    best, tried = None, {}
    for n_central in _n_central_candidates(n_train, options, selection):
        opts = replace(options, n_central=n_central)
        candidates = _affordable(selection.candidate_orders, _smallest_training_set(len(world), replace(
            selection, folds=folds)), options.basis, selection.min_points_per_term)
        table, used = _with_lowering(
            lambda orders: camera_order_table(world, image, image_size=image_size, options=opts,
                                              candidate_orders=orders, rule=selection.rule, folds=folds,
                                              seed=selection.seed), candidates)
        orders = select_orders(table)
        value = _value(table, orders, ["P", "Q"])
        tried[str(n_central)] = {"orders": list(orders), "criterion_value_px": value, "candidate_orders": used}
        if best is None or value < best[0]:
            best = (value, n_central, orders)
    return best, tried


def choose(points, *, image_size=None, options: PaperOptions = PaperOptions(),
           selection: OrderSelection = OrderSelection()) -> Choice:
    """Choose the orders (and, if asked, the central points) of the paper's method.

    Automatic choice: if no combination of the candidate orders can be fitted
    (more coefficients than points), the candidates are lowered by one, with a
    warning, until some can.
    """
    scope = selection.scope_for(points.n_cameras)
    if scope == "joint":
        if not (points.seen.sum(axis=0) >= 2).any():
            raise IllConditionedError("orders: no point is seen by two cameras, so the joint order sweep has nothing "
                                      "to reconstruct; fix the orders (--orders) or add points both cameras see")
        return _choose_joint(points, image_size, options, selection)
    sizes = as_image_sizes(image_size, points.n_cameras)
    orders, n_central, per_camera = [], [], {}
    for c, name in enumerate(points.names):
        (value, n_c, pq), tried = _choose_camera(*points.view(c), sizes[c], options, selection)
        orders += list(pq)
        n_central.append(n_c)
        per_camera[name or "1"] = {"orders": list(pq), "n_central": n_c, "criterion_value_px": value,
                                   "tried": tried}
    summary = _summary(selection, "per-camera", None, per_camera)
    summary["criterion"] = "rms of the reprojection residual in the corrected image (px)"
    return Choice(tuple(orders), tuple(n_central), summary)


def fit_paper_rig(points, *, image_size=None, options: PaperOptions = PaperOptions(), orders=None,
                  selection: OrderSelection = OrderSelection()) -> tuple[list, Choice | None]:
    """Calibrate every camera of a rig by the paper's method, choosing the orders unless given.

    Parameters
    ----------
    points : MultiViewPoints
        Each camera is calibrated on the points it sees.
    image_size : (int, int) or sequence of them, optional
    options : PaperOptions
    orders : sequence of int, optional
        Fixed orders ``(P_1, Q_1, ..., P_C, Q_C)``; chosen by ``selection`` if not given.
    selection : OrderSelection

    Returns
    -------
    cameras : list of PaperCamera
    choice : Choice or None
        How the orders were chosen (None for fixed orders).
    """
    choice = None
    if orders is None:
        choice = choose(points, image_size=image_size, options=options, selection=selection)
        orders, n_central = choice.orders, choice.n_central
    else:
        orders = _fixed_orders(orders, points.n_cameras)
        n_central = (options.n_central,) * points.n_cameras
    sizes = as_image_sizes(image_size, points.n_cameras)
    cameras = [fit_paper_camera(*points.view(c), image_size=sizes[c], orders=orders[2 * c:2 * c + 2],
                                options=replace(options, n_central=n_central[c]))
               for c in range(points.n_cameras)]
    return cameras, choice


def _fixed_orders(orders, n_cameras: int) -> tuple[int, ...]:
    try:
        flat = tuple(check_order(o) for o in orders)
    except (TypeError, InputError):
        raise InputError(f"orders: expected integers from 0 to {MAX_ORDER} (P, Q for each camera), got "
                         f"{orders!r}") from None
    if len(flat) != 2 * n_cameras:
        raise InputError(f"orders: expected {2 * n_cameras} orders (P, Q for each of the {n_cameras} cameras), "
                         f"got {orders!r}")
    return flat
