"""The pipeline diagram of Section 4 builds, names its equations, reads left to right, keys its
colours in words, and closes."""

import matplotlib.pyplot as plt

from stereocal.diagrams import (
    _ARROWS,
    _BOXES,
    PIPELINE_ROLES,
    PIPELINE_TITLE,
    plot_pipeline,
)


def test_pipeline_builds_with_every_equation_and_closes():
    fig = plot_pipeline()
    try:
        assert tuple(fig.get_size_inches()) == (12.0, 5.4)
        texts = [t.get_text() for ax in fig.axes for t in ax.texts]
        for eq in ("eq. 5", "eq. 6", "eq. 7", "eq. 8", "eq. 9", "eqs. 6-7"):
            assert eq in texts, f"no box labelled {eq}"
        assert fig.get_suptitle() == PIPELINE_TITLE and "?" in PIPELINE_TITLE
        assert any("81" in t for t in texts) and any("21" in t for t in texts)  # the sweep, the central points
        assert any("Order sweep" in t for t in texts)  # the sweep is drawn as a loop, and named
        for _, _, tag in PIPELINE_ROLES.values():  # each kind of box is named in words, not by colour alone
            assert tag in texts, f"no box tagged {tag!r}"
        legend = fig.axes[0].get_legend()
        assert all(h.get_facecolor()[3] > 0 for h in legend.legend_handles[:len(PIPELINE_ROLES)])  # filled
        for start, end, _ in _ARROWS:  # each row reads left to right: its arrows join neighbours rightwards
            assert _BOXES[start].row == _BOXES[end].row and _BOXES[end].column == _BOXES[start].column + 1
        fig.canvas.draw()  # every mathtext label parses
    finally:
        plt.close(fig)
    assert not plt.fignum_exists(fig.number)
