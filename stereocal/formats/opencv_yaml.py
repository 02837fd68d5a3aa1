"""OpenCV's camera file: FileStorage YAML with the keys of OpenCV's calibration sample, and the pose.

OpenCV's sample ``samples/cpp/calibration.cpp`` writes ``image_width``,
``image_height``, ``camera_matrix`` (``K``) and ``distortion_coefficients``
(a column of 4, 5, 8, 12 or 14 values, ``k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4
[tauX tauY]]]]``); for one view of a 3-D target this module adds ``R`` (3x3)
and ``T`` (3x1), world to camera (``x_cam = R X + T``), so that
``cv2.projectPoints(X, cv2.Rodrigues(R)[0], T, camera_matrix,
distortion_coefficients)`` gives the camera's observed pixels. The pixel
convention is OpenCV's and the project's: origin top-left, the centre of the
top-left pixel at (0, 0); nothing is converted.

:func:`dumps` writes with ``cv2.FileStorage`` itself (17 significant digits), and
:func:`loads` reads with it, checking every key: a missing key, a non-finite
value, a wrong count or shape, a skew (which ``projectPoints`` ignores), or an
``R`` that is not a rotation is a one-line :class:`~stereocal.errors.DataFileError`
naming the file and the key (or the line, for a YAML syntax error).
"""

from __future__ import annotations

import re

import cv2
import numpy as np

from ..baselines import OpenCVCamera
from ..errors import DataFileError

__all__ = ["dumps", "loads", "DISTORTION_COUNTS", "ROTATION_TOL"]

#: Lengths of OpenCV's distortion vector.
DISTORTION_COUNTS = (4, 5, 8, 12, 14)
#: Largest ``|R R^T - I|`` accepted (a file of 6 significant digits passes; re-orthonormalised after).
ROTATION_TOL = 1e-6
_FLAGS_READ = cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY
_FLAGS_WRITE = cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY | cv2.FILE_STORAGE_FORMAT_YAML


def dumps(camera: OpenCVCamera, image_size, *, comments=()) -> str:
    """The YAML text of one camera (``comments``: lines written as ``#`` comments at the top)."""
    fs = cv2.FileStorage(".yml", _FLAGS_WRITE)
    for line in comments:
        fs.writeComment(str(line))
    fs.write("image_width", int(image_size[0]))
    fs.write("image_height", int(image_size[1]))
    fs.write("camera_matrix", np.asarray(camera.K, dtype=float))
    fs.write("distortion_coefficients", np.asarray(camera.dist, dtype=float).reshape(-1, 1))
    fs.write("R", np.asarray(camera.R, dtype=float))
    fs.write("T", np.asarray(camera.t, dtype=float).reshape(3, 1))
    return fs.releaseAndGetString()


def _open(text: str, source: str):
    try:
        fs = cv2.FileStorage(text, _FLAGS_READ)
    except (cv2.error, SystemError) as exc:
        message = str(exc.__cause__ or exc).strip().splitlines()[-1] if str(exc.__cause__ or exc).strip() else ""
        line = re.search(r"'\((\d+)\): ([^']*)'", message)
        where = f"line {line.group(1)}: {line.group(2)}" if line else "not an OpenCV FileStorage (YAML/XML/JSON) file"
        raise DataFileError(f"{source}: {where}") from None
    if not fs.isOpened():
        raise DataFileError(f"{source}: not an OpenCV FileStorage (YAML/XML/JSON) file")
    return fs


def _matrix(fs, key: str, source: str) -> np.ndarray:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        raise DataFileError(f"{source}: key '{key}' is missing")
    try:
        m = node.mat() if node.isMap() else None
    except cv2.error:
        raise DataFileError(f"{source}: key '{key}': the matrix's data do not match its rows and cols") from None
    if m is None:
        raise DataFileError(f"{source}: key '{key}': expected an !!opencv-matrix")
    m = np.asarray(m, dtype=float)
    if not np.isfinite(m).all():
        raise DataFileError(f"{source}: key '{key}': contains a value that is not finite (NaN or inf)")
    return m


def _size(fs, key: str, source: str) -> int:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        raise DataFileError(f"{source}: key '{key}' is missing")
    if not node.isInt() or not 1 <= node.real() <= 1_000_000:
        raise DataFileError(f"{source}: key '{key}': expected a positive integer (pixels) up to 10^6")
    return int(node.real())


def _shape(m: np.ndarray, shape, key: str, source: str) -> np.ndarray:
    if m.shape != shape:
        raise DataFileError(f"{source}: key '{key}': expected a {shape[0]}x{shape[1]} matrix, got "
                            f"{m.shape[0]}x{m.shape[1] if m.ndim > 1 else 1}")
    return m


def _intrinsics(fs, source: str) -> np.ndarray:
    K = _shape(_matrix(fs, "camera_matrix", source), (3, 3), "camera_matrix", source)
    if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
        raise DataFileError(f"{source}: key 'camera_matrix': expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
    if K[0, 1] != 0:
        raise DataFileError(f"{source}: key 'camera_matrix': a skew K[0][1] = {K[0, 1]:.6g}, which cv2.projectPoints "
                            "ignores: the file does not say which camera it means")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise DataFileError(f"{source}: key 'camera_matrix': focal lengths must be positive")
    return K


def _pose(fs, source: str) -> tuple[np.ndarray, np.ndarray]:
    R = _shape(_matrix(fs, "R", source), (3, 3), "R", source)
    error = float(np.abs(R @ R.T - np.eye(3)).max())
    if error > ROTATION_TOL:
        raise DataFileError(f"{source}: key 'R': not orthonormal (largest |R R^T - I| = {error:.3g}, more than "
                            f"{ROTATION_TOL:g})")
    if np.linalg.det(R) < 0:
        raise DataFileError(f"{source}: key 'R': a reflection (det -1), not a rotation: the world frame is "
                            "left-handed relative to the image")
    U, _, Vt = np.linalg.svd(R)  # the nearest rotation: a 6-digit file is exact to 1e-6 only
    T = _matrix(fs, "T", source)
    if T.size != 3:
        raise DataFileError(f"{source}: key 'T': expected 3 values, got {T.size}")
    return U @ Vt, T.ravel()


def loads(text: str, source: str) -> tuple[OpenCVCamera, tuple[int, int]]:
    """The camera of one YAML text, and its image size; :class:`DataFileError` naming ``source``."""
    fs = _open(text, source)
    size = (_size(fs, "image_width", source), _size(fs, "image_height", source))
    K = _intrinsics(fs, source)
    dist = _matrix(fs, "distortion_coefficients", source)
    if min(dist.shape) != 1 or dist.size not in DISTORTION_COUNTS:
        raise DataFileError(f"{source}: key 'distortion_coefficients': {dist.size} values in a "
                            f"{dist.shape[0]}x{dist.shape[1] if dist.ndim > 1 else 1} matrix; expected a row or "
                            f"column of {', '.join(map(str, DISTORTION_COUNTS))} (OpenCV's lens vectors)")
    R, T = _pose(fs, source)
    fs.release()
    dist = dist.ravel()
    model = "full" if dist.size <= 5 else "tilted"
    dist = np.concatenate([dist, np.zeros((5 if model == "full" else 14) - dist.size)])
    return OpenCVCamera(K=K, dist=dist, R=R, t=T, rms=float("nan"), model=model, image_size=size), size
