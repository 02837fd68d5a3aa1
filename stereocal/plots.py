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
           "plot_image_points", "plot_scan", "plot_residual_vs_radius", "plot_image_residuals", "METHOD_COLORS",
           "METHOD_MARKERS", "METHOD_LABELS"]

#: Okabe & Ito's colour-blind-safe palette, one colour per method (with distinct markers).
METHOD_COLORS = {"linear": "#D55E00", "paper": "#0072B2", "paper_fixed": "#56B4E9", "tsai": "#E69F00",
                 "tsai_full": "#000000", "opencv": "#009E73", "opencv_k1": "#56B4E9", "opencv_tilted": "#F0E442",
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


def save_figure(fig, name: str, folder=None) -> list[Path]:
    """Write ``figures/<name>.png`` and ``.svg`` without run-dependent metadata."""
    folder = Path(folder) if folder is not None else study_path("figures")
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext, meta in (("png", {"Software": None}), ("svg", {"Date": None, "Creator": None})):
        path = folder / f"{name}.{ext}"
        fig.savefig(path, metadata=meta, bbox_inches="tight")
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


def plot_image_residuals(image, pixels, residuals: dict, *, scale: float, title: str, unit: str = "px"):
    """The camera's image with its points and each model's residual vectors, one panel per model.

    ``residuals`` maps a label (a method name) to ``(N, 2)`` residuals at
    ``pixels``; arrows are drawn ``scale`` times their length (said in each
    panel's title) so that pixel-sized residuals are visible on a large image.
    """
    fig, axes = plt.subplots(1, len(residuals), figsize=(5.2 * len(residuals), 5.0), squeeze=False)
    h, w = image.shape[:2]
    for ax, (label, r) in zip(axes[0], residuals.items()):
        ax.imshow(image, cmap="gray", extent=(-0.5, w - 0.5, h - 0.5, -0.5), alpha=0.55)
        ax.scatter(pixels[:, 0], pixels[:, 1], s=4, c="#56B4E9", lw=0)
        ax.quiver(pixels[:, 0], pixels[:, 1], r[:, 0], r[:, 1], color=METHOD_COLORS.get(label, "#D55E00"),
                  angles="xy", scale_units="xy", scale=1.0 / scale, width=0.004)
        rms = float(np.sqrt((np.asarray(r) ** 2).sum(axis=1).mean()))
        ax.set_title(f"{METHOD_LABELS.get(label, label)}: RMS {rms:.2f} {unit}\n(arrows x{scale:g})", fontsize=10)
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
        ax.set_xlabel("u (px)")
        ax.grid(False)
    axes[0][0].set_ylabel("v (px)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
