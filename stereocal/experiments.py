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
from .scene import Scenario, SyntheticStereo, generate
from .sweep import error_statistics

__all__ = ["MethodSpec", "DEFAULT_METHODS", "normalise_methods", "evaluate_methods",
           "scenario_with", "scan", "summarise_scan"]

#: label -> (method name, options)
MethodSpec = Mapping[str, tuple[str, dict]]

DEFAULT_METHODS: dict[str, tuple[str, dict]] = {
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


def evaluate_methods(data: SyntheticStereo, methods=DEFAULT_METHODS, *, on: str = "test",
                     quiet: bool = True) -> pd.DataFrame:
    """Fit each method on ``data.calibration`` and reconstruct ``data.<on>``.

    Returns one row per method with :func:`~stereocal.sweep.error_statistics`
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
            orders = model.info.get("orders")
            if orders:
                row["orders"] = (f"{orders['left']['P']}/{orders['left']['Q']}, "
                                 f"{orders['right']['P']}/{orders['right']['Q']}")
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


def scan(param: str, values: Sequence, methods=DEFAULT_METHODS, *, base: Scenario = Scenario(n_test=0),
         seeds: Sequence[int] = (0,), on: str = "test", progress: bool = False) -> pd.DataFrame:
    """Held-out error of each method as one scenario parameter varies, over seeds.

    Each (value, seed) pair is a fresh scenario ``scenario_with(base, param,
    value)`` with ``seed`` replaced: new noise and, if ``base.n_test`` is set, a
    new draw of test points. Returns a long table: ``param, value, seed, method``
    and the error statistics.
    """
    frames = []
    values = list(values)
    for i, value in enumerate(values):
        for seed in seeds:
            sc = replace(scenario_with(base, param, value), seed=int(seed))
            table = evaluate_methods(generate(sc), methods, on=on)
            frames.append(table.assign(param=param, value=value, seed=int(seed)))
        if progress:
            print(f"{param} = {value}: {i + 1}/{len(values)} values done ({len(seeds)} seeds each)", flush=True)
    out = pd.concat(frames, ignore_index=True)
    return out[["param", "value", "seed"] + [c for c in out.columns if c not in ("param", "value", "seed")]]


def summarise_scan(table: pd.DataFrame, stat: str = "mean_dist") -> pd.DataFrame:
    """Mean, standard deviation and quartiles over seeds of ``stat`` per value and method."""
    g = table.groupby(["value", "method"], sort=False)[stat]
    out = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=1), "q25": g.quantile(0.25),
                        "median": g.median(), "q75": g.quantile(0.75), "n_seeds": g.size()})
    return out.reset_index()
