"""Study-level experiments: run named methods over synthetic scenarios.

The notebooks call these loops instead of writing their own, so that a figure
and the test that guards it run the same code. Every scenario carries its seed;
every random draw comes from it.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from .methods import fit_method
from .scene import Scenario, SyntheticStereo, cube_points, generate, observe_points, visible_mask
from .errors import InputError
from .evaluation import error_statistics

__all__ = ["MethodSpec", "DEFAULT_SPECS", "normalise_methods", "evaluate_methods",
           "scenario_with", "scan", "summarise_scan", "fit_methods", "scan_options", "extrapolation_split",
           "off_surface_split", "scan_transform",
           "selection_bias", "summarise_selection_bias", "fig4_readings", "fig4_lens_match", "propagation_monte_carlo",
           "trust_map"]

#: label -> (method name, options)
MethodSpec = Mapping[str, tuple[str, dict]]

DEFAULT_SPECS: dict[str, tuple[str, dict]] = {
    "linear": ("linear", {}),
    "paper": ("paper", {}),
    "tsai": ("tsai", {}),
    "opencv": ("opencv", {}),
    "oracle": ("oracle", {}),
}


def normalise_methods(methods) -> dict[str, tuple[str, dict]]:
    """Accept a list of names or a mapping ``label -> (name, options)``."""
    if isinstance(methods, Mapping):
        return {k: (v[0], dict(v[1])) for k, v in methods.items()}
    return {m: (m, {}) for m in methods}


def evaluate_methods(data: SyntheticStereo, methods=DEFAULT_SPECS, *, on: str = "test",
                     quiet: bool = True) -> pd.DataFrame:
    """Fit each method on ``data.calibration`` and reconstruct ``data.<on>``.

    Returns one row per method with :func:`~stereocal.evaluation.error_statistics`
    (mm) and, for the paper's method, the orders used.
    """
    points = getattr(data, on)
    rows = []
    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore")
        for label, (name, options) in normalise_methods(methods).items():
            model = fit_method(name, data.calibration, image_size=data.scenario.image_size,
                               truth=(data.left, data.right), **options)
            row = {"method": label, **error_statistics(model.reconstruct_points(points), points.world)}
            if model.orders is not None:
                row["orders"] = model.orders_text()
            rows.append(row)
    return pd.DataFrame(rows)


def scenario_with(base: Scenario, param: str, value) -> Scenario:
    """``base`` with one parameter changed.

    ``param`` is a :class:`~stereocal.scene.Scenario` field, or ``"lens"``: a
    factor scaling both cameras' distortion coefficients (0 = perfect lens,
    1 = the default lens).
    """
    if param == "lens":
        return replace(base, distortion_left=base.distortion_left.scaled(value),
                       distortion_right=base.distortion_right.scaled(value))
    return replace(base, **{param: value})


def _scan(label: str, values: Sequence, seeds: Sequence[int], make_data, methods_for, *, on: str = "test",
          progress: bool = False) -> pd.DataFrame:
    """The loop of every scan: for each value and seed, ``make_data(value, seed)`` judged by the methods
    ``methods_for(value)``. A long table: ``param, value, seed, method``, the error statistics and the
    sizes of the calibration and test sets."""
    frames = []
    values = list(values)
    for i, value in enumerate(values):
        for seed in seeds:
            data = make_data(value, int(seed))
            table = evaluate_methods(data, methods_for(value), on=on)
            frames.append(table.assign(param=label, value=value, seed=int(seed), n_calibration=len(data.calibration),
                                       n_test=len(getattr(data, on))))
        if progress:
            print(f"{label} = {value}: {i + 1}/{len(values)} values done ({len(seeds)} seeds each)", flush=True)
    out = pd.concat(frames, ignore_index=True)
    return out[["param", "value", "seed"] + [c for c in out.columns if c not in ("param", "value", "seed")]]


def scan(param: str, values: Sequence, methods=DEFAULT_SPECS, *, base: Scenario = Scenario(n_test=0),
         seeds: Sequence[int] = (0,), on: str = "test", progress: bool = False) -> pd.DataFrame:
    """Held-out error of each method as one scenario parameter varies, over seeds.

    Each (value, seed) pair is a fresh scenario ``scenario_with(base, param,
    value)`` with ``seed`` replaced: new noise and, if ``base.n_test`` is set, a
    new draw of test points. Returns a long table: ``param, value, seed, method``
    and the error statistics.
    """
    return _scan(param, values, seeds, lambda v, s: generate(replace(scenario_with(base, param, v), seed=s)),
                 lambda v: methods, on=on, progress=progress)


def summarise_scan(table: pd.DataFrame, stat: str = "mean_dist") -> pd.DataFrame:
    """Mean, standard deviation and quartiles over seeds of ``stat`` per value and method."""
    g = table.groupby(["value", "method"], sort=False)[stat]
    out = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=1), "q25": g.quantile(0.25),
                        "median": g.median(), "q75": g.quantile(0.75), "n_seeds": g.size()})
    return out.reset_index()


def fit_methods(data: SyntheticStereo, methods=DEFAULT_SPECS, *, quiet: bool = True) -> dict:
    """Fit each method on ``data.calibration``; returns ``label -> RigModel``."""
    out = {}
    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore")
        for label, (name, options) in normalise_methods(methods).items():
            out[label] = fit_method(name, data.calibration, image_size=data.scenario.image_size,
                                    truth=(data.left, data.right), **options)
    return out


def scan_options(option: str, values: Sequence, method: str = "paper", *, fixed: dict | None = None,
                 base: Scenario = Scenario(n_test=0), seeds: Sequence[int] = (0,), on: str = "test",
                 progress: bool = False) -> pd.DataFrame:
    """Held-out error of one method as one of its options varies, over seeds: the layout of
    :func:`scan`, with ``param = option`` and the method labelled ``method``."""
    return _scan(option, values, seeds, lambda v, s: generate(replace(base, seed=s)),
                 lambda v: {method: (method, {**(fixed or {}), option: v})}, on=on, progress=progress)


def extrapolation_split(data: SyntheticStereo, calibration_extent: float) -> SyntheticStereo:
    """Calibrate only on points within ``calibration_extent`` of the block's corner; test outside.

    Calibration points keep every world coordinate <= ``calibration_extent``
    (a smaller block around the corner, which images near the centre); test
    points are the test points with some coordinate beyond it, so the test
    pixels lie outside the image region the calibration covered.
    """
    inside = (data.calibration.world <= calibration_extent + 1e-9).all(axis=1)
    outside = (data.test.world > calibration_extent + 1e-9).any(axis=1)
    return replace(data, calibration=data.calibration.subset(inside), test=data.test.subset(outside),
                   calibration_true=data.calibration_true.subset(inside), test_true=data.test_true.subset(outside))


def off_surface_split(data: SyntheticStereo, distance: float, *, seed_offset: int = 7919) -> SyntheticStereo:
    """Replace the test points by points ``distance`` mm in front of the block's faces.

    The calibration points all lie on the three faces; these test points sit
    off them (along each face's outward normal), where a correction that is a
    function of the pixel alone is not guaranteed to be right. Points both
    cameras see are kept; noise is drawn from the scenario's seed plus
    ``seed_offset``.
    """
    sc = data.scenario
    pts, normals = cube_points(sc.cube_size, sc.spacing, offset=0.5 * sc.spacing)
    moved = pts + distance * normals
    keep = (visible_mask(data.left, moved, normals, margin=sc.margin)
            & visible_mask(data.right, moved, normals, margin=sc.margin))
    rng = np.random.default_rng(sc.seed + seed_offset)
    noisy, true = observe_points(data.left, data.right, moved[keep], sc.noise_sigma, rng)
    return replace(data, test=noisy, test_true=true)


def scan_transform(name: str, values: Sequence, transform, methods=DEFAULT_SPECS, *,
                   base: Scenario = Scenario(n_test=0), seeds: Sequence[int] = (0,),
                   progress: bool = False) -> pd.DataFrame:
    """Like :func:`scan`, but each value transforms the generated data (``transform(data, value)``),
    e.g. :func:`extrapolation_split` or :func:`off_surface_split`."""
    return _scan(name, values, seeds, lambda v, s: transform(generate(replace(base, seed=s)), v),
                 lambda v: methods, progress=progress)


def fig4_readings(factors: Sequence[float], *, base: Scenario = Scenario(n_test=0), seeds: Sequence[int] = (0,),
                  n_central: int = 21) -> pd.DataFrame:
    """The linear model's error under the two readings of the paper's Fig. 4, as the lens strength varies.

    Reading A, "mean 3-D distance": the paper's DLT (eq. 5, ``m34 = 1``) fitted on
    all calibration points, the mean distance of the reconstructed test points
    (the normalised DLT beside it). Reading B, "signed bias" (appendix A1): the
    DLT fitted on the central points only (Section 4, step 1), the signed error of
    every reconstructed coordinate of the test points: its mean, the share of
    coordinates too large and its 5th to 95th percentiles (Fig. 4 prints 1.8684 mm,
    "most" too large, 0 to 3 mm). ``factors`` scale the default lens (negative:
    the opposite distortion). One row per factor, means over ``seeds``.
    """
    readings = {"A": ("linear", {"formulation": "m34"}), "A, normalised": ("linear", {}),
                "B": ("linear", {"formulation": "m34", "n_central": n_central})}
    rows = []
    for factor in factors:
        per_seed = []
        for seed in seeds:
            data = generate(replace(scenario_with(base, "lens", factor), seed=int(seed)))
            errors = {k: m.reconstruct_points(data.test) - data.test.world for k, m in fit_methods(data, readings).items()}
            signed = errors["B"]
            per_seed.append([np.linalg.norm(errors["A"], axis=1).mean(), np.linalg.norm(errors["A, normalised"], axis=1).mean(),
                             signed.mean(), (signed > 0).mean(), *np.percentile(signed, [5, 95])])
        a, a_norm, b, share, p5, p95 = np.mean(per_seed, axis=0)
        rows.append({"lens factor": factor, "A: mean 3-D distance, m34 DLT (mm)": a,
                     "A: normalised DLT (mm)": a_norm, "B: signed mean, central DLT (mm)": b,
                     "B: share too large": share, "B: 5th percentile (mm)": p5, "B: 95th percentile (mm)": p95})
    return pd.DataFrame(rows).set_index("lens factor")


def fig4_lens_match(readings: pd.DataFrame, *, mean: float, low: float, high: float,
                    tolerance: float = 0.5) -> dict:
    """Which lens strength matches the paper's linear numbers under each reading of Fig. 4?

    ``readings`` is :func:`fig4_readings`'s table; ``mean``, ``low`` and ``high`` are the
    paper's printed linear mean and range (1.8684 mm, 0 to 3 mm). Reading A: the lens factor
    at which the m34 DLT's mean 3-D distance equals ``mean``, interpolated linearly between
    the factors at and above zero (where it grows with the lens). Reading B: the factors whose
    signed mean is within ``tolerance`` of ``mean`` and whose 5th to 95th percentile range lies
    within ``tolerance`` of ``low`` to ``high``. Also the values at the default lens (1.0), the
    typical lens (0.2) and the perfect lens (0), and the narrowest percentile range.
    """
    a = readings.loc[0.0:, "A: mean 3-D distance, m34 DLT (mm)"]
    if len(a) < 2 or not np.all(np.diff(a.to_numpy()) > 0):
        raise InputError("fig4_lens_match: reading A must grow with the lens over at least two factors >= 0")
    b = readings["B: signed mean, central DLT (mm)"]
    lo, hi = readings["B: 5th percentile (mm)"], readings["B: 95th percentile (mm)"]
    match_b = readings.index[((b - mean).abs() < tolerance) & (lo > low - tolerance) & (hi < high + tolerance)]
    width = hi - lo
    return {"factor_a": float(np.interp(mean, a.to_numpy(), a.index.to_numpy())),
            "a_default": float(a.loc[1.0]), "a_normalised_default": float(readings.loc[1.0, "A: normalised DLT (mm)"]),
            "a_typical": float(a.loc[0.2]),
            "match_b": "no lens strength" if match_b.empty else "the lens strengths " + ", ".join(f"{f:g}" for f in match_b),
            "b_default": float(b.loc[1.0]), "share_default": float(readings.loc[1.0, "B: share too large"]),
            "low_default": float(lo.loc[1.0]), "high_default": float(hi.loc[1.0]),
            "narrowest": float(width.idxmin()), "narrowest_width": float(width.min()),
            "low_perfect": float(lo.loc[0.0]), "high_perfect": float(hi.loc[0.0])}


def selection_bias(seeds: Sequence[int], *, base: Scenario = Scenario(n_test=0),
                   candidate_orders=(2, 3, 4), folds: int = 5, **fit_opts) -> pd.DataFrame:
    """How optimistic is each rule's estimate of the error of the orders it picks?

    For each seed and each rule (``"in-sample"``: the paper's rule, on the
    calibration points; ``"cv"``: 5-fold cross-validation), the orders are
    chosen and the rule's own estimate of their RMS 3-D error (mm) is recorded.
    The same orders are then judged on held-out points: the scenario's test
    points (the half-shifted grid between the calibration points, with noise of
    their own, as notebooks 03 and 04 test), so ``gap = held_out - estimate`` is
    the optimism of the estimate (> 0: optimistic); ``best held_out`` is the
    best any combination does on those points (what a perfect rule would pick).
    """
    from .correction import PaperOptions
    from .sweep import ORDER_COLUMNS, cross_validate_orders, select_orders, sweep_orders

    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in seeds:
            data = generate(replace(base, seed=int(seed)))
            size = data.scenario.image_size
            opts = dict(candidate_orders=candidate_orders, image_size=size, options=PaperOptions(**fit_opts))
            held_out = sweep_orders(data.calibration, data.test, **opts).set_index(ORDER_COLUMNS)["rms_dist"]
            tables = {"in-sample": sweep_orders(data.calibration, **opts),
                      "cv": cross_validate_orders(data.calibration, folds=folds, seed=int(seed), **opts)}
            for rule, table in tables.items():
                orders = select_orders(table)
                estimate = float(table.set_index(ORDER_COLUMNS).loc[orders, "rms_dist"])
                rows.append({"seed": int(seed), "n_points": len(data.calibration), "rule": rule,
                             "orders": "/".join(map(str, orders)), "estimate": estimate,
                             "held_out": float(held_out.loc[orders]), "best held_out": float(held_out.min())})
    out = pd.DataFrame(rows)
    out["gap"] = out["held_out"] - out["estimate"]
    return out


def summarise_selection_bias(bias: pd.DataFrame) -> pd.DataFrame:
    """Mean estimate, held-out error and gap per calibration-set size and rule (:func:`selection_bias`)."""
    t = bias.assign(picked_best=bias["held_out"] == bias["best held_out"])
    out = t.groupby(["n_points", "rule"]).agg(estimate=("estimate", "mean"), held_out=("held_out", "mean"),
                                               gap=("gap", "mean"), gap_sd=("gap", "std"),
                                               picked_best=("picked_best", "mean")).reset_index()
    out["optimism (%)"] = 100 * out["gap"] / out["held_out"]
    out["optimism sd (%)"] = 100 * out["gap_sd"] / out["held_out"]
    return out


def _centre(M: np.ndarray) -> np.ndarray:
    """The camera centre of a projection matrix: ``-M3^-1 m4``."""
    return -np.linalg.solve(M[:, :3], M[:, 3])


def _centre_covariance(M: np.ndarray, cov_M: np.ndarray) -> np.ndarray:
    """First-order covariance of the camera centre from that of ``vec(M)`` (central differences)."""
    G = np.zeros((3, 12))
    for j in range(12):
        h = 1e-7 * max(abs(M.flat[j]), 1e-3 * np.abs(M).max())
        plus, minus = M.copy(), M.copy()
        plus.flat[j] += h
        minus.flat[j] -= h
        G[:, j] = (_centre(plus) - _centre(minus)) / (2 * h)
    return G @ cov_M @ G.T


def propagation_monte_carlo(seeds: Sequence[int], *, method: str = "paper", lens: float = 0.0,
                            base: Scenario = Scenario(n_test=0), every: int = 15, **options) -> dict:
    """Draws of a fixed rig (new noise each seed), each calibrated, propagated
    (:mod:`stereocal.uncertainty`) and judged on the same test points (every ``every``-th point
    of the half-shifted grid, noise of their own).

    Returns per-point sums over the draws (``n``, ``sum_e`` (P, 3), ``sum_ee`` (P, 3, 3),
    ``sum_cov`` (P, 3, 3) propagated, ``inside95`` (P,) counts of errors inside the 95 %
    ellipsoid) and, for the paper's method, the first step's camera centres: their errors
    ``centre_error`` (draws, cameras, 3) and propagated covariances ``centre_cov``
    (draws, cameras, 3, 3). Sums add across calls, so chunks of seeds can run apart.
    """
    from .correction import PaperCamera
    from .uncertainty import CHI2_95, camera_uncertainty, first_step_jacobian, mahalanobis_squared, point_covariances

    out = None
    centre_error, centre_cov = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in seeds:
            data = generate(replace(scenario_with(base, "lens", lens), seed=int(seed)))
            test = data.test.subset(np.arange(0, len(data.test), every))
            model = fit_method(method, data.calibration, image_size=data.scenario.image_size, **options)
            sigma = data.scenario.noise_sigma
            uncs = [camera_uncertainty(cam, *data.calibration.view(c), sigma) for c, cam in enumerate(model.cameras)]
            X, C = point_covariances(model, uncs, test.pixels)
            e = X - test.world
            inside = mahalanobis_squared(e, C) <= CHI2_95[3]
            if out is None:
                P = len(test)
                out = {"n": 0, "sum_e": np.zeros((P, 3)), "sum_ee": np.zeros((P, 3, 3)), "sum_cov": np.zeros((P, 3, 3)),
                       "inside95": np.zeros(P)}
            out["n"] += 1
            out["sum_e"] += e
            out["sum_ee"] += np.einsum("ni,nj->nij", e, e)
            out["sum_cov"] += C
            out["inside95"] += inside
            if all(isinstance(c, PaperCamera) for c in model.cameras):
                errs, covs = [], []
                for c, (cam, truth) in enumerate(zip(model.cameras, (data.left, data.right))):
                    world, uv = data.calibration.view(c)
                    J = first_step_jacobian(cam, world, uv)
                    errs.append(_centre(cam.M_initial) - truth.center)
                    covs.append(_centre_covariance(cam.M_initial, sigma**2 * J @ J.T))
                centre_error.append(errs)
                centre_cov.append(covs)
    if centre_error:
        out["centre_error"], out["centre_cov"] = np.array(centre_error), np.array(centre_cov)
    return out


def trust_map(seeds: Sequence[int], *, method: str = "paper", lens: float = 1.0, off_faces: float = 0.0,
              base: Scenario = Scenario(n_test=0), **options) -> pd.DataFrame:
    """Where can a calibration be trusted? Per test point (the half-shifted grid, or points
    ``off_faces`` mm in front of the faces): its pixel in the left image, the standard deviation
    the propagation predicts (``sigma``: the square root of the largest eigenvalue of its
    covariance, averaged over the draws) and its actual RMS 3-D error over the draws (``rms``).
    Where ``rms`` is far above ``sigma`` the error is bias, which no propagation of noise sees."""
    from .uncertainty import camera_uncertainty, point_covariances

    seeds = list(seeds)
    sums = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in seeds:
            data = generate(replace(scenario_with(base, "lens", lens), seed=int(seed)))
            if off_faces:
                data = off_surface_split(data, off_faces)
            model = fit_method(method, data.calibration, image_size=data.scenario.image_size, **options)
            uncs = [camera_uncertainty(cam, *data.calibration.view(c), data.scenario.noise_sigma)
                    for c, cam in enumerate(model.cameras)]
            X, C = point_covariances(model, uncs, data.test.pixels)
            sigma = np.sqrt(np.maximum(np.linalg.eigvalsh(C)[:, -1], 0.0))
            e2 = ((X - data.test.world) ** 2).sum(axis=1)
            if sums is None:
                sums = {"u": data.test.left[:, 0], "v": data.test.left[:, 1], "sigma": np.zeros(len(X)),
                        "e2": np.zeros(len(X))}
            sums["sigma"] += sigma
            sums["e2"] += e2
    n = len(seeds)
    return pd.DataFrame({"u": sums["u"], "v": sums["v"], "sigma": sums["sigma"] / n, "rms": np.sqrt(sums["e2"] / n)})
