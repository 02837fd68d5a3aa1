"""Checkerboard corners of a folded two-plane calibration target seen by a stereo pair.

The target: two orthogonal checkerboards meeting at a fold, the plane ``Z = 0`` (grid
coordinates ``a = X / square``, ``b = Y / square``) and the plane ``X = 0`` (``a = Z / square``,
``b = Y / square``); ``a = 0`` is the fold. Whole-board detectors expect one flat pattern,
so each plane and image is grown on its own from hand-labelled anchors: an unfound node
next to found ones is predicted by a homography of the found nodes of its 5 x 5 grid
neighbourhood (local, so that the lens distortion does not break it), refined with
``cv2.cornerSubPix`` and accepted only if it is a saddle of the expected colours, with
edges along the predicted grid lines, close to its prediction. Fold corners must agree
with both planes. Only corners found in both images are returned.

Pixels follow the labelled file: origin at the image's top-left corner, the top-left
pixel's centre at ``(0.5, 0.5)``; OpenCV puts pixel centres at integers (:data:`PIXEL_ORIGIN`).
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np

from .errors import DataFileError, InputError
from .io import read_image, read_table_csv
from .validation import as_points

__all__ = ["CORNER_COLUMNS", "PIXEL_ORIGIN", "read_labelled_points", "extract_corners",
           "write_corners_csv", "refine_corner"]

CORNER_COLUMNS = ("X", "Y", "Z", "uL", "vL", "uR", "vR")
PIXEL_ORIGIN = 0.5  # labelled pixel = OpenCV pixel + 0.5 (shoot1: labels - cornerSubPix = +0.50 px mean)
PLANES = {"Z=0": (0, 1, 2), "X=0": (2, 1, 0)}  # world axes of grid coordinates a, b; the zero axis

# A fixed final window: a corner does not depend on the path by which the grid reached it.
FINE_HALF_WINDOW = 12  # cv2.cornerSubPix winSize (12, 12): a 25 x 25 px window, no zero zone
FINE_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
MAX_COARSE_HALF_WINDOW = 30  # the coarse winSize is a fifth of the local square, 6..30 px
COARSE_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 1e-2)

MAX_LABEL_OFFSET = 3.0        # px: a labelled point farther from its refined corner is refused
MAX_LABEL_RESIDUAL = 0.25     # of a square: each labelled point fits the others' homography to this
MAX_PREDICTION_ERROR = 0.2    # of a square: the refined corner lies this close to its prediction
MAX_FINE_COARSE = 1.0         # px: coarse and fine refinement agree (a clean saddle)
MIN_CONTRAST = 0.5            # of the anchors' contrast, between every light and every dark square
EDGE_TOLERANCE = np.deg2rad(15.0)  # each grey-level edge this close to its predicted grid line
MAX_FOLD_DISAGREEMENT = 0.05  # of a square: a fold corner lies this close to both planes' predictions
MIN_SUPPORT = 5               # found nodes in the 5 x 5 neighbourhood needed to predict a node
_QUADRANTS = ((1, 1), (-1, 1), (-1, -1), (1, -1))  # (sign along a, sign along b) of each square
_STEPS = np.array([0.2, 0.35, 0.5])  # grid offsets of the grey-level samples inside a square
_EVERYWHERE = (-np.inf, -np.inf, np.inf, np.inf)  # no crop window


def read_labelled_points(path, square: float = 20.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read the hand-labelled anchors: world ``(N, 3)``, left and right pixels ``(N, 2)``.

    Every point must be a grid corner, off the fold, of the plane ``Z = 0`` or
    ``X = 0`` (coordinates multiples of ``square``), each plane needs four, and no
    point may repeat; otherwise a :class:`DataFileError` says which.
    """
    cols = read_table_csv(path, CORNER_COLUMNS)
    world = np.column_stack([cols[c] for c in "XYZ"])
    for row, w in enumerate(world, start=2):
        on_grid = np.allclose(w / square, np.round(w / square), rtol=0, atol=1e-9)
        if not (on_grid and (w[0] == 0) != (w[2] == 0)):
            raise DataFileError(f"{path}: row {row}: world point {w.tolist()} is not a corner of the plane "
                                f"X = 0 or Z = 0 (off the fold) on a {square:g} grid")
    if len(np.unique(world, axis=0)) < len(world):
        raise DataFileError(f"{path}: a world point is labelled twice")
    for plane, (_, _, zero_axis) in PLANES.items():
        if (world[:, zero_axis] == 0).sum() < 4:
            raise DataFileError(f"{path}: fewer than four labelled points on the plane {plane}")
    return world, np.column_stack([cols["uL"], cols["vL"]]), np.column_stack([cols["uR"], cols["vR"]])


def _apply(H: np.ndarray, pts) -> np.ndarray:
    """Map grid points ``(N, 2)`` through a homography."""
    p = np.asarray(pts, dtype=float) @ H[:, :2].T + H[:, 2]
    return p[:, :2] / p[:, 2:]


def _homography(grid, pixels, min_count: int) -> np.ndarray | None:
    """Least-squares grid-to-pixel homography; None for fewer than ``min_count`` or collinear nodes."""
    grid = np.asarray(grid, dtype=float).reshape(-1, 2)
    if len(grid) < min_count or len(np.unique(grid[:, 0])) < 2 or len(np.unique(grid[:, 1])) < 2:
        return None
    return cv2.findHomography(grid, np.asarray(pixels, dtype=float), 0)[0]


def _local_homography(found: dict, node) -> np.ndarray | None:
    """Homography of the found nodes in ``node``'s 5 x 5 neighbourhood (at least :data:`MIN_SUPPORT`)."""
    a, b = node
    near = [(a + i, b + j) for i in range(-2, 3) for j in range(-2, 3) if (a + i, b + j) in found]
    return _homography(near, [found[n] for n in near], MIN_SUPPORT)


def _neighbours(H: np.ndarray, node) -> np.ndarray:
    """Pixels ``(4, 2)`` of the grid neighbours ``a+1, b+1, a-1, b-1`` under ``H``."""
    a, b = node
    return _apply(H, [(a + 1, b), (a, b + 1), (a - 1, b), (a, b - 1)])


def _predict(H: np.ndarray, node) -> tuple[np.ndarray, float]:
    """Pixel of ``node`` under ``H`` and the local square size (px to the nearest neighbour)."""
    pred = _apply(H, [node])[0]
    return pred, float(np.linalg.norm(_neighbours(H, node) - pred, axis=1).min())


def _squares(H: np.ndarray, node, shift, parity: int, signs) -> tuple[np.ndarray, np.ndarray]:
    """Sample pixels ``(len(signs), 9, 2)`` inside the squares around ``node``, and their darkness.

    The grid square ``[i, i+1] x [j, j+1]`` is dark when ``(i + j) % 2 == parity``.
    """
    t1, t2 = (g.ravel() for g in np.meshgrid(_STEPS, _STEPS))
    pts = [_apply(H, np.column_stack([node[0] + sa * t1, node[1] + sb * t2])) + shift for sa, sb in signs]
    dark = [(node[0] + (sa - 1) // 2 + node[1] + (sb - 1) // 2) % 2 == parity for sa, sb in signs]
    return np.array(pts), np.array(dark)


def _sample(image: np.ndarray, pts) -> np.ndarray:
    """Bilinear grey levels of ``image`` at the positions ``(..., 2)`` (OpenCV pixels)."""
    pts = np.asarray(pts, dtype=np.float32).reshape(1, -1, 2)
    return cv2.remap(image, pts[..., 0], pts[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()


def _is_saddle(image, corner, quadrants, dark, edges, contrast: float) -> bool:
    """The checkerboard saddle test.

    Parameters
    ----------
    image : ndarray
        The smoothed grey-level image.
    corner, quadrants, dark, edges : ndarray
        The refined corner ``(2,)``; sample positions ``(4, M, 2)`` inside the four
        squares around it and which of them ``(4,)`` the grid parity makes dark; the
        pixels ``(4, 2)`` of the grid neighbours, towards which the edges leave.
    contrast : float
        Every light square must exceed every dark one by :data:`MIN_CONTRAST` of it.

    Returns
    -------
    bool
        Whether the squares have the expected colours and a circle around the corner
        crosses exactly four edges, each near a predicted grid line. Near the border the
        circle shrinks to fit, samples outside the image are dropped (at least 3 of 9 left).
    """
    offsets = edges - corner
    size = np.array(image.shape[::-1]) - 1
    radius = min(0.3 * np.linalg.norm(offsets, axis=1).min(), np.min([corner, size - corner]) - 1)
    inside = ((quadrants >= 0) & (quadrants <= size)).all(axis=-1)
    if (inside.sum(axis=1) < 3).any():
        return False
    levels = np.array([np.median(_sample(image, q[m])) for q, m in zip(quadrants, inside)])
    if levels[~dark].min() - levels[dark].max() < MIN_CONTRAST * contrast:
        return False
    theta = np.linspace(0.0, 2 * np.pi, 144, endpoint=False)
    ring = _sample(image, corner + radius * np.column_stack([np.cos(theta), np.sin(theta)]))
    light = ring > 0.5 * (levels[~dark].min() + levels[dark].max())
    flips = np.flatnonzero(light != np.roll(light, -1))
    if len(flips) != 4:
        return False
    crossing = theta[flips] + np.pi / 144  # halfway between the two samples that differ
    expected = np.arctan2(offsets[:, 1], offsets[:, 0])
    gap = np.abs(np.angle(np.exp(1j * (expected[:, None] - crossing[None, :]))))
    return bool((gap.min(axis=1) < EDGE_TOLERANCE).all())


def _refine(gray: np.ndarray, guess, square_px: float, window) -> np.ndarray | None:
    """Coarse (window a fifth of a square) then fine (fixed window) ``cv2.cornerSubPix``.

    None if the two disagree by over :data:`MAX_FINE_COARSE` px or the guess or the
    result is not :func:`_inside`.
    """
    if not _inside(guess, gray.shape, window):
        return None
    half = int(np.clip(round(0.2 * square_px), 6, MAX_COARSE_HALF_WINDOW))
    p = np.array(guess, dtype=np.float32).reshape(1, 1, 2)
    coarse = cv2.cornerSubPix(gray, p, (half, half), (-1, -1), COARSE_CRITERIA).copy()
    fine = cv2.cornerSubPix(gray, coarse.copy(), (FINE_HALF_WINDOW, FINE_HALF_WINDOW), (-1, -1), FINE_CRITERIA)
    corner = fine.reshape(2).astype(float)
    ok = np.linalg.norm(fine - coarse) <= MAX_FINE_COARSE and _inside(corner, gray.shape, window)
    return corner if ok else None


def refine_corner(gray: np.ndarray, guess, square_px: float) -> np.ndarray | None:
    """A checkerboard corner refined from ``guess`` as this module refines every corner (OpenCV pixels).

    The coarse window is a fifth of the local square ``square_px``, the fine one fixed; None
    when the two disagree by over :data:`MAX_FINE_COARSE` px or the corner is within
    :data:`MAX_COARSE_HALF_WINDOW` + 1 px of the border. The saddle test is the caller's.
    """
    return _refine(gray, guess, square_px, _EVERYWHERE)


def _inside(corner, shape, window) -> bool:
    """Whether the corner is in the crop window, the largest refinement window inside the image."""
    m, (u, v), (u0, v0, u1, v1) = MAX_COARSE_HALF_WINDOW + 1, corner, window
    return m <= u <= shape[1] - 1 - m and m <= v <= shape[0] - 1 - m and u0 <= u < u1 and v0 <= v < v1


def _grid_corner(gray, image, H, node, parity, contrast, window, guess=None, tolerance=None) -> np.ndarray | None:
    """The corner of ``node`` refined from ``guess`` (default: its prediction ``H(node)``).

    None unless within ``tolerance`` px of the guess (default :data:`MAX_PREDICTION_ERROR`
    of a square) and a saddle under the grid geometry of ``H`` moved onto it.
    """
    pred, square_px = _predict(H, node)
    guess = pred if guess is None else guess
    corner = _refine(gray, guess, square_px, window)
    if corner is None or np.linalg.norm(corner - guess) > (tolerance or MAX_PREDICTION_ERROR * square_px):
        return None
    quadrants, dark = _squares(H, node, corner - pred, parity, _QUADRANTS)
    ok = _is_saddle(image, corner, quadrants, dark, _neighbours(H, node) + corner - pred, contrast)
    return corner if ok else None


def _label_residuals(grid, pixels) -> np.ndarray:
    """Distance (in squares) of each labelled point from the homography of the others."""
    out = np.zeros(len(grid))
    for k, node in enumerate(grid):
        H = _homography(grid[:k] + grid[k + 1:], np.delete(pixels, k, axis=0), 4)
        if H is not None:
            pred, square_px = _predict(H, node)
            out[k] = np.linalg.norm(pixels[k] - pred) / square_px
    return out


def _anchor_plane(gray, image, grid, pixels, names) -> tuple[dict, int, float]:
    """Check one plane's labelled points and return them, refined, as the seeds of its grid.

    ``gray``, ``image``: the image raw (8 bits) and smoothed; ``grid``, ``pixels``,
    ``names``: the grid nodes ``(a, b)`` of the labelled points, their labels ``(N, 2)``
    (OpenCV convention) and how an error message names them.

    Returns
    -------
    seeds, parity, contrast : dict, int, float
        Grid node -> refined pixel; the grid square ``(i, j)`` is dark when
        ``(i + j) % 2 == parity``; the median light - dark grey-level difference.
    """
    H = _homography(grid, pixels, 4)
    if H is None:
        raise DataFileError(f"{names[0]}: the labelled points of its plane are collinear")
    residual = _label_residuals(grid, pixels)
    if residual.max() > MAX_LABEL_RESIDUAL:
        worst = int(np.argmax(residual))
        raise DataFileError(f"{names[worst]}: {residual[worst]:.2f} of a square off the grid of the other "
                            "labelled points of its plane (wrong world coordinates?)")
    # the colour parity and contrast from the labels themselves: H fits them to a tenth of a square
    quadrants, dark = zip(*(_squares(H, node, 0.0, 0, _QUADRANTS) for node in grid))
    levels = np.median(_sample(image, np.array(quadrants)).reshape(len(grid), 4, -1), axis=2)
    diffs = [lv[~d].mean() - lv[d].mean() for lv, d in zip(levels, dark)]  # light - dark if the parity is 0
    parity, contrast = int(np.median(diffs) < 0), float(np.median(np.abs(diffs)))
    seeds = {}
    for node, px, name in zip(grid, pixels, names):
        seeds[node] = _grid_corner(gray, image, H, node, parity, contrast, _EVERYWHERE, px, MAX_LABEL_OFFSET)
        if seeds[node] is None:
            raise DataFileError(f"{name}: no checkerboard saddle of the expected colours within "
                                f"{MAX_LABEL_OFFSET:g} px of the label (wrong world coordinates?)")
    return seeds, parity, contrast


def _grow_plane(gray, image, seeds: dict, parity: int, contrast: float, window) -> dict:
    """Grow the grid of one plane outward from its seeds (nodes with ``a >= 1``, off the fold).

    Each wave tries every unfound node next to a found one, best supported first (a fixed
    order: deterministic); a rejected node is retried once more of its neighbours are found.
    """
    found, support_when_rejected, progress = dict(seeds), {}, True
    while progress:
        progress = False
        frontier = {(a + da, b + db) for a, b in found for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1))}
        support = {n: sum((n[0] + i, n[1] + j) in found for i in range(-2, 3) for j in range(-2, 3))
                   for n in frontier if n not in found and n[0] >= 1}
        for node in sorted(support, key=lambda n: (-support[n], n)):
            if support_when_rejected.get(node, -1) >= support[node]:
                continue
            H = _local_homography(found, node)
            corner = None if H is None else _grid_corner(gray, image, H, node, parity, contrast, window)
            if corner is None:
                support_when_rejected[node] = support[node]
                continue
            found[node], progress = corner, True
    return found


def _fold_corners(gray, image, planes: dict, window) -> dict:
    """Fold corners ``(0, b)`` agreeing with both planes: b -> pixel (planes: name -> grid, parity, contrast)."""
    (found_z, parity_z, contrast), (found_x, parity_x, _) = planes["Z=0"], planes["X=0"]
    out = {}
    for b in sorted({b for a, b in found_z if a == 1} & {b for a, b in found_x if a == 1}):
        node = (0, b)
        Hz, Hx = _local_homography(found_z, node), _local_homography(found_x, node)
        if Hz is None or Hx is None:
            continue
        (pz, sz), (px, sx) = _predict(Hz, node), _predict(Hx, node)
        corner = _refine(gray, 0.5 * (pz + px), min(sz, sx), window)
        if corner is None or np.linalg.norm([corner - pz, corner - px], axis=1).max() > (
                MAX_FOLD_DISAGREEMENT * min(sz, sx)):
            continue
        # the half of each plane's saddle on its side of the fold; edges to both planes' neighbours
        qz, dz = _squares(Hz, node, corner - pz, parity_z, ((1, 1), (1, -1)))
        qx, dx = _squares(Hx, node, corner - px, parity_x, ((1, 1), (1, -1)))
        nz, nx = _neighbours(Hz, node) + corner - pz, _neighbours(Hx, node) + corner - px
        edges = np.array([nz[0], 0.5 * (nz[1] + nx[1]), nx[0], 0.5 * (nz[3] + nx[3])])
        if _is_saddle(image, corner, np.concatenate([qz, qx]), np.concatenate([dz, dx]), edges, contrast):
            out[b] = corner
    return out


def _image_corners(image_path, world, labelled, square, window) -> dict:
    """Accepted corners of one image, ``(X, Y, Z)`` -> OpenCV pixel (a plane needs 4 labels in the window)."""
    gray = read_image(image_path)
    # sigma 1.5 px for the colour and edge tests: JPEG noise and one-pixel specks must not flip them
    image = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 1.5)
    pixels, planes, corners = labelled - PIXEL_ORIGIN, {}, {}
    for plane, (ia, ib, zero_axis) in PLANES.items():
        rows = np.flatnonzero((world[:, zero_axis] == 0) & [_inside(p, gray.shape, window) for p in pixels])
        if len(rows) < 4:
            continue
        grid = [(round(world[i, ia] / square), round(world[i, ib] / square)) for i in rows]
        names = [f"{image_path}: labelled point {world[i].tolist()} (row {i + 2})" for i in rows]
        seeds, parity, contrast = _anchor_plane(gray, image, grid, pixels[rows], names)
        planes[plane] = (_grow_plane(gray, image, seeds, parity, contrast, window), parity, contrast)
        to_world = np.zeros((2, 3))
        to_world[0, ia] = to_world[1, ib] = square
        corners.update({tuple((np.array(n) @ to_world + 0.0).tolist()): px for n, px in planes[plane][0].items()
                        if _inside(px, gray.shape, window)})  # a seed may be refined to just outside the crop
    if len(planes) == 2:  # a fold corner belongs to both planes: one entry
        fold = _fold_corners(gray, image, planes, window)
        corners.update({(0.0, float(b * square), 0.0): px for b, px in fold.items()})
    return corners


def _as_window(crop) -> tuple[float, float, float, float]:
    """The crop ``(u0, v0, u1, v1)`` (labelled-pixel convention) in OpenCV pixels; None = everything."""
    if crop is None:
        return _EVERYWHERE
    try:
        u0, v0, u1, v1 = (float(c) for c in crop)
    except (TypeError, ValueError):
        raise InputError(f"crop: expected (u0, v0, u1, v1) in pixels, got {crop!r}") from None
    if not (u0 < u1 and v0 < v1):
        raise InputError(f"crop: expected u0 < u1 and v0 < v1, got {crop!r}")
    return (u0 - PIXEL_ORIGIN, v0 - PIXEL_ORIGIN, u1 - PIXEL_ORIGIN, v1 - PIXEL_ORIGIN)


def extract_corners(left_image_path, right_image_path, labelled_csv_path, *, square: float = 20.0,
                    crop=None) -> np.ndarray:
    """Every checkerboard corner found in both images of the stereo pair.

    Parameters
    ----------
    left_image_path, right_image_path, labelled_csv_path : path-like
        The two images; the hand-labelled anchors (see :func:`read_labelled_points`).
    square : float
        Side of a checkerboard square in world units.
    crop : (u0, v0, u1, v1), optional
        Restrict the extraction to this pixel window (for a fast run); a corner is
        kept if it lies inside it in both images.

    Returns
    -------
    ndarray, shape (N, 7)
        Rows ``X, Y, Z, uL, vL, uR, vR`` (pixels in the labelled file's convention),
        each world point once, sorted by plane (``Z = 0`` with the fold first, then
        ``X = 0``) and world coordinates.

    Raises
    ------
    DataFileError
        A file is missing, unreadable or malformed, or a label is not at a checkerboard corner.
    InputError
        ``square`` or ``crop`` is malformed, or no plane has four labelled points inside the crop.
    """
    if not (np.isfinite(square) and square > 0):
        raise InputError(f"square: expected a positive size, got {square!r}")
    window = _as_window(crop)
    world, left, right = read_labelled_points(labelled_csv_path, square)
    found = [_image_corners(path, world, px, square, window)
             for path, px in ((left_image_path, left), (right_image_path, right))]
    if not (found[0] and found[1]):
        raise InputError(f"crop {crop!r}: no plane has four labelled points inside it in both images")
    common = sorted(set(found[0]) & set(found[1]), key=lambda w: (w[2] != 0, w))
    rows = [[*w, *(found[0][w] + PIXEL_ORIGIN), *(found[1][w] + PIXEL_ORIGIN)] for w in common]
    return np.array(rows, dtype=float).reshape(-1, len(CORNER_COLUMNS))


def write_corners_csv(path, rows: np.ndarray, *, decimals: int = 4) -> None:
    """Write corner rows ``(N, 7)`` as CSV with a header and fixed decimals (stable bytes)."""
    rows = as_points(rows, "rows", len(CORNER_COLUMNS), min_count=0)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(CORNER_COLUMNS)
        # round() + 0.0 turns -0.00001 into 0.0: a value is never printed "-0.0000"
        writer.writerows([f"{round(v, decimals) + 0.0:.{decimals}f}" for v in row] for row in rows)
