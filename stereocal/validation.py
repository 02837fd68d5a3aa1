"""Input checks done once, at the public boundary of the package."""

from __future__ import annotations

import numpy as np

from .errors import DegenerateConfigurationError, InputError
from .numeric import median_last_axis, singular_values

__all__ = ["as_points", "as_matrix", "as_rotation", "as_image_size", "as_image_sizes", "check_same_length",
           "check_duplicates", "check_not_coplanar", "check_image_spread", "DuplicatePointsError", "as_world_box",
           "MAX_IMAGE_SIDE", "check_numbers", "number", "check_hull"]


def as_points(values, name: str, dim: int, *, min_count: int = 1) -> np.ndarray:
    """Return ``values`` as a float array of shape ``(N, dim)`` or raise :class:`InputError`.

    Parameters
    ----------
    values : array_like
        The points, one per row.
    name : str
        Argument name used in error messages.
    dim : int
        Required number of columns (2 for image points, 3 for world points).
    min_count : int
        Smallest acceptable number of rows.
    """
    if isinstance(values, list):
        check_numbers(values, name)
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if arr.ndim == 1 and arr.shape[0] == dim:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise InputError(f"{name}: expected an array of shape (N, {dim}), got shape {arr.shape}")
    if arr.shape[0] < min_count:
        raise DegenerateConfigurationError(
            f"{name}: needs at least {min_count} points, got {arr.shape[0]}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise InputError(
            f"{name}: {int(bad.any(axis=1).sum())} row(s) contain NaN or infinite values "
            f"(first at row {row}, column {col})"
        )
    return arr


def check_numbers(values, name: str) -> None:
    """Refuse, in nested lists (read from JSON), a leaf that is not a number: NumPy would read
    ``true`` as 1 and ``"1.5"`` as 1.5. Arrays pass unchanged."""
    if isinstance(values, np.ndarray):
        return
    stack = [values]
    while stack:
        item = stack.pop()
        if isinstance(item, (list, tuple)):
            stack.extend(item)
        elif isinstance(item, np.ndarray):
            if item.dtype.kind not in "iuf":
                raise InputError(f"{name}: expected numbers, got an array of {item.dtype}")
        elif isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float, np.number)):
            raise InputError(f"{name}: expected numbers, got {item!r:.40}")


def number(value, name: str) -> float:
    """A finite number (not a boolean, not a string) as a float, or :class:`InputError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise InputError(f"{name}: expected a number, got {value!r:.40}")
    try:
        value = float(value)
    except OverflowError:
        raise InputError(f"{name}: expected a finite number, got an integer of {len(str(value))} digits") from None
    if not np.isfinite(value):
        raise InputError(f"{name}: expected a finite number, got {value!r}")
    return value


def as_matrix(values, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``values`` as a finite float array of exactly ``shape`` (numbers only: see :func:`check_numbers`)."""
    check_numbers(values, name)
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if arr.shape != tuple(shape):
        raise InputError(f"{name}: expected shape {tuple(shape)}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name}: contains NaN or infinite values")
    return arr


def check_same_length(**arrays: np.ndarray) -> int:
    """Raise :class:`InputError` unless all arrays have the same number of rows."""
    lengths = {name: len(a) for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {v}" for k, v in lengths.items())
        raise InputError(f"point arrays must have the same number of rows: {desc}")
    return next(iter(lengths.values()))


#: Weights of the hash :func:`check_duplicates` sorts (irrational ratios, so that distinct rows of
#: integers rarely share one; a shared one only costs the exact test).
_HASH_WEIGHTS = np.array([1.0, np.sqrt(2.0) * 1e3, np.sqrt(3.0) * 1e6, np.sqrt(5.0) * 1e9])


def check_duplicates(points: np.ndarray, name: str, *, rel_tol: float = 1e-9) -> None:
    """Raise if two rows of ``points`` coincide (to ``rel_tol`` of the point spread)."""
    # A robust scale (median absolute deviation): one far outlier must not make
    # every other point look like a duplicate of its neighbours.
    by_column = np.ascontiguousarray(points.T)  # medians along contiguous rows
    scale = float(median_last_axis(np.abs(by_column - median_last_axis(by_column)[:, None])).max())
    scale = scale or float(np.ptp(points, axis=0).max()) or 1.0
    keys = np.round(points / (scale * rel_tol))
    # Equal rows have equal hashes (element-wise products and sums, each exactly rounded
    # the same way in every row): if no two hashes are equal, no two rows are (the common
    # case, one sort of a vector); equal hashes are checked row by row below.
    hashes = keys[:, 0].copy()
    for j in range(1, keys.shape[1]):
        hashes += keys[:, j] * _HASH_WEIGHTS[j % len(_HASH_WEIGHTS)]
    hashes.sort()
    if not (hashes[1:] == hashes[:-1]).any():
        return
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    if (counts > 1).any():
        group = int(np.argmax(counts > 1))
        first, second = (int(i) for i in np.flatnonzero(inverse.ravel() == group)[:2])
        raise DuplicatePointsError(
            f"{name}: {int((counts - 1).sum())} duplicated point(s), e.g. rows {first} and {second} (0-based) = "
            f"{points[first].tolist()}; each calibration point must be distinct", (first, second))


class DuplicatePointsError(DegenerateConfigurationError):
    """Two calibration points coincide; ``pair`` holds their 0-based rows."""

    def __init__(self, message: str, pair: tuple[int, int]):
        super().__init__(message)
        self.pair = pair


def check_not_coplanar(world: np.ndarray, name: str, *, rel_tol: float = 1e-6) -> None:
    """Raise if the 3-D points are (nearly) coplanar or collinear.

    The ratio of the smallest to the largest singular value of the centred
    point cloud measures the flatness; below ``rel_tol`` the points do not
    constrain a general 3x4 projection matrix (paper, Section 2: "at least six
    non-coplanar points").
    """
    s = _centred_singular_values(world)
    if s[0] == 0 or s[-1] / s[0] < rel_tol:
        flat = 0.0 if s[0] == 0 else s[-1] / s[0]
        raise DegenerateConfigurationError(
            f"{name}: the points are coplanar or collinear (flatness "
            f"sigma_min/sigma_max = {flat:.2e} < {rel_tol:g}); a projection matrix needs "
            "non-coplanar 3-D points"
        )


def _centred_singular_values(points: np.ndarray) -> np.ndarray:
    """Singular values of the points minus their centroid."""
    return singular_values(points - np.ones(len(points)) @ points / len(points))


def as_rotation(values, name: str = "R") -> np.ndarray:
    """A 3x3 proper rotation (orthonormal, det +1, to 1e-9), or :class:`InputError`."""
    R = as_matrix(values, name, (3, 3))
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise InputError(f"{name}: must be a proper rotation matrix (orthonormal, det = +1)")
    return R


def as_world_box(values, name: str = "world_box") -> np.ndarray:
    """``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` as a ``(2, 3)`` array, positive extent on every axis."""
    box = as_matrix(values, name, (2, 3))
    if not (box[1] > box[0]).all():
        raise InputError(f"{name}: expected a minimum below the maximum on every axis, got {box.tolist()}")
    return box


#: Largest image side accepted (px): well beyond any sensor, a bound on what an argument allocates.
MAX_IMAGE_SIDE = 1_000_000


def as_image_size(image_size, name: str = "image_size") -> tuple[int, int]:
    """``(width, height)`` as two positive integers up to :data:`MAX_IMAGE_SIDE`, or :class:`InputError`."""
    try:
        w, h = (int(x) for x in image_size)
        ok = all(float(x) == int(x) for x in image_size)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name}: expected (width, height) in pixels, got {image_size!r}") from None
    if not ok or w <= 0 or h <= 0:
        raise InputError(f"{name}: expected two positive integers (width, height), got {image_size!r}")
    if max(w, h) > MAX_IMAGE_SIDE:
        raise InputError(f"{name}: {w} x {h} px is larger than any sensor (at most {MAX_IMAGE_SIDE} px a side)")
    return w, h


def as_image_sizes(image_size, n_cameras: int, name: str = "image_size") -> list:
    """One ``(width, height)`` per camera: from None (unknown, for every camera), one pair
    for every camera, or a sequence of ``n_cameras`` pairs."""
    if image_size is None:
        return [None] * n_cameras
    try:
        nested = len(image_size) > 0 and all(np.ndim(s) == 1 for s in image_size)
    except TypeError:
        raise InputError(f"{name}: expected (width, height) in pixels, got {image_size!r}") from None
    if not nested:
        return [as_image_size(image_size, name)] * n_cameras
    if len(image_size) != n_cameras:
        raise InputError(f"{name}: {len(image_size)} image sizes for {n_cameras} cameras; give one (W, H) "
                         "for all or one per camera")
    return [as_image_size(s, f"{name}[{c}]") for c, s in enumerate(image_size)]


def check_image_spread(image: np.ndarray, name: str, *, rel_tol: float = 1e-9) -> None:
    """Raise if the pixels are all identical or collinear: they cannot determine a camera."""
    s = _centred_singular_values(image)
    identical = s[0] <= 1e-12 * max(float(np.abs(image).max()), 1e-300) * np.sqrt(len(image))
    if identical or s[-1] / s[0] < rel_tol:
        what = "all identical" if identical else "collinear"
        raise DegenerateConfigurationError(f"{name}: the pixels are {what}; the points must spread over the image")


def check_hull(hull: np.ndarray) -> np.ndarray:
    """``hull`` if it is a convex polygon traversed once counter-clockwise (as the paper's method saves the calibrated region), else
    :class:`InputError`: :meth:`~stereocal.correction.PaperCamera.outside` trusts it (a clockwise, self-intersecting or flat
    polygon would call every pixel inside, or outside). Each turn must be to the left (up to the
    round-off of the 12 digits a calibration is saved with), the turns must add up to one revolution,
    and the area must be positive."""
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    scale = float(np.abs(hull).max()) or 1.0
    if not (lengths > 1e-9 * scale).all():
        raise InputError("hull: two consecutive vertices coincide: a degenerate polygon")
    nxt = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    area = 0.5 * float(np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1]))
    turns = np.arctan2(cross, (edges * nxt).sum(axis=1))
    if not area > 1e-12 * scale**2:
        raise InputError("hull: the polygon is clockwise or has no area; expected the counter-clockwise vertices "
                         "of the calibrated region's convex hull")
    if (cross < -1e-9 * scale * lengths * np.roll(lengths, -1)).any() or abs(turns.sum() - 2 * np.pi) > 1e-6:
        raise InputError("hull: the polygon is not convex (it turns right, or crosses itself); expected the "
                         "counter-clockwise vertices of the calibrated region's convex hull")
    return hull
