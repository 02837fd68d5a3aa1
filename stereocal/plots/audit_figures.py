"""Figures and tables of the audit of the paper's printed numbers (appendix A1)."""

from __future__ import annotations

import re

import matplotlib.pyplot as plt
import numpy as np

from ..errors import InputError

__all__ = ["plot_m13_scan", "plot_block_in_image", "plot_term_sizes", "for_display", "format_quantity", "findings_for_display", "finding_line",
           "PLAIN_WORDS", "plain_claim", "is_test", "verdict_word", "plain_finding_line"]

#: The paper's printed words that a finding quotes (``data/paper_values.csv``, column ``printed_text``),
#: in English: Fig. 4's statements and the printed orders.
PLAIN_WORDS = {
    "线性模型下重建的坐标大部分比实际坐标偏大": "with the linear model most reconstructed coordinates are larger than the true ones",
    "均值为 1.868~4~mm": "the mean is 1.8684 mm",
    "绝对误差在 0~3~mm 之间": "the absolute error lies between 0 and 3 mm",
    "绝对误差分布在-1.0~1.0~mm 之间": "the absolute error lies between -1.0 and 1.0 mm",
    "均值为-0.546~μm": "the mean is -0.546 um",
    '重建坐标误差"下移" 趋近零值线': "the errors of the reconstructed coordinates move down towards the zero line",
    "3 阶": "order 3", "2 阶": "order 2", "均取 3 阶": "order 3 (both directions)",
}
_CJK = re.compile(r"[\u3000-\u9fff\uff00-\uffef]")
#: A verdict word of a check that cannot fail, in words that claim no test.
_NO_TEST_WORDS = {"reproduces": "matches", "does not reproduce": "does not match", "consistent": "matches",
                  "inconsistent": "does not match"}


def plot_m13_scan(values, grid=None):
    """Which m13 would make the printed M_l a consistent camera? Three panels over m13:
    closed-form u0, the focal length (closed form and row norm |m1|) and the angle
    between r1 and r2, each against its printed or required value
    (:func:`stereocal.audit.entry_scan` of the transcription ``values``)."""
    from ..audit import entry_scan, plausible_m13, printed_intrinsics, printed_value

    grid = np.linspace(-2700.0, 300.0, 301) if grid is None else grid
    scan = entry_scan(values, "left", "m13", grid)
    intr = printed_intrinsics(values, "left")
    printed = printed_value(values, "M", "left", "m13")
    best = plausible_m13(values)
    right_angle = 90.0
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True)
    x = scan["m13"]
    axes[0].plot(x, scan["u0"], color="#0072B2", label="closed-form u0 of M_l")
    axes[0].axhline(intr.cx, color="k", lw=0.9, ls=":", label=f"printed u0 = {intr.cx:.1f}")
    axes[0].set_ylabel("u0 (px)")
    axes[1].plot(x, scan["alpha_x"], color="#0072B2", label="closed-form alpha_x")
    axes[1].plot(x, scan["norm_m1"], color="#E69F00", label="row norm |m1|")
    axes[1].axhline(intr.fx, color="k", lw=0.9, ls=":", label=f"printed alpha_x = {intr.fx:.1f}")
    axes[1].set_ylabel("focal length (px)")
    axes[2].plot(x, scan["angle_r1_r2_deg"], color="#0072B2", label="angle(r1, r2), closed-form R")
    axes[2].axhline(right_angle, color="k", lw=0.9, ls=":", label=f"{right_angle:g} deg (a real camera)")
    axes[2].set_ylabel("angle (deg)")
    axes[2].set_xlabel("m13 of M_l (px)")
    for ax in axes:
        ax.axvline(printed, color="#D55E00", lw=1.2, ls="--")
        ax.axvline(best, color="#009E73", lw=1.2, ls="--")
        ax.legend(loc="best", fontsize=8)
    axes[0].text(printed, axes[0].get_ylim()[1], f" printed {printed:.1f}", color="#D55E00", va="top", fontsize=8)
    axes[0].text(best, axes[0].get_ylim()[1], f" {best:.1f}", color="#009E73", va="top", fontsize=8)
    fig.suptitle("Which m13 would make the printed M_l a consistent camera?")
    fig.tight_layout()
    return fig


def plot_block_in_image(values, scenario=None):
    """Where do the printed M put the calibration block in the image? The block's
    feature points projected by M_l (as printed and with
    :func:`stereocal.audit.plausible_m13`) and M_r, inside the scenario's image frame."""
    from matplotlib.patches import Rectangle

    from ..audit import block_projection, plausible_m13, printed_intrinsics, printed_matrix, printed_value
    from ..scene import Scenario

    scenario = scenario or Scenario()
    w, h = scenario.image_size
    best = plausible_m13(values)
    printed = printed_value(values, "M", "left", "m13")
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2), sharey=True)
    panels = (("left", [(f"m13 = {best:.1f}", {"m13": best}, "#0072B2"),
                        (f"as printed (m13 = {printed:.3f})", {}, "#D55E00")]),
              ("right", [("as printed", {}, "#0072B2")]))
    for ax, (cam, readings) in zip(axes, panels):
        ax.add_patch(Rectangle((0, 0), w, h, fill=False, color="k", lw=1.2, label=f"image frame {w} x {h}"))
        for label, repl, color in readings:
            p = block_projection(printed_matrix(values, cam, replace=repl), scenario)
            ax.scatter(p["uv"][:, 0], p["uv"][:, 1], s=3, color=color, alpha=0.55,
                       label=f"M_{cam[0]} {label}: {p['inside'].mean():.0%} inside")
        intr = printed_intrinsics(values, cam)
        ax.scatter([intr.cx], [intr.cy], marker="+", s=150, color="k", linewidths=1.5, label="printed (u0, v0)")
        ax.set_xlim(-150, w + 150)
        ax.set_ylim(h + 350, -150)
        ax.set_aspect("equal")
        ax.set_xlabel("u (px)")
        ax.set_title(f"M_{cam[0]} ({cam} camera)")
        leg = ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=1)
        for handle in leg.legend_handles[1:len(readings) + 1]:
            handle.set_sizes([20])
    axes[0].set_ylabel("v (px)")
    fig.suptitle(f"Where do the printed M put the {scenario.cube_size:.0f} mm block in the {w} x {h} image?")
    fig.tight_layout()
    return fig


def plot_term_sizes(values, *, point=None):
    """Could the printed coefficients be raw-pixel ones? Size of each printed term at
    the image corner under three readings (tensor basis, :func:`stereocal.audit.term_sizes`),
    against a band of plausible corrections. Printed zeros are not drawn."""
    from ..audit import COEFFICIENT_VECTORS, term_sizes, vector_order
    from ..scene import PAPER_IMAGE_SIZE

    corner = PAPER_IMAGE_SIZE if point is None else point
    plausible = (0.1, 10.0)  # px: a correction a lens could need
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 6.4), sharey=True)
    styles = (("raw pixels, study order", dict(assignment="study"), "o", "#D55E00"),
              ("raw pixels, most favourable order", dict(assignment="favourable"), "v", "#E69F00"),
              ("scaled to [-1, 1]", dict(coordinates="scaled"), "s", "#0072B2"))
    for ax, name in zip(axes.ravel(), COEFFICIENT_VECTORS):
        ax.axhspan(*plausible, color="#009E73", alpha=0.15,
                   label=f"{plausible[0]:g} to {plausible[1]:g} px: a plausible correction")
        for label, kw, marker, color in styles:
            t = term_sizes(values, name, basis="tensor", point=point, **kw)
            t = t[t["term_px"] > 0]  # a printed 0 has no size on a log axis
            ax.scatter(t["position"], t["term_px"], marker=marker, s=22, color=color, label=label)
        cam, axis, which = COEFFICIENT_VECTORS[name]
        ax.set_yscale("log")
        ax.set_ylim(1e-13, 1e13)
        ax.set_title(f"{name} ({cam}, delta_{axis}, {which} = {vector_order(values, name)})")
        ax.set_xlabel("position in the printed vector")
    for ax in axes[:, 0]:
        ax.set_ylabel("|term| at the corner (px)")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle("Could the printed coefficients be raw-pixel ones? Each term at the image corner "
                 f"({corner[0]:g}, {corner[1]:g}),\ntensor basis, printed multipliers (printed zeros not drawn)")
    fig.tight_layout()
    return fig


def for_display(table, *, decimals: int = 3, significant: int = 4, significant_columns=(), zero_below: float = 1e-14):
    """A copy of ``table`` (a :class:`pandas.DataFrame`) rounded for display, so that shown
    outputs are stable.

    Magnitudes below ``zero_below`` (floating-point noise, e.g. a dot product
    that is zero by construction) become 0. Float columns whose non-zero
    magnitudes then all lie in ``[0.01, 1e6]`` are rounded to ``decimals``
    decimals (pixels, millimetres); the others, and those named in
    ``significant_columns`` (ratios), to ``significant`` significant digits.
    Other columns are left as they are.
    """
    import pandas as pd

    out = table.copy()
    for name in out.columns:
        col = out[name]
        if not pd.api.types.is_float_dtype(col):
            continue
        col = col.where(~(col.abs() < zero_below), 0.0)
        mags = col.abs()[(col != 0) & np.isfinite(col)]
        if name in significant_columns or (len(mags) and (mags.min() < 0.01 or mags.max() > 1e6)):
            out[name] = col.map(lambda x: float(f"{x:.{significant}g}") if np.isfinite(x) else x)
        else:
            out[name] = col.round(decimals)
    return out


def _format_number(x: float, tolerance: float, significant: int) -> str:
    """One number, to the decimal one finer than ``tolerance`` (which then resolves it),
    or to ``significant`` digits when there is no tolerance or the number is huge."""
    x = float(x)
    if not np.isfinite(x) or tolerance <= 0 or abs(x) >= 1e7:
        return f"{x:.{significant}g}"
    decimals = max(0, 1 - int(np.floor(np.log10(tolerance))))
    return f"{x:.{decimals}f}"


def format_quantity(x, tolerance: float = 0.0, *, significant: int = 4) -> str:
    """A finding's value or reference as text (:class:`stereocal.audit.Finding`).

    A number is shown to the decimal one finer than ``tolerance``, or to
    ``significant`` digits without one; a pair ``(low, high)`` as a range
    ``low to high``, or as ``>= low`` / ``<= high`` when the other end is infinite.
    """
    if not isinstance(x, tuple):
        return _format_number(x, tolerance, significant)
    low, high = (_format_number(v, tolerance, significant) for v in x)
    if np.isinf(x[1]):
        return f">= {low}"
    if np.isinf(x[0]):
        return f"<= {high}"
    return f"{low} to {high}"


def findings_for_display(table, *, significant: int = 4):
    """The findings table of :func:`stereocal.audit.findings` with ``value``, ``reference``
    and ``tolerance`` as text (:func:`format_quantity`), for a notebook."""
    out = table.copy()
    for column in ("value", "reference"):
        out[column] = [format_quantity(x, t, significant=significant) for x, t in zip(table[column], table["tolerance"])]
    out["tolerance"] = [f"+-{t:.2g}" if t else "" for t in table["tolerance"]]
    return out


def finding_line(finding, *, significant: int = 4) -> str:
    """One :class:`stereocal.audit.Finding` as a line of text: verdict, check, value,
    what it is held against, and the paper's quoted words."""
    unit = f" {finding.unit}" if finding.unit else ""
    tol = f" +-{finding.tolerance:.2g}" if finding.tolerance else ""
    value = format_quantity(finding.value, finding.tolerance, significant=significant)
    reference = format_quantity(finding.reference, finding.tolerance, significant=significant)
    return (f"[{finding.verdict.upper()}] {finding.check}: {value}{unit} "
            f"(against {reference}{tol}{unit}; the paper: {finding.claim})")


def plain_claim(claim: str) -> str:
    """A finding's quote of the paper (:func:`stereocal.audit.transcription.quote`) in plain English.

    Each ``key: printed text`` part of the quote becomes the English of :data:`PLAIN_WORDS`:
    the transcription's internal keys (``fig4_linear_mean``) are dropped, a printed order
    keeps its camera and direction (``order left P`` becomes ``left camera, P``). A part
    without printed text (a paraphrase in English) is kept as it is.

    Parameters
    ----------
    claim : str
        ``Finding.claim``.

    Returns
    -------
    str

    Raises
    ------
    InputError
        If a part is in Chinese and has no English in :data:`PLAIN_WORDS`: no
        untranslated text is printed.
    """
    parts = []
    for part in claim.split("; "):
        key, _, text = part.partition(": ")
        if text in PLAIN_WORDS:
            words = key.split()
            label = f"{words[1]} camera, {words[2]}: " if words[0] == "order" and len(words) == 3 else ""
            parts.append(label + PLAIN_WORDS[text])
        elif _CJK.search(part):
            raise InputError(f"plain_claim: no English for the printed words {part!r}")
        else:
            parts.append(part)
    return "; ".join(parts)


def is_test(finding) -> bool:
    """Whether a :class:`stereocal.audit.Finding` tests something: False for a check that holds by
    construction of the study, whose ``check`` says so ("not a test", e.g. the linear model's mean
    matched by the choice of lens)."""
    return "not a test" not in finding.check


def verdict_word(finding) -> str:
    """The finding's verdict, in words that claim no test where it is none (:func:`is_test`):
    ``"reproduces"``, but ``"matches"`` for a check that cannot fail."""
    return finding.verdict if is_test(finding) else _NO_TEST_WORDS.get(finding.verdict, finding.verdict)


def plain_finding_line(finding, *, significant: int = 4) -> str:
    """:func:`finding_line` in plain English, labelled by what it is.

    The label is the verdict (``[REPRODUCES]``, ``[DOES NOT REPRODUCE]``), or ``[NO TEST]``
    for a check that cannot fail (:func:`is_test`); the paper's words are given in
    English (:func:`plain_claim`).

    Parameters
    ----------
    finding : stereocal.audit.Finding
    significant : int
        Significant digits of a value without tolerance (:func:`format_quantity`).

    Returns
    -------
    str
    """
    unit = f" {finding.unit}" if finding.unit else ""
    tol = f" +-{finding.tolerance:.2g}" if finding.tolerance else ""
    value = format_quantity(finding.value, finding.tolerance, significant=significant)
    reference = format_quantity(finding.reference, finding.tolerance, significant=significant)
    label = finding.verdict.upper() if is_test(finding) else "NO TEST"
    return (f"[{label}] {finding.check}: {value}{unit} "
            f"(against {reference}{tol}{unit}; the paper: {plain_claim(finding.claim)})")
