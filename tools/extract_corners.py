"""Extract every checkerboard corner of the bailus shoot1 stereo pair with ``stereocal points``.

Usage: .venv/bin/python tools/extract_corners.py [--write]

Runs ``python -m stereocal points --kind corners`` on data/real/bailus_shoot1/{left,right}.jpg
with the folded board's grid (target.csv) and the 26 hand labels as anchors (anchors.csv, the
labels' convention: ``--anchor-convention 0.5``; ``--anchor-tolerance 25``: the DLT leaves the
strong lens in the anchors' leave-one-out residuals, up to 19 px, where a wrong id is ~100 px),
keeps the corners found in both images, puts them back in corners.csv's convention (the centre of
the top-left pixel at (0.5, 0.5)) and compares them with the committed corners.csv (written by
the folded-board extractor ``stereocal.corners.extract_corners``). It prints the corners per plane,
the agreement of the labelled points with their extracted corners, the epipolar distances of a
fundamental matrix fitted to all correspondences (a pinhole model: a few px come from the lens
distortion, a misassigned corner would be ~100 px off) and the wall time. With ``--write`` it
rewrites corners.csv (columns X,Y,Z,uL,vL,uR,vR, 4 decimals, sorted as before). Exits with status 1
and a one-line message on failure.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from stereocal.cli import main as stereocal_main
from stereocal.corners import PIXEL_ORIGIN, read_labelled_points, write_corners_csv
from stereocal.errors import StereocalError
from stereocal.io import read_points_csv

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


def command_corners() -> np.ndarray:
    """``stereocal points --kind corners`` on the pair: rows X,Y,Z,uL,vL,uR,vR seen in both, corners.csv's order
    and convention."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "points.csv"
        code = stereocal_main(["points", "--kind", "corners", "--anchor-convention", "0.5", "--anchor-tolerance", "25",
                               "--target", str(FOLDER / "target.csv"), "--anchors", str(FOLDER / "anchors.csv"),
                               str(FOLDER / "left.jpg"), str(FOLDER / "right.jpg"), "--out", str(out)])
        if code != 0:
            raise StereocalError(f"stereocal points failed (exit {code})")
        pts = read_points_csv(out)
    both = np.isfinite(pts.pixels[0][:, 0]) & np.isfinite(pts.pixels[1][:, 0])
    rows = np.column_stack([pts.world, pts.pixels[0] + PIXEL_ORIGIN, pts.pixels[1] + PIXEL_ORIGIN])[both]
    order = sorted(range(len(rows)), key=lambda k: (rows[k, 2] != 0, tuple(rows[k, :3])))
    return rows[order]


def compare_with_committed(rows: np.ndarray) -> str:
    """How the rows differ from the committed corners.csv: corners in common, their largest shift, the others."""
    old = read_points_csv(FOLDER / "corners.csv")
    index = {tuple(w): k for k, w in enumerate(rows[:, :3].tolist())}
    common = [(k, index[tuple(w)]) for k, w in enumerate(old.world.tolist()) if tuple(w) in index]
    shift = max(np.abs(np.column_stack(old.pixels)[a] - rows[b, 3:]).max() for a, b in common)
    gone = sorted(set(map(tuple, old.world.tolist())) - set(index))
    new = sorted(set(index) - set(map(tuple, old.world.tolist())))
    return (f"against the committed corners.csv ({len(old)} corners): {len(common)} in common, largest pixel "
            f"difference {shift:.4f} px; not found now: {gone or 'none'}; new: {new or 'none'}")


def main() -> int:
    start = time.perf_counter()
    try:
        rows = command_corners()
        comparison = compare_with_committed(rows)
        if "--write" in sys.argv[1:]:
            write_corners_csv(FOLDER / "corners.csv", rows)
        agreement = labelled_agreement(rows, FOLDER / "points.csv")
    except (StereocalError, OSError) as exc:
        print(f"extract_corners: {exc}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - start
    fold = (rows[:, 0] == 0) & (rows[:, 2] == 0)
    print(f"{len(rows)} corners in both images: {int((rows[:, 2] == 0).sum() - fold.sum())} on Z = 0, "
          f"{int((rows[:, 0] == 0).sum() - fold.sum())} on X = 0, {int(fold.sum())} on the fold"
          + (f" (written to {FOLDER / 'corners.csv'})" if "--write" in sys.argv[1:] else ""))
    print(comparison)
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
