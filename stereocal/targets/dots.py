"""Bright or dark dots of a calibration target: blobs and their sub-pixel centroids.

The image is smoothed lightly (Gaussian, :data:`BLUR_SIGMA` px) against JPEG noise, its local
background (a :data:`BACKGROUND_SIDE` px box mean) is subtracted, and the pixels whose contrast
exceeds a threshold form the blobs (8-connected, OpenCV's connected components). A blob's centre
is the mean of its pixel positions weighted by their contrast less half the threshold (the
estimator of MyPTV's segmentation, Shnapp 2022, ``segmentation_mod.particle_segmentation``,
"labeling", with a softer rim; settings chosen on MyPTV's three images). The threshold is a fraction of the dots' own contrast, measured at the anchors, so that one setting
serves a faint and a bright image. Pixel centres are at integers (the project's convention).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import DataFileError

__all__ = ["BLUR_SIGMA", "BACKGROUND_SIDE", "THRESHOLD_FRACTION", "contrast_image", "dot_polarity", "detect_dots"]

BLUR_SIGMA = 0.8          # px: against JPEG blocking, small beside a dot (MyPTV's dots: 4-6 px)
BACKGROUND_SIDE = 31      # px: the local background's box, several dots wide
THRESHOLD_FRACTION = 0.25  # of the anchors' median dot contrast
WEIGHT_OFFSET = 0.5       # of the threshold, taken off every weight: the rim of a blob counts less
MIN_AREA, MAX_AREA = 3, 2000  # px: a blob smaller is noise, larger is not a dot
_PEAK_SIDE = 5            # px: an anchor's contrast is the largest in this box around it


def contrast_image(gray: np.ndarray, polarity: str) -> np.ndarray:
    """The smoothed image minus its local background, sign chosen so that a dot is positive."""
    smooth = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), BLUR_SIGMA)
    contrast = smooth - cv2.blur(smooth, (BACKGROUND_SIDE, BACKGROUND_SIDE), borderType=cv2.BORDER_REFLECT)
    return contrast if polarity == "bright" else -contrast


def _peaks(contrast: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    at = np.clip(np.round(pixels).astype(int), 0, np.array(contrast.shape[::-1]) - 1)
    peak = cv2.dilate(contrast, np.ones((_PEAK_SIDE, _PEAK_SIDE), np.uint8))
    return peak[at[:, 1], at[:, 0]]


def dot_polarity(gray: np.ndarray, anchors: np.ndarray) -> str:
    """``"bright"`` or ``"dark"``: which the anchors are, against their local background."""
    bright = np.median(_peaks(contrast_image(gray, "bright"), anchors))
    dark = np.median(_peaks(contrast_image(gray, "dark"), anchors))
    return "bright" if bright >= dark else "dark"


def detect_dots(gray: np.ndarray, anchors: np.ndarray, *, polarity: str = "auto", name: str = "image") -> np.ndarray:
    """Centroids ``(D, 2)`` of every dot-like blob of ``gray`` (project pixel convention).

    Parameters
    ----------
    gray : ndarray (H, W)
        The grey-level image.
    anchors : ndarray (K, 2)
        Approximate pixels of a few dots: their median contrast sets the threshold
        (:data:`THRESHOLD_FRACTION` of it) and, with ``polarity="auto"``, their polarity.
    polarity : {"auto", "bright", "dark"}
    name : str
        How a message names the image.

    Raises
    ------
    DataFileError
        The anchors show no dots (no contrast there: a wrong image, or wrong anchors).
    """
    if polarity == "auto":
        polarity = dot_polarity(gray, anchors)
    contrast = contrast_image(gray, polarity)
    level = float(np.median(_peaks(contrast, anchors)))
    if not level > 0:
        raise DataFileError(f"{name}: no {polarity} dot at the anchors (their median contrast is {level:.1f} grey "
                            "levels): a wrong image, or anchors of another image")
    threshold = THRESHOLD_FRACTION * level
    mask = (contrast > threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    weight = np.where(labels > 0, contrast - WEIGHT_OFFSET * threshold, 0.0).ravel()
    flat = labels.ravel()
    rows, cols = np.indices(gray.shape)
    total = np.bincount(flat, weights=weight, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.bincount(flat, weights=weight * cols.ravel(), minlength=n) / total
        v = np.bincount(flat, weights=weight * rows.ravel(), minlength=n) / total
    keep = (stats[:, cv2.CC_STAT_AREA] >= MIN_AREA) & (stats[:, cv2.CC_STAT_AREA] <= MAX_AREA) & (total > 0)
    keep[0] = False  # the background
    return np.column_stack([u, v])[keep]
