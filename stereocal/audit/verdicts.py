"""A finding: one claim of the paper, the number the study computes for it, and a verdict.

A :class:`Finding` keeps its numbers as numbers (they are formatted only when
shown, :func:`stereocal.plots.findings_for_display`), quotes the paper from the
transcription, and gets its verdict from :func:`judge`: whether the computed
value lies within the reference (a printed value, or the interval a claim
allows) widened by the tolerance (the printed rounding, or a stated margin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Finding", "CONSISTENCY", "REPRODUCTION", "RESOLUTION", "at_least", "at_most", "within", "judge",
           "compare"]

#: Verdict words: (the value is within the reference, it is not).
CONSISTENCY = ("consistent", "inconsistent")
REPRODUCTION = ("reproduces", "does not reproduce")
RESOLUTION = ("resolvable", "not resolvable")


@dataclass(frozen=True)
class Finding:
    """One checked claim of the paper.

    Attributes
    ----------
    claim : str
        The paper's words or printed tokens, quoted from the transcription
        (:func:`stereocal.audit.transcription.quote`).
    value : float or (float, float)
        What the study computes (a number, or a range ``(low, high)``).
    verdict : str
        Computed by :func:`judge` (or by the check from its own data), one of
        the words of :data:`CONSISTENCY`, :data:`REPRODUCTION`, :data:`RESOLUTION`.
    reference : float or (float, float)
        What ``value`` is held against: a printed number, or an interval
        ``(low, high)`` (``-inf`` or ``inf`` for a one-sided bound).
    tolerance : float
        How far outside ``reference`` the value may lie (printed rounding, or a
        stated margin); 0 for none.
    unit : str
    check : str
        What is tested, in words.
    topic : str
        Which part of the paper: ``"intrinsics"``, ``"Fig. 4"``, ...
    """

    claim: str
    value: float | tuple[float, float]
    verdict: str
    reference: float | tuple[float, float]
    tolerance: float = 0.0
    unit: str = ""
    check: str = ""
    topic: str = ""


def at_least(bound: float) -> tuple[float, float]:
    """The interval ``[bound, inf)``, a reference for "at least"."""
    return (float(bound), math.inf)


def at_most(bound: float) -> tuple[float, float]:
    """The interval ``(-inf, bound]``, a reference for "at most"."""
    return (-math.inf, float(bound))


def _bounds(x) -> tuple[float, float]:
    if isinstance(x, tuple):
        return float(x[0]), float(x[1])
    return float(x), float(x)


def within(value, reference, tolerance: float = 0.0) -> bool:
    """Whether ``value`` (a number or a range) lies inside ``reference`` widened by ``tolerance``.

    A range value must lie inside entirely. NaN is never within.
    """
    lo, hi = _bounds(value)
    ref_lo, ref_hi = _bounds(reference)
    return bool(ref_lo - tolerance <= lo and hi <= ref_hi + tolerance)


def judge(value, reference, tolerance: float = 0.0, words: tuple[str, str] = CONSISTENCY) -> str:
    """The verdict word for :func:`within`: ``words[0]`` if the value is within, else ``words[1]``."""
    return words[0] if within(value, reference, tolerance) else words[1]


def _number(x):
    return tuple(float(v) for v in x) if isinstance(x, tuple) else float(x)


def compare(*, claim: str, value, reference, tolerance: float = 0.0, unit: str = "", check: str = "",
            topic: str = "", words: tuple[str, str] = CONSISTENCY) -> Finding:
    """A :class:`Finding` whose verdict is :func:`judge` of its value, reference and tolerance."""
    value, reference, tolerance = _number(value), _number(reference), float(tolerance)
    return Finding(claim=claim, value=value, verdict=judge(value, reference, tolerance, words),
                   reference=reference, tolerance=tolerance, unit=unit, check=check, topic=topic)
