"""Calibration point sets: world points and their pixels in one or more cameras."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .validation import as_points

__all__ = ["MultiViewPoints", "default_camera_names", "MAX_CAMERAS"]

#: Most cameras a point set (and so a calibration, written or read back) may have: one bound for the
#: CSV reader, :class:`MultiViewPoints` and :func:`stereocal.saved.read_calibration`.
MAX_CAMERAS = 64


def default_camera_names(n_cameras: int) -> tuple[str, ...]:
    """``("",)`` for one camera, ``("L", "R")`` for a stereo pair, ``("1", ..., "N")`` otherwise.

    The names are the suffixes of the CSV columns ``u<name>, v<name>``.
    """
    if n_cameras == 1:
        return ("",)
    if n_cameras == 2:
        return ("L", "R")
    return tuple(str(i + 1) for i in range(n_cameras))


def _as_pixels(values, name: str, n: int) -> np.ndarray:
    """Pixels ``(n, 2)`` where a row of two NaN means "not seen"; half a pair or inf is refused."""
    arr = np.asarray(values, dtype=float) if not isinstance(values, np.ndarray) else values.astype(float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{name}: expected an array of shape (N, 2), got shape {arr.shape}")
    if len(arr) != n:
        raise InputError(f"point arrays must have the same number of rows: world has {n}, {name} has {len(arr)}")
    nan = np.isnan(arr)
    half = nan.any(axis=1) & ~nan.all(axis=1)
    if half.any():
        raise InputError(f"{name}: row {int(np.flatnonzero(half)[0])} has one pixel coordinate but not the other")
    if np.isinf(arr).any():
        raise InputError(f"{name}: row {int(np.flatnonzero(np.isinf(arr).any(axis=1))[0])} has an infinite value")
    return arr


@dataclass(frozen=True, eq=False, init=False)
class MultiViewPoints:
    """N world points ``(X, Y, Z)`` and their pixels ``(u, v)`` in each of C cameras.

    ``MultiViewPoints(world, uv_1, ..., uv_C)``. A camera that does not see a
    point has NaN in both of its pixel coordinates for that row; each camera is
    calibrated on the points it sees. A stereo pair is ``C = 2`` (``left``,
    ``right``). Validated on construction: shapes ``(N, 3)`` and ``(N, 2)``,
    finite world coordinates, pixel pairs either complete or empty.

    Attributes
    ----------
    world : ndarray, shape (N, 3)
    pixels : tuple of ndarray, shape (N, 2) each
    names : tuple of str
        Camera names, the suffixes of the CSV columns (:func:`default_camera_names`).
    rows : ndarray of int, shape (N,)
        Where each point came from, for messages: the line of its CSV file where its
        record starts (:func:`~stereocal.io.read_points_csv`); by default the line it
        would have in a file written by :func:`~stereocal.io.write_points_csv` (a
        header, then one line per point: ``2 ... N + 1``).
    """

    world: np.ndarray
    pixels: tuple
    names: tuple
    rows: np.ndarray

    def __init__(self, world, *pixels, names=None, rows=None) -> None:
        world = as_points(world, "world", 3)
        if not pixels:
            raise InputError("pixels: at least one camera's pixels are needed")
        if len(pixels) > MAX_CAMERAS:
            raise InputError(f"pixels: {len(pixels)} cameras; at most {MAX_CAMERAS} are supported")
        names = default_camera_names(len(pixels)) if names is None else tuple(str(n) for n in names)
        if len(names) != len(pixels) or len(set(names)) != len(names):
            raise InputError(f"names: expected {len(pixels)} distinct camera names, got {names!r}")
        label = ("left", "right") if len(pixels) == 2 else tuple(f"camera {n or 1}" for n in names)
        pix = tuple(_as_pixels(p, label[c], len(world)) for c, p in enumerate(pixels))
        rows = np.arange(2, len(world) + 2) if rows is None else np.asarray(rows, dtype=int)
        if rows.shape != (len(world),):
            raise InputError(f"rows: expected one row number per point ({len(world)}), got shape {rows.shape}")
        object.__setattr__(self, "world", world)
        object.__setattr__(self, "pixels", pix)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "rows", rows)

    def __len__(self) -> int:
        return len(self.world)

    @property
    def n_cameras(self) -> int:
        return len(self.pixels)

    @property
    def left(self) -> np.ndarray:
        """Pixels of the first camera."""
        return self.pixels[0]

    @property
    def right(self) -> np.ndarray:
        """Pixels of the second camera."""
        if self.n_cameras < 2:
            raise InputError("right: this point set has a single camera")
        return self.pixels[1]

    @property
    def seen(self) -> np.ndarray:
        """``(C, N)`` booleans: which camera sees which point."""
        return np.array([~np.isnan(p[:, 0]) for p in self.pixels])

    @property
    def complete(self) -> bool:
        """True if every camera sees every point."""
        return bool(self.seen.all())

    def view(self, camera: int) -> tuple[np.ndarray, np.ndarray]:
        """``(world, pixels)`` of the points camera ``camera`` (0-based) sees."""
        mask = ~np.isnan(self.pixels[camera][:, 0])
        return self.world[mask], self.pixels[camera][mask]

    def subset(self, index) -> "MultiViewPoints":
        """The points selected by an index array or boolean mask."""
        index = np.asarray(index)
        return MultiViewPoints(self.world[index], *(p[index] for p in self.pixels), names=self.names,
                               rows=self.rows[index])

    def with_world(self, world) -> "MultiViewPoints":
        """The same pixels with other world coordinates (e.g. the world frame moved or rescaled)."""
        return MultiViewPoints(world, *self.pixels, names=self.names, rows=self.rows)

    def in_project_convention(self, pixel_centre: float) -> "MultiViewPoints":
        """The same points read from files that put the centre of the top-left pixel at
        ``(pixel_centre, pixel_centre)``, in the project's convention (that centre at (0, 0))."""
        if pixel_centre == 0:
            return self
        return MultiViewPoints(self.world, *[uv - pixel_centre for uv in self.pixels], names=self.names,
                               rows=self.rows)

    def cameras(self, indices) -> "MultiViewPoints":
        """The same points seen by a subset of the cameras (0-based indices), in that order."""
        indices = [int(i) for i in indices]
        return MultiViewPoints(self.world, *(self.pixels[i] for i in indices),
                               names=tuple(self.names[i] for i in indices), rows=self.rows)

    def row_of(self, camera: int, k: int) -> int:
        """The row (:attr:`rows`) of the ``k``-th point that camera ``camera`` sees (0-based)."""
        return int(self.rows[np.flatnonzero(~np.isnan(self.pixels[camera][:, 0]))[k]])

    def columns(self) -> list[str]:
        """CSV column names: ``X, Y, Z, u<name>, v<name>, ...``."""
        return ["X", "Y", "Z"] + [f"{a}{n}" for n in self.names for a in "uv"]

    def as_array(self) -> np.ndarray:
        """Columns :meth:`columns` (NaN where a camera does not see a point)."""
        return np.column_stack([self.world, *self.pixels])
