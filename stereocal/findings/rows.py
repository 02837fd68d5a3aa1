"""The rows of ``data/findings.csv``: one per finding and quantity, computed from the runs.

A row compares two methods (``a / b``: a ratio, judged by
:mod:`stereocal.verdict`) or measures one quantity (a mean over seeds, no
verdict), on one setting. Its id is ``<setting>:<quantity key>``, e.g.
``lens-1:paper/linear``; the statements of the README and of notebook 10 cite
rows by id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..verdict import N_BOOT, compare_points, compare_seeds, mean_over_seeds, verdict_of
from .settings import FIELD_METHODS, EXTENTS, LENSES, NOISES, OFF_FACES, REAL, UNCERTAINTY, UNCERTAINTY_BLOCK, setting_text


__all__ = ["RowSpec", "ROW_COLUMNS", "row_specs", "compute_rows", "LABELS"]

ROW_COLUMNS = ["id", "finding", "quantity", "setting", "statistic", "estimate", "low", "high", "n", "scheme",
               "verdict", "draw_low", "draw_high", "n_points", "n_failed"]

#: How each method label reads in a quantity.
LABELS = {"linear": "linear (normalised DLT)", "linear_m34": "linear (the paper's m34 DLT)",
          "linear_central": "linear on the 21 central points", "paper": "paper (orders by CV)",
          "paper_printed": "paper (printed orders 3/2, 3/3)", "paper_iterated": "paper iterated 20 times",
          "paper_n50": "paper, 50 central points", "paper_n100": "paper, 100 central points",
          "paper_n200": "paper, 200 central points", "paper_all": "paper, every point as central",
          "improved": "improved variant", "radial": "radial first step", "soloff": "Soloff volume polynomial", "openptv": "OpenPTV", "tsai": "Tsai two-step", "tsai_full": "Tsai, principal point refined",
          "opencv": "OpenCV", "opencv_k1": "OpenCV k1 only", "opencv_tilted": "OpenCV tilted sensor",
          "oracle": "oracle (true cameras)", "in-sample": "in-sample rule", "cv": "cross-validation",
          "best": "best combination"}


@dataclass(frozen=True)
class RowSpec:
    """One row to compute: ``a / b`` (or ``a`` alone when ``b`` is None) of ``statistic`` on ``setting``."""

    finding: str
    setting: str
    a: str
    b: str | None = None
    statistic: str = "mean_dist"
    a_statistic: str | None = None  # a's statistic when it differs from b's (an estimate against an error)
    what: str = ""
    name: str = ""  # the id's key, where ``a/b.statistic`` would not say it

    @property
    def id(self) -> str:
        if self.name:
            return f"{self.setting}:{self.name}"
        key = f"{self.a}/{self.b}" if self.b else self.a
        return f"{self.setting}:{key}" + (f".{self.statistic}" if self.statistic not in ("mean_dist", "held_out")
                                          else "")

    @property
    def quantity(self) -> str:
        if self.what:
            return self.what
        if self.b is None:
            return LABELS.get(self.a, self.a)
        return f"{LABELS.get(self.a, self.a)} / {LABELS.get(self.b, self.b)}"


def _ratio_rows(finding, setting, pairs, statistic="mean_dist"):
    return [RowSpec(finding, setting, a, b, statistic) for a, b in pairs]


def row_specs() -> list[RowSpec]:
    """Every row of the findings table."""
    return _synthetic_rows() + _selection_rows() + _real_rows() + _uncertainty_rows()


def _synthetic_rows() -> list[RowSpec]:
    rows = []
    for setting, finding in (("fig4", "central claim"), ("fig4-typical", "typical lens")):
        rows += _ratio_rows(finding, setting, [("paper", "linear_m34"), ("paper", "linear"), ("paper", "tsai"),
                                               ("paper", "oracle"), ("paper_printed", "paper"), ("opencv", "oracle"),
                                               ("improved", "oracle"), ("linear", "linear_m34")])
        rows += [RowSpec("Fig. 4 readings", setting, m, None, s) for m in ("linear_m34", "linear_central", "paper")
                 for s in ("signed_mean", "share_too_large")]
        rows += [RowSpec("Fig. 4 readings", setting, m) for m in ("linear_m34", "paper", "oracle")]
    for lens in LENSES:
        rows += _ratio_rows("lens curve", f"lens-{lens:g}",
                            [("paper", "linear"), ("paper", "linear_m34"), ("paper", "tsai"), ("paper", "oracle"),
                             ("paper_printed", "paper"), ("improved", "oracle"), ("improved", "opencv"),
                             ("tsai", "oracle"), ("opencv", "oracle"), ("linear", "oracle")])
        rows += [RowSpec("lens curve", f"lens-{lens:g}", m) for m in ("linear", "paper", "oracle")]
    rows += _ratio_rows("central points", "lens-1",
                        [("paper_n50", "paper"), ("paper_n100", "paper_n50"), ("paper_n200", "paper_n50"),
                         ("paper_all", "paper_n50"), ("paper_iterated", "paper"), ("improved", "paper")])
    rows += [RowSpec("mechanism", "lens-1", "paper", None, s, what=w) for s, w in (
        ("refit_change", "largest relative change of M in the refit of eq. (8), |M - M_initial| / |M|"),
        ("centre_error_initial", "camera-centre error of M_initial (mm, mean of both cameras)"),
        ("centre_error_refit", "camera-centre error of the refitted M (mm, mean of both cameras)"))]
    rows.append(RowSpec("mechanism", "lens-1", "opencv", None, "centre_error_refit",
                        what="camera-centre error of OpenCV's M (mm, mean of both cameras)"))
    rows += _radial_rows()
    for noise in NOISES:
        if noise == 0:  # no noise, every seed the same: the floors of the methods themselves
            rows += [RowSpec("noise", "noise-0", m) for m in ("linear", "paper", "improved", "tsai", "opencv")]
            continue
        rows += _ratio_rows("noise", f"noise-{noise:g}", [("paper", "tsai"), ("paper", "oracle"), ("paper", "linear"),
                                                           ("opencv", "oracle"), ("improved", "oracle")])
    floor = [(m, "oracle") for m in ("linear", "paper", "improved", "tsai", "opencv")]
    for d in OFF_FACES:
        rows += _ratio_rows("extrapolation", f"off-{d:g}", [("paper", "linear"), ("paper", "opencv"),
                                                            ("improved", "linear"), ("improved", "opencv"),
                                                            ("tsai", "linear"), *floor])
    for e in EXTENTS:
        rows += _ratio_rows("extrapolation", f"extent-{e:g}", [("paper", "linear"), ("paper", "opencv"),
                                                               ("improved", "opencv"), ("opencv", "oracle")])
    rows += _ratio_rows("improved variant", "spacing-40", [("improved", "opencv"), ("paper", "linear"),
                                                           ("paper", "tsai"), *floor])
    for p in (2, 3, 4):
        rows.append(RowSpec("basis and scaling", "basis", f"paper_total_image_{p}", f"paper_tensor_image_{p}",
                            what=f"total-degree basis / tensor basis, orders {p}/{p}, scaled pixels"))
        rows += [RowSpec("basis and scaling", "basis", f"paper_{b}_raw_{p}", f"paper_{b}_image_{p}",
                         what=f"raw pixels / scaled pixels, {b} basis, orders {p}/{p}") for b in ("tensor", "total")]
    return rows


#: Issue 28: the radial first step against the paper's method, the improved variant, OpenCV and the floor.
_RADIAL_PAIRS = [("radial", "paper"), ("radial", "improved"), ("radial", "opencv"), ("radial", "oracle"),
                 ("radial", "linear")]


def _radial_rows() -> list[RowSpec]:
    rows = []
    for key in ([f"lens-{lens:g}" for lens in LENSES] + [f"noise-{n:g}" for n in NOISES if n]
                + [f"off-{d:g}" for d in OFF_FACES] + [f"extent-{e:g}" for e in EXTENTS] + ["spacing-40", "fig4"]):
        rows += _ratio_rows("radial first step", key, _RADIAL_PAIRS)
    rows.append(RowSpec("radial first step", "noise-0", "radial"))
    rows += [RowSpec("radial first step", "lens-1", "radial", None, s, what=w) for s, w in (
        ("centre_error_initial", "camera-centre error of the radial first step's M (mm, mean of both cameras)"),
        ("centre_error_refit", "camera-centre error of the radial method's refitted M (mm, mean of both cameras)"))]
    rows.append(RowSpec("radial first step", "lens-1", "improved", None, "centre_error_refit",
                        what="camera-centre error of the improved variant's M (mm, mean of both cameras)"))
    rows += _ratio_rows("field's tools", "lens-1", [(m, b) for m in FIELD_METHODS
                                                    for b in ("paper", "improved", "opencv", "oracle")])
    return rows


def _selection_rows() -> list[RowSpec]:
    rows = []
    for n in (808, 214, 90):
        setting = f"selection-{n}"
        rows += [RowSpec("order selection", setting, rule, rule, "held_out", "estimate",
                         what=f"{LABELS[rule]}: its estimate / the held-out RMS of the orders it picks",
                         name=f"{rule}_estimate/held-out")
                 for rule in ("in-sample", "cv")]
        rows.append(RowSpec("order selection", setting, "in-sample", "cv", "held_out",
                            what="held-out RMS of the orders the in-sample rule picks / of those CV picks"))
        rows.append(RowSpec("order selection", setting, "cv", "best", "held_out",
                            what="held-out RMS of the orders CV picks / of the best combination"))
    return rows


def _real_rows() -> list[RowSpec]:
    rows = []
    for key, r in REAL.items():
        methods = ["paper", "improved", "tsai", "tsai_full", "opencv", "opencv_k1", "opencv_tilted"]
        if r.split is not None or r.cameras is not None:
            methods = ["paper", "improved", "tsai_full", "opencv"]
        rows += [RowSpec("real data", key, m, "linear", "held_out") for m in methods]
        rows += [RowSpec("real data", key, m, "opencv", "held_out") for m in ("paper", "improved", "radial")]
        rows.append(RowSpec("real data", key, "improved", "paper", "held_out"))
        rows += [RowSpec("real data", key, "radial", b, "held_out") for b in ("paper", "improved", "linear")]
        rows += [RowSpec("field's tools", key, m, b, "held_out") for m in FIELD_METHODS
                 for b in ("paper", "improved", "opencv", "linear")]
    return rows


_POINT_STATISTICS = {
    "trace_ratio": "Monte Carlo / propagated variance (trace of the 3-D covariance) of each test point",
    "within_3se": "share of test points whose Monte Carlo variance is within 3 standard errors of the propagated",
    "mse": "mean squared 3-D error of the test points (mm^2)",
    "variance": "its variance part: the propagated covariance's trace (mm^2)",
    "bias2": "its bias part: the squared mean error, less the noise of that mean (mm^2)",
}


def _uncertainty_rows() -> list[RowSpec]:
    rows = []
    for key, u in UNCERTAINTY.items():
        for m in u.methods:
            rows.append(RowSpec("uncertainty", key, m, None, "coverage95",
                                what=f"{LABELS.get(m, m)}: share of test points inside their propagated 95 % ellipsoid"))
            rows += [RowSpec("uncertainty", key, m, None, f"pt:{stat}", what=f"{LABELS.get(m, m)}: {text}")
                     for stat, text in _POINT_STATISTICS.items()]
        for m in (m for m in u.methods if m in ("paper", "radial")):
            for side in "LR":
                rows += [RowSpec("uncertainty", key, m, None, f"centre_{what}_{side}",
                                 what=f"camera {side}, first step's camera centre: {text}")
                         for what, text in (("error", "mean error (mm)"), ("sd", "propagated standard deviation (mm)"),
                                            ("ex", "mean X error (mm): its bias"), ("ey", "mean Y error (mm)"),
                                            ("ez", "mean Z error (mm)"))]
    return rows


_SUMS = ["n", "e0", "e1", "e2"] + [f"{k}{i}{j}" for k in ("ee", "cov") for i in range(3) for j in range(i, 3)]


def _point_statistic(sums: np.ndarray, statistic: str) -> np.ndarray:
    """Per test point, from the draws' sums of :func:`~.runs.uncertainty_records`: ``sums`` is
    ``(..., P, len(_SUMS))`` (leading axes: bootstrap resamples), the result ``(..., P)``."""
    n = sums[..., 0]
    mean = sums[..., 1:4] / n[..., None]
    second = np.zeros(sums.shape[:-1] + (3, 3))
    prop = np.zeros_like(second)
    k = 4
    for target in (second, prop):
        for i in range(3):
            for j in range(i, 3):
                target[..., i, j] = target[..., j, i] = sums[..., k] / n
                k += 1
    emp = (second - mean[..., :, None] * mean[..., None, :]) * (n / (n - 1))[..., None, None]
    tr_emp, tr_prop = np.trace(emp, axis1=-2, axis2=-1), np.trace(prop, axis1=-2, axis2=-1)
    if statistic == "trace_ratio":
        return tr_emp / tr_prop
    if statistic == "within_3se":  # var(trace S) = 2 tr(C^2) / (n - 1) for Gaussian errors
        se = np.sqrt(2 * np.einsum("...ij,...ij->...", emp, emp) / (n - 1))
        return (np.abs(tr_emp - tr_prop) < 3 * se).astype(float)
    if statistic == "mse":
        return np.trace(second, axis1=-2, axis2=-1)
    if statistic == "variance":
        return tr_prop
    return np.einsum("...i,...i->...", mean, mean) - tr_emp / n  # bias2


def mean_over_blocks(here: pd.DataFrame, statistic: str, *, n_boot: int = N_BOOT, seed: int = 0):
    """The mean over test points of a per-point statistic of the draws, with a 95 % bootstrap
    interval that resamples *blocks of draws* (the test points share their draws, so resampling
    points would treat correlated values as independent): ``(estimate, low, high, n_draws, n_points)``."""
    blocks = sorted(here["block"].unique())
    points = sorted(here["point"].unique())
    wide = here.set_index(["block", "point"])[_SUMS].reindex(pd.MultiIndex.from_product([blocks, points]), fill_value=0.0)
    per_block = wide.to_numpy(float).reshape(len(blocks), len(points), len(_SUMS))
    estimate = float(_point_statistic(per_block.sum(axis=0), statistic).mean())
    rng = np.random.default_rng(seed)
    counts = np.stack([np.bincount(rng.integers(0, len(blocks), len(blocks)), minlength=len(blocks))
                       for _ in range(n_boot)]).astype(float)
    totals = (counts @ per_block.reshape(len(blocks), -1)).reshape(n_boot, len(points), len(_SUMS))
    with np.errstate(invalid="ignore", divide="ignore"):
        boot = _point_statistic(totals, statistic).mean(axis=1)
    # resampled blocks repeat draws, which shrinks every variance by about 1/blocks: the interval is
    # the bootstrap's percentiles shifted by that bias (its median to the estimate)
    low, high = np.nanpercentile(boot, [2.5, 97.5]) + estimate - np.nanpercentile(boot, 50)
    if statistic == "within_3se":  # a count of tests, not an estimate: no interval
        low = high = math.nan
    return estimate, float(low), float(high), int(per_block[:, 0, 0].sum()), len(points)


def _scheme(name: str) -> str:
    return {"leave-one-out": "loo", "test set": "fixed split"}.get(name, "repeated k-fold" if " x " in name
                                                                   else "k-fold")


def _seed_values(seeds: pd.DataFrame, setting, method, statistic) -> pd.Series:
    t = seeds[(seeds["setting"] == setting) & (seeds["method"] == method) & (seeds["statistic"] == statistic)]
    return t.set_index("seed")["value"]


def _row(spec: RowSpec, runs: dict) -> dict:
    base = {"id": spec.id, "finding": spec.finding, "quantity": spec.quantity, "setting": setting_text(spec.setting),
            "draw_low": math.nan, "draw_high": math.nan, "n_points": math.nan, "n_failed": 0}
    if spec.setting in REAL:
        pts, draws = runs["points"], runs["draws"]
        here = pts[pts["setting"] == spec.setting]
        a = here[here["method"] == spec.a].set_index("point")["value"]
        b = here[here["method"] == spec.b].set_index("point")["value"]
        d = draws[draws["setting"] == spec.setting]
        da = d[d["method"] == spec.a].set_index("draw")["value"]
        db = d[d["method"] == spec.b].set_index("draw")["value"].reindex(da.index)
        c = compare_points(a.to_numpy(), b.reindex(a.index).to_numpy(), draws_a=da.to_numpy(), draws_b=db.to_numpy())
        scheme = _scheme(here["scheme"].iloc[0])
        n = len(da) if scheme == "repeated k-fold" else c.n
        return {**base, "statistic": c.statistic, "estimate": c.estimate, "low": c.low, "high": c.high, "n": n,
                "scheme": scheme, "verdict": c.verdict, "draw_low": c.draw_low, "draw_high": c.draw_high,
                "n_points": c.n, "n_failed": c.failed}
    if spec.statistic.startswith("pt:"):
        u = runs["uncertainty"]
        here = u[(u["setting"] == spec.setting) & (u["method"] == spec.a)]
        stat = spec.statistic[3:]
        estimate, low, high, n, n_points = mean_over_blocks(here, stat)
        verdict = verdict_of(low, high) if stat == "trace_ratio" else ""
        return {**base, "statistic": f"{stat}: mean over test points, bootstrap over blocks of {UNCERTAINTY_BLOCK} draws",
                "estimate": estimate, "low": low, "high": high, "n": n, "scheme": "seeds", "verdict": verdict,
                "n_points": n_points}
    seeds = runs["seeds"]
    a = _seed_values(seeds, spec.setting, spec.a, spec.a_statistic or spec.statistic)
    if spec.b is None:
        c = mean_over_seeds(a.to_numpy())
        statistic = f"{spec.statistic} of {LABELS.get(spec.a, spec.a)}: mean over seeds"
    else:
        b = _seed_values(seeds, spec.setting, spec.b, spec.statistic).reindex(a.index)
        c = compare_seeds(a.to_numpy(), b.to_numpy())
        statistic = c.statistic if spec.statistic == "mean_dist" else f"ratio of means over seeds of {spec.statistic}"
    return {**base, "statistic": statistic, "estimate": c.estimate, "low": c.low, "high": c.high, "n": c.n,
            "scheme": "seeds", "verdict": c.verdict, "n_failed": c.failed}


def compute_rows(runs: dict, specs=None) -> pd.DataFrame:
    """The findings table from the runs (:func:`~.runs.run_all`), one row per spec (default: all)."""
    specs = row_specs() if specs is None else specs
    table = pd.DataFrame([_row(s, runs) for s in specs], columns=ROW_COLUMNS)
    if table["id"].duplicated().any():
        raise ValueError(f"findings: duplicated row ids {sorted(table.loc[table['id'].duplicated(), 'id'])}")
    return table
