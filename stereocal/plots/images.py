"""Figures in the image and in the world: the rig, lens fields, residual fields."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patheffects

from ..camera import distort_pixels
from .style import METHOD_COLORS, METHOD_LABELS

__all__ = ["plot_rig_3d", "plot_distortion_field", "plot_residual_field", "plot_error_fields", "plot_image_points", "plot_residual_vs_radius", "plot_image_residuals",
           "TRUST_PANELS", "plot_trust_maps"]


def plot_rig_3d(left, right, world, *, ax=None, title=None):
    """The calibration block's points and both cameras' centres and viewing directions."""
    if ax is None:
        fig = plt.figure(figsize=(6.5, 5.5))
        ax = fig.add_subplot(projection="3d")
    ax.scatter(*world.T, s=3, c="k", alpha=0.5, label="feature points")
    for cam, name, color in ((left, "left", "#0072B2"), (right, "right", "#D55E00")):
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


def plot_distortion_field(camera, *, ax=None, title=None, n=15, calibration=None):
    """Displacement from ideal to observed pixels over the whole image: arrows on a heat map.

    ``calibration`` (observed pixels of the calibration points, ``(N, 2)``), if given, draws the
    region they cover (their convex hull) and names the largest displacement inside it: beyond
    the outline no calibration point tells a method what the lens does.
    """
    ax = ax or plt.subplots(figsize=(7, 5))[1]
    ideal, shape = _grid(camera.image_size, n)
    observed = distort_pixels(ideal, camera.K, camera.distortion)
    disp = observed - ideal
    mag = np.linalg.norm(disp, axis=1).reshape(shape)
    w, h = camera.image_size
    im = ax.imshow(mag, extent=(0, w, h, 0), cmap="viridis", origin="upper")
    ax.quiver(ideal[:, 0], ideal[:, 1], disp[:, 0], disp[:, 1], color="w", angles="xy",
              scale_units="xy", scale=1.0, width=0.003)
    if calibration is not None:
        from scipy.spatial import ConvexHull

        cal = np.asarray(calibration, dtype=float)
        corners = ConvexHull(cal).vertices
        hull = cal[np.append(corners, corners[0])]
        inside = float(np.linalg.norm(cal - camera.undistort(cal), axis=1).max())
        ax.plot(hull[:, 0], hull[:, 1], color="#F0E442", lw=1.6,  # yellow with a dark rim: visible on every colour
                path_effects=[patheffects.withStroke(linewidth=3.4, foreground="k")],
                label=f"calibration points' region\n(largest displacement at a point: {inside:.0f} px)")
    ax.plot(camera.intrinsics.cx, camera.intrinsics.cy, "r+", ms=12, label="principal point")
    ax.figure.colorbar(im, ax=ax, fraction=0.046 * h / w, pad=0.03, label="|displacement| (px)")  # about as tall as the image
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title or "How far does the lens move each pixel? (arrows to scale)")
    if calibration is None:
        ax.legend(loc="lower right")
    else:  # under the axes: inside, it would hide part of the outline
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8.5, frameon=False)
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


def plot_image_points(data, *, title=None):
    """Calibration and test points as each camera sees them, inside the image frame."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, side in zip(axes, ("left", "right")):
        cam = getattr(data, side)
        w, h = cam.image_size
        ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, lw=1.2, color="k"))
        cal = getattr(data.calibration, side)
        test = getattr(data.test, side)
        ax.scatter(cal[:, 0], cal[:, 1], s=4, c="#0072B2", label=f"calibration ({len(cal)})")
        ax.scatter(test[:, 0], test[:, 1], s=18, marker="x", c="#D55E00", label=f"test ({len(test)})")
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


def plot_image_residuals(views, *, title: str, unit: str = "px", arrow_fraction: float = 0.1):
    """Each camera's image with its points and each model's residual vectors, all on one scale.

    ``views`` is a list, one entry per camera, of ``(name, image, pixels,
    residuals)`` with ``residuals`` mapping a method to ``(N, 2)`` residuals at
    ``pixels`` and ``image`` a grey-level array or an image size ``(W, H)`` (no
    picture). One row per camera, one column per method. Every panel magnifies its
    arrows by the same factor (in the figure's title), chosen so that the largest
    95th-percentile residual of any panel is about ``arrow_fraction`` of the widest
    image, so that arrow lengths compare across panels; each panel has a key arrow of
    a round length in ``unit``.
    """
    n_methods = len(views[0][3])
    sizes = [image.shape[1::-1] if len(np.shape(image)) == 2 else image for _, image, _, _ in views]
    p95 = max(np.percentile(np.linalg.norm(r, axis=1), 95) for *_, residuals in views for r in residuals.values())
    scale = _nice_scale(arrow_fraction * max(w for w, _ in sizes) / max(p95, 1e-12))
    key = _nice_scale(arrow_fraction * max(w for w, _ in sizes) / scale)  # a round residual, as long as the largest
    fig, axes = plt.subplots(len(views), n_methods, figsize=(4.6 * n_methods, 4.2 * len(views) + 0.3), squeeze=False)
    for row, (name, image, pixels, residuals), (w, h) in zip(axes, views, sizes):
        for ax, (label, r) in zip(row, residuals.items()):
            if len(np.shape(image)) == 2:
                ax.imshow(_thumbnail(image), cmap="gray", extent=(-0.5, w - 0.5, h - 0.5, -0.5), alpha=0.5)
            mag = np.linalg.norm(r, axis=1)
            # thousands of arrows: rasterised, so that the SVG stays small
            ax.scatter(pixels[:, 0], pixels[:, 1], s=2, c="#333333", lw=0, rasterized=True)
            q = ax.quiver(pixels[:, 0], pixels[:, 1], r[:, 0], r[:, 1], color=METHOD_COLORS.get(label, "#D55E00"),
                          angles="xy", scale_units="xy", scale=1.0 / scale, width=0.004, rasterized=True)
            ax.quiverkey(q, 0.92, 1.015, key, f"{key:g} {unit}", labelpos="W", coordinates="axes",
                         fontproperties={"size": 8})
            rms = float(np.sqrt((mag**2).mean()))
            ax.set_title(f"camera {name}, {METHOD_LABELS.get(label, label)}\nRMS {rms:.2f} {unit}", fontsize=9,
                         loc="left")
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
            ax.set_aspect("equal")
            ax.set_xlabel("u (px)")
            ax.set_ylabel("v (px)")
            ax.grid(False)
    fig.suptitle(f"{title}\nevery panel on one scale: arrows {scale:g} times the residual (key arrow at each "
                 f"panel's top right)", fontsize=11)
    fig.tight_layout()
    return fig


#: The panels of :func:`plot_trust_maps`: distance of the test points off the faces (mm), the column
#: drawn, and its name.
TRUST_PANELS = ((0.0, "sigma", "propagated sigma"), (0.0, "rms", "actual RMS"), (20.0, "sigma", "propagated, 20 mm off"),
                (20.0, "rms", "actual, 20 mm off"))


def plot_trust_maps(maps: dict, calibration: np.ndarray, *, title: str, methods=("linear", "paper"),
                    panels=TRUST_PANELS, norm=(0.05, 10)):
    """Where can each calibration be trusted: per method (rows) and panel (columns), a map over the
    image of the propagated sigma or the actual RMS error at each test pixel
    (:func:`stereocal.experiments.trust_map`), on one logarithmic colour scale, with the
    calibration points and the outline of their region (their convex hull).

    Parameters
    ----------
    maps : dict
        ``(method, distance off the faces) -> trust_map table`` (columns ``u``, ``v`` and
        the panels' columns).
    calibration : numpy.ndarray
        The calibration points' pixels in the image mapped, shape (N, 2).
    title : str
        The figure's title.
    methods : sequence of str
        One row of panels each.
    panels : sequence of (float, str, str)
        Each column's distance, column of the map and name (:data:`TRUST_PANELS`).
    norm : (float, float)
        The colour scale's ends (mm).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from scipy.spatial import ConvexHull

    hull = ConvexHull(calibration).vertices
    outline = calibration[np.append(hull, hull[0])]
    fig, axes = plt.subplots(len(methods), len(panels), figsize=(17, 7.4), sharex=True, sharey=True, squeeze=False)
    for row, m in enumerate(methods):
        for ax, (d, column, what) in zip(axes[row], panels):
            t = maps[(m, d)]
            sc = ax.scatter(t["u"], t["v"], c=t[column], s=8, cmap="cividis", norm=plt.matplotlib.colors.LogNorm(*norm))
            ax.plot(calibration[:, 0], calibration[:, 1], ",", color="k", alpha=0.3)
            ax.plot(outline[:, 0], outline[:, 1], color="k", lw=0.8)
            ax.set_title(f"{m}: {what} (mm)", fontsize=10)
    axes[0, 0].invert_yaxis()  # image rows grow downwards (the axes share it)
    fig.colorbar(sc, ax=axes, label="mm (log scale)")
    fig.suptitle(title)
    return fig
