"""Sentences and tables rendered from rows of the findings table, so that no stated number or
direction drifts from the row it rests on.

A template is Markdown with fields that name a row by its id:

``{r:ID}``
    the estimate with its 95 % interval, ``0.42 [0.32, 0.55]``;
``{inv:ID}``
    a ratio's inverse, ``2.4 [1.8, 3.1]`` (for "N times smaller");
``{e:ID}``, ``{lo:ID}``, ``{hi:ID}``, ``{n:ID}``
    the estimate, the interval's ends, the count it rests on;
``{dr:ID}``
    the ratio's range over fold draws, ``0.91-1.89``;
``{v:ID|lower words|higher words|equivalent words|not-resolved words}``
    the words for the row's verdict (:mod:`stereocal.verdict`);
``{w:NAME}``
    a word or number of the notebook's own run, given by name to :func:`render`
    (``words={"cv_orders": "left 4/4, right 4/4"}``): what one seed's verdict says,
    beside the rows of the table.

A format spec may follow the id after a semicolon (``{e:ID;.3f}``; default
``.2f``, or ``.3g`` for measurements that are not ratios; a ``{w:NAME}`` without one
is its value as text). Ids and names have no spaces.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from ..errors import InputError
from ..verdict import PHRASES, VERDICTS, relation
from .statements import STATEMENTS

__all__ = ["render", "describe", "STATEMENTS", "statements_markdown", "stated_ids", "field_ids", "rows_frame",
           "seed_summary", "seed_curve", "seed_ranking", "ratio_grid", "held_out_table"]

_FIELD = re.compile(r"\{(r|inv|e|lo|hi|n|dr|v|w):([^{}|;\s]+)(?:;([^{}|]+))?((?:\|[^{}|]*){4})?\}")


def _spec(row, spec):
    if spec:
        return spec
    if row["verdict"] == "":
        return ".3g"
    return f".{_ratio_decimals(row['estimate'], row['low'], row['high'])}f"


def _ratio_decimals(estimate: float, low: float, high: float) -> int:
    """Decimals for a ratio and its interval: 2, or more (up to 4) for a ratio below 0.1 (two significant
    digits) and for an interval that 2 decimals would print as the estimate (0.0593 [0.0551, 0.0637] is not
    0.06 [0.06, 0.06])."""
    digits = 2
    if np.isfinite(estimate) and 0 < abs(estimate) < 0.1:
        digits = max(digits, int(-np.floor(np.log10(abs(estimate)))) + 1)
    while digits < 4 and low != high and (round(low, digits) == round(estimate, digits)
                                          or round(high, digits) == round(estimate, digits)):
        digits += 1
    return min(digits, 4)


def _value(kind: str, row, spec, choices) -> str:
    fmt = _spec(row, spec)
    if kind == "r":
        return f"{row['estimate']:{fmt}} [{row['low']:{fmt}}, {row['high']:{fmt}}]"
    if kind == "inv":
        return f"{1 / row['estimate']:{fmt}} [{1 / row['high']:{fmt}}, {1 / row['low']:{fmt}}]"
    if kind == "e":
        return f"{row['estimate']:{fmt}}"
    if kind == "lo":
        return f"{row['low']:{fmt}}"
    if kind == "hi":
        return f"{row['high']:{fmt}}"
    if kind == "n":
        return f"{int(row['n'])}"
    if kind == "dr":
        return f"{row['draw_low']:{fmt}}-{row['draw_high']:{fmt}}"
    if row["verdict"] not in VERDICTS:
        raise InputError(f"findings: row {row.name} has no verdict to choose words by")
    return dict(zip(VERDICTS, choices.split("|")[1:]))[row["verdict"]]


def render(template: str, table: pd.DataFrame, words: dict | None = None) -> str:
    """The template with every field filled from ``table`` (indexed by row id).

    Parameters
    ----------
    template : str
        Markdown with fields (module docstring).
    table : pandas.DataFrame
        The findings table (:func:`stereocal.findings.load`).
    words : dict, optional
        The values of the template's ``{w:NAME}`` fields, by name.

    Returns
    -------
    str
    """
    def fill(m):
        kind, rid, spec, choices = m.groups()
        if kind == "w":
            if words is None or rid not in words:
                raise InputError(f"findings: no word {rid!r} given to fill the template")
            return f"{words[rid]:{spec}}" if spec else str(words[rid])
        if rid not in table.index:
            raise InputError(f"findings: no row {rid!r} in the findings table")
        return _value(kind, table.loc[rid], spec, choices or "")
    return _FIELD.sub(fill, template)


def field_ids(template: str) -> list[str]:
    """The row ids a template cites, in order (not the names of its ``{w:NAME}`` fields)."""
    return [m.group(2) for m in _FIELD.finditer(template) if m.group(1) != "w"]


def describe(rid: str, table: pd.DataFrame, *, lower: str = PHRASES[0], higher: str = PHRASES[1],
             equivalent: str = PHRASES[2], unresolved: str = PHRASES[3], other: pd.DataFrame | None = None) -> str:
    """``"paper (orders by CV) better than linear (normalised DLT): ratio 0.42 [0.32, 0.55], 30 seeds"``.

    With ``other`` (the table of a run with another master seed), a verdict that differs there is
    said to: ``"... (not robust: with other seeds or fold draws, not resolved against ...)"``.
    """
    row = table.loc[rid]
    a, _, b = row["quantity"].partition(" / ")
    unit = {"seeds": "seeds", "repeated k-fold": "fold draws"}.get(row["scheme"], "points")
    if row["verdict"] == "":
        return f"{row['quantity']}: {render('{r:' + rid + '}', table)}, {int(row['n'])} {unit}"
    def words(verdict):
        return relation(verdict, lower, higher, equivalent, unresolved)

    text = f"{a} {words(row['verdict'])} {b}: ratio {render('{r:' + rid + '}', table)}, {int(row['n'])} {unit}"
    if other is not None and other.loc[rid, "verdict"] != row["verdict"]:
        text += f" (not robust: with other seeds or fold draws, {words(other.loc[rid, 'verdict'])} {b})"
    return text


def statements_markdown(table: pd.DataFrame, statements=None) -> str:
    """The numbered findings, rendered."""
    statements = STATEMENTS if statements is None else statements
    return "\n".join(f"{k}. **{title}** {render(body, table)}" for k, (title, body) in enumerate(statements, 1))


def stated_ids(statements=None) -> set[str]:
    """Every row id the statements cite."""
    statements = STATEMENTS if statements is None else statements
    return {rid for title, body in statements for rid in field_ids(title + body)}


def rows_frame(table: pd.DataFrame, ids) -> pd.DataFrame:
    """Rows of the findings table for display: quantity, estimate, 95 % interval, verdict, n and scheme
    (and the range over fold draws where there is one)."""
    t = table.loc[list(ids)]
    out = pd.DataFrame({"quantity": t["quantity"], "estimate": t["estimate"], "95% low": t["low"],
                        "95% high": t["high"], "verdict": t["verdict"], "n": t["n"].astype(int),
                        "scheme": t["scheme"]}, index=t.index)
    if t["draw_low"].notna().any():
        out["draws: low"], out["draws: high"] = t["draw_low"], t["draw_high"]
    return out


def seed_summary(seeds: pd.DataFrame, settings, methods, statistic: str = "mean_dist") -> pd.DataFrame:
    """Per setting and method, the mean of a per-seed statistic over the seeds with its 95 % bootstrap
    interval (:func:`~stereocal.verdict.mean_over_seeds`): ``setting, method, mean, low, high, n``."""
    from ..verdict import mean_over_seeds

    rows = []
    for setting in settings:
        here = seeds[(seeds["setting"] == setting) & (seeds["statistic"] == statistic)]
        for method in methods:
            values = here.loc[here["method"] == method, "value"].to_numpy()
            if len(values) < 2:
                continue
            c = mean_over_seeds(values)
            rows.append({"setting": setting, "method": method, "mean": c.estimate, "low": c.low, "high": c.high,
                         "n": c.n})
    return pd.DataFrame(rows, columns=["setting", "method", "mean", "low", "high", "n"])


def seed_curve(seeds: pd.DataFrame, settings, values, methods, statistic: str = "mean_dist") -> pd.DataFrame:
    """Per-seed means of some settings as a scan of one parameter.

    Parameters
    ----------
    seeds : pandas.DataFrame
        The per-seed run table (``findings.load_runs()["seeds"]``).
    settings : sequence of str
        Setting keys, one per value of the parameter (``["noise-0.1", "lens-1"]``).
    values : sequence of float
        The parameter's value of each setting, in the same order.
    methods : sequence of str
    statistic : str

    Returns
    -------
    pandas.DataFrame
        :func:`seed_summary` of the settings and methods, with a column ``value``
        (each row's parameter value), as :func:`stereocal.plots.plot_scan` reads it.
    """
    settings = list(settings)
    out = seed_summary(seeds, settings, methods, statistic)
    return out.assign(value=out["setting"].map(dict(zip(settings, values))))


def seed_ranking(seeds: pd.DataFrame, settings: dict, methods: dict, columns=("protocol", "lens"),
                 statistic: str = "mean_dist") -> pd.DataFrame:
    """:func:`seed_summary` with display names: each method renamed, each setting described by labels.

    Parameters
    ----------
    seeds : pandas.DataFrame
        The per-seed run table.
    settings : dict
        Setting key to a tuple of labels, one per name of ``columns``
        (``{"fig4": ("21 test points", "strong lens (default)")}``).
    methods : dict
        Method key to its display name.
    columns : sequence of str
        The names of the label columns.
    statistic : str

    Returns
    -------
    pandas.DataFrame
        ``setting, method, mean, low, high, n`` and the label columns; ``method`` holds the display names.
    """
    out = seed_summary(seeds, list(settings), list(methods), statistic)
    out["method"] = out["method"].map(methods)
    out[list(columns)] = out["setting"].map(settings).tolist()
    return out


def ratio_grid(table: pd.DataFrame, settings: dict, methods, *, reference: str = "oracle",
               text: bool = False) -> pd.DataFrame:
    """The rows ``<setting>:<method>/<reference>`` of the findings table as a grid.

    Parameters
    ----------
    table : pandas.DataFrame
        The findings table.
    settings : dict
        Row label of the grid to setting key (``{"strong lens (default)": "lens-1"}``).
    methods : sequence of str
        The grid's columns.
    reference : str
        The ratio's denominator.
    text : bool
        False: each cell is the row's estimate (a number); True: its estimate and 95 %
        interval as :func:`render` writes them, ``"1.48 [1.37, 1.62]"``.

    Returns
    -------
    pandas.DataFrame
        One row per setting (indexed by its label), one column per method.
    """
    def cell(rid):
        return render("{r:" + rid + "}", table) if text else table.loc[rid, "estimate"]
    return pd.DataFrame({m: [cell(f"{k}:{m}/{reference}") for k in settings.values()] for m in methods},
                        index=list(settings))


def held_out_table(runs: dict, table: pd.DataFrame, settings, *, reference: str = "linear") -> pd.DataFrame:
    """Real data: per setting and method, the held-out RMS (over points, each point's error averaged
    over the fold draws) and the row ``<setting>:<method>/<reference>`` of the findings table (ratio,
    95 % interval, range over draws, verdict); the reference itself has ratio 1."""
    points = runs["points"]
    rows = []
    for setting in settings:
        here = points[points["setting"] == setting]
        for method, g in here.groupby("method", sort=False):
            rid = f"{setting}:{method}/{reference}"
            row = {"data set": setting.split("-", 1)[1], "method": method,
                   "rms": float(np.sqrt(np.nanmean(g["value"].to_numpy() ** 2))), "scheme": g["scheme"].iloc[0]}
            if rid in table.index:
                r = table.loc[rid]
                row.update({f"rms / {reference}": r["estimate"], "95% low": r["low"], "95% high": r["high"],
                            "draw low": r["draw_low"], "draw high": r["draw_high"], "verdict": r["verdict"]})
            elif method == reference:
                row.update({f"rms / {reference}": 1.0, "95% low": 1.0, "95% high": 1.0})
            else:
                continue
            rows.append(row)
    return pd.DataFrame(rows)
