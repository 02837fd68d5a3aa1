"""Small numerical helpers shared by the modules of the package."""

from __future__ import annotations

import numpy as np

__all__ = ["median_last_axis"]


def median_last_axis(a) -> np.ndarray:
    """``np.median(a, axis=-1)``, the same values, by a sort of each row.

    For the short rows of this package (a few to a few thousand values, many
    rows at once) the sort is several times cheaper than the selection
    ``np.median`` runs for an even count (two partitions). NaN sorts last, so a
    row with NaN does not give NaN as ``np.median`` would: callers pass finite values.
    """
    s = np.sort(a, axis=-1)
    n = s.shape[-1]
    if n == 0:
        return np.full(s.shape[:-1], np.nan)
    k = n // 2
    return s[..., k] if n % 2 else (s[..., k - 1] + s[..., k]) / 2.0
