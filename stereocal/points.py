"""Stereo point sets: world points and their pixels in both cameras."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .validation import as_points, check_same_length

__all__ = ["StereoPoints"]


@dataclass(frozen=True, eq=False)
class StereoPoints:
    """N world points ``(X, Y, Z)`` and their pixels ``(uL, vL)``, ``(uR, vR)``.

    Validated on construction: shapes ``(N, 3)``, ``(N, 2)``, ``(N, 2)``, finite values.
    """

    world: np.ndarray
    left: np.ndarray
    right: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "world", as_points(self.world, "world", 3))
        object.__setattr__(self, "left", as_points(self.left, "left", 2))
        object.__setattr__(self, "right", as_points(self.right, "right", 2))
        check_same_length(world=self.world, left=self.left, right=self.right)

    def __len__(self) -> int:
        return len(self.world)

    def subset(self, index) -> "StereoPoints":
        """The points selected by an index array or boolean mask."""
        index = np.asarray(index)
        return StereoPoints(self.world[index], self.left[index], self.right[index])

    def as_array(self) -> np.ndarray:
        """Columns ``X, Y, Z, uL, vL, uR, vR``."""
        return np.column_stack([self.world, self.left, self.right])
