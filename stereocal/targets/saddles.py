"""Checkerboard corners near predicted pixels: refined as :mod:`stereocal.corners` refines them,
accepted only where the image is a saddle.

A whole-image corner detector sees corners everywhere (text, board edges, the floor); the
labelling (:mod:`.labelling`) knows where each target point should be, so a corner is looked
for only there: ``cv2.cornerSubPix`` from the prediction (coarse window a fifth of the local
square, then the fixed fine window of :func:`stereocal.corners.refine_corner`), and the result
kept if a circle around it (radius :data:`RING_FRACTION` of the square, on a copy smoothed with
sigma 1.5 px) crosses exactly four light/dark edges, in two pairs of opposite directions (one pair within
:data:`LINE_TOLERANCE` of a straight line, the other within :data:`FOLD_TOLERANCE`, so that a
corner on the fold of a two-plane target, whose second line bends, passes), with light and dark differing by :data:`MIN_CONTRAST_FRACTION` of the
anchors' contrast. A T-junction where a board ends, a lone edge or a blob fails.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..corners import refine_corner

__all__ = ["RING_FRACTION", "LINE_TOLERANCE", "smoothed", "ring_contrast", "corners_near"]

RING_FRACTION = 0.3
LINE_TOLERANCE = np.deg2rad(20.0)
FOLD_TOLERANCE = np.deg2rad(50.0)  # a corner on the fold of two boards: its other grid line bends there
MIN_CONTRAST_FRACTION = 0.4
_THETA = np.linspace(0.0, 2 * np.pi, 144, endpoint=False)


def smoothed(gray: np.ndarray) -> np.ndarray:
    """The copy the saddle test reads: sigma 1.5 px, so that JPEG noise does not flip it."""
    return cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 1.5)


def _ring(image: np.ndarray, centre, radius: float) -> np.ndarray:
    pts = (centre + radius * np.column_stack([np.cos(_THETA), np.sin(_THETA)])).astype(np.float32)
    return cv2.remap(image, pts[None, :, 0], pts[None, :, 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).ravel()


def ring_contrast(image: np.ndarray, centre, radius: float) -> float | None:
    """Light minus dark grey level on a circle around a saddle, or None if it is not one."""
    ring = _ring(image, np.asarray(centre, dtype=float), radius)
    low, high = np.percentile(ring, [10, 90])
    light = ring > 0.5 * (low + high)
    flips = np.flatnonzero(light != np.roll(light, -1))
    if len(flips) != 4:
        return None
    crossing = _THETA[flips] + np.pi / 144
    bends = sorted(abs(np.angle(np.exp(1j * (crossing[b] - crossing[a] - np.pi)))) for a, b in ((0, 2), (1, 3)))
    if bends[0] > LINE_TOLERANCE or bends[1] > FOLD_TOLERANCE:  # one straight grid line, the other may fold
        return None
    return float(high - low)


def corners_near(gray: np.ndarray, image: np.ndarray, predictions: np.ndarray, spacing: np.ndarray,
                 min_contrast: float) -> np.ndarray:
    """A saddle corner refined from each prediction ``(N, 2)``, NaN where there is none.

    ``spacing``: the local square (px) at each prediction; ``min_contrast``: the anchors'
    ring contrast, of which a corner needs :data:`MIN_CONTRAST_FRACTION`.
    """
    out = np.full((len(predictions), 2), np.nan)
    for k, (guess, square) in enumerate(zip(predictions, spacing)):
        if not (np.isfinite(guess).all() and square > 4):
            continue
        corner = refine_corner(gray, guess, square)
        if corner is None:
            continue
        c = ring_contrast(image, corner, RING_FRACTION * square)
        if c is not None and c >= MIN_CONTRAST_FRACTION * min_contrast:
            out[k] = corner
    return out
