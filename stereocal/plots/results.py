"""Figures of results: order maps, signed errors, scans, ratios, costs. A comparison
shows its spread (seeds, bootstrap intervals or runs)."""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from .style import METHOD_COLORS, METHOD_LABELS, METHOD_MARKERS

__all__ = ["plot_terms_curve", "plot_order_heatmaps", "plot_signed_errors", "plot_interval_ranking", "plot_scan", "plot_fig4_readings", "plot_ratio_intervals", "plot_ratio_heatmap", "plot_cost",
           "plot_ranking_panels", "plot_mean_with_floor", "plot_coverage_and_bias", "plot_ratio_curve"]


#: Outline of a marked cell of :func:`plot_order_heatmaps`, in turn: the chosen orders' (solid,
#: thick) and the others' (dashed, dotted, each drawn a little inside the cell).
_MARK_STYLES = (("-", 3.0, 0.47), ("--", 1.8, 0.38), (":", 2.0, 0.30))


def plot_order_heatmaps(table, *, value="rms_dist", title=None, label="held-out RMS 3-D error (mm)",
                        chosen=None, marks=None):
    """Error over the orders of each camera: left (P_L, Q_L) and right (P_R, Q_R), each cell
    the best over the other camera's orders, on one colour scale with one colour bar.

    ``label`` names the quantity in words (the colour bar); ``chosen`` is a pair ``(name,
    (P_L, Q_L, P_R, Q_R))``, the selected orders, outlined solid in both panels; ``marks`` maps a
    name to other orders the text discusses (dashed, then dotted outlines). The legend under
    the panels names each outline. Returns the figure.
    """
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.3), layout="constrained")
    best = {side: table.groupby([f"P_{side}", f"Q_{side}"])[value].min().unstack() for side in ("L", "R")}
    norm = mpl.colors.Normalize(min(np.nanmin(b.values) for b in best.values()),
                                max(np.nanmax(b.values) for b in best.values()))
    cmap = mpl.colormaps["viridis_r"]
    outlines = ([chosen] if chosen else []) + list((marks or {}).items())
    handles = []
    for ax, side, other in ((axes[0], "L", "R"), (axes[1], "R", "L")):
        b = best[side]
        im = ax.imshow(b.values, cmap=cmap, norm=norm, origin="lower")
        ax.grid(False)
        ax.set_xticks(range(b.shape[1]), b.columns)
        ax.set_yticks(range(b.shape[0]), b.index)
        ax.set_xlabel(f"$Q_{side}$ (order of $\\delta_v$)")
        ax.set_ylabel(f"$P_{side}$ (order of $\\delta_u$)")
        ax.set_title(f"{'left' if side == 'L' else 'right'} camera (best over the {'right' if side == 'L' else 'left'} "
                     "camera's orders)", fontsize=10)
        for (i, j), val in np.ndenumerate(b.values):
            r, g, bl, _ = cmap(norm(val))
            light = 0.299 * r + 0.587 * g + 0.114 * bl > 0.5
            ax.text(j, i, f"{val:.3f}", ha="center", va="center", color="k" if light else "w", fontsize=9)
        for (name, orders), (ls, lw, half) in zip(outlines, _MARK_STYLES):
            P, Q = orders[:2] if side == "L" else orders[2:]
            i, j = list(b.index).index(P), list(b.columns).index(Q)
            for color, width in (("w", lw + 2.0), ("k", lw)):  # a white rim: visible on dark cells too
                ax.add_patch(Rectangle((j - half, i - half), 2 * half, 2 * half, fill=False, ls=ls,
                                                   lw=width, ec=color, zorder=3))
            if side == "L":
                handles.append(Line2D([], [], color="k", ls=ls, lw=lw,
                                                label=f"{name}: left {orders[0]}/{orders[1]}, right "
                                                      f"{orders[2]}/{orders[3]} (P/Q)"))
    fig.colorbar(im, ax=axes, label=f"{label}\n(best over the other camera's orders)", shrink=0.9)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 2), fontsize=8.5,
                   frameon=False, handlelength=2.5)
    fig.suptitle(title or "Which orders reconstruct best?")
    return fig


def _style(label: str, styles: dict | None = None) -> tuple[str | None, str, str]:
    """Colour, marker and legend label of a method label: ``styles`` maps a label to a
    method key of :data:`METHOD_COLORS`; otherwise the label itself, or its first word."""
    key = (styles or {}).get(label, label)
    if key not in METHOD_COLORS:
        key = key.split()[0].rstrip(",")
    return METHOD_COLORS.get(key), METHOD_MARKERS.get(key, "o"), METHOD_LABELS.get(label, label)


def _dodge(n_series: int, width: float) -> np.ndarray:
    """Offsets that spread ``n_series`` series side by side over ``width``."""
    return np.linspace(-width / 2, width / 2, n_series) if n_series > 1 else np.zeros(1)


def plot_signed_errors(errors: dict, *, title=None, axis_names="XYZ", band: float | None = None,
                       band_label: str | None = None, styles: dict | None = None):
    """The paper's Fig. 4: the signed error of each test point per axis, one marker per
    method and point (no joining lines: the points have no order), side by side.

    ``band`` shades ``+-band`` (the paper's corrected range, 1 mm); ``styles`` maps
    a series label to a method key of the palette (e.g. ``{"paper 3/2, 3/3": "paper_fixed"}``).
    """
    fig, axes = plt.subplots(len(axis_names), 1, figsize=(8.5, 2.3 * len(axis_names)), sharex=True)
    axes = np.atleast_1d(axes)
    offsets = _dodge(len(errors), 0.6)
    for j, ax in enumerate(axes):
        if band:
            ax.axhspan(-band, band, color="#999999", alpha=0.18, lw=0,
                       label=band_label or f"+-{band:g} mm")
        for off, (name, e) in zip(offsets, errors.items()):
            color, marker, label = _style(name, styles)
            x = np.arange(1, len(e) + 1) + off
            ax.plot(x, e[:, j], ls="none", marker=marker, ms=4.5, color=color, mfc=color, mec="k", mew=0.3,
                    label=label)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylabel(f"error in {axis_names[j]} (mm)")
    n = len(next(iter(errors.values())))
    axes[-1].set_xlabel("test point")
    axes[-1].set_xticks(np.arange(1, n + 1, max(1, n // 20)))
    axes[0].legend(ncol=3, loc="lower left", bbox_to_anchor=(0, 1.02), fontsize=8, frameon=False)
    fig.suptitle(title or "Does the correction move the errors to zero? Signed error per test point", y=1.0)
    fig.tight_layout()
    return fig


def plot_interval_ranking(table, *, value: str, low: str, high: str, xlabel: str, title: str, ax=None,
                          references: dict | None = None, styles: dict | None = None, group: str | None = None):
    """One marker per method (and per ``group``, e.g. lens) with an interval: a ranking that
    shows its uncertainty. ``table`` has one row per method (index) or per (method, group);
    ``references`` maps a label to an x value drawn as a vertical line (e.g. the paper's number)."""
    groups = list(dict.fromkeys(table[group])) if group else [None]
    methods = list(dict.fromkeys(table.index))
    ax = ax or plt.subplots(figsize=(7.5, 0.9 + 0.42 * len(methods) * max(1, len(groups) * 0.7)))[1]
    offsets = _dodge(len(groups), 0.45)
    fills = ("full", "none", "left", "right")
    for k, (off, g) in enumerate(zip(offsets, groups)):
        t = table if g is None else table[table[group] == g]
        for i, m in enumerate(methods):
            if m not in t.index:
                continue
            row = t.loc[m]
            color, marker, label = _style(m, styles)
            ax.errorbar(row[value], i + off, xerr=[[row[value] - row[low]], [row[high] - row[value]]],
                        fmt=marker, color=color, ms=6, capsize=3, fillstyle=fills[k % len(fills)],
                        label=(f"{('filled', 'open', 'left-filled', 'right-filled')[k]} markers: {g}"
                               if g is not None and i == 0 else None))
    for (name, x), ls in zip((references or {}).items(), ("--", ":", "-.")):
        ax.axvline(x, color="k", ls=ls, lw=1, label=name)
    ax.set_yticks(range(len(methods)), [_style(m, styles)[2] for m in methods])
    if not ax.yaxis_inverted():  # first method on top (a shared axis is inverted once)
        ax.invert_yaxis()
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    if group or references:
        ax.legend(fontsize=8, loc="best")
    return ax


def plot_scan(summary, *, xlabel, title, ylabel="mean 3-D error (mm): mean over seeds, 95% interval", logy=False,
              ax=None, band: bool = True, floor: str = "oracle", center: str = "mean", low: str = "low",
              high: str = "high", labels: dict | None = None):
    """A statistic over seeds against a parameter, per method, with its interval.

    ``summary`` has columns ``value``, ``method`` and ``center``, ``low``, ``high``
    (by default the mean over seeds and its 95 % bootstrap interval,
    :func:`stereocal.findings.seed_summary`; or a median and its interquartile
    range, ``center="median", low="q25", high="q75"``, from
    :func:`stereocal.experiments.summarise_scan`). The ``floor`` method is drawn as
    a wide dashed line under the others, so that a method on the floor (OpenCV's
    hollow markers) stays visible on top of it. No sideways shift: on a steep
    curve it would misplace a method against the floor. ``labels`` renames methods
    in the legend.
    """
    ax = ax or plt.subplots(figsize=(7.5, 4.5))[1]
    for method, g in summary.groupby("method", sort=False):
        color, marker, label = _style(method)
        label = (labels or {}).get(method, label)
        x = pd.to_numeric(g["value"])
        if method == floor:
            ax.plot(x, g[center], color=color, ls="--", lw=3.0, alpha=0.8, label=f"{label}: the noise floor", zorder=1)
        else:
            ax.plot(x, g[center], marker=marker, ms=5, color=color, label=label, zorder=3,
                    mfc="none" if method == "opencv" else color, mew=1.3)
        if band and g[low].notna().any():
            lo = np.maximum(g[low], g[center] * 1e-3)
            if method == floor:
                ax.fill_between(x, lo, g[high], color=color, alpha=0.12, lw=0)
            else:
                ax.errorbar(x, g[center], yerr=[g[center] - lo, g[high] - g[center]], fmt="none",
                            ecolor=color, capsize=2.5, lw=1, zorder=2)
    if logy:
        ax.set_yscale("log")
        fmt = mpl.ticker.FuncFormatter(lambda y, _: f"{y:g}")
        ax.yaxis.set_major_formatter(fmt)
        ax.yaxis.set_minor_locator(mpl.ticker.LogLocator(subs=(2, 3, 5)))
        ax.yaxis.set_minor_formatter(fmt)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    return ax


def plot_fig4_readings(table, *, paper_mean: float, paper_range: tuple[float, float], title: str | None = None):
    """The linear model's error against the lens strength under the two readings of Fig. 4
    (:func:`stereocal.experiments.fig4_readings`): A, the mean 3-D distance of a DLT fitted
    on every calibration point; B, the signed per-coordinate error of a DLT fitted on the
    central points (mean, and 5th to 95th percentiles). The paper's printed mean and range
    are drawn where each reading puts them."""
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(12.5, 4.3))
    x = table.index.to_numpy(float)
    ax_a.plot(x, table["A: mean 3-D distance, m34 DLT (mm)"], marker="s", color=METHOD_COLORS["linear"],
              label="paper's DLT (m34 = 1), all calibration points")
    ax_a.plot(x, table["A: normalised DLT (mm)"], marker="o", mfc="none", ls=":", color=METHOD_COLORS["linear"],
              label="normalised DLT, all calibration points")
    ax_a.axhline(paper_mean, color="k", ls="--", lw=1, label=f"paper: linear, mean {paper_mean:g} mm")
    ax_a.set_ylabel("mean 3-D distance (mm)")
    ax_a.set_title("A: the paper's 1.87 mm as a mean 3-D distance")
    ax_b.fill_between(x, table["B: 5th percentile (mm)"], table["B: 95th percentile (mm)"],
                      color=METHOD_COLORS["linear"], alpha=0.18, lw=0, label="5th to 95th percentile")
    ax_b.plot(x, table["B: signed mean, central DLT (mm)"], marker="s", color=METHOD_COLORS["linear"],
              label="signed mean, DLT on the central points")
    ax_b.axhspan(*paper_range, color="#999999", alpha=0.25, lw=0, label=f"paper: {paper_range[0]:g} to {paper_range[1]:g} mm")
    ax_b.axhline(paper_mean, color="k", ls="--", lw=1, label=f"paper: mean {paper_mean:g} mm")
    ax_b.axhline(0, color="k", lw=0.6)
    ax_b.set_ylabel("signed error per coordinate (mm)")
    ax_b.set_title("B: the paper's 1.87 mm as a signed bias (appendix A1)")
    for ax in (ax_a, ax_b):
        ax.set_xlabel("lens strength (x default distortion; < 0: pincushion)")
        ax.legend(fontsize=8)
    fig.suptitle(title or "Which lens gives the linear model the paper's error? Both readings of Fig. 4 "
                 "(means over seeds)")
    fig.tight_layout()
    return fig


#: Tick values offered to a log axis of ratios (:func:`plot_ratio_intervals`).
_RATIO_TICKS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1, 2, 3, 5, 10, 20)


def _ratio_ticks(ax) -> None:
    """Plain-number ticks on a log axis of ratios: a few round values, no minor labels."""
    lo, hi = ax.get_xlim()
    ticks = [t for t in _RATIO_TICKS if lo <= t <= hi]
    if len(ticks) > 4:  # a wide axis: the 1-2-5 values only
        ticks = [t for t in ticks if f"{t:g}".lstrip("0.")[0] in "125"]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())


def plot_ratio_intervals(table, *, reference: str = "linear", title: str, units: dict | None = None):
    """Held-out RMS of each method relative to ``reference``: one small panel per data set, the
    methods named on its axis, each with its 95 % paired-bootstrap interval (thick horizontal bar)
    and, where the folds were drawn several times, the ratio's range over the draws (thin), against
    a dashed reference line at ratio 1 (the reference method itself).

    ``table`` has columns ``data set, method, rms / <reference>, 95% low, 95% high`` and
    optionally ``rms`` and ``draw low, draw high`` (:func:`stereocal.findings.held_out_table`,
    :func:`stereocal.real.ratio_table`). With ``units`` (data set -> unit of its error, e.g.
    ``"mm"`` for a 3-D error, ``"px"`` for a reprojection error) and an ``rms`` column, each panel's
    title names its error and gives the reference's own RMS, the denominator of its ratios.
    Returns the figure.
    """
    col = f"rms / {reference}"
    name = METHOD_LABELS.get(reference, reference)
    sets = list(dict.fromkeys(table["data set"]))
    own = table[table["method"] == reference].set_index("data set")
    table = table[table["method"] != reference]
    methods = list(dict.fromkeys(table["method"]))
    fig, axes = plt.subplots(1, len(sets), figsize=(3.3 * len(sets), 1.5 + 0.36 * len(methods)), sharey=True,
                             layout="constrained")
    for ax, key in zip(np.atleast_1d(axes), sets):
        t = table[table["data set"] == key].set_index("method").reindex(methods)
        y = np.arange(len(methods))
        if {"draw low", "draw high"} <= set(t.columns) and t["draw low"].notna().any():
            ax.hlines(y, t["draw low"], t["draw high"], color="#999999", lw=1, zorder=1)
        for i, m in enumerate(methods):
            if np.isnan(t.loc[m, col]):
                continue
            ax.errorbar(t.loc[m, col], i, xerr=[[t.loc[m, col] - t.loc[m, "95% low"]], [t.loc[m, "95% high"] - t.loc[m, col]]],
                        fmt=METHOD_MARKERS.get(m, "o"), color=METHOD_COLORS.get(m), ms=5, capsize=2, lw=2, zorder=2)
        ax.axvline(1.0, color="k", lw=1.0, ls="--", zorder=0)
        ax.set_xscale("log")
        _ratio_ticks(ax)
        heading = key
        if units and key in units and "rms" in own.columns and key in own.index:
            kind = {"mm": "3-D error", "px": "reprojection error"}.get(units[key], "error")
            heading += f": {kind}\nratio 1 = {name}, {own.loc[key, 'rms']:.3g} {units[key]}"
        ax.set_title(heading, fontsize=9.5)
        ax.set_yticks(range(len(methods)), [METHOD_LABELS.get(m, m) for m in methods])
    np.atleast_1d(axes)[0].invert_yaxis()
    fig.supxlabel(f"ratio = held-out RMS error of the method / that of {name}, over the same held-out points "
                  f"(log scale; dashed line: ratio 1, as good as {name}; left of it: a smaller error)\n"
                  "thick bar: 95 % paired-bootstrap interval over the points; thin grey bar: range over the fold draws",
                  fontsize=9)
    fig.suptitle(title)
    return fig


def plot_ratio_heatmap(table, *, label: str, title: str, vmin: float, vmax: float, log: bool = False, ax=None):
    """A table of ratios as a heat map (rows: situations or data sets; columns: methods).

    Colour-blind-safe sequential map (cividis), light for small ratios; each
    cell carries its value, in black on light cells and white on dark ones.
    Values beyond ``vmin``/``vmax`` get the end colours.
    """
    ax = ax or plt.subplots(figsize=(1.2 + 1.05 * table.shape[1], 0.9 + 0.5 * table.shape[0]))[1]
    norm = mpl.colors.LogNorm(vmin, vmax) if log else mpl.colors.Normalize(vmin, vmax)
    cmap = mpl.colormaps["cividis_r"]
    im = ax.imshow(table.values, cmap=cmap, norm=norm, aspect="auto")
    ax.grid(False)
    ax.set_xticks(range(table.shape[1]), table.columns, rotation=30, ha="right")
    ax.set_yticks(range(table.shape[0]), table.index)
    for (i, j), v in np.ndenumerate(table.values):
        if np.isfinite(v):
            r, g, b, _ = cmap(norm(np.clip(v, vmin, vmax)))
            light = 0.299 * r + 0.587 * g + 0.114 * b > 0.5
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=9, color="k" if light else "w")
    ax.figure.colorbar(im, ax=ax, label=label)
    ax.set_title(title)
    return ax


#: Colour, marker and label of each method of the benchmark (:mod:`stereocal.bench`).
_COST_STYLE = {
    "linear": ("linear", "linear (DLT), one camera"),
    "paper": ("paper", "paper's method P=3, Q=2, one camera"),
    "propagation": ("oracle", "its propagated covariance, one camera"),
    "sweep81": ("paper_fixed", "paper's 81-order sweep, stereo pair"),
    "improved": ("improved", "improved variant, stereo pair"),
    "tsai": ("tsai", "Tsai two-step, one camera"),
    "opencv": ("opencv", "cv2.calibrateCamera, one call"),
}


def plot_cost(rows: list, *, title: str | None = None):
    """Median wall time against the number of points (log-log, bars from the fastest to the
    slowest run), and the ratio of each median to OpenCV's at the same number of points."""
    fig, (ax_t, ax_r) = plt.subplots(1, 2, figsize=(12, 4.8))
    for name, (style, label) in _COST_STYLE.items():
        mine = sorted((r for r in rows if r["method"] == name), key=lambda r: r["n_points"])
        if not mine:
            continue
        n = np.array([r["n_points"] for r in mine])
        med = np.array([r["median_s"] for r in mine])
        err = np.array([[m - r["min_s"], r["max_s"] - m] for m, r in zip(med, mine)]).T
        kw = dict(color=METHOD_COLORS[style], marker=METHOD_MARKERS[style], ms=5, lw=1.3, label=label)
        ax_t.errorbar(n, med, yerr=err, capsize=3, **kw)
        if all("ratio_to_opencv" in r for r in mine):
            ax_r.plot(n, [r["ratio_to_opencv"] for r in mine], **kw)
    sizes = sorted({r["n_points"] for r in rows})
    for ax in (ax_t, ax_r):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.set_xlabel("number of calibration points")
    ax_t.set_ylabel("wall time per run (s)")
    ax_t.set_title("How long does one calibration take?")
    ax_t.legend(loc="upper left", fontsize=8)
    ax_r.axhline(1.0, color=METHOD_COLORS["opencv"], lw=1, ls="--")
    ax_r.set_ylabel("median time / cv2.calibrateCamera median")
    ax_r.set_title("How many OpenCV calibrations is that? (markers as left)")
    fig.suptitle(title or "What does calibration cost? Median of repeated runs on this machine "
                 "(bars: fastest to slowest run)")
    fig.tight_layout()
    return fig


def plot_ranking_panels(table, *, panel: str, title: str, logx: bool = False, figsize=(13, 4.8), **kwargs):
    """:func:`plot_interval_ranking` side by side, one panel per value of a column, on a shared method axis.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per method and panel (and group), with a column ``method`` (the
        names shown) and the column ``panel``.
    panel : str
        The column whose values are the panels, in the order they first occur.
    title : str
        Each panel's title, with ``{}`` for the panel's value.
    logx : bool
        A logarithmic x axis, its ticks written as plain numbers.
    figsize : (float, float)
    **kwargs
        Passed to :func:`plot_interval_ranking` (``value``, ``low``, ``high``, ``xlabel``,
        ``group``, ``styles``, ``references``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = list(dict.fromkeys(table[panel]))
    fig, axes = plt.subplots(1, len(panels), figsize=figsize, sharey=True)
    for ax, name in zip(np.atleast_1d(axes), panels):
        plot_interval_ranking(table[table[panel] == name].set_index("method"), ax=ax, title=title.format(name),
                              **kwargs)
        if logx:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(plt.FuncFormatter(lambda x, _: f"{x:g}"))
    fig.tight_layout()
    return fig


def plot_mean_with_floor(summary, ticks, floor: float, *, label: str, xlabel: str, title: str,
                         method: str = "paper", ylabel: str = "mean 3-D error (mm)",
                         floor_label: str = "oracle (noise floor, same seeds)"):
    """One method's mean error over settings, each with its 95 % interval, above the noise floor.

    Parameters
    ----------
    summary : pandas.DataFrame
        One row per setting, in order, with ``mean``, ``low`` and ``high``
        (:func:`stereocal.findings.seed_summary`).
    ticks : sequence of str
        The x tick label of each row.
    floor : float
        The oracle's mean error, drawn as a dashed line.
    label, xlabel, title, ylabel, floor_label : str
    method : str
        Whose colour the markers take.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    x = np.arange(len(summary))
    ax.errorbar(x, summary["mean"], yerr=[summary["mean"] - summary["low"], summary["high"] - summary["mean"]],
                fmt="o-", capsize=4, color=METHOD_COLORS[method], label=label)
    ax.axhline(floor, color=METHOD_COLORS["oracle"], ls="--", label=floor_label)
    ax.set_xticks(x, list(ticks))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper center")
    return fig


def plot_coverage_and_bias(split, *, coverage_title: str, split_title: str, methods=("linear", "paper"),
                           bias_floor: float = 1e-5):
    """Two panels over the lens strength: the share of points inside their 95 % ellipsoids, and the
    mean squared 3-D error split into the propagated variance and the squared bias.

    Parameters
    ----------
    split : pandas.DataFrame
        One row per lens and method: ``lens``, ``method``, ``coverage95`` with its interval
        ``low``, ``high``, and ``variance (mm^2)``, ``bias^2 (mm^2)``.
    coverage_title, split_title : str
        The panels' titles.
    methods : sequence of str
    bias_floor : float
        Squared biases below it are drawn at it (the axis is logarithmic; a bias can be
        estimated negative).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax_c, ax_s) = plt.subplots(1, 2, figsize=(13, 4.3))
    for m in methods:
        g = split[split["method"] == m]
        ax_c.errorbar(g["lens"], g["coverage95"], yerr=[g["coverage95"] - g["low"], g["high"] - g["coverage95"]],
                      fmt="o-", capsize=3, color=METHOD_COLORS[m], label=m)
        ax_s.plot(g["lens"], g["variance (mm^2)"], "o-", color=METHOD_COLORS[m], label=f"{m}: variance (propagated)")
        ax_s.plot(g["lens"], np.maximum(g["bias^2 (mm^2)"], bias_floor), "s--", color=METHOD_COLORS[m], mfc="none",
                  label=f"{m}: squared bias (Monte Carlo)")
    ax_c.axhline(0.95, color="k", lw=0.8, ls=":")
    ax_c.set(xlabel="lens strength (x default)", ylabel="share inside the 95 % ellipsoids", title=coverage_title)
    ax_s.set_yscale("log")
    ax_s.set(xlabel="lens strength (x default)", ylabel="mean over the test points (mm^2)", title=split_title)
    ax_c.legend()
    ax_s.legend(fontsize=8)
    return fig


def plot_ratio_curve(table, settings: dict, methods, *, reference: str = "oracle", xlabel: str, title: str,
                     ax=None, logy: bool = True):
    """Rows ``<setting>:<method>/<reference>`` of the findings table against a setting's value: one line per
    method, each point its ratio with its 95 % paired-bootstrap interval (bars), ratio 1 dashed.

    ``settings`` maps the x value to the setting key (``{0: "lens-1", 20: "off-20"}``). Returns the axes.
    """
    if ax is None:
        ax = plt.subplots(figsize=(7.5, 4.2), layout="constrained")[1]
    xs = np.array(list(settings), dtype=float)
    dodge = _dodge(len(methods), 0.04 * (xs.max() - xs.min() or 1.0))
    for k, m in enumerate(methods):
        rows = table.loc[[f"{key}:{m}/{reference}" for key in settings.values()]]
        est = rows["estimate"].to_numpy()
        ax.errorbar(xs + dodge[k], est, yerr=[est - rows["low"].to_numpy(), rows["high"].to_numpy() - est],
                    fmt=METHOD_MARKERS.get(m, "o") + "-", color=METHOD_COLORS.get(m), capsize=3, ms=5,
                    label=METHOD_LABELS.get(m, m))
    ax.axhline(1.0, color="k", lw=1.0, ls="--")
    if logy:
        ax.set_yscale("log")
    ax.set_xticks(xs, [f"{x:g}" for x in xs])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"mean 3-D error / {METHOD_LABELS.get(reference, reference)}'s\n(95 % interval over seeds)")
    ax.set_title(title)
    ax.legend(fontsize=8.5)
    return ax


#: The two rules of :func:`plot_terms_curve` (Tol's bright palette, colour-blind safe).
_RULE_STYLE = {"in-sample": ("#4477AA", "o", "in-sample (the calibration points)"),
               "cv": ("#EE6677", "s", "5-fold cross-validation (held out)")}


def plot_terms_curve(curve, *, title: str, ax=None):
    """:func:`stereocal.sweep.terms_curve` drawn: each view's two curves thin, their means thick, the RMS on a
    log scale against the number of terms. Returns the axes."""
    if ax is None:
        ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")[1]
    for rule, (colour, marker, label) in _RULE_STYLE.items():
        rows = curve[curve["rule"] == rule]
        for _, one in rows.groupby("view"):
            ax.plot(one["terms"], one["rms"], color=colour, lw=0.7, alpha=0.45)
        mean = rows.groupby("terms")["rms"].mean()
        ax.plot(mean.index, mean.to_numpy(), color=colour, marker=marker, lw=2.0,
                label=f"{label}: mean of {rows['view'].nunique()} seeds (thin: each seed)")
    orders = curve.drop_duplicates("terms").sort_values("terms")
    ax.set_xticks(orders["terms"], [f"{t}\n(P = Q = {o})" for t, o in zip(orders["terms"], orders["order"])],
                  fontsize=8)
    ax.set_yscale("log")
    ax.set_xlabel("coefficients of the two polynomials")
    ax.set_ylabel("reprojection RMS (px)")
    ax.set_title(title)
    ax.legend(fontsize=8.5)
    return ax

