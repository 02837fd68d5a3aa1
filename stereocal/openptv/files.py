"""OpenPTV's camera files (``.ori``, ``.addpar``) and its ``ptv.par``, read and written without liboptv.

Layouts (liboptv's ``calibration.c`` ``write_ori``/``read_ori`` and ``parameters.c``
``read_control_par``; read free-format, as its ``fscanf`` does):

``.ori``, 21 numbers::

    x0 y0 z0                 (line 1: projection centre)
    omega phi kappa          (line 2: angles, radians)
                             (blank)
    Dm[0, :]                 (lines 4-6: the rotation matrix, camera to world)
    Dm[1, :]
    Dm[2, :]
                             (blank)
    xh yh                    (line 8: principal point, mm)
    cc                       (line 9: principal distance, mm)
                             (blank)
    gx gy gz                 (line 11: glass vector)

``.addpar``, 7 numbers: ``k1 k2 k3 p1 p2 scx she``.

``ptv.par``: the number of cameras, an image and a calibration-image name per camera, the
high-pass, all-cameras and TIFF flags, ``imx``, ``imy``, ``pix_x``, ``pix_y``, ``chfield``, ``n1``,
``n2``, ``n3``, ``d``, one per line (one wall only).

liboptv ignores the matrix and recomputes it from the angles; :func:`read_openptv` requires it
orthonormal and equal to the angles' (to the 7 decimals liboptv writes). ``Calibration.write``
prints ``xh, yh, cc`` with 4 decimals and the ``.addpar`` with 8 (``k3 = 3e-8`` keeps one digit):
:func:`write_openptv` writes every number with 17 significant digits, which ``read_ori``'s
``%lf`` reads back exactly.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import DataFileError, InputError
from ..validation import as_image_size
from .fit import as_pixel_pitch
from .model import AIR, Media, OpenPTVCamera, rotation_from_angles

__all__ = ["write_openptv", "read_openptv", "write_ptv_par", "read_ptv_par", "ORI_GROUPS"]

#: The ``.ori``'s numbers in order: (name, count).
ORI_GROUPS = (("projection centre (x0 y0 z0)", 3), ("angles (omega phi kappa)", 3), ("rotation matrix", 9),
              ("principal point and distance (xh yh cc)", 3), ("glass vector", 3))
#: Largest file read (bytes): an .ori is about 300.
_MAX_BYTES = 1_000_000
#: Numbers per non-blank line of the ``.ori`` liboptv writes.
_ORI_LAYOUT = (3, 3, 3, 3, 3, 2, 1, 3)
_ADDPAR_NAMES = ("k1", "k2", "k3", "p1", "p2", "scx", "she")
#: Largest entry of ``Dm Dm^T - I``, and of the file's matrix minus the angles', accepted (7 decimals written).
_ROTATION_TOLERANCE = 1e-6


def _g(x: float) -> str:
    return f"{float(x):.17g}"


def write_openptv(camera: OpenPTVCamera, ori_path, addpar_path) -> None:
    """Write ``camera`` as OpenPTV's ``.ori`` and ``.addpar`` (liboptv's layout, full precision)."""
    if not isinstance(camera, OpenPTVCamera):
        raise InputError(f"camera: expected an OpenPTVCamera, got {type(camera).__name__} (see openptv_from_model)")
    Dm = camera.rotation
    lines = [" ".join(map(_g, camera.position)), "    " + "  ".join(map(_g, camera.angles)), ""]
    lines += ["    " + " ".join(map(_g, row)) for row in Dm]
    lines += ["", "    " + " ".join(map(_g, (camera.xh, camera.yh))), "    " + _g(camera.cc), "",
              "    " + " ".join(map(_g, camera.glass))]
    _write(ori_path, "\n".join(lines) + "\n")
    _write(addpar_path, " ".join(map(_g, (*camera.radial, *camera.decentering, camera.scale, camera.shear))) + "\n")


def _write(path, text: str) -> None:
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", encoding="ascii") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _numbers(path, expected: int, groups, layout=None) -> tuple[list, list]:
    """The numbers of a whitespace-separated file and the line of each, or :class:`DataFileError`.

    The file is read free-format, as liboptv's ``fscanf`` reads it; when it holds too few or too
    many numbers, the line named is the first whose count differs from ``layout`` (the numbers per
    non-blank line that liboptv writes), else the last line read.
    """
    try:
        if os.path.getsize(path) > _MAX_BYTES:
            raise DataFileError(f"{path}: larger than {_MAX_BYTES} bytes; not an OpenPTV camera file")
        with open(path, encoding="utf-8-sig", errors="strict") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise DataFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: cannot read it ({exc.__class__.__name__})") from None
    values, line_of = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        for token in line.split():
            try:
                value = float(token)
            except ValueError:
                raise DataFileError(f"{path}, line {number}: expected a number, got {token[:20]!r}") from None
            if not np.isfinite(value):
                raise DataFileError(f"{path}, line {number}: {_name_of(len(values), groups)} is not finite ({token})")
            values.append(value)
            line_of.append(number)
    if len(values) != expected:
        counts = [(n, line_of.count(n)) for n in dict.fromkeys(line_of)]
        off = [n for (n, got), want in zip(counts, layout or ()) if got != want]
        where = off[0] if off else (line_of[min(len(values), expected)] if len(values) > expected
                                    else (line_of[-1] if line_of else 1))
        if len(values) > expected:
            raise DataFileError(f"{path}, line {where}: {len(values)} numbers, more than the file's {expected}")
        raise DataFileError(f"{path}, line {where}: the file ends after {len(values)} of its {expected} numbers; "
                            f"missing the {_name_of(len(values), groups)}")
    return values, line_of


def _name_of(index: int, groups) -> str:
    """The name of the group the ``index``-th number belongs to."""
    for name, count in groups:
        if index < count:
            return name
        index -= count
    return "end"


def read_openptv(ori_path, addpar_path=None, *, image_size, pixel_size, media: Media | None = None) -> OpenPTVCamera:
    """Read OpenPTV's ``.ori`` (and ``.addpar``; without it, no distortion, as liboptv) into a camera.

    Parameters
    ----------
    ori_path, addpar_path : path
    image_size : (int, int)
        Width and height in pixels (``ptv.par``'s ``imx``, ``imy``).
    pixel_size : float or (float, float)
        ``ptv.par``'s ``pix_x``, ``pix_y`` (mm).
    media : Media, optional
        ``ptv.par``'s media; the glass vector is the file's.

    Raises
    ------
    DataFileError
        A file is missing or malformed: a one-line message naming the file and the line (a number
        missing, not a number, not finite, one too many; a rotation matrix that is not orthonormal
        or not the angles'; a non-positive ``cc`` or scale, a zero glass vector).
    """
    values, line_of = _numbers(ori_path, 21, ORI_GROUPS, _ORI_LAYOUT)
    angles, Dm = values[3:6], np.reshape(values[6:15], (3, 3))
    orthonormal = np.abs(Dm @ Dm.T - np.eye(3)).max()
    if orthonormal > _ROTATION_TOLERANCE or np.linalg.det(Dm) < 0:
        raise DataFileError(f"{ori_path}, lines {line_of[6]}-{line_of[14]}: the rotation matrix is not a rotation "
                            f"(largest entry of Dm Dm^T - I {orthonormal:.2g}, det {np.linalg.det(Dm):.6g})")
    gap = np.abs(Dm - rotation_from_angles(angles)).max()
    if gap > _ROTATION_TOLERANCE:
        raise DataFileError(f"{ori_path}, lines {line_of[6]}-{line_of[14]}: the rotation matrix differs from the one "
                            f"of the angles on line {line_of[3]} by {gap:.2g} (liboptv uses the angles)")
    xh, yh, cc = values[15:18]
    if cc <= 0:
        raise DataFileError(f"{ori_path}, line {line_of[17]}: the principal distance cc must be positive, got {cc}")
    if not np.linalg.norm(values[18:21]) > 0:
        raise DataFileError(f"{ori_path}, line {line_of[18]}: the glass vector is zero (liboptv then projects NaN)")
    lens = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    if addpar_path is not None:
        lens, add_lines = _numbers(addpar_path, 7, tuple((n, 1) for n in _ADDPAR_NAMES), (7,))
        if lens[5] <= 0 or not abs(lens[6]) < np.pi / 2:
            raise DataFileError(f"{addpar_path}, line {add_lines[5]}: expected scx > 0 and |she| < pi/2, "
                                f"got {lens[5]}, {lens[6]}")
    media = AIR if media is None else media
    try:
        return OpenPTVCamera(position=values[0:3], angles=angles, cc=cc, xh=xh, yh=yh, radial=lens[0:3],
                             decentering=lens[3:5], scale=lens[5], shear=lens[6], glass=values[18:21],
                             image_size=image_size, pixel_size=as_pixel_pitch(pixel_size), media=media)
    except InputError as exc:
        raise DataFileError(f"{ori_path}: {exc}") from None


def write_ptv_par(path, image_sizes, pixel_size, media: Media | None = None, *, image_names=None,
                  calibration_names=None) -> None:
    """Write OpenPTV's ``ptv.par``: the cameras, the image and pixel size, the media (one wall).

    Parameters
    ----------
    path : path
    image_sizes : sequence of (int, int)
        One per camera; liboptv holds one size for all, so they must agree.
    pixel_size : float or (float, float)
        The pitch in mm.
    media : Media, optional
        Air by default; ``ptv.par`` holds one wall.
    image_names, calibration_names : sequence of str, optional
        Per camera (default ``img/cam1.``, ``cal/cam1.tif``, ...).
    """
    sizes = {as_image_size(s) for s in image_sizes}
    if len(sizes) != 1:
        raise InputError(f"image_sizes: ptv.par holds one image size for all cameras, got {sorted(sizes)}")
    (W, H), (dx, dy), media = sizes.pop(), as_pixel_pitch(pixel_size), AIR if media is None else media
    n = len(image_sizes)
    if len(media.n2) != 1:
        raise InputError(f"media: ptv.par holds one wall, got {len(media.n2)}")
    images = list(image_names or [f"img/cam{c + 1}." for c in range(n)])
    calibrations = list(calibration_names or [f"cal/cam{c + 1}.tif" for c in range(n)])
    if len(images) != n or len(calibrations) != n or any(not s or any(ch.isspace() for ch in s)
                                                        for s in images + calibrations):
        raise InputError("image_names/calibration_names: one name per camera, without spaces")
    lines = [str(n)] + [name for pair in zip(images, calibrations) for name in pair]
    lines += ["1", "0", "1", str(W), str(H), _g(dx), _g(dy), "0", _g(media.n1), _g(media.n2[0]), _g(media.n3),
              _g(media.d[0])]
    _write(path, "\n".join(lines) + "\n")


def read_ptv_par(path) -> dict:
    """``ptv.par`` as ``{"n_cameras", "image_names", "calibration_names", "image_size", "pixel_size", "media"}``
    (the media's glass vector comes from each ``.ori``); :class:`DataFileError` naming file and line."""
    try:
        if os.path.getsize(path) > _MAX_BYTES:
            raise DataFileError(f"{path}: larger than {_MAX_BYTES} bytes; not OpenPTV's ptv.par")
        with open(path, encoding="utf-8-sig") as fh:
            lines = [line.strip() for line in fh.read().splitlines()]
    except FileNotFoundError:
        raise DataFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{path}: cannot read it ({exc.__class__.__name__})") from None

    def field(k: int, kind, what: str):
        if k >= len(lines) or not lines[k]:
            raise DataFileError(f"{path}, line {k + 1}: missing the {what}")
        try:
            value = kind(lines[k].split()[0])
        except ValueError:
            raise DataFileError(f"{path}, line {k + 1}: expected the {what}, got {lines[k][:20]!r}") from None
        if kind is float and not np.isfinite(value) or kind is int and value < 0:
            raise DataFileError(f"{path}, line {k + 1}: the {what} must be finite and non-negative, got {value}")
        return value

    n = field(0, int, "number of cameras")
    if not 1 <= n <= 64:
        raise DataFileError(f"{path}, line 1: expected 1 to 64 cameras, got {n}")
    names = [field(k, str, "image name") for k in range(1, 2 * n + 1)]
    k = 2 * n + 1
    W, H = field(k + 3, int, "image width"), field(k + 4, int, "image height")
    dx, dy = field(k + 5, float, "pixel width"), field(k + 6, float, "pixel height")
    n1, n2, n3, d = (field(k + 8 + j, float, what) for j, what in enumerate(("n1", "n2", "n3", "wall thickness")))
    try:
        # the glass vector is each camera's (its .ori); Media needs one outside air, a placeholder here
        media = Media(n1=n1, n2=(n2,), d=(d,), n3=n3, glass=None if n1 == n2 == n3 == 1.0 else (0.0, 0.0, 1.0))
        size, pitch = as_image_size((W, H)), as_pixel_pitch((dx, dy))
    except InputError as exc:
        raise DataFileError(f"{path}: {exc}") from None
    return {"n_cameras": n, "image_names": names[0::2], "calibration_names": names[1::2], "image_size": size,
            "pixel_size": pitch, "media": media}
