"""Write the target and anchor files of ``stereocal points`` for the study's two image data sets.

Usage: .venv/bin/python tools/target_files.py

- data/real/myptv_example/target.csv: MyPTV's world points (points.csv), ids 1..433 in its row order;
  anchors.csv: 8 per camera from MyPTV's own pixels, spread out: per depth level Z = 0, -6, -12
  (4, 2, 2 anchors), the first farthest from the level's mean pixel and each next farthest from
  those chosen (farthest-point sampling); pixels as MyPTV's (centre of the top-left pixel at (0, 0)).
- data/real/bailus_shoot1/target.csv: the folded checkerboard's grid, 20 mm squares, planes Z = 0
  (X = 0..180) and X = 0 (Z = 20..180), Y = -180..80; anchors.csv: the 26 hand labels of points.csv
  in both cameras, in their convention (centre of the top-left pixel at (0.5, 0.5):
  ``--anchor-convention 0.5``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from stereocal.io import read_points_csv, write_columns_csv  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent / "data" / "real"
LEVEL_ANCHORS = ((0.0, 4), (-6.0, 2), (-12.0, 2))


def spread_anchors(pixels: np.ndarray, world: np.ndarray, levels=LEVEL_ANCHORS) -> np.ndarray:
    """Rows of ``pixels`` to use as anchors: farthest-point sampling within each depth level."""
    out = []
    for z, n in levels:
        rows = np.flatnonzero(np.isfinite(pixels[:, 0]) & (world[:, 2] == z))
        d = np.linalg.norm(pixels[rows] - pixels[rows].mean(axis=0), axis=1)
        for _ in range(n):
            k = int(np.argmax(d))
            out.append(int(rows[k]))
            d = np.minimum(d, np.linalg.norm(pixels[rows] - pixels[rows[k]], axis=1))
    return np.array(out)


def bailus_id(w) -> str:
    return f"X{w[0]:g}_Y{w[1]:g}_Z{w[2]:g}"


def main() -> int:
    pts = read_points_csv(ROOT / "myptv_example" / "points.csv")
    ids = [str(k + 1) for k in range(len(pts))]
    write_columns_csv(ROOT / "myptv_example" / "target.csv", {"id": ids, "X": pts.world[:, 0], "Y": pts.world[:, 1],
                                                               "Z": pts.world[:, 2]}, decimals=2)
    rows = [(ids[r], str(c + 1), *pts.pixels[c][r]) for c in range(pts.n_cameras)
            for r in spread_anchors(pts.pixels[c], pts.world)]
    write_columns_csv(ROOT / "myptv_example" / "anchors.csv", {
        "id": [r[0] for r in rows], "camera": [r[1] for r in rows], "u": np.array([r[2] for r in rows]),
        "v": np.array([r[3] for r in rows])}, decimals=2)
    grid = [(x, y, 0.0) for x in range(0, 200, 20) for y in range(-180, 100, 20)]
    grid += [(0.0, y, z) for z in range(20, 200, 20) for y in range(-180, 100, 20)]
    grid = np.array(grid, dtype=float)
    write_columns_csv(ROOT / "bailus_shoot1" / "target.csv", {"id": [bailus_id(w) for w in grid], "X": grid[:, 0],
                                                               "Y": grid[:, 1], "Z": grid[:, 2]}, decimals=0)
    lab = read_points_csv(ROOT / "bailus_shoot1" / "points.csv")
    rows = [(bailus_id(w), str(c + 1), *lab.pixels[c][k]) for c in range(2) for k, w in enumerate(lab.world)]
    write_columns_csv(ROOT / "bailus_shoot1" / "anchors.csv", {
        "id": [r[0] for r in rows], "camera": [r[1] for r in rows], "u": np.array([r[2] for r in rows]),
        "v": np.array([r[3] for r in rows])}, decimals=1)
    print("wrote target.csv and anchors.csv in", ROOT / "myptv_example", "and", ROOT / "bailus_shoot1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
