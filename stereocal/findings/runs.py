"""Running the findings' settings: per-seed errors of the synthetic rigs, held-out errors of the real data.

Each task (one setting and one seed, or one real setting) is independent and
seeded, so the tasks run in parallel (joblib, one process per core) and give
the same numbers whatever runs beside them or in which order.

Three long tables come out (:func:`run_all`):

``seeds``
    ``setting, seed, method, statistic, value``: per seed, each method's mean
    3-D error of the test points (``mean_dist``, mm) and the other per-seed
    quantities the rows need.
``points``
    ``setting, point, method, value``: per real setting, each point's held-out
    error (averaged over the fold draws, :attr:`~stereocal.evaluation.HeldOut.distances`).
``draws``
    ``setting, draw, method, value``: the RMS held-out error of each fold draw.
"""

from __future__ import annotations

import warnings
import numpy as np
import pandas as pd

from ..evaluation import error_statistics
from ..experiments import (extrapolation_split, off_surface_split, propagation_monte_carlo, scenario_with,
                           selection_bias)
from ..linear import normalize_projection
from ..methods import fit_method
from ..scene import Scenario, generate
from .settings import METHODS, REAL, SELECTION_SPACINGS, SYNTHETIC, UNCERTAINTY, UNCERTAINTY_BLOCK, UNCERTAINTY_CHUNK, seeds_of

__all__ = ["synthetic_records", "selection_records", "real_records", "run_all"]


def _data(setting, seed: int):
    base = Scenario(n_test=setting.n_test, noise_sigma=setting.noise, spacing=setting.spacing, seed=int(seed))
    data = generate(scenario_with(base, "lens", setting.lens))
    if setting.test == "off":
        data = off_surface_split(data, setting.amount)
    elif setting.test == "extent":
        data = extrapolation_split(data, setting.amount)
    return data


def _centre_error(M, camera) -> float:
    """Distance of M's own camera centre, the null vector ``-M[:, :3]^-1 m4`` (H&Z eq. 6.13), from the truth.
    (Not ``-R^T t`` of a decomposition: for a fitted, skewed M its R is not orthonormal.)"""
    M = np.asarray(M, dtype=float)
    return float(np.linalg.norm(-np.linalg.solve(M[:, :3], M[:, 3]) - camera.center))


def _mechanism(model, data) -> dict:
    """The paper's step 3 against its step 1: how far the refit moves M, and both camera centres' errors."""
    truth = (data.left, data.right)
    change = max(float(np.abs(normalize_projection(c.M) - normalize_projection(c.M_initial)).max()
                       / np.abs(normalize_projection(c.M)).max()) for c in model.cameras)
    return {"refit_change": change,
            "centre_error_initial": float(np.mean([_centre_error(c.M_initial, t) for c, t in zip(model.cameras, truth)])),
            "centre_error_refit": float(np.mean([_centre_error(c.M, t) for c, t in zip(model.cameras, truth)]))}


def synthetic_records(key: str, seed: int) -> list[dict]:
    """Every method of a synthetic setting fitted on one seed's calibration points and judged on its test points."""
    setting = SYNTHETIC[key]
    data = _data(setting, seed)
    out = []

    def record(method, statistic, value):
        out.append({"setting": key, "seed": int(seed), "method": method, "statistic": statistic,
                    "value": float(value)})

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for label in setting.methods:
            name, options = METHODS[label]
            try:
                model = fit_method(name, data.calibration, image_size=data.scenario.image_size,
                                   truth=(data.left, data.right), **options)
                errors = model.reconstruct_points(data.test) - data.test.world
            except Exception:  # a method that cannot be fitted on this seed: recorded as missing
                record(label, "mean_dist", np.nan)
                continue
            stats = error_statistics(errors, 0.0)
            record(label, "mean_dist", stats["mean_dist"])
            if setting.n_test:  # Fig. 4's statistics of the signed coordinates
                record(label, "signed_mean", errors.mean())
                record(label, "share_too_large", (errors > 0).mean())
            if setting.mechanism and label in ("paper", "radial"):
                for statistic, value in _mechanism(model, data).items():
                    record(label, statistic, value)
            if setting.mechanism and label in ("opencv", "improved"):
                record(label, "centre_error_refit",
                       np.mean([_centre_error(c.M, t) for c, t in zip(model.cameras, (data.left, data.right))]))
    return out


def selection_records(spacing: float, seed: int) -> list[dict]:
    """Each order-selection rule's estimate and the held-out error of the orders it picks, one seed."""
    table = selection_bias([seed], base=Scenario(n_test=0, spacing=spacing))
    key = f"selection-{len(generate(Scenario(n_test=0, spacing=spacing, seed=seed)).calibration)}"
    out = []
    for _, row in table.iterrows():
        for statistic in ("estimate", "held_out"):
            out.append({"setting": key, "seed": int(seed), "method": row["rule"], "statistic": statistic,
                        "value": float(row[statistic])})
    out.append({"setting": key, "seed": int(seed), "method": "best", "statistic": "held_out",
                "value": float(table["best held_out"].iloc[0])})
    return out


def uncertainty_records(key: str, seeds) -> tuple[list[dict], list[dict]]:
    """One chunk of draws of an uncertainty setting: per draw the share of test points inside their
    95 % ellipsoid (and, for the paper's method, the first step's camera-centre errors and propagated
    standard deviations), and per test point the sums that the covariance checks add over chunks."""
    setting = UNCERTAINTY[key]
    per_draw, per_point = [], []
    for method in setting.methods:
        options = ({"orders": (4, 4, 4, 4), "n_central": setting.n_central} if method == "paper" else
                   {"orders": (4, 4, 4, 4)} if method == "radial" else {})
        for seed in seeds:
            r = propagation_monte_carlo([seed], method=method, lens=setting.lens, **options)
            per_draw.append({"setting": key, "seed": int(seed), "method": method, "statistic": "coverage95",
                             "value": float(r["inside95"].mean())})
            if "centre_error" in r:
                e, cov = r["centre_error"][0], r["centre_cov"][0]
                for c, side in enumerate("LR"):
                    for axis, name in enumerate("xyz"):
                        per_draw.append({"setting": key, "seed": int(seed), "method": method,
                                         "statistic": f"centre_e{name}_{side}", "value": float(e[c, axis])})
                    per_draw.append({"setting": key, "seed": int(seed), "method": method,
                                     "statistic": f"centre_sd_{side}", "value": float(np.sqrt(np.trace(cov[c])))})
                    per_draw.append({"setting": key, "seed": int(seed), "method": method,
                                     "statistic": f"centre_error_{side}", "value": float(np.linalg.norm(e[c]))})
            for p in range(len(r["inside95"])):
                row = {"setting": key, "method": method, "block": int(seed) % 10_000 // UNCERTAINTY_BLOCK, "point": p,
                       "n": r["n"], "inside95": r["inside95"][p]}
                row.update({f"e{i}": r["sum_e"][p, i] for i in range(3)})
                row.update({f"ee{i}{j}": r["sum_ee"][p, i, j] for i in range(3) for j in range(i, 3)})
                row.update({f"cov{i}{j}": r["sum_cov"][p, i, j] for i in range(3) for j in range(i, 3)})
                per_point.append(row)
    return per_draw, per_point


def _real_points(setting):
    from ..real import REAL_DATA_SETS, level_splits

    ds = REAL_DATA_SETS[setting.data]
    pts = ds.points()
    if setting.cameras is not None:
        pts = pts.cameras(list(setting.cameras))
    if setting.split is None:
        return ds, pts, None
    if setting.split.startswith("level:"):
        level = float(setting.split.split(":")[1])
        _, train, test = next(s for s in level_splits(pts) if s[0] == level)
        return ds, pts.subset(train), pts.subset(test)
    radius = np.linalg.norm(pts.pixels[0] - np.array(ds.image_size) / 2, axis=1)
    outer = radius > 0.8 * radius.max()
    return ds, pts.subset(~outer), pts.subset(outer)


def real_records(key: str, master_seed: int) -> tuple[list[dict], list[dict]]:
    """Every method of the study on a real setting (:func:`~stereocal.report.calibration_report`,
    the calibrate command's own evaluation, fold seed ``master_seed``): per-point and per-draw errors."""
    from ..real import REAL_METHODS
    from ..report import calibration_report

    setting = REAL[key]
    ds, pts, test = _real_points(setting)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = calibration_report(pts, image_size=ds.image_size, methods=REAL_METHODS, test=test,
                                    seed=int(master_seed), source=setting.data)
    points, draws = [], []
    scheme = result["evaluation"]["scheme"]
    for method, entry in result["methods"].items():
        if "error" in entry:
            continue
        for i, value in enumerate(entry["per_point"]):
            points.append({"setting": key, "scheme": scheme, "point": i, "method": method,
                           "value": np.nan if value is None else float(value)})
        stats = entry.get("held_out") or entry["test"]
        for r, value in enumerate(stats.get("rms_by_draw", [stats["rms"]])):
            draws.append({"setting": key, "draw": r, "method": method, "value": float(value)})
    return points, draws


def run_all(master_seed: int = 0, *, n_seeds: int | None = None, jobs: int = 2, synthetic=None, selection=None,
            real=None, uncertainty=None, progress: bool = False) -> dict[str, pd.DataFrame]:
    """Run the settings for one master seed: every one by default, or those named in ``synthetic``
    (keys of :data:`~.settings.SYNTHETIC`), ``selection`` (grid spacings) and ``real`` (keys of
    :data:`~.settings.REAL`); ``n_seeds`` seeds per synthetic setting.

    Returns the ``seeds``, ``points`` and ``draws`` tables (see the module docstring).
    """
    from joblib import Parallel, delayed

    seeds = seeds_of(master_seed) if n_seeds is None else seeds_of(master_seed, n_seeds)
    synthetic = list(SYNTHETIC) if synthetic is None else list(synthetic)
    selection = list(SELECTION_SPACINGS) if selection is None else list(selection)
    real = list(REAL) if real is None else list(real)
    uncertainty = list(UNCERTAINTY) if uncertainty is None else list(uncertainty)
    chunks = [(key, list(range(10_000 * master_seed + k, 10_000 * master_seed + min(k + UNCERTAINTY_CHUNK, n))))
              for key in uncertainty
              for n in [UNCERTAINTY[key].draws if n_seeds is None else n_seeds] for k in range(0, n, UNCERTAINTY_CHUNK)]
    tasks = ([delayed(real_records)(key, master_seed) for key in real]
             + [delayed(uncertainty_records)(key, draws) for key, draws in chunks]
             + [delayed(synthetic_records)(key, seed) for key in synthetic for seed in seeds]
             + [delayed(selection_records)(float(s), seed) for s in selection for seed in seeds])
    results = Parallel(n_jobs=jobs, verbose=5 if progress else 0)(tasks)
    real_out = results[:len(real)]
    unc_out = results[len(real):len(real) + len(chunks)]
    rest = results[len(real) + len(chunks):]
    seeds_table = pd.DataFrame([r for part in rest for r in part] + [r for part, _ in unc_out for r in part],
                               columns=["setting", "seed", "method", "statistic", "value"])
    unc_points = pd.DataFrame([r for _, part in unc_out for r in part])
    if len(unc_points):
        unc_points = unc_points.groupby(["setting", "method", "block", "point"], sort=False).sum().reset_index()
    points = pd.DataFrame([r for part, _ in real_out for r in part],
                          columns=["setting", "scheme", "point", "method", "value"])
    draws = pd.DataFrame([r for _, part in real_out for r in part], columns=["setting", "draw", "method", "value"])
    return {"seeds": seeds_table, "points": points, "draws": draws, "uncertainty": unc_points}
