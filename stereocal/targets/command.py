"""``stereocal points``: images of a known target -> the calibration-points CSV ``calibrate`` reads.

One image per camera, in the order of the output's cameras (``--camera`` says otherwise), or
several per camera for a target moved to known depths (``--plane-offset`` per image, or one
target file per image): images with the same target file and offset show one *position*, and
each position's points are one block of rows. Detection (:mod:`.dots` or :mod:`.saddles`) and
labelling (:mod:`.labelling`) run per camera; every check on the input runs before any output is
written (:func:`stereocal.io.check_output_path`), and the CSV is written atomically.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFileError, StereocalError
from ..io import check_output_path, read_image, write_columns_csv
from .dots import detect_dots
from .files import PIXEL_CONVENTIONS, read_anchors_csv, read_target_csv
from .labelling import MAX_ANCHOR_RESIDUAL, label_camera
from .saddles import RING_FRACTION, corners_near, ring_contrast, smoothed

__all__ = ["add_points_arguments", "PointsRun", "run_points", "check_points_outputs", "write_points", "report_lines",
           "find_points", "points", "points_table"]


def add_points_arguments(p) -> None:
    """The arguments of ``stereocal points`` on an argparse parser."""
    p.add_argument("images", nargs="+", metavar="IMAGE", help="one image per camera (or several, see --camera)")
    p.add_argument("--target", nargs="+", required=True, metavar="TARGET.csv",
                   help="the target's points, columns id,X,Y,Z: one file, or one per image")
    p.add_argument("--anchors", required=True, metavar="ANCHORS.csv",
                   help="hand-located points, columns id,camera,u,v (and image, with several images per camera); "
                        "at least 8 per image")
    p.add_argument("--out", required=True, metavar="POINTS.csv", help="output: id,X,Y,Z,u1,v1,...")
    p.add_argument("--kind", choices=("dots", "corners"), default="dots",
                   help="dots (default; bright or dark blobs) or checkerboard corners")
    p.add_argument("--polarity", choices=("auto", "bright", "dark"), default="auto",
                   help="dots brighter or darker than the target (default: from the anchors)")
    p.add_argument("--camera", nargs="+", type=int, metavar="N",
                   help="the camera number of each image (default 1, 2, ... in order)")
    p.add_argument("--plane-offset", nargs="+", type=float, metavar="DZ",
                   help="per image: the target moved by DZ along Z (a plate on a stage)")
    p.add_argument("--anchor-convention", choices=tuple(PIXEL_CONVENTIONS), default="0",
                   help="where the anchors put the centre of the top-left pixel: 0 (default, OpenCV's and this "
                        "project's) or 0.5")
    p.add_argument("--anchor-tolerance", type=float, default=MAX_ANCHOR_RESIDUAL, metavar="PX",
                   help=f"largest leave-one-out DLT residual of an anchor (default {MAX_ANCHOR_RESIDUAL:g} px; a "
                        "strong lens needs more)")
    p.add_argument("--overlay", metavar="DIR", help="also draw each image's detections, labels and residuals here")


@dataclass(frozen=True)
class PointsRun:
    """What ``points`` found: the output columns, each camera's labels and each image's detections and time."""

    columns: dict
    labels: dict
    images: tuple
    detections: tuple
    seconds: tuple
    cameras: tuple
    kind: str


def _per_image(values, n: int, option: str, default):
    if values is None:
        return [default(i) for i in range(n)]
    if len(values) == 1 and option == "--target":
        return list(values) * n
    if len(values) != n:
        raise StereocalError(f"{option}: expected {'one value or ' if option == '--target' else ''}one per image "
                             f"({n}), got {len(values)}")
    return list(values)


def _inputs(args):
    n = len(args.images)
    cameras = _per_image(args.camera, n, "--camera", lambda i: i + 1)
    if sorted(set(cameras)) != list(range(1, max(cameras) + 1)):
        raise StereocalError(f"--camera: camera numbers must be 1, 2, ... without a gap, got {cameras}")
    offsets = _per_image(args.plane_offset, n, "--plane-offset", lambda i: 0.0)
    if not all(np.isfinite(offsets)):
        raise StereocalError("--plane-offset: expected finite numbers")
    if not (np.isfinite(args.anchor_tolerance) and args.anchor_tolerance > 0):
        raise StereocalError(f"--anchor-tolerance: expected a positive number of pixels, got {args.anchor_tolerance}")
    target_files = _per_image(args.target, n, "--target", None)
    return cameras, offsets, target_files


def _positions(cameras, offsets, target_files):
    """Position of each image (same target file and offset), checked: one image per camera and position."""
    keys = list(dict.fromkeys(zip(target_files, offsets)))
    position = [keys.index(k) for k in zip(target_files, offsets)]
    seen = {}
    for i, (c, p) in enumerate(zip(cameras, position)):
        if (c, p) in seen:
            raise StereocalError(f"images {seen[(c, p)] + 1} and {i + 1}: camera {c} twice at one position (same "
                                 "target and --plane-offset); give each image its own offset or target file")
        seen[(c, p)] = i
    return position, len(keys)


def _pool(kind, gray, anchors, polarity, name):
    """The detection pool of one image (a function of predictions and spacings) and its detections."""
    if kind == "dots":
        dets = detect_dots(gray, anchors.pixels, polarity=polarity, name=name)
        return (lambda pred, spacing: dets), dets
    image = smoothed(gray)
    spread = np.linalg.norm(anchors.pixels[:, None] - anchors.pixels[None], axis=2)
    square = np.sort(spread, axis=1)[:, 1]  # an upper bound of the local square at each anchor
    contrast = [ring_contrast(image, p, RING_FRACTION * min(s, 60.0)) for p, s in zip(anchors.pixels, square)]
    level = float(np.median([c for c in contrast if c is not None] or [0.0]))
    if not level > 0:
        raise DataFileError(f"{name}: no checkerboard saddle at the anchors: a wrong image, or anchors of another "
                            "image")
    found = []

    def pool(pred, spacing):
        corners = corners_near(gray, image, pred, spacing, level)
        found.append(corners)
        return corners
    return pool, found


def run_points(args) -> PointsRun:
    """Everything ``stereocal points`` does before writing: read, check, detect, label."""
    cameras, offsets, target_files = _inputs(args)
    position, n_positions = _positions(cameras, offsets, target_files)
    files = {f: read_target_csv(f) for f in dict.fromkeys(target_files)}
    targets = [files[f].shifted(dz) for f, dz in zip(target_files, offsets)]
    anchors = read_anchors_csv(args.anchors, targets, cameras, convention=args.anchor_convention)
    grays = [read_image(path) for path in args.images]
    for path, g in zip(args.images, grays):
        if g.max() == g.min():
            raise DataFileError(f"{path}: the image is empty (one grey level everywhere)")
    labels, pools, detections, seconds = {}, [None] * len(grays), [None] * len(grays), [0.0] * len(grays)
    for i, (path, g) in enumerate(zip(args.images, grays)):
        start = time.perf_counter()
        pools[i], detections[i] = _pool(args.kind, g, anchors[i], args.polarity, path)
        seconds[i] = time.perf_counter() - start
    for c in sorted(set(cameras)):
        own = [i for i, cam in enumerate(cameras) if cam == c]
        sizes = {grays[i].shape for i in own}
        if len(sizes) > 1:
            raise DataFileError(f"camera {c}: its images differ in size ({', '.join(args.images[i] for i in own)})")
        start = time.perf_counter()
        labels[c] = label_camera([targets[i].world for i in own], [pools[i] for i in own], [anchors[i] for i in own],
                                 grays[own[0]].shape[::-1], tolerance=args.anchor_tolerance)
        for i in own:
            seconds[i] += (time.perf_counter() - start) / len(own)
    return PointsRun(_columns(targets, cameras, position, n_positions, labels), labels, tuple(args.images),
                     tuple(np.concatenate(d) if isinstance(d, list) else d for d in detections), tuple(seconds),
                     tuple(cameras), args.kind)


def _columns(targets, cameras, position, n_positions, labels) -> dict:
    """One row per position and target point: id (position), X, Y, Z, u1, v1, ... (empty where not found)."""
    n_cam = max(cameras)
    slot = {}  # (camera, image) -> index of the image among its camera's
    for c in labels:
        own = [i for i, cam in enumerate(cameras) if cam == c]
        slot.update({i: (c, k) for k, i in enumerate(own)})
    ids, pos, world, pixels = [], [], [], [[] for _ in range(n_cam)]
    for p in range(n_positions):
        images = [i for i in range(len(cameras)) if position[i] == p]
        target = targets[images[0]]
        ids += list(target.ids)
        pos += [str(p + 1)] * len(target.ids)
        world.append(target.world)
        for c in range(1, n_cam + 1):
            at = [i for i in images if cameras[i] == c]
            uv = labels[c].views[slot[at[0]][1]].pixels if at else np.full((len(target.ids), 2), np.nan)
            pixels[c - 1].append(uv)
    world = np.concatenate(world)
    columns = {"id": ids}
    if n_positions > 1:
        columns["position"] = pos
    columns.update({"X": world[:, 0], "Y": world[:, 1], "Z": world[:, 2]})
    for c in range(n_cam):
        uv = np.concatenate(pixels[c])
        columns[f"u{c + 1}"], columns[f"v{c + 1}"] = uv[:, 0], uv[:, 1]
    return columns


def check_points_outputs(args) -> None:
    """Refuse, before any work, an output that would replace an input or cannot be written."""
    inputs = [args.anchors, *args.target, *args.images]
    check_output_path(args.out, inputs=inputs, option="--out")
    if args.overlay is not None:
        folder = Path(args.overlay)
        if folder.exists() and not folder.is_dir():
            raise DataFileError(f"--overlay: {folder} is a file, not a folder")
        for image in args.images:  # the folder is writable (or creatable), and no overlay replaces an input
            check_output_path(folder / f"{Path(image).stem}_labels.png", inputs=inputs, option="--overlay")


def write_points(args, run: PointsRun) -> list[Path]:
    """With ``--overlay``, one PNG per image, then the CSV (atomically, last: a failure before leaves no CSV);
    return the overlays."""
    overlays = []
    if args.overlay is not None:
        from ..plots.overlay import save_label_overlays

        overlays = save_label_overlays(run, args.overlay)
    write_columns_csv(args.out, run.columns, decimals=4)
    return overlays


def find_points(images, target, anchors, *, kind: str = "dots", polarity: str = "auto", camera=None,
                plane_offset=None, anchor_convention: str = "0",
                anchor_tolerance: float = MAX_ANCHOR_RESIDUAL) -> PointsRun:
    """``stereocal points`` from Python, without writing: the same checks, detection and labelling.

    ``target`` is one path or one per image; the other arguments are the command's options.
    """
    import argparse

    args = argparse.Namespace(images=[str(p) for p in images], anchors=str(anchors), kind=kind, polarity=polarity,
                              target=[str(t) for t in (target if isinstance(target, (list, tuple)) else [target])],
                              camera=camera, plane_offset=plane_offset, anchor_convention=anchor_convention,
                              anchor_tolerance=anchor_tolerance)
    return run_points(args)


def points(run: PointsRun):
    """The labelled points as a :class:`~stereocal.points.MultiViewPoints` (what ``calibrate`` reads)."""
    from ..points import MultiViewPoints

    c = run.columns
    n = max(run.cameras)
    return MultiViewPoints(np.column_stack([c["X"], c["Y"], c["Z"]]),
                           *[np.column_stack([c[f"u{k}"], c[f"v{k}"]]) for k in range(1, n + 1)],
                           names=tuple(str(k) for k in range(1, n + 1)))


def points_table(run: PointsRun):
    """One row per image: camera, found, expected, ambiguous, detections, and the camera's fit."""
    import pandas as pd

    rows = []
    for c, lab in sorted(run.labels.items()):
        own = [i for i, cam in enumerate(run.cameras) if cam == c]
        for k, i in enumerate(own):
            v = lab.views[k]
            rows.append({"camera": c, "image": Path(run.images[i]).name, "found": v.found, "expected": v.expected,
                         "ambiguous": int(v.ambiguous.sum()), "detections": len(run.detections[i]),
                         "fit rms (px)": lab.rms, "model": lab.model})
    return pd.DataFrame(rows).set_index(["camera", "image"])


def report_lines(run: PointsRun, out) -> list[str]:
    """Found / expected / ambiguous per camera and image, the fit residual and the time per image."""
    n_rows = len(run.columns["X"])
    lines = [f"{n_rows} target points to {out} ({run.kind})"]
    for c, lab in sorted(run.labels.items()):
        own = [i for i, cam in enumerate(run.cameras) if cam == c]
        for k, i in enumerate(own):
            v = lab.views[k]
            lines.append(f"camera {c}, {run.images[i]}: {v.found} found of {v.expected} expected in the image, "
                         f"{int(v.ambiguous.sum())} ambiguous (left out), {len(run.detections[i])} detections, "
                         f"{run.seconds[i]:.2f} s")
        lines.append(f"camera {c}: fit residual {lab.rms:.3f} px RMS ({lab.model}, {lab.passes} growth steps)")
    return lines
