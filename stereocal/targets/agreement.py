"""How far labelled points lie from an independent measurement of the same points (per camera)."""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["agreement_table"]


def agreement_table(found, reference, *, shift: float = 0.0, mirror_width: int | None = None) -> pd.DataFrame:
    """Per camera: how many of ``reference``'s points ``found`` has, their pixel distances and wrong ids.

    Parameters
    ----------
    found, reference : MultiViewPoints
        The same world points, row for row (``found`` may have more rows: only ``reference``'s
        world points are looked up, by their coordinates).
    shift : float
        Added to ``found``'s pixels first (0.5: into the convention of the bailus files).
    mirror_width : int, optional
        ``reference`` mirrored left-right in an image this wide (``u -> W - 1 - u``).

    Returns
    -------
    DataFrame
        One row per camera: reference points, found (count and %), median and max distance (px),
        how many over 1 px, and wrong ids: found pixels nearer another reference point than their own.
    """
    index = {tuple(w): k for k, w in enumerate(np.asarray(found.world).tolist())}
    at = np.array([index.get(tuple(w), -1) for w in np.asarray(reference.world).tolist()])
    rows = []
    for c in range(reference.n_cameras):
        ref = reference.pixels[c].copy()
        if mirror_width is not None:
            ref[:, 0] = mirror_width - 1 - ref[:, 0]
        got = np.where((at >= 0)[:, None], found.pixels[c][np.maximum(at, 0)] + shift, np.nan)
        seen = np.isfinite(ref[:, 0])
        both = seen & np.isfinite(got[:, 0])
        d = np.linalg.norm(got[both] - ref[both], axis=1)
        nearest = np.argmin(np.linalg.norm(got[both][:, None] - ref[seen][None], axis=2), axis=1)
        rows.append({"camera": reference.names[c] or str(c + 1), "reference points": int(seen.sum()),
                     "found": int(both.sum()), "found %": 100.0 * both.sum() / max(seen.sum(), 1),
                     "median (px)": float(np.median(d)) if len(d) else np.nan,
                     "max (px)": float(d.max()) if len(d) else np.nan, "over 1 px": int((d > 1).sum()),
                     "wrong id": int((np.flatnonzero(seen)[nearest] != np.flatnonzero(both)).sum())})
    return pd.DataFrame(rows).set_index("camera")
