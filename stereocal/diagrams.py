"""Diagrams of the method, drawn with matplotlib patches and arrows only.

:func:`plot_pipeline` draws Section 4 of the paper as boxes and arrows in two rows, each
read left to right: the calibration (the three steps for each camera, eqs. 5-8, and the
triangulation of the calibration points, eq. 9, with the order sweep of step 2 drawn as a
loop back to the polynomials), then what a calibration does with new observations. Colours
are Okabe & Ito's colour-blind-safe palette, one per kind of step; every box is also tinted,
titled and tagged with its kind in words, so colour is never the only cue.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch, Patch
from matplotlib.path import Path

__all__ = ["plot_pipeline", "PIPELINE_TITLE", "PIPELINE_ROLES"]

PIPELINE_TITLE = "How does the paper's method turn pixels into 3-D points? Section 4, eqs. 5-9"

#: Kind of step -> (Okabe-Ito colour, legend label, tag written in each box of that kind).
PIPELINE_ROLES = {
    "data": ("#999999", "input data", "input"),
    "linear": ("#0072B2", "linear camera", "DLT"),
    "poly": ("#E69F00", "error polynomials", "polynomial"),
    "stereo": ("#009E73", "triangulation with both cameras", "stereo"),
    "result": ("#D55E00", "3-D points and the paper's check", "output"),
}
#: Colour of the order sweep's loop (Okabe-Ito reddish purple).
_LOOP_COLOR = "#CC79A7"

# The drawing is laid out in inches of the 12 x 5.4 inch figure: the calibration row (six
# boxes) on top, the row of new observations (five boxes) below, the legend at the bottom.
_WIDTH, _HEIGHT = 12.0, 5.4
_AXES_TOP = 0.92  # the top 8 % of the figure holds the title
_ROWS = {  # row -> (left edge of the first box, box width, gap between boxes, bottom, height)
    1: (0.15, 1.75, 0.23, 2.72, 1.22),
    2: (0.15, 2.02, 0.40, 0.62, 0.98),
}


@dataclass(frozen=True)
class _Box:
    column: int
    row: int
    role: str
    title: str
    body: str
    eq: str = ""

    @property
    def width(self) -> float:
        return _ROWS[self.row][1]

    @property
    def left(self) -> float:
        x0, w, gap, _, _ = _ROWS[self.row]
        return x0 + self.column * (w + gap)

    @property
    def bottom(self) -> float:
        return _ROWS[self.row][3]

    @property
    def height(self) -> float:
        return _ROWS[self.row][4]

    @property
    def top(self) -> float:
        return self.bottom + self.height

    @property
    def center_x(self) -> float:
        return self.left + self.width / 2

    def anchor(self, side: str) -> tuple[float, float]:
        """The middle of the box's ``"left"``, ``"right"``, ``"top"`` or ``"bottom"`` edge."""
        cy = self.bottom + self.height / 2
        return {"left": (self.left, cy), "right": (self.left + self.width, cy),
                "top": (self.center_x, self.top), "bottom": (self.center_x, self.bottom)}[side]


_BOXES = {
    "data": _Box(0, 1, "data", "Calibration data",
                 "world points $(X_w, Y_w, Z_w)$\nof the block and their\nobserved pixels $(u, v)$"),
    "dlt": _Box(1, 1, "linear", "Step 1: linear fit",
                "DLT on the ~21 points\nnearest the image\ncentre $\\rightarrow M_{initial}$", "eq. 5"),
    "error": _Box(2, 1, "poly", "Imaging error",
                  "project all points with\n$M_{initial}$: ideal pixels $(\\tilde u, \\tilde v)$;\n"
                  "$\\delta$ = ideal $-$ observed", "eq. 6"),
    "poly": _Box(3, 1, "poly", "Step 2: polynomials",
                 "$\\delta_u(u, v)$ of order $P$,\n$\\delta_v(u, v)$ of order $Q$,\nlinear least squares", "eq. 7"),
    "refit": _Box(4, 1, "linear", "Step 3: refit M",
                  "$\\tilde u = u + \\delta_u$, $\\tilde v = v + \\delta_v$;\nDLT on the corrected\n"
                  "pixels $\\rightarrow M$", "eq. 8"),
    "tri_cal": _Box(5, 1, "stereo", "Triangulate",
                    "the calibration points\nwith $M_L$ and $M_R$: 3-D\nerror vs. the known ones", "eq. 9"),
    "obs": _Box(0, 2, "data", "New observations", "pixels $(u, v)$ of a point\nin both images"),
    "correct": _Box(1, 2, "poly", "Correct",
                    "$\\tilde u = u + \\delta_u(u, v)$\n$\\tilde v = v + \\delta_v(u, v)$", "eqs. 6-7"),
    "tri_new": _Box(2, 2, "stereo", "Triangulate", "with $M_L$ and $M_R$\n(4 equations, SVD)", "eq. 9"),
    "points": _Box(3, 2, "result", "3-D points", "$(X, Y, Z)$ of the\nnew observations"),
    "step4": _Box(4, 2, "result", "Step 4 (Fig. 4)", "reconstruct 21 test points,\ncompare with measured ones"),
}

# (from, to, dashed): the arrows between neighbours of a row, left to right; the dashed one
# is the paper's final check.
_ARROWS = (
    ("data", "dlt", False), ("dlt", "error", False), ("error", "poly", False), ("poly", "refit", False),
    ("refit", "tri_cal", False),
    ("obs", "correct", False), ("correct", "tri_new", False), ("tri_new", "points", False),
    ("points", "step4", True),
)
_ARROW_STYLE = {"arrowstyle": "-|>", "mutation_scale": 13, "linewidth": 1.3, "color": "#333333"}
_LABEL_STYLE = {"fontsize": 8, "style": "italic", "color": "#333333"}


def _draw_box(ax, box: _Box) -> None:
    """One step: a rounded box tinted by its kind, a bold title, a body, an equation badge on its
    top edge and the kind in words at the lower right."""
    color, _, tag = PIPELINE_ROLES[box.role]
    ax.add_patch(FancyBboxPatch((box.left, box.bottom), box.width, box.height,
                                boxstyle="round,pad=0,rounding_size=0.08", linewidth=1.6,
                                edgecolor=color, facecolor=color + "33"))  # hex alpha: a light tint
    ax.text(box.left + 0.08, box.top - 0.08, box.title, ha="left", va="top", fontsize=9.5, fontweight="bold")
    ax.text(box.left + 0.08, box.top - 0.34, box.body, ha="left", va="top", fontsize=8.5, linespacing=1.35)
    if box.eq:
        ax.text(box.left + box.width - 0.1, box.top, box.eq, ha="right", va="center", fontsize=8,
                fontweight="bold", color="white",
                bbox={"boxstyle": "round,pad=0.18", "facecolor": color, "edgecolor": "none"})
    ax.text(box.left + box.width - 0.07, box.bottom + 0.05, tag, ha="right", va="bottom", fontsize=7,
            style="italic", color="#444444")


def _draw_arrow(ax, start, end, *, dashed: bool = False) -> None:
    ax.add_patch(FancyArrowPatch(start, end, linestyle="--" if dashed else "-", shrinkA=2, shrinkB=2,
                                 **_ARROW_STYLE))


def _draw_polyline(ax, points, *, color="#333333", dashed=False, width=1.3) -> None:
    """An arrow along straight segments through ``points`` (inches), its head at the last one."""
    path = Path(points, [Path.MOVETO] + [Path.LINETO] * (len(points) - 1))
    style = dict(_ARROW_STYLE, color=color, linewidth=width)
    ax.add_patch(FancyArrowPatch(path=path, linestyle="--" if dashed else "-", shrinkA=0, shrinkB=2, **style))


def _draw_sweep_loop(ax) -> None:
    """Step 2's order sweep: from the triangulation back over the row to the polynomials."""
    start, end = _BOXES["tri_cal"], _BOXES["poly"]
    y = start.top + 0.42
    _draw_polyline(ax, [(start.center_x, start.top), (start.center_x, y), (end.center_x, y), (end.center_x, end.top)],
                   color=_LOOP_COLOR, width=2.2)
    ax.text((start.center_x + end.center_x) / 2, y + 0.05,
            "Order sweep (step 2): next orders $P, Q$ of each camera,\nall $3^4 = 81$ combinations",
            ha="center", va="bottom", fontsize=8.5, fontweight="bold", color="#333333", linespacing=1.25)


def _draw_handover(ax) -> None:
    """The calibration, at the end of the first row, handed to the second: a bus from the
    triangulation's box down to the boxes that use it."""
    start, correct, tri = _BOXES["tri_cal"], _BOXES["correct"], _BOXES["tri_new"]
    y = (start.bottom + correct.top) / 2 + 0.05
    ax.plot([start.center_x, start.center_x, correct.center_x], [start.bottom, y, y], color="#333333", lw=1.3,
            solid_joinstyle="miter")
    _draw_arrow(ax, (correct.center_x, y), correct.anchor("top"))
    _draw_arrow(ax, (tri.center_x, y), tri.anchor("top"))
    ax.text(correct.center_x + 0.07, (y + correct.top) / 2, "$\\delta_u, \\delta_v$", ha="left", va="center",
            **_LABEL_STYLE)
    ax.text(tri.center_x + 0.07, (y + tri.top) / 2, "$M_L, M_R$", ha="left", va="center", **_LABEL_STYLE)
    ax.text(start.center_x - 0.1, y + 0.06,
            "the calibration: $M_L$, $M_R$ and the polynomials at the orders with the smallest 3-D error",
            ha="right", va="bottom", **_LABEL_STYLE)


def _draw_captions(ax) -> None:
    """Row captions, above each row's first box."""
    ax.text(_BOXES["data"].left, _BOXES["data"].top + 0.12,
            "1. Calibration, for each camera, left and right (Section 4, steps 1-3)", fontsize=9.5,
            style="italic", va="bottom")
    ax.text(_BOXES["obs"].left, _BOXES["obs"].top + 0.1, "2. Using the calibration", fontsize=9.5,
            style="italic", va="bottom")


def _draw_legend(ax) -> None:
    """The key to the tints, in one line under the drawing: filled swatches with words (each box
    also names its kind at its lower right), and the loop."""
    handles = [Patch(facecolor=c + "33", edgecolor=c, linewidth=1.6, label=f"{tag}: {label}")
               for c, label, tag in PIPELINE_ROLES.values()]
    handles.append(Line2D([], [], color=_LOOP_COLOR, lw=2.2, label="the order sweep's loop"))
    ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.15, 0.0), bbox_transform=ax.transData,
              ncol=len(handles), fontsize=7.5, frameon=False, handlelength=1.6, columnspacing=1.2,
              borderaxespad=0.0, title="Box colour and tag: the kind of step", title_fontsize=7.5,
              alignment="left")


def plot_pipeline():
    """Section 4 of the paper as a box-and-arrow diagram tied to its equations, in two rows
    read left to right.

    First row, the calibration: the calibration data; the DLT on the central points
    (eq. 5); the imaging error (eq. 6); the error polynomials (eq. 7); the corrected points
    and the refitted M (eq. 8), for each camera; the triangulation of the calibration points
    with both cameras (eq. 9). The order sweep of step 2 is a loop from the triangulation
    back to the polynomials over the 81 order combinations; the orders with the smallest
    3-D error make the calibration, handed down to the second row: new observations,
    corrected with the polynomials and triangulated, and the paper's step 4 check (Fig. 4).

    Returns
    -------
    matplotlib.figure.Figure
        A 12 x 5.4 inch figure with one axes (axis off), in inches as data units.
        Save it with :func:`stereocal.plots.save_figure`; close it with
        ``plt.close(fig)``.
    """
    fig = plt.figure(figsize=(_WIDTH, _HEIGHT))
    ax = fig.add_axes((0.0, 0.0, 1.0, _AXES_TOP))
    ax.set_xlim(0.0, _WIDTH)
    ax.set_ylim(0.0, _HEIGHT * _AXES_TOP)
    ax.set_axis_off()
    for box in _BOXES.values():
        _draw_box(ax, box)
    for start, end, dashed in _ARROWS:
        _draw_arrow(ax, _BOXES[start].anchor("right"), _BOXES[end].anchor("left"), dashed=dashed)
    _draw_sweep_loop(ax)
    _draw_handover(ax)
    _draw_captions(ax)
    _draw_legend(ax)
    fig.suptitle(PIPELINE_TITLE, fontsize=13, fontweight="bold", y=0.975)
    return fig
