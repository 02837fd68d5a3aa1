"""Figures of the study. Every figure states its question in its title and has
axes with units; :func:`save_figure` writes PNG and SVG reproducibly (no
timestamps, fixed SVG ids), so re-running a notebook changes no tracked file
unless a result changed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np

from .camera import distort_pixels
from .io import study_path

__all__ = ["save_figure", "use_study_style", "plot_rig_3d", "plot_distortion_field",
           "plot_residual_field", "plot_error_fields", "plot_order_heatmaps", "plot_signed_errors",
           "plot_image_points", "plot_scan", "plot_residual_vs_radius", "plot_image_residuals", "plot_ratio_intervals",
           "plot_ratio_heatmap", "plot_m13_scan", "plot_block_in_image", "plot_term_sizes", "for_display",
           "format_quantity", "findings_for_display", "finding_line", "plot_cost",
           "METHOD_COLORS",
           "METHOD_MARKERS", "METHOD_LABELS"]

#: Okabe & Ito's colour-blind-safe palette, one colour per method (with distinct markers).
METHOD_COLORS = {"linear": "#D55E00", "paper": "#0072B2", "paper_fixed": "#56B4E9", "tsai": "#E69F00",
                 "tsai_full": "#000000", "opencv": "#009E73", "opencv_k1": "#56B4E9", "opencv_tilted": "#882255",
                 "oracle": "#999999", "iterative": "#CC79A7", "improved": "#CC79A7"}
METHOD_MARKERS = {"linear": "s", "paper": "o", "paper_fixed": "v", "tsai": "^", "tsai_full": "<", "opencv": "D",
                  "opencv_k1": "d", "opencv_tilted": "P", "oracle": "x", "iterative": ">", "improved": "*"}
METHOD_LABELS = {"linear": "linear (DLT)", "paper": "paper's correction", "tsai": "Tsai two-step",
                 "tsai_full": "Tsai, full refinement", "opencv": "OpenCV full model", "opencv_k1": "OpenCV k1 only",
                 "opencv_tilted": "OpenCV tilted sensor", "oracle": "oracle (true cameras)",
                 "improved": "improved variant"}


def use_study_style() -> None:
    """Matplotlib settings shared by all notebooks (deterministic SVG output)."""
    mpl.rcParams.update({
        "figure.dpi": 100, "savefig.dpi": 110, "figure.figsize": (7.5, 4.5),
        "axes.grid": True, "grid.alpha": 0.3, "axes.titlesize": 11, "axes.labelsize": 10,
        "legend.fontsize": 9, "svg.hashsalt": "stereocal", "svg.fonttype": "none",
    })


def save_figure(fig, name: str, folder=None, *, formats=("png", "svg")) -> list[Path]:
    """Write ``figures/<name>.png`` and ``.svg`` without run-dependent metadata.

    Figures drawn over photographs are better kept as PNG only (``formats=("png",)``):
    an SVG would embed the picture as a bitmap anyway, several times larger.
    """
    folder = Path(folder) if folder is not None else study_path("figures")
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    meta = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}
    for ext in formats:
        path = folder / f"{name}.{ext}"
        fig.savefig(path, metadata=meta[ext], bbox_inches="tight")
        paths.append(path)
    return paths


def plot_rig_3d(left, right, world, *, ax=None, title=None):
    """The calibration block's points and both cameras' centres and viewing directions."""
    if ax is None:
        fig = plt.figure(figsize=(6.5, 5.5))
        ax = fig.add_subplot(projection="3d")
    ax.scatter(*world.T, s=3, c="k", alpha=0.5, label="feature points")
    for cam, name, color in ((left, "left", "#1f77b4"), (right, "right", "#d62728")):
        c = cam.center
        ax.scatter(*c, s=40, c=color, label=f"{name} camera")
        ax.plot(*np.column_stack([c, c + 150 * cam.R[2]]), c=color)
    ax.set_xlabel("X (mm)")
    ax.set_ylabel("Y (mm)")
    ax.set_zlabel("Z (mm)")
    ax.set_title(title or "Where are the cameras? The stereo rig and the calibration block")
    ax.legend(loc="upper left")
    ax.set_box_aspect((1, 1, 1))
    return ax


def _grid(image_size, n=25):
    w, h = image_size
    u, v = np.meshgrid(np.linspace(0, w - 1, n), np.linspace(0, h - 1, int(round(n * h / w))))
    return np.column_stack([u.ravel(), v.ravel()]), u.shape


def plot_distortion_field(camera, *, ax=None, title=None, n=15):
    """Displacement from ideal to observed pixels over the whole image: arrows on a heat map."""
    ax = ax or plt.subplots(figsize=(7, 5))[1]
    ideal, shape = _grid(camera.image_size, n)
    observed = distort_pixels(ideal, camera.K, camera.distortion)
    disp = observed - ideal
    mag = np.linalg.norm(disp, axis=1).reshape(shape)
    w, h = camera.image_size
    im = ax.imshow(mag, extent=(0, w, h, 0), cmap="viridis", origin="upper")
    ax.quiver(ideal[:, 0], ideal[:, 1], disp[:, 0], disp[:, 1], color="w", angles="xy",
              scale_units="xy", scale=1.0, width=0.003)
    ax.plot(camera.intrinsics.cx, camera.intrinsics.cy, "r+", ms=12, label="principal point")
    plt.colorbar(im, ax=ax, label="|displacement| (px)")
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title or "How far does the lens move each pixel? (arrows to scale)")
    ax.legend(loc="lower right")
    return ax


def plot_residual_field(pixels, residuals, image_size, *, ax=None, title=None, scale=None, unit="px"):
    """Residual vectors at their pixels (arrows), coloured by magnitude."""
    ax = ax or plt.subplots(figsize=(7, 5))[1]
    mag = np.linalg.norm(residuals, axis=1)
    scale = scale or max(np.percentile(mag, 95) / 60.0, 1e-12)
    q = ax.quiver(pixels[:, 0], pixels[:, 1], residuals[:, 0], residuals[:, 1], mag, angles="xy",
                  scale_units="xy", scale=scale, cmap="plasma", width=0.003)
    plt.colorbar(q, ax=ax, label=f"|residual| ({unit})")
    w, h = image_size
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title or "Residuals")
    return ax


def plot_error_fields(pixels, fields: dict, image_size, *, title=None, own_scale=()):
    """Side-by-side scalar fields (e.g. true and fitted delta_u, px) at the same pixels.

    Fields share one symmetric colour scale, except those named in ``own_scale``
    (e.g. a small residual), which get their own.
    """
    fig, axes = plt.subplots(1, len(fields), figsize=(4.3 * len(fields), 3.8), sharey=True)
    axes = np.atleast_1d(axes)
    shared = [v for k, v in fields.items() if k not in own_scale]
    vmax_shared = max(np.abs(v).max() for v in shared) if shared else None
    w, h = image_size
    for ax, (name, values) in zip(axes, fields.items()):
        vmax = np.abs(values).max() if name in own_scale else vmax_shared
        sc = ax.scatter(pixels[:, 0], pixels[:, 1], c=values, s=8, cmap="RdBu_r", vmin=-vmax, vmax=vmax)
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("u (px)")
        fig.colorbar(sc, ax=ax, label="px", shrink=0.8)
    axes[0].set_ylabel("v (px)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_order_heatmaps(table, *, value="rms_dist", title=None, unit="mm"):
    """Error over the orders of each camera: left (P_L, Q_L) and right (P_R, Q_R),
    each cell the best over the other camera's orders."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, side, other in ((axes[0], "L", "R"), (axes[1], "R", "L")):
        best = table.groupby([f"P_{side}", f"Q_{side}"])[value].min().unstack()
        im = ax.imshow(best.values, cmap="viridis_r", origin="lower")
        ax.grid(False)
        lo, hi = np.nanmin(best.values), np.nanmax(best.values)
        ax.set_xticks(range(best.shape[1]), best.columns)
        ax.set_yticks(range(best.shape[0]), best.index)
        ax.set_xlabel(f"Q_{side} (order of delta_v)")
        ax.set_ylabel(f"P_{side} (order of delta_u)")
        ax.set_title(f"{'left' if side == 'L' else 'right'} camera (best over {other} orders)")
        for (i, j), val in np.ndenumerate(best.values):
            light = (val - lo) < 0.5 * (hi - lo)  # viridis_r is light at the low end
            ax.text(j, i, f"{val:.3f}", ha="center", va="center", color="k" if light else "w", fontsize=9)
        fig.colorbar(im, ax=ax, label=f"{value} ({unit})")
    fig.suptitle(title or "Which orders reconstruct best?")
    fig.tight_layout()
    return fig


def plot_signed_errors(errors: dict, *, title=None, axis_names="XYZ"):
    """The paper's Fig. 4 style: signed error of each test point per axis, one series per method."""
    fig, axes = plt.subplots(len(axis_names), 1, figsize=(8, 2.2 * len(axis_names)), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        for name, e in errors.items():
            x = np.arange(1, len(e) + 1)
            ax.plot(x, e[:, j], marker="o", ms=3.5, lw=1, color=METHOD_COLORS.get(name),
                    label=METHOD_LABELS.get(name, name))
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylabel(f"error in {axis_names[j]} (mm)")
    np.atleast_1d(axes)[-1].set_xlabel("test point")
    n = len(next(iter(errors.values())))
    np.atleast_1d(axes)[-1].set_xticks(np.arange(1, n + 1, max(1, n // 20)))
    np.atleast_1d(axes)[0].legend(ncol=3, loc="upper left", bbox_to_anchor=(0, 1.45))
    fig.suptitle(title or "Does the correction move the errors to zero? Signed error per test point", y=1.02)
    fig.tight_layout()
    return fig


def plot_image_points(data, *, title=None):
    """Calibration and test points as each camera sees them, inside the image frame."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, side in zip(axes, ("left", "right")):
        cam = getattr(data, side)
        w, h = cam.image_size
        ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=1.2, color="k"))
        cal = getattr(data.calibration, side)
        test = getattr(data.test, side)
        ax.scatter(cal[:, 0], cal[:, 1], s=4, c="#1f77b4", label=f"calibration ({len(cal)})")
        ax.scatter(test[:, 0], test[:, 1], s=18, marker="x", c="#d62728", label=f"test ({len(test)})")
        ax.plot(w / 2, h / 2, "k+", ms=14, label="image centre")
        ax.set_xlim(-50, w + 50)
        ax.set_ylim(h + 50, -50)
        ax.set_aspect("equal")
        ax.set_xlabel("u (px)")
        ax.set_title(f"{side} image")
    axes[0].set_ylabel("v (px)")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(title or "What does each camera see? Feature points of the block in both images")
    fig.tight_layout()
    return fig


def plot_scan(summary, *, xlabel, title, ylabel="mean 3-D error (mm)", logy=False, ax=None,
              band: bool = True):
    """Mean over seeds of a statistic against a parameter, per method, with a band of
    plus or minus one standard deviation over seeds (the spread of single runs).

    ``summary`` is :func:`stereocal.experiments.summarise_scan` output (``value``,
    ``method``, ``mean``, ``std``, ...).
    """
    ax = ax or plt.subplots(figsize=(7.5, 4.5))[1]
    for method, g in summary.groupby("method", sort=False):
        color = METHOD_COLORS.get(method)
        ax.plot(g["value"], g["mean"], marker="o", ms=4, color=color, label=METHOD_LABELS.get(method, method))
        if band and "std" in g and g["std"].notna().any():
            lo = np.maximum(g["mean"] - g["std"].fillna(0), g["mean"] * 1e-3)
            ax.fill_between(g["value"], lo, g["mean"] + g["std"].fillna(0), color=color, alpha=0.15, lw=0)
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


def plot_residual_vs_radius(pixels, residuals, center, *, ax=None, title=None, label=None, color=None):
    """|residual| of each point against its distance from ``center`` in the image."""
    ax = ax or plt.subplots(figsize=(7, 4))[1]
    r = np.linalg.norm(np.asarray(pixels) - np.asarray(center), axis=1)
    ax.scatter(r, np.linalg.norm(residuals, axis=1), s=6, alpha=0.6, label=label, color=color)
    ax.set_xlabel("distance from the image centre (px)")
    ax.set_ylabel("|reprojection residual| (px)")
    ax.set_title(title or "Does the residual grow toward the image edges?")
    if label:
        ax.legend()
    return ax


def _nice_scale(x: float) -> float:
    """The largest of 1, 2, 5 times a power of ten not above ``x``."""
    power = 10.0 ** np.floor(np.log10(x))
    return float(max(m for m in (1, 2, 5) if m * power <= x) * power)


def _thumbnail(image: np.ndarray, max_side: int = 480) -> np.ndarray:
    """The image shrunk (area averaging) so that its larger side is at most ``max_side`` pixels."""
    import cv2

    factor = max(image.shape[:2]) / max_side
    if factor <= 1:
        return image
    return cv2.resize(image, (round(image.shape[1] / factor), round(image.shape[0] / factor)),
                      interpolation=cv2.INTER_AREA)


def plot_image_residuals(views, *, title: str, unit: str = "px", arrow_fraction: float = 0.06):
    """Each camera's image with its points and each model's residual vectors.

    ``views`` is a list, one entry per camera, of ``(name, image, pixels,
    residuals)`` with ``residuals`` mapping a method to ``(N, 2)`` residuals at
    ``pixels`` and ``image`` a grey-level array or an image size ``(W, H)`` (no
    picture). One row per camera, one column per method. Each panel draws its
    arrows magnified by its own factor (in its title), chosen so that the 95th
    percentile residual is about ``arrow_fraction`` of the image width.
    """
    n_methods = len(views[0][3])
    fig, axes = plt.subplots(len(views), n_methods, figsize=(4.6 * n_methods, 4.2 * len(views)), squeeze=False)
    for row, (name, image, pixels, residuals) in zip(axes, views):
        picture = len(np.shape(image)) == 2
        w, h = image.shape[1::-1] if picture else image
        for ax, (label, r) in zip(row, residuals.items()):
            if picture:
                ax.imshow(_thumbnail(image), cmap="gray", extent=(-0.5, w - 0.5, h - 0.5, -0.5), alpha=0.5)
            mag = np.linalg.norm(r, axis=1)
            scale = _nice_scale(arrow_fraction * w / max(np.percentile(mag, 95), 1e-12))
            # thousands of arrows: rasterised, so that the SVG stays small
            ax.scatter(pixels[:, 0], pixels[:, 1], s=4, c="#56B4E9", lw=0, rasterized=True)
            ax.quiver(pixels[:, 0], pixels[:, 1], r[:, 0], r[:, 1], color=METHOD_COLORS.get(label, "#D55E00"),
                      angles="xy", scale_units="xy", scale=1.0 / scale, width=0.004, rasterized=True)
            rms = float(np.sqrt((mag**2).mean()))
            ax.set_title(f"camera {name}, {METHOD_LABELS.get(label, label)}\nRMS {rms:.2f} {unit} "
                         f"(arrows x{scale:g})", fontsize=9)
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
            ax.set_aspect("equal")
            ax.set_xlabel("u (px)")
            ax.set_ylabel("v (px)")
            ax.grid(False)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_ratio_intervals(table, *, reference: str = "linear", title: str, ax=None):
    """Held-out RMS of each method relative to ``reference``, per data set, with its 95 % interval.

    ``table`` is :func:`stereocal.real.ratio_table` output. One row of the
    figure per data set, one marker per method (colour and shape).
    """
    col = f"rms / {reference}"
    sets = list(dict.fromkeys(table["data set"]))
    methods = list(dict.fromkeys(table["method"]))
    ax = ax or plt.subplots(figsize=(8.5, 1.1 + 0.75 * len(sets)))[1]
    offsets = np.linspace(-0.32, 0.32, len(methods))
    for off, m in zip(offsets, methods):
        t = table[table["method"] == m].set_index("data set").reindex(sets)
        y = np.arange(len(sets)) + off
        ax.errorbar(t[col], y, xerr=[t[col] - t["95% low"], t["95% high"] - t[col]], fmt=METHOD_MARKERS.get(m, "o"),
                    color=METHOD_COLORS.get(m), ms=5, capsize=2, lw=1, label=METHOD_LABELS.get(m, m))
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(mpl.ticker.FuncFormatter(lambda x, _: f"{x:g}"))
    ax.set_yticks(range(len(sets)), sets)
    ax.invert_yaxis()
    ax.set_xlabel(f"held-out RMS error / {METHOD_LABELS.get(reference, reference)}'s (log scale; < 1 is better)")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.25 - 0.05 * len(sets) ** 0), frameon=False)
    return ax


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


# --------------------------------------------------------------------------------------
# The audit of the printed numbers (notebook 05): figures and display helpers
# --------------------------------------------------------------------------------------

def plot_m13_scan(values, grid=None):
    """Which m13 would make the printed M_l a consistent camera? Three panels over m13:
    closed-form u0, the focal length (closed form and row norm |m1|) and the angle
    between r1 and r2, each against its printed or required value
    (:func:`stereocal.audit.entry_scan` of the transcription ``values``)."""
    from .audit import entry_scan, plausible_m13, printed_intrinsics, printed_value

    grid = np.linspace(-2700.0, 300.0, 301) if grid is None else grid
    scan = entry_scan(values, "left", "m13", grid)
    intr = printed_intrinsics(values, "left")
    printed = printed_value(values, "M", "left", "m13")
    best = plausible_m13(values)
    right_angle = 90.0
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True)
    x = scan["m13"]
    axes[0].plot(x, scan["u0"], color="#1f77b4", label="closed-form u0 of M_l")
    axes[0].axhline(intr.cx, color="k", lw=0.9, ls=":", label=f"printed u0 = {intr.cx:.1f}")
    axes[0].set_ylabel("u0 (px)")
    axes[1].plot(x, scan["alpha_x"], color="#1f77b4", label="closed-form alpha_x")
    axes[1].plot(x, scan["norm_m1"], color="#ff7f0e", label="row norm |m1|")
    axes[1].axhline(intr.fx, color="k", lw=0.9, ls=":", label=f"printed alpha_x = {intr.fx:.1f}")
    axes[1].set_ylabel("focal length (px)")
    axes[2].plot(x, scan["angle_r1_r2_deg"], color="#1f77b4", label="angle(r1, r2), closed-form R")
    axes[2].axhline(right_angle, color="k", lw=0.9, ls=":", label=f"{right_angle:g} deg (a real camera)")
    axes[2].set_ylabel("angle (deg)")
    axes[2].set_xlabel("m13 of M_l (px)")
    for ax in axes:
        ax.axvline(printed, color="#d62728", lw=1.2, ls="--")
        ax.axvline(best, color="#2ca02c", lw=1.2, ls="--")
        ax.legend(loc="best", fontsize=8)
    axes[0].text(printed, axes[0].get_ylim()[1], f" printed {printed:.1f}", color="#d62728", va="top", fontsize=8)
    axes[0].text(best, axes[0].get_ylim()[1], f" {best:.1f}", color="#2ca02c", va="top", fontsize=8)
    fig.suptitle("Which m13 would make the printed M_l a consistent camera?")
    fig.tight_layout()
    return fig


def plot_block_in_image(values, scenario=None):
    """Where do the printed M put the calibration block in the image? The block's
    feature points projected by M_l (as printed and with
    :func:`stereocal.audit.plausible_m13`) and M_r, inside the scenario's image frame."""
    from matplotlib.patches import Rectangle

    from .audit import block_projection, plausible_m13, printed_intrinsics, printed_matrix, printed_value
    from .scene import Scenario

    scenario = scenario or Scenario()
    w, h = scenario.image_size
    best = plausible_m13(values)
    printed = printed_value(values, "M", "left", "m13")
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2), sharey=True)
    panels = (("left", [(f"m13 = {best:.1f}", {"m13": best}, "#1f77b4"),
                        (f"as printed (m13 = {printed:.3f})", {}, "#d62728")]),
              ("right", [("as printed", {}, "#1f77b4")]))
    for ax, (cam, readings) in zip(axes, panels):
        ax.add_patch(Rectangle((0, 0), w, h, fill=False, color="k", lw=1.2, label=f"image frame {w} x {h}"))
        for label, repl, color in readings:
            p = block_projection(printed_matrix(values, cam, replace=repl), scenario)
            ax.scatter(p["uv"][:, 0], p["uv"][:, 1], s=3, color=color, alpha=0.55,
                       label=f"M_{cam[0]} {label}: {p['inside'].mean():.0%} inside")
        intr = printed_intrinsics(values, cam)
        ax.scatter([intr.cx], [intr.cy], marker="+", s=150, color="k", linewidths=1.5, label="printed (u0, v0)")
        ax.set_xlim(-150, w + 150)
        ax.set_ylim(h + 350, -150)
        ax.set_aspect("equal")
        ax.set_xlabel("u (px)")
        ax.set_title(f"M_{cam[0]} ({cam} camera)")
        leg = ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=1)
        for handle in leg.legend_handles[1:len(readings) + 1]:
            handle.set_sizes([20])
    axes[0].set_ylabel("v (px)")
    fig.suptitle(f"Where do the printed M put the {scenario.cube_size:.0f} mm block in the {w} x {h} image?")
    fig.tight_layout()
    return fig


def plot_term_sizes(values, *, point=None):
    """Could the printed coefficients be raw-pixel ones? Size of each printed term at
    the image corner under three readings (tensor basis, :func:`stereocal.audit.term_sizes`),
    against a band of plausible corrections. Printed zeros are not drawn."""
    from .audit import COEFFICIENT_VECTORS, term_sizes, vector_order
    from .scene import PAPER_IMAGE_SIZE

    corner = PAPER_IMAGE_SIZE if point is None else point
    plausible = (0.1, 10.0)  # px: a correction a lens could need
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 6.4), sharey=True)
    styles = (("raw pixels, study order", dict(assignment="study"), "o", "#d62728"),
              ("raw pixels, most favourable order", dict(assignment="favourable"), "v", "#ff7f0e"),
              ("scaled to [-1, 1]", dict(coordinates="scaled"), "s", "#1f77b4"))
    for ax, name in zip(axes.ravel(), COEFFICIENT_VECTORS):
        ax.axhspan(*plausible, color="#2ca02c", alpha=0.15,
                   label=f"{plausible[0]:g} to {plausible[1]:g} px: a plausible correction")
        for label, kw, marker, color in styles:
            t = term_sizes(values, name, basis="tensor", point=point, **kw)
            t = t[t["term_px"] > 0]  # a printed 0 has no size on a log axis
            ax.scatter(t["position"], t["term_px"], marker=marker, s=22, color=color, label=label)
        cam, axis, which = COEFFICIENT_VECTORS[name]
        ax.set_yscale("log")
        ax.set_ylim(1e-13, 1e13)
        ax.set_title(f"{name} ({cam}, delta_{axis}, {which} = {vector_order(values, name)})")
        ax.set_xlabel("position in the printed vector")
    for ax in axes[:, 0]:
        ax.set_ylabel("|term| at the corner (px)")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle("Could the printed coefficients be raw-pixel ones? Each term at the image corner "
                 f"({corner[0]:g}, {corner[1]:g}),\ntensor basis, printed multipliers (printed zeros not drawn)")
    fig.tight_layout()
    return fig


def for_display(table, *, decimals: int = 3, significant: int = 4, significant_columns=(), zero_below: float = 1e-14):
    """A copy of ``table`` (a :class:`pandas.DataFrame`) rounded for display, so that shown
    outputs are stable.

    Magnitudes below ``zero_below`` (floating-point noise, e.g. a dot product
    that is zero by construction) become 0. Float columns whose non-zero
    magnitudes then all lie in ``[0.01, 1e6]`` are rounded to ``decimals``
    decimals (pixels, millimetres); the others, and those named in
    ``significant_columns`` (ratios), to ``significant`` significant digits.
    Other columns are left as they are.
    """
    import pandas as pd

    out = table.copy()
    for name in out.columns:
        col = out[name]
        if not pd.api.types.is_float_dtype(col):
            continue
        col = col.where(~(col.abs() < zero_below), 0.0)
        mags = col.abs()[(col != 0) & np.isfinite(col)]
        if name in significant_columns or (len(mags) and (mags.min() < 0.01 or mags.max() > 1e6)):
            out[name] = col.map(lambda x: float(f"{x:.{significant}g}") if np.isfinite(x) else x)
        else:
            out[name] = col.round(decimals)
    return out


def _format_number(x: float, tolerance: float, significant: int) -> str:
    """One number, to the decimal one finer than ``tolerance`` (which then resolves it),
    or to ``significant`` digits when there is no tolerance or the number is huge."""
    x = float(x)
    if not np.isfinite(x) or tolerance <= 0 or abs(x) >= 1e7:
        return f"{x:.{significant}g}"
    decimals = max(0, 1 - int(np.floor(np.log10(tolerance))))
    return f"{x:.{decimals}f}"


def format_quantity(x, tolerance: float = 0.0, *, significant: int = 4) -> str:
    """A finding's value or reference as text (:class:`stereocal.audit.Finding`).

    A number is shown to the decimal one finer than ``tolerance``, or to
    ``significant`` digits without one; a pair ``(low, high)`` as a range
    ``low to high``, or as ``>= low`` / ``<= high`` when the other end is infinite.
    """
    if not isinstance(x, tuple):
        return _format_number(x, tolerance, significant)
    low, high = (_format_number(v, tolerance, significant) for v in x)
    if np.isinf(x[1]):
        return f">= {low}"
    if np.isinf(x[0]):
        return f"<= {high}"
    return f"{low} to {high}"


def findings_for_display(table, *, significant: int = 4):
    """The findings table of :func:`stereocal.audit.findings` with ``value``, ``reference``
    and ``tolerance`` as text (:func:`format_quantity`), for a notebook."""
    out = table.copy()
    for column in ("value", "reference"):
        out[column] = [format_quantity(x, t, significant=significant) for x, t in zip(table[column], table["tolerance"])]
    out["tolerance"] = [f"+-{t:.2g}" if t else "" for t in table["tolerance"]]
    return out


def finding_line(finding, *, significant: int = 4) -> str:
    """One :class:`stereocal.audit.Finding` as a line of text: verdict, check, value,
    what it is held against, and the paper's quoted words."""
    unit = f" {finding.unit}" if finding.unit else ""
    tol = f" +-{finding.tolerance:.2g}" if finding.tolerance else ""
    value = format_quantity(finding.value, finding.tolerance, significant=significant)
    reference = format_quantity(finding.reference, finding.tolerance, significant=significant)
    return (f"[{finding.verdict.upper()}] {finding.check}: {value}{unit} "
            f"(against {reference}{tol}{unit}; the paper: {finding.claim})")


#: Colour, marker and label of each method of the benchmark (:mod:`stereocal.bench`).
_COST_STYLE = {
    "linear": ("linear", "linear (DLT), one camera"),
    "paper": ("paper", "paper's method P=3, Q=2, one camera"),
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
