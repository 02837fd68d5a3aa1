"""Extract every checkerboard corner of the bailus shoot1 stereo pair into corners.csv.

Usage: .venv/bin/python tools/extract_corners.py

Reads data/real/bailus_shoot1/{left,right}.jpg and the hand-labelled points.csv,
writes data/real/bailus_shoot1/corners.csv (columns X,Y,Z,uL,vL,uR,vR, 4 decimals:
a rerun gives the same bytes) and prints the corners per plane, the agreement of
the labelled points with their extracted corners, the epipolar distances of a
fundamental matrix fitted to all correspondences (a pinhole model: a few px come
from the lens distortion, a misassigned corner would be ~100 px off) and the wall
time. Exits with status 1 and a one-line message on failure.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

from stereocal.corners import extract_corners, read_labelled_points, write_corners_csv
from stereocal.errors import StereocalError

FOLDER = Path(__file__).resolve().parent.parent / "data" / "real" / "bailus_shoot1"


def labelled_agreement(rows: np.ndarray, labelled_csv: Path) -> dict[str, np.ndarray]:
    """Pixel distance from each labelled point to its extracted corner, per image (NaN if missing)."""
    world, left, right = read_labelled_points(labelled_csv)
    index = {tuple(w): i for i, w in enumerate(rows[:, :3].tolist())}
    at = np.array([index.get(tuple(w), -1) for w in world.tolist()])
    out = {}
    for name, labels, cols in (("left", left, [3, 4]), ("right", right, [5, 6])):
        d = np.linalg.norm(rows[at][:, cols] - labels, axis=1)
        out[name] = np.where(at >= 0, d, np.nan)
    return out


def epipolar_distances(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Larger of the two point-to-epipolar-line distances (px) under an 8-point fundamental matrix."""
    F, _ = cv2.findFundamentalMat(left, right, cv2.FM_8POINT)
    hl, hr = np.column_stack([left, np.ones(len(left))]), np.column_stack([right, np.ones(len(right))])
    lines_r, lines_l = hl @ F.T, hr @ F  # epipolar lines in the right and in the left image
    d_r = np.abs((lines_r * hr).sum(axis=1)) / np.hypot(lines_r[:, 0], lines_r[:, 1])
    d_l = np.abs((lines_l * hl).sum(axis=1)) / np.hypot(lines_l[:, 0], lines_l[:, 1])
    return np.maximum(d_l, d_r)


def main() -> int:
    start = time.perf_counter()
    try:
        rows = extract_corners(FOLDER / "left.jpg", FOLDER / "right.jpg", FOLDER / "points.csv")
        write_corners_csv(FOLDER / "corners.csv", rows)
        agreement = labelled_agreement(rows, FOLDER / "points.csv")
    except (StereocalError, OSError) as exc:
        print(f"extract_corners: {exc}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - start
    fold = (rows[:, 0] == 0) & (rows[:, 2] == 0)
    print(f"{FOLDER / 'corners.csv'}: {len(rows)} corners: {int((rows[:, 2] == 0).sum() - fold.sum())} on Z = 0, "
          f"{int((rows[:, 0] == 0).sum() - fold.sum())} on X = 0, {int(fold.sum())} on the fold")
    for name, d in agreement.items():
        missing = int(np.isnan(d).sum())
        print(f"labelled points vs corners, {name} image: max {np.nanmax(d):.2f} px, mean {np.nanmean(d):.2f} px"
              + (f", {missing} labelled point(s) NOT extracted" if missing else ""))
    epi = epipolar_distances(rows[:, 3:5], rows[:, 5:7])
    print(f"epipolar distance (8-point F): median {np.median(epi):.2f} px, 95th percentile "
          f"{np.percentile(epi, 95):.2f} px, max {epi.max():.2f} px")
    print(f"wall time: {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
