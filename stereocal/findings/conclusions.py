"""The closing words of the study notebooks, rendered from rows of the findings table.

Each notebook's "What this notebook showed" (or "In plain words") is a list of bullets,
templates of :mod:`.text`: every number and direction is a row of ``data/findings.csv``,
or, where a notebook reruns one seed itself (notebook 04's Fig. 4), a word of that run
given by name (``{w:NAME}``, :func:`fig4_words`). The notebook calls :func:`conclusion`;
nothing here is a number of its own, except the paper's printed values.
"""

from __future__ import annotations

from ..verdict import PHRASES, SHORT_PHRASES

import pandas as pd

from ..errors import InputError
from .text import render

__all__ = ["CONCLUSIONS", "conclusion", "conclusion_ids", "fig4_words"]

_BETTER = "|".join(PHRASES)
_SHORT = "|".join(SHORT_PHRASES)

#: Per notebook (its file name without ``.ipynb``), the bullets of its conclusion.
CONCLUSIONS: dict[str, list[str]] = {
    "04_fig4": [
        "- With the strong lens, over 30 seeds, the paper's method's error is {r:fig4:paper/linear_m34} times its DLT's "
        "({v:fig4:paper/linear_m34|" + _SHORT + "}) and {r:fig4:paper/tsai} times Tsai's "
        "({v:fig4:paper/tsai|" + _SHORT + "}), without non-linear optimisation. With the typical lens it is "
        "{r:fig4-typical:paper/linear_m34} times the DLT's ({v:fig4-typical:paper/linear_m34|" + _SHORT
        + "}) and {r:fig4-typical:paper/tsai} times Tsai's: Tsai's two-step method is "
        "{v:fig4-typical:paper/tsai|worse than|better than|equivalent to|not resolved against} the paper's method there.",
        "- The corrected range within +-1 mm {w:corrected_range} with the cross-validated orders "
        "({w:cv_orders}) and {w:printed_range} with the printed ones on this seed; "
        "over 30 seeds the printed orders give {r:fig4:paper_printed/paper} times the error.",
        "- The linear model's description: under reading A the mean {w:linear_mean} (by the choice of lens: no "
        "test), 'mostly too large' {w:linear_too_large} and the range {w:linear_range}; under reading B the mean {w:central_mean}, "
        "'mostly too large' {w:central_too_large} and the range {w:central_range}.",
        "- The corrected mean of -0.546 um {w:corrected_mean} only in that this run's mean, "
        "{w:signed_mean;.3f} mm, lies within two standard errors ({w:se_of_mean;.3f} mm) of it; "
        "no sample of {w:n_coordinates} coordinates resolves a micrometre (over 30 seeds: "
        "{r:fig4:paper.signed_mean;.3f} mm).",
    ],
    "05_where_it_works": [
        "- The paper's method needs a strong lens and little noise: at 1 px of noise it is "
        "{v:noise-1:paper/tsai|" + _BETTER + "} Tsai.",
        "- It does not extrapolate, because its camera is the first step's. Relative to the linear model its error grows "
        "to {r:off-20:paper/linear} at 20 mm off the faces and {r:off-40:paper/linear} at 40 mm "
        "({v:off-40:paper/linear|" + _BETTER + "} it), while OpenCV stays at {r:off-40:opencv/oracle;.3f} times the "
        "floor. Calibrated within 100 mm of the block's corner, it is {v:extent-100:paper/opencv|" + _BETTER + "} "
        "OpenCV ({r:extent-100:paper/opencv}), and OpenCV is {r:extent-100:opencv/oracle} times the floor.",
    ],
    "07_real_data": [
        "- Against the linear model, the paper's method: bailus {r:real-bailus:paper/linear}, bailus_dense "
        "{r:real-bailus_dense:paper/linear}, MyPTV {r:real-myptv:paper/linear} ({v:real-myptv:paper/linear|" + _SHORT
        + "}), Heikkila {r:real-heikkila:paper/linear}; the improved variant: bailus "
        "{r:real-bailus:improved/linear}, bailus_dense {r:real-bailus_dense:improved/linear}, MyPTV "
        "{r:real-myptv:improved/linear}, Heikkila {r:real-heikkila:improved/linear}.",
        "- OpenCV against the linear model: bailus {r:real-bailus:opencv/linear}, bailus_dense "
        "{r:real-bailus_dense:opencv/linear}, MyPTV {r:real-myptv:opencv/linear}, Heikkila {r:real-heikkila:opencv/linear}.",
        "- The improved variant against OpenCV: {v:real-bailus:improved/opencv|" + _SHORT + "} on bailus "
        "({r:real-bailus:improved/opencv}), {v:real-bailus_dense:improved/opencv|" + _SHORT + "} on "
        "bailus_dense ({r:real-bailus_dense:improved/opencv}), {v:real-myptv:improved/opencv|" + _SHORT + "} "
        "on MyPTV ({r:real-myptv:improved/opencv}), {v:real-heikkila:improved/opencv|" + _SHORT + "} on "
        "Heikkila's camera ({r:real-heikkila:improved/opencv}).",
        "- Tsai's two-step method against the linear model: bailus {r:real-bailus:tsai/linear}, bailus_dense "
        "{r:real-bailus_dense:tsai/linear}, MyPTV {r:real-myptv:tsai/linear}, Heikkila {r:real-heikkila:tsai/linear}.",
        "- The radial first step against the paper's method: bailus {r:real-bailus:radial/paper}, bailus_dense "
        "{r:real-bailus_dense:radial/paper}, MyPTV {r:real-myptv:radial/paper}, Heikkila {r:real-heikkila:radial/paper}; "
        "the Soloff volume polynomial against it: bailus_dense {r:real-bailus_dense:soloff/paper}, MyPTV "
        "{r:real-myptv:soloff/paper} ({v:real-myptv:soloff/paper|" + _SHORT + "}), Heikkila "
        "{r:real-heikkila:soloff/paper}; OpenPTV's camera against OpenCV: bailus {r:real-bailus:openptv/opencv}, "
        "bailus_dense {r:real-bailus_dense:openptv/opencv}, MyPTV {r:real-myptv:openptv/opencv} "
        "({v:real-myptv:openptv/opencv|" + _SHORT + "}), Heikkila {r:real-heikkila:openptv/opencv}.",
        "- Tested on MyPTV's top level, outside the image region the two deeper levels cover, the paper's polynomial "
        "extrapolates: {r:split-myptv_top:paper/linear;.0f} times the linear model's RMS, and the radial first step's "
        "(orders up to 6) {r:split-myptv_top:radial/linear;.0f} times. At the bailus border it is "
        "{v:split-bailus_border:paper/opencv|" + _BETTER + "} OpenCV "
        "({r:split-bailus_border:paper/opencv}).",
    ],
}


def conclusion(notebook: str, table: pd.DataFrame, words: dict | None = None, *, templates=None) -> str:
    """A notebook's conclusion as Markdown: its bullets, rendered one per line.

    Parameters
    ----------
    notebook : str
        The notebook's file name without ``.ipynb`` (``"05_where_it_works"``).
    table : pandas.DataFrame
        The findings table (:func:`stereocal.findings.load`).
    words : dict, optional
        The values of the ``{w:NAME}`` fields (:func:`fig4_words` for notebook 04).
    templates : dict, optional
        Bullets per notebook in place of :data:`CONCLUSIONS`.

    Returns
    -------
    str
    """
    templates = CONCLUSIONS if templates is None else templates
    if notebook not in templates:
        raise InputError(f"findings: no conclusion for notebook {notebook!r}; expected one of {sorted(templates)}")
    return "\n".join(render(line, table, words) for line in templates[notebook])


def conclusion_ids(field: str = "v", templates=None) -> set[str]:
    """The row ids the conclusions cite in fields of one kind (``"v"``: their verdicts)."""
    import re

    templates = CONCLUSIONS if templates is None else templates
    pattern = re.compile(r"\{" + field + r":([^{}|;\s]+)")
    return {rid for lines in templates.values() for line in lines for rid in pattern.findall(line)}


def fig4_words(checks, summary: pd.DataFrame, *, cv_orders: str, n_coordinates: int, corrected: str = "paper",
               printed: str = "paper 3/2, 3/3", linear: str = "linear",
               central: str = "linear, central points") -> dict:
    """The words of notebook 04's conclusion that one seed's Fig. 4 verdict gives.

    Parameters
    ----------
    checks : list of stereocal.audit.Finding
        :func:`stereocal.audit.fig4_verdict` of this run.
    summary : pandas.DataFrame
        :func:`stereocal.audit.fig4_summary` of this run.
    cv_orders : str
        The orders cross-validation chose (``"left 4/4, right 4/4"``).
    n_coordinates : int
        The number of test coordinates pooled (three per test point).
    corrected, printed, linear, central : str
        The method labels of ``summary``: the paper's method, with the printed orders, the
        linear model of reading A and the DLT on the central points (reading B).

    Returns
    -------
    dict
        ``corrected_range``, ``printed_range``, ``corrected_mean``, ``linear_mean``,
        ``linear_too_large``, ``linear_range``, ``central_mean``, ``central_too_large``,
        ``central_range``: each the verdict of the first check that starts with its label
        and what it checks, in the words of :func:`stereocal.plots.verdict_word`
        (``"matches"``, not ``"reproduces"``, for a check that cannot fail); ``cv_orders``,
        ``n_coordinates``, and ``signed_mean`` and ``se_of_mean`` of the corrected model (mm).
    """
    from ..plots.audit_figures import verdict_word

    def word(start):
        found = [f for f in checks if f.check.startswith(start)]
        if not found:
            raise InputError(f"fig4_words: no check starts with {start!r}")
        return verdict_word(found[0])

    return {"corrected_range": word(f"{corrected}: every coordinate"), "printed_range": word(f"{printed}: every coordinate"),
            "corrected_mean": word(f"{corrected}: signed mean"), "linear_mean": word(f"{linear}: mean 3-D error"),
            "linear_too_large": word(f"{linear}: most reconstructed"), "linear_range": word(f"{linear}: every coordinate"),
            "central_mean": word(f"{central}: signed mean"), "central_too_large": word(f"{central}: most reconstructed"),
            "central_range": word(f"{central}: every coordinate"), "cv_orders": cv_orders,
            "n_coordinates": int(n_coordinates), "signed_mean": float(summary.loc[corrected, "signed mean"]),
            "se_of_mean": float(summary.loc[corrected, "SE of mean"])}
