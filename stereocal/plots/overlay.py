"""The overlay of ``stereocal points --overlay``: what was detected, what was labelled, and the
residual of each labelled point from the final model, drawn over the image."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import METHOD_COLORS, save_figure

__all__ = ["plot_label_overlay", "save_label_overlays"]

MAX_SHOWN_SIDE = 1000  # px of the picture drawn under the points (the points keep their own pixels)


def plot_label_overlay(gray: np.ndarray, detections: np.ndarray, pixels: np.ndarray, predicted: np.ndarray,
                       ambiguous: np.ndarray, *, title: str, scale: float | None = None, ax=None):
    """Detections (rings), labelled points (dots), ambiguous points (crosses, at their prediction) and
    the residual vectors (labelled minus predicted by the final model, magnified ``scale`` times)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 7.5 * gray.shape[0] / gray.shape[1]))
    H, W = gray.shape
    step = int(np.ceil(max(H, W) / MAX_SHOWN_SIDE))  # a 3000 px photograph is drawn from a reduced copy
    shown = gray[::step, ::step] if step > 1 else gray
    ax.imshow(shown, cmap="gray", vmin=np.percentile(shown, 1), vmax=np.percentile(shown, 99.5),
              extent=(-0.5, W - 0.5, H - 0.5, -0.5), interpolation="antialiased")
    dets = np.asarray(detections, dtype=float).reshape(-1, 2)
    dets = dets[np.isfinite(dets).all(axis=1)]
    found = np.isfinite(pixels).all(axis=1)
    res = pixels[found] - predicted[found]
    if scale is None:
        typical = np.percentile(np.linalg.norm(res, axis=1), 90) if len(res) else 1.0
        scale = float(10 ** np.round(np.log10(0.03 * max(gray.shape) / max(typical, 1e-3))))
    ax.scatter(dets[:, 0], dets[:, 1], s=14, facecolors="none", edgecolors=METHOD_COLORS["tsai"], linewidths=0.6,
               label=f"detections ({len(dets)})")
    ax.scatter(pixels[found, 0], pixels[found, 1], s=4, color=METHOD_COLORS["paper"],
               label=f"labelled ({int(found.sum())})")
    amb = ambiguous & np.isfinite(predicted).all(axis=1)
    ax.scatter(predicted[amb, 0], predicted[amb, 1], s=30, marker="x", color=METHOD_COLORS["linear"],
               label=f"ambiguous, left out ({int(amb.sum())})")
    ax.quiver(pixels[found, 0], pixels[found, 1], scale * res[:, 0], scale * res[:, 1], angles="xy",
              scale_units="xy", scale=1, color=METHOD_COLORS["opencv"], width=0.003,
              label=f"residual x {scale:g}")
    ax.set(xlim=(-0.5, W - 0.5), ylim=(H - 0.5, -0.5), xlabel="u (px)", ylabel="v (px)", title=title)
    ax.grid(False)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
    return ax


def save_label_overlays(run, folder) -> list[Path]:
    """One PNG per image of a :class:`~stereocal.targets.command.PointsRun`: ``<image stem>_labels.png``."""
    import matplotlib.pyplot as plt

    from ..io import read_image

    out = []
    for c, lab in sorted(run.labels.items()):
        own = [i for i, cam in enumerate(run.cameras) if cam == c]
        for k, i in enumerate(own):
            v = lab.views[k]
            ax = plot_label_overlay(read_image(run.images[i]), run.detections[i], v.pixels, v.predicted, v.ambiguous,
                                    title=f"camera {c}: {v.found} of {v.expected} target points labelled, "
                                          f"fit residual {lab.rms:.2f} px RMS")
            out += save_figure(ax.figure, f"{Path(run.images[i]).stem}_labels", folder, formats=("png",))
            plt.close(ax.figure)
    return out
