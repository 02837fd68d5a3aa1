"""proPTV's Soloff files: 19 coefficients per camera and image axis, and the calibrated volume.

proPTV's calibration (``code/preProcessing/7_calibration/calibration.py``) writes
each camera's two polynomials with ``np.savetxt`` to ``soloff_c{cam}x.txt`` and
``soloff_c{cam}y.txt`` (cameras numbered from 0), one coefficient per line in
the term order of :data:`~stereocal.baselines.soloff.TERM_NAMES`, in the world
frame of the calibration points; its triangulation reads them with
``np.loadtxt`` and starts from the centre of the measurement volume ``Vmin``,
``Vmax`` of its configuration, which :func:`volume_text` writes beside them
(``soloff_volume.txt``: two lines ``Vmin`` and ``Vmax``, three numbers each).
proPTV's pixels are image columns and rows (``cv2.moments`` of the marker
blobs): origin top-left, the centre of the top-left pixel at (0, 0), the
project's convention; nothing is converted. Lines starting with ``#`` are
comments (``np.loadtxt`` skips them too).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..baselines.soloff import TERM_NAMES
from ..errors import DataFileError

__all__ = ["coefficient_text", "volume_text", "parse_numbers", "coefficient_name", "VOLUME_NAME", "parse_name"]

VOLUME_NAME = "soloff_volume.txt"
_NAME = re.compile(r"c(\d+)([xy])\.txt$")


def coefficient_name(camera: int, axis: str) -> str:
    """proPTV's file name of a camera's polynomial (``camera`` from 0, ``axis`` ``"x"`` or ``"y"``)."""
    return f"soloff_c{camera}{axis}.txt"


def parse_name(path) -> tuple[int, str] | None:
    """``(camera, axis)`` of a file named as proPTV names them (``...c3x.txt``), else None."""
    m = _NAME.search(Path(path).name)
    return (int(m.group(1)), m.group(2)) if m else None


def coefficient_text(coefficients, *, comment: str = "") -> str:
    """One polynomial (19 numbers) as proPTV's ``np.savetxt`` writes it, to 17 significant digits."""
    head = f"# {comment}\n" if comment else ""
    return head + "".join(f"{float(a):.17g}\n" for a in coefficients)


def volume_text(world_box) -> str:
    box = np.asarray(world_box, dtype=float)
    return ("# proPTV's measurement volume (config.py: Vmin, Vmax), world units: the calibrated box\n"
            + "".join(" ".join(f"{x:.17g}" for x in row) + "\n" for row in box))


def parse_numbers(text: str, source: str, *, per_line: int, lines: int) -> np.ndarray:
    """``lines`` rows of ``per_line`` finite numbers; comments (``#``) and blank lines skipped.

    Raises :class:`DataFileError` naming the file and the line of the first problem.
    """
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        fields = body.replace(",", " ").split()
        if len(fields) != per_line:
            raise DataFileError(f"{source}: line {number}: expected {per_line} number(s), got {len(fields)}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise DataFileError(f"{source}: line {number}: not a number ({body[:40]!r})") from None
        if not np.isfinite(values).all():
            raise DataFileError(f"{source}: line {number}: a value that is not finite ({body[:40]!r})")
        rows.append(values)
        if len(rows) > lines:
            raise DataFileError(f"{source}: line {number}: more than {lines} rows (expected {lines}"
                                + (f": proPTV's {len(TERM_NAMES)} Soloff terms)" if lines == len(TERM_NAMES) else ")"))
    if len(rows) != lines:
        raise DataFileError(f"{source}: {len(rows)} row(s), expected {lines}"
                            + (f" (proPTV's {len(TERM_NAMES)} Soloff terms)" if lines == len(TERM_NAMES) else ""))
    return np.array(rows)
