"""Diagrams of the method, drawn with matplotlib patches and arrows only.

:func:`plot_pipeline` draws Section 4 of the paper as boxes and arrows: the three steps
for each camera (eqs. 5-8), the order sweep and triangulation of the stereo pair (eq. 9),
and what a calibration does with new observations. Colours are Okabe & Ito's
colour-blind-safe palette, one per kind of step, and every box also says in words what
it is, so the colours are never the only cue.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch, Patch

__all__ = ["plot_pipeline", "PIPELINE_TITLE", "PIPELINE_ROLES"]

PIPELINE_TITLE = "How does the paper's method turn pixels into 3-D points? Section 4, eqs. 5-9"

#: Kind of step -> (Okabe-Ito colour, legend label).
PIPELINE_ROLES = {
    "data": ("#999999", "data and evaluation"),
    "linear": ("#0072B2", "linear camera (DLT)"),
    "poly": ("#E69F00", "error polynomials"),
    "stereo": ("#009E73", "stereo pair, triangulation"),
    "select": ("#CC79A7", "order selection"),
    "new": ("#56B4E9", "new observations"),
    "result": ("#D55E00", "result"),
}

# The drawing is laid out in inches of the 12 x 5 inch figure: five columns, three rows.
_WIDTH, _HEIGHT = 12.0, 5.0
_COLUMN_X = (0.15, 2.57, 4.99, 7.41, 9.83)
_BOX_W = 2.02
_ROW_Y = {1: (2.78, 1.2), 2: (1.42, 0.94), 3: (0.12, 0.86)}  # row -> (bottom, height)


@dataclass(frozen=True)
class _Box:
    column: int
    row: int
    role: str
    title: str
    body: str
    eq: str = ""

    @property
    def left(self) -> float:
        return _COLUMN_X[self.column]

    @property
    def bottom(self) -> float:
        return _ROW_Y[self.row][0]

    @property
    def height(self) -> float:
        return _ROW_Y[self.row][1]

    def anchor(self, side: str, shift: float = 0.0) -> tuple[float, float]:
        """A point on the box's edge: ``"left"``, ``"right"``, ``"top"`` or ``"bottom"``,
        moved by ``shift`` inches along that edge (from its middle)."""
        cx, cy = self.left + _BOX_W / 2 + shift, self.bottom + self.height / 2 + shift
        return {"left": (self.left, cy), "right": (self.left + _BOX_W, cy),
                "top": (cx, self.bottom + self.height), "bottom": (cx, self.bottom)}[side]


_BOXES = {
    "data": _Box(0, 1, "data", "Calibration data",
                 "world points $(X_w, Y_w, Z_w)$\nof the block and their\nobserved pixels $(u, v)$"),
    "dlt": _Box(1, 1, "linear", "Step 1: linear fit",
                "DLT on the ~21 points\nnearest the image centre\n$\\rightarrow M_{initial}$", "eq. 5"),
    "error": _Box(2, 1, "poly", "Imaging error",
                  "project all points with $M_{initial}$:\nideal pixels $(\\tilde u, \\tilde v)$;\n"
                  "$\\delta$ = ideal $-$ observed", "eq. 6"),
    "poly": _Box(3, 1, "poly", "Step 2: polynomials",
                 "$\\delta_u(u, v)$ of order $P$,\n$\\delta_v(u, v)$ of order $Q$,\nby linear least squares", "eq. 7"),
    "refit": _Box(4, 1, "linear", "Step 3: refit M",
                  "$\\tilde u = u + \\delta_u$, $\\tilde v = v + \\delta_v$;\nDLT on the corrected\n"
                  "pixels $\\rightarrow M$", "eq. 8"),
    "pair": _Box(4, 2, "stereo", "Both cameras",
                 "left: $M_L$, $\\delta_{u,L}$, $\\delta_{v,L}$\nright: $M_R$, $\\delta_{u,R}$, $\\delta_{v,R}$"),
    "tri_cal": _Box(3, 2, "stereo", "Triangulate",
                    "the calibration points\n$\\rightarrow$ 3-D points, compared\nwith the known ones", "eq. 9"),
    "sweep": _Box(2, 2, "select", "Order sweep (step 2)",
                  "$P, Q \\in \\{2, 3, 4\\}$, both cameras:\n$3^4 = 81$ combinations;\nkeep the smallest 3-D error"),
    "chosen": _Box(1, 2, "linear", "The calibration",
                   "$M_L$, $M_R$ and the polynomials\nat the chosen orders\n(step 3 reports $M$)"),
    "obs": _Box(0, 3, "new", "New observations", "pixels $(u, v)$ of a point\nin both images"),
    "correct": _Box(1, 3, "poly", "Correct",
                    "$\\tilde u = u + \\delta_u(u, v)$\n$\\tilde v = v + \\delta_v(u, v)$", "eqs. 6-7"),
    "tri_new": _Box(2, 3, "stereo", "Triangulate", "with $M_L$ and $M_R$\n(4 equations, SVD)", "eq. 9"),
    "points": _Box(3, 3, "result", "3-D points", "$(X, Y, Z)$ of the\nnew observations"),
    "step4": _Box(4, 3, "data", "Step 4 (Fig. 4)", "reconstruct 21 test points,\ncompare with measured ones"),
}

# (from, side, shift, to, side, shift, label, dashed): the flow of Section 4. A shift (inches)
# moves an end along its edge, so that two arrows leaving one edge stay apart; dashed
# arrows are the sweep's loop and the paper's final check.
_ARROWS = (
    ("data", "right", 0.0, "dlt", "left", 0.0, "", False),
    ("dlt", "right", 0.0, "error", "left", 0.0, "", False),
    ("error", "right", 0.0, "poly", "left", 0.0, "", False),
    ("poly", "right", 0.0, "refit", "left", 0.0, "", False),
    ("refit", "bottom", 0.0, "pair", "top", 0.0, "left and right", False),
    ("pair", "left", 0.0, "tri_cal", "right", 0.0, "", False),
    ("tri_cal", "left", 0.0, "sweep", "right", 0.0, "", False),
    ("sweep", "top", 0.6, "poly", "bottom", -0.6, "next $P, Q$", True),
    ("sweep", "left", 0.0, "chosen", "right", 0.0, "", False),
    ("chosen", "bottom", -0.45, "correct", "top", -0.45, "polynomials", False),
    ("chosen", "bottom", 0.6, "tri_new", "top", -0.5, "$M_L, M_R$", False),
    ("obs", "right", 0.0, "correct", "left", 0.0, "", False),
    ("correct", "right", 0.0, "tri_new", "left", 0.0, "", False),
    ("tri_new", "right", 0.0, "points", "left", 0.0, "", False),
    ("points", "right", 0.0, "step4", "left", 0.0, "", True),
)


def _draw_box(ax, box: _Box) -> None:
    """One step: a rounded box tinted by its role, a bold title, a body and an equation badge."""
    color = PIPELINE_ROLES[box.role][0]
    ax.add_patch(FancyBboxPatch((box.left, box.bottom), _BOX_W, box.height,
                                boxstyle="round,pad=0,rounding_size=0.08", linewidth=1.6,
                                edgecolor=color, facecolor=color + "26"))  # hex alpha: a light tint
    top = box.bottom + box.height
    ax.text(box.left + 0.09, top - 0.08, box.title, ha="left", va="top", fontsize=9.5, fontweight="bold")
    ax.text(box.left + 0.09, top - 0.34, box.body, ha="left", va="top", fontsize=8.5, linespacing=1.35)
    if box.eq:
        ax.text(box.left + _BOX_W - 0.07, top - 0.08, box.eq, ha="right", va="top", fontsize=8,
                fontweight="bold", color="white",
                bbox={"boxstyle": "round,pad=0.18", "facecolor": color, "edgecolor": "none"})


def _draw_arrow(ax, start: tuple[float, float], end: tuple[float, float], label: str, dashed: bool) -> None:
    """An arrow between two box edges, its label beside its middle, on the side the line leaves free."""
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=13, linewidth=1.3,
                                 color="#333333", linestyle="--" if dashed else "-", shrinkA=2, shrinkB=2))
    if not label:
        return
    (x0, y0), (x1, y1) = start, end
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    style = {"fontsize": 8, "style": "italic", "color": "#333333"}
    if abs(x1 - x0) < 1e-9:  # vertical: to the right of the line
        ax.text(mx + 0.07, my, label, ha="left", va="center", **style)
    else:  # slanted: above the line, on the side away from its upper end
        rising = (x1 - x0) * (y1 - y0) > 0
        ax.text(mx + (-0.1 if rising else 0.1), my + 0.05, label, ha="right" if rising else "left", va="bottom",
                **style)


def _draw_lanes(ax) -> None:
    """Row captions: above the per-camera steps, and in the first column of the stereo row."""
    top = _ROW_Y[1][0] + _ROW_Y[1][1]
    ax.text(0.15, top + 0.12, "For each camera, left and right (Section 4, steps 1-3)", fontsize=9.5,
            style="italic", va="bottom")
    ax.text(0.15 + _BOX_W / 2, _ROW_Y[2][0] + _ROW_Y[2][1] / 2,
            "Stereo pair:\nchoose the orders\nby the 3-D error\nof the calibration\npoints", fontsize=9,
            style="italic", ha="center", va="center", linespacing=1.3)


def _draw_legend(ax) -> None:
    """The colour key, in the top right corner above the per-camera steps."""
    handles = [Patch(facecolor=c + "26", edgecolor=c, linewidth=1.6, label=label)
               for c, label in PIPELINE_ROLES.values()]
    ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(_WIDTH - 0.15, _ROW_Y[1][0] + _ROW_Y[1][1] + 0.04),
              bbox_transform=ax.transData, ncol=4, fontsize=7.5, frameon=False, handlelength=1.2,
              columnspacing=1.0, borderaxespad=0.0)


def plot_pipeline():
    """Section 4 of the paper as a box-and-arrow diagram tied to its equations.

    Top row: the three steps for one camera (the DLT on the central points, eq. 5;
    the imaging error, eq. 6; the error polynomials, eq. 7; the corrected points
    and the refitted M, eq. 8). Middle row: both cameras, triangulation of the
    calibration points (eq. 9) and the order sweep of step 2 (81 combinations,
    chosen by the reconstruction error), which yields the calibration. Bottom row:
    new observations, corrected with the polynomials and triangulated, and the
    paper's step 4 check (Fig. 4).

    Returns
    -------
    matplotlib.figure.Figure
        A 12 x 5 inch figure with one axes (axis off), in inches as data units.
        Save it with :func:`stereocal.plots.save_figure`; close it with
        ``plt.close(fig)``.
    """
    fig = plt.figure(figsize=(_WIDTH, _HEIGHT))
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.92))  # the top 8 % of the figure holds the title
    ax.set_xlim(0.0, _WIDTH)
    ax.set_ylim(0.0, _HEIGHT * 0.92)
    ax.set_axis_off()
    for box in _BOXES.values():
        _draw_box(ax, box)
    for start, start_side, start_shift, end, end_side, end_shift, label, dashed in _ARROWS:
        _draw_arrow(ax, _BOXES[start].anchor(start_side, start_shift), _BOXES[end].anchor(end_side, end_shift),
                    label, dashed)
    _draw_lanes(ax)
    _draw_legend(ax)
    fig.suptitle(PIPELINE_TITLE, fontsize=13, fontweight="bold", y=0.975)
    return fig
