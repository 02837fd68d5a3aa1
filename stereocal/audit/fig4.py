"""The paper's Fig. 4 (Section 4, step 4): its printed statistics, and the study's against them.

Section 4 reconstructs 21 test points with the linear and the corrected model
and reports, for the "absolute error" (绝对误差, measured minus true) of their
coordinates, a range and a mean for each model. The numbers are read from the
transcription (:func:`printed_fig4`, :func:`paper_fig4`), checked against each
other (:func:`fig4_checks`, :func:`fig4_mean_plausibility`), and the study's own
errors are summarised in the paper's terms (:func:`fig4_summary`) and held
against them (:func:`fig4_verdict`, one :class:`~stereocal.audit.verdicts.Finding`
per claim).
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np
import pandas as pd

from ..errors import InputError
from ..evaluation import error_statistics
from .transcription import CAMERAS, printed_row, printed_value, quote
from .verdicts import REPRODUCTION, Finding, at_least, compare

__all__ = ["printed_fig4", "paper_fig4", "fig4_checks", "fig4_mean_plausibility", "fig4_summary",
           "too_large_finding", "linear_mean_finding", "range_finding", "corrected_mean_finding",
           "better_than_finding", "fig4_verdict"]

_MEAN_UNITS = {"mm": 1.0, "um": 1e-3}
#: The paper's comparison with Tsai has no row in the transcription; its words, paraphrased.
_TSAI_CLAIM = "better than the two-step first-order model of its ref. [11] (Section 4, step 4)"


def printed_fig4(values: pd.DataFrame) -> dict:
    """The printed Fig. 4 statistics in mm: ``lin_min, lin_max, lin_mean, cor_min, cor_max,
    cor_mean_mm`` (the corrected mean converted from its printed unit), ``cor_mean_alt_mm``
    (the alternative readings of it) and ``n_test`` (the number of test points)."""
    mean_row = printed_row(values, "fig4_corrected_mean")
    unit = mean_row["unit"]
    if unit not in _MEAN_UNITS:
        raise InputError(f"values: fig4_corrected_mean has unit {unit!r}; expected mm or um")
    return {"lin_min": printed_value(values, "fig4_linear_min"), "lin_max": printed_value(values, "fig4_linear_max"),
            "lin_mean": printed_value(values, "fig4_linear_mean"),
            "cor_min": printed_value(values, "fig4_corrected_min"),
            "cor_max": printed_value(values, "fig4_corrected_max"),
            "cor_mean_mm": float(mean_row["value"]) * _MEAN_UNITS[unit],
            "cor_mean_alt_mm": [a * _MEAN_UNITS[unit] for a in mean_row["alternatives"]],
            "n_test": int(printed_value(values, "n_test_points"))}


def paper_fig4(values: pd.DataFrame) -> pd.DataFrame:
    """The paper's Fig. 4 statistics (mm), one row per model (``linear``, ``paper``):
    ``min``, ``max``, ``mean`` and the transcription's note on the paper's statement."""
    f = printed_fig4(values)
    notes = [printed_row(values, f"fig4_{m}_statement")["note"] for m in ("linear", "corrected")]
    return pd.DataFrame({"min": [f["lin_min"], f["cor_min"]], "max": [f["lin_max"], f["cor_max"]],
                         "mean": [f["lin_mean"], f["cor_mean_mm"]], "note": notes}, index=["linear", "paper"])


def fig4_checks(values: pd.DataFrame) -> pd.DataFrame:
    """Internal consistency of the Fig. 4 statistics (Section 4, step 4).

    Returns one row per check: ``check``, ``value`` (a number, in mm unless
    said) and ``holds`` (bool), with ``meaning``.
    """
    f = printed_fig4(values)
    bias_share = f["lin_mean"] / f["lin_max"]
    mean_ratio = f["lin_mean"] / abs(f["cor_mean_mm"])
    band_ratio = (f["lin_max"] - f["lin_min"]) / (f["cor_max"] - f["cor_min"])
    rows = [
        ("linear: mean inside its printed range", f["lin_mean"], f["lin_min"] <= f["lin_mean"] <= f["lin_max"],
         "possible for signed errors and for distances alike"),
        ("corrected: mean inside its printed range", f["cor_mean_mm"],
         f["cor_min"] <= f["cor_mean_mm"] <= f["cor_max"], "possible"),
        ("corrected: range reaches negative values", f["cor_min"], f["cor_min"] < 0,
         "an 'absolute error' here is signed (绝对误差 = measured - true), not |e|: "
         "a mean of |e| cannot be negative"),
        ("linear: lower end of the range is >= 0", f["lin_min"], f["lin_min"] >= 0,
         "with signed errors, every linear coordinate is too large or exact: a bias, not scatter "
         "(the text says 'mostly too large': the range must be rounded, or a few values are slightly negative)"),
        ("linear: mean / upper end", bias_share, bias_share > 0.5,
         "the mean exceeds the half-width of the range: the linear error is mostly a systematic offset, "
         "which a least-squares DLT leaves only away from the points it was fitted to"),
        ("linear mean / |corrected mean|", mean_ratio, mean_ratio > band_ratio,
         "as printed, the correction shrinks the mean far more than it narrows the band of the errors"),
    ]
    for alt in f["cor_mean_alt_mm"]:
        rows.append(("linear mean / |corrected mean|, the alternative reading of the corrected mean",
                     f["lin_mean"] / abs(alt), f["cor_min"] <= alt <= f["cor_max"],
                     "read so, the corrected mean is a bias: the correction would overshoot, leaving most "
                     "coordinates too small"))
    return pd.DataFrame(rows, columns=["check", "value", "holds", "meaning"])


def fig4_mean_plausibility(values: pd.DataFrame, n_values=None) -> pd.DataFrame:
    """How unusual is the printed corrected mean for signed errors that fill the printed band?

    If the corrected signed errors are spread over the printed band with no
    bias, their standard deviation is about ``half-width/sqrt(3)`` (uniform
    fill) or ``half-width/2.5`` (normal, the band being +-2.5 sigma), and the
    mean of ``n`` of them has standard error ``sigma/sqrt(n)``. The chance that
    such a mean falls within ``+-|printed mean|`` of zero is about
    ``2 |mean| / (sqrt(2 pi) SE)`` (the mean is far below SE).

    ``n_values`` defaults to the printed number of test points and their
    coordinates (three per point).
    """
    f = printed_fig4(values)
    n_values = n_values or (f["n_test"], 3 * f["n_test"])
    half = (f["cor_max"] - f["cor_min"]) / 2.0
    rows = []
    for spread, sigma in (("uniform over the band", half / math.sqrt(3)), ("normal, band = +-2.5 sigma", half / 2.5)):
        for n in n_values:
            se = sigma / math.sqrt(n)
            m = abs(f["cor_mean_mm"])
            rows.append({"spread": spread, "n": int(n), "sigma_mm": sigma, "standard_error_mm": se,
                         "mean_over_se": m / se, "chance": min(1.0, 2 * m / (math.sqrt(2 * math.pi) * se))})
    return pd.DataFrame(rows)


def fig4_summary(errors: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """Per-axis error statistics in the paper's terms, one row per method (mm).

    Pools the X, Y and Z errors of all points (the paper's Fig. 4 plots
    coordinates): signed mean and its standard error, mean absolute, min, max,
    the share of coordinates reconstructed too large (error > 0), and the mean
    and RMS 3-D distance (:func:`stereocal.evaluation.error_statistics`). Points
    that could not be reconstructed (NaN) are left out.
    """
    rows = []
    for label, e in errors.items():
        e = np.asarray(e, dtype=float)
        e = e[np.isfinite(e).all(axis=1)]
        flat = e.ravel()
        stats = error_statistics(e, np.zeros_like(e))
        rows.append({"method": label, "signed mean": flat.mean(),
                     "SE of mean": flat.std(ddof=1) / np.sqrt(flat.size), "mean |e|": stats["mean_abs"],
                     "min": flat.min(), "max": flat.max(), "share too large": (flat > 0).mean(),
                     "mean 3-D": stats["mean_dist"], "RMS 3-D": stats["rms_dist"]})
    return pd.DataFrame(rows).set_index("method")


def too_large_finding(summary: pd.DataFrame, values: pd.DataFrame, label: str = "linear") -> Finding:
    """The linear model's "most reconstructed coordinates too large": the share of
    coordinates with a positive error must be at least one half."""
    return compare(claim=quote(values, ("fig4_linear_statement", "", "")), value=summary.loc[label, "share too large"],
                   reference=at_least(0.5), unit="", topic="Fig. 4", words=REPRODUCTION,
                   check=f"{label}: most reconstructed coordinates are too large (share of positive errors)")


def linear_mean_finding(summary: pd.DataFrame, values: pd.DataFrame, label: str = "linear", *,
                        relative_tolerance: float = 0.1, reading: str = "A") -> Finding:
    """The linear model's printed mean error against this run's, under one reading of Fig. 4.

    Reading ``"A"``: the mean 3-D distance (the study's lens is chosen so that
    this holds: it calibrates the scenario, it does not test the method).
    Reading ``"B"``: the signed mean per coordinate (appendix A1's reading; row
    ``label`` is then the DLT fitted on the central points). ``relative_tolerance``
    is a share of the printed mean.
    """
    printed = printed_fig4(values)["lin_mean"]
    column, what = {"A": ("mean 3-D", "mean 3-D error equals the printed mean (reading A; set by the study's "
                                      "choice of lens, not a test of the method)"),
                    "B": ("signed mean", "signed mean error per coordinate equals the printed mean (reading B)")}[reading]
    return compare(claim=quote(values, ("fig4_linear_mean", "", "")), value=summary.loc[label, column],
                   reference=printed, tolerance=relative_tolerance * printed, unit="mm", topic="Fig. 4",
                   words=REPRODUCTION, check=f"{label}: {what}")


def range_finding(summary: pd.DataFrame, values: pd.DataFrame, label: str, printed: str = "corrected", *,
                  orders: bool = False) -> Finding:
    """Every coordinate's error of ``label`` within the printed range of the ``printed``
    model (``"linear"`` or ``"corrected"``). ``orders`` quotes the paper's printed
    orders too (for a fit with those orders)."""
    f = printed_fig4(values)
    keys = [(f"fig4_{printed}_min", "", "")]
    if orders:
        keys += [("order", cam, o) for cam in CAMERAS for o in ("P", "Q")]
    short = {"linear": "lin", "corrected": "cor"}[printed]
    return compare(claim=quote(values, *keys), value=(summary.loc[label, "min"], summary.loc[label, "max"]),
                   reference=(f[f"{short}_min"], f[f"{short}_max"]), unit="mm", topic="Fig. 4", words=REPRODUCTION,
                   check=f"{label}: every coordinate's error lies in the printed {printed} range")


def corrected_mean_finding(summary: pd.DataFrame, values: pd.DataFrame, label: str = "paper", *,
                           n_se: float = 2.0) -> Finding:
    """The corrected model's printed mean against the signed mean here, within
    ``n_se`` standard errors of the mean (a sub-micrometre mean cannot be resolved
    with a few dozen coordinates)."""
    row = summary.loc[label]
    return compare(claim=quote(values, ("fig4_corrected_mean", "", "")), value=row["signed mean"],
                   reference=printed_fig4(values)["cor_mean_mm"], tolerance=n_se * row["SE of mean"], unit="mm",
                   topic="Fig. 4", words=REPRODUCTION,
                   check=f"{label}: signed mean error agrees with the printed mean (tolerance: a multiple "
                         "of its standard error)")


def better_than_finding(summary: pd.DataFrame, values: pd.DataFrame, label: str = "paper", than: str = "linear",
                        *, claim: str | None = None) -> Finding:
    """``label`` reconstructs better than ``than``: the ratio of their mean 3-D errors
    (``than`` over ``label``) is at least one. ``claim`` defaults to the paper's
    statement that the corrected errors move to the zero line."""
    ratio = summary.loc[than, "mean 3-D"] / summary.loc[label, "mean 3-D"]
    return compare(claim=claim or quote(values, ("fig4_corrected_statement", "", "")), value=ratio,
                   reference=at_least(1.0), unit="x", topic="Fig. 4", words=REPRODUCTION,
                   check=f"{label}: mean 3-D error below {than}'s (ratio {than} / {label})")


def fig4_verdict(summary: pd.DataFrame, values: pd.DataFrame, *, linear: str = "linear", corrected: str = "paper",
                 tsai: str = "tsai", printed_orders: str | None = None, central: str | None = None) -> list[Finding]:
    """The paper's Fig. 4 claims checked against ``summary`` (:func:`fig4_summary`).

    One :class:`~stereocal.audit.verdicts.Finding` per claim, quoting the
    transcription ``values``: the linear model's share of too-large coordinates,
    its mean (matched by construction of the scenario), its range; the corrected
    model's range and mean; corrected better than linear; if the rows exist,
    the range with the paper's printed orders (row ``printed_orders``),
    corrected better than Tsai (row ``tsai``), and the linear claims under
    reading B for the DLT fitted on the central points (row ``central``).
    """
    out = [too_large_finding(summary, values, linear), linear_mean_finding(summary, values, linear),
           range_finding(summary, values, linear, "linear"), range_finding(summary, values, corrected, "corrected"),
           corrected_mean_finding(summary, values, corrected), better_than_finding(summary, values, corrected, linear)]
    if printed_orders and printed_orders in summary.index:
        out.append(range_finding(summary, values, printed_orders, "corrected", orders=True))
    if tsai in summary.index:
        out.append(better_than_finding(summary, values, corrected, tsai, claim=_TSAI_CLAIM))
    if central and central in summary.index:
        out += [too_large_finding(summary, values, central), linear_mean_finding(summary, values, central, reading="B"),
                range_finding(summary, values, central, "linear")]
    return out
