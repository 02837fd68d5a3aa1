"""The study's figure style: a colour-blind-safe palette with one colour and marker per
method, and :func:`save_figure`, which writes PNG and SVG reproducibly (no timestamps,
fixed SVG ids), so re-running a notebook changes no tracked file unless a result changed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl

from ..io import output_path, replacing

__all__ = ["METHOD_COLORS", "METHOD_MARKERS", "METHOD_LABELS", "use_study_style", "save_figure"]


#: Okabe & Ito's colour-blind-safe palette, one colour per method (with distinct markers).
METHOD_COLORS = {"linear": "#D55E00", "paper": "#0072B2", "paper_fixed": "#56B4E9", "tsai": "#E69F00",
                 "tsai_full": "#000000", "opencv": "#009E73", "opencv_k1": "#56B4E9", "opencv_tilted": "#882255",
                 "oracle": "#999999", "iterative": "#CC79A7", "improved": "#CC79A7", "radial": "#332288",
                 "soloff": "#44AA99", "openptv": "#AA4499"}
METHOD_MARKERS = {"linear": "s", "paper": "o", "paper_fixed": "v", "tsai": "^", "tsai_full": "<", "opencv": "D",
                  "opencv_k1": "d", "opencv_tilted": "P", "oracle": "x", "iterative": ">", "improved": "*",
                  "radial": "h", "soloff": "p", "openptv": "X"}
METHOD_LABELS = {"linear": "linear (DLT)", "paper": "paper's correction", "tsai": "Tsai two-step",
                 "tsai_full": "Tsai, full refinement", "opencv": "OpenCV full model", "opencv_k1": "OpenCV k1 only",
                 "opencv_tilted": "OpenCV tilted sensor", "oracle": "oracle (true cameras)",
                 "improved": "improved variant", "radial": "radial first step",
                 "soloff": "Soloff volume polynomial", "openptv": "OpenPTV"}


def use_study_style(*, precision: int | None = None, width: int | None = None,
                    max_colwidth: int | None = None) -> None:
    """Matplotlib settings shared by all notebooks (deterministic SVG output), and pandas's display.

    Parameters
    ----------
    precision, width, max_colwidth : int, optional
        pandas's ``display.precision``, ``display.width`` and ``display.max_colwidth``
        for the notebook's tables; each left as it is when not given.
    """
    mpl.rcParams.update({
        "figure.dpi": 100, "savefig.dpi": 110, "figure.figsize": (7.5, 4.5),
        "axes.grid": True, "grid.alpha": 0.3, "axes.titlesize": 11, "axes.labelsize": 10,
        "legend.fontsize": 9, "svg.hashsalt": "stereocal", "svg.fonttype": "none",
    })
    options = {"precision": precision, "width": width, "max_colwidth": max_colwidth}
    if any(v is not None for v in options.values()):
        import pandas as pd

        for name, value in options.items():
            if value is not None:
                pd.set_option(f"display.{name}", value)


def save_figure(fig, name: str, folder=None, *, formats=("png", "svg")) -> list[Path]:
    """Write ``figures/<name>.png`` and ``.svg`` (:func:`~stereocal.io.output_path`) without run-dependent metadata.

    Figures drawn over photographs are better kept as PNG only (``formats=("png",)``):
    an SVG would embed the picture as a bitmap anyway, several times larger.
    """
    folder = Path(folder) if folder is not None else output_path("figures")
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    meta = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}
    for ext in formats:
        path = folder / f"{name}.{ext}"
        with replacing(path) as tmp:  # never a half-written figure for a reader
            fig.savefig(tmp, metadata=meta[ext], bbox_inches="tight")
        paths.append(path)
    return paths
