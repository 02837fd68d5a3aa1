"""The pipeline diagram of Section 4 builds, names its equations, and closes."""

import matplotlib.pyplot as plt

from stereocal.diagrams import PIPELINE_TITLE, plot_pipeline


def test_pipeline_builds_with_every_equation_and_closes():
    fig = plot_pipeline()
    try:
        assert tuple(fig.get_size_inches()) == (12.0, 5.0)
        texts = [t.get_text() for ax in fig.axes for t in ax.texts]
        for eq in ("eq. 5", "eq. 6", "eq. 7", "eq. 8", "eq. 9", "eqs. 6-7"):
            assert eq in texts, f"no box labelled {eq}"
        assert fig.get_suptitle() == PIPELINE_TITLE and "?" in PIPELINE_TITLE
        assert any("81" in t for t in texts) and any("21" in t for t in texts)  # the sweep, the central points
        fig.canvas.draw()  # every mathtext label parses
    finally:
        plt.close(fig)
    assert not plt.fignum_exists(fig.number)
