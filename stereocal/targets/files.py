"""The files of ``stereocal points``: a target (``id,X,Y,Z``) and hand-located anchors (``id,camera,u,v``).

Pixels follow the project's one convention: the centre of the top-left pixel at ``(0, 0)``
(OpenCV's, and MyPTV's points); :data:`PIXEL_CONVENTIONS` names the other one a file may use
(the bailus labels put that centre at ``(0.5, 0.5)``), converted on the way in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataFileError
from ..io import parse_number, read_csv_rows

__all__ = ["PIXEL_CONVENTIONS", "MIN_ANCHORS", "Target", "Anchors", "read_target_csv", "read_anchors_csv"]

#: Where a convention puts the centre of the top-left pixel; a pixel is converted to the
#: project's convention (``"0"``) by subtracting it.
PIXEL_CONVENTIONS = {"0": 0.0, "0.5": 0.5}
#: Anchors needed per camera: a DLT has 11 unknowns, and each anchor left out in turn must
#: still leave an over-determined fit (7 anchors, 14 equations).
MIN_ANCHORS = 8


@dataclass(frozen=True)
class Target:
    """The target's points: ids (text, as in the file) and world coordinates ``(T, 3)``."""

    ids: tuple[str, ...]
    world: np.ndarray
    path: str = "target"

    @property
    def index(self) -> dict:
        """id -> row."""
        return {name: k for k, name in enumerate(self.ids)}

    def shifted(self, dz: float) -> "Target":
        """The same target moved by ``dz`` along Z (a plate on a stage, ``--plane-offset``)."""
        return Target(self.ids, self.world + np.array([0.0, 0.0, dz]), self.path)


@dataclass(frozen=True)
class Anchors:
    """Hand-located target points of one image: target indices, pixels ``(K, 2)`` (project convention),
    and how a message names each (file and row)."""

    index: np.ndarray
    pixels: np.ndarray
    names: tuple[str, ...]


def read_target_csv(path) -> Target:
    """Read a target file: columns ``id,X,Y,Z`` (extra columns ignored); ids must be unique."""
    header, rows = read_csv_rows(path)
    missing = [c for c in ("id", "X", "Y", "Z") if c not in header]
    if missing:
        raise DataFileError(f"{path}: missing column(s) {', '.join(missing)}; a target file has id,X,Y,Z")
    j = {c: header.index(c) for c in ("id", "X", "Y", "Z")}
    ids, world, seen = [], [], {}
    for line, row in rows:
        name = row[j["id"]].strip()
        if not name:
            raise DataFileError(f"{path}: row {line}: empty id")
        if name in seen:
            raise DataFileError(f"{path}: row {line}: duplicate id {name!r} (first at row {seen[name]})")
        seen[name] = line
        ids.append(name)
        world.append([parse_number(row[j[c]], path, line, c) for c in "XYZ"])
    return Target(tuple(ids), np.array(world, dtype=float), str(path))


def read_anchors_csv(path, targets, cameras, *, convention: str = "0") -> list[Anchors]:
    """Read the anchors, one :class:`Anchors` per image.

    Columns ``id,camera,u,v``, and ``image`` (the 1-based position of the image on the command
    line) when a camera has several images. ``cameras[i]`` is the camera number of image ``i``.
    Errors name the file and row: an id not in the target, a camera or image that does not exist,
    an anchor given twice, fewer than :data:`MIN_ANCHORS` for an image.
    """
    if convention not in PIXEL_CONVENTIONS:
        raise DataFileError(f"--anchor-convention: expected one of {', '.join(PIXEL_CONVENTIONS)}, got {convention!r}")
    header, rows = read_csv_rows(path)
    missing = [c for c in ("id", "camera", "u", "v") if c not in header]
    if missing:
        raise DataFileError(f"{path}: missing column(s) {', '.join(missing)}; an anchors file has id,camera,u,v")
    n_images = len(cameras)
    col = {c: header.index(c) for c in ("id", "camera", "u", "v", "image") if c in header}
    per_image: list[list] = [[] for _ in range(n_images)]
    for line, row in rows:
        name = row[col["id"]].strip()
        image = _image_of(path, line, row, col, cameras)
        by_id = targets[image].index
        if name not in by_id:
            raise DataFileError(f"{path}: row {line}: anchor id {name!r} is not in the target {targets[image].path}")
        if any(by_id[name] == k for k, _, _ in per_image[image]):
            raise DataFileError(f"{path}: row {line}: anchor {name!r} is given twice for image {image + 1}")
        uv = [parse_number(row[col[c]], path, line, c) - PIXEL_CONVENTIONS[convention] for c in "uv"]
        per_image[image].append((by_id[name], uv, f"{path}: row {line}: anchor {name!r} (camera {cameras[image]})"))
    out = []
    for i, entries in enumerate(per_image):
        if len(entries) < MIN_ANCHORS:
            raise DataFileError(f"{path}: camera {cameras[i]} (image {i + 1}) has {len(entries)} anchor(s); at least "
                                f"{MIN_ANCHORS} are needed, spread over the target")
        out.append(Anchors(np.array([e[0] for e in entries]), np.array([e[1] for e in entries], dtype=float),
                           tuple(e[2] for e in entries)))
    return out


def _image_of(path, line, row, col, cameras) -> int:
    """The 0-based image an anchor row belongs to: its ``image`` column, or its camera's only image."""
    text = row[col["camera"]].strip()
    if not text.isdigit() or int(text) not in cameras:
        raise DataFileError(f"{path}: row {line}: camera {text!r} has no image (cameras "
                            f"{', '.join(str(c) for c in sorted(set(cameras)))})")
    camera = int(text)
    own = [i for i, c in enumerate(cameras) if c == camera]
    if "image" in col and row[col["image"]].strip():
        image = row[col["image"]].strip()
        if not image.isdigit() or int(image) - 1 not in own:
            raise DataFileError(f"{path}: row {line}: image {image!r} is not an image of camera {camera}")
        return int(image) - 1
    if len(own) > 1:
        raise DataFileError(f"{path}: row {line}: camera {camera} has {len(own)} images; say which in a column "
                            "'image' (its position on the command line)")
    return own[0]
