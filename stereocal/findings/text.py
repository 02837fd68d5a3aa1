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
``{v:ID|lower words|higher words|indistinguishable words}``
    the words for the row's verdict (:mod:`stereocal.verdict`).

A format spec may follow the id after a semicolon (``{e:ID;.3f}``; default
``.2f``, or ``.3g`` for measurements that are not ratios). Ids have no spaces.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from ..errors import InputError
from .statements import STATEMENTS

__all__ = ["render", "describe", "STATEMENTS", "statements_markdown", "stated_ids", "field_ids", "rows_frame",
           "seed_summary", "held_out_table"]

_FIELD = re.compile(r"\{(r|inv|e|lo|hi|n|dr|v):([^{}|;\s]+)(?:;([^{}|]+))?((?:\|[^{}|]*){3})?\}")


def _spec(row, spec):
    return spec or (".2f" if row["verdict"] != "" else ".3g")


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
    lower, higher, same = choices.split("|")[1:]
    if row["verdict"] not in ("lower", "higher", "indistinguishable"):
        raise InputError(f"findings: row {row.name} has no verdict to choose words by")
    return {"lower": lower, "higher": higher, "indistinguishable": same}[row["verdict"]]


def render(template: str, table: pd.DataFrame) -> str:
    """The template with every field filled from ``table`` (indexed by row id)."""
    def fill(m):
        kind, rid, spec, choices = m.groups()
        if rid not in table.index:
            raise InputError(f"findings: no row {rid!r} in the findings table")
        return _value(kind, table.loc[rid], spec, choices or "")
    return _FIELD.sub(fill, template)


def field_ids(template: str) -> list[str]:
    """The row ids a template cites, in order."""
    return [m.group(2) for m in _FIELD.finditer(template)]


def describe(rid: str, table: pd.DataFrame, *, lower: str = "better than", higher: str = "worse than",
             same: str = "indistinguishable from", other: pd.DataFrame | None = None) -> str:
    """``"paper (orders by CV) better than linear (normalised DLT): ratio 0.42 [0.32, 0.55], 30 seeds"``.

    With ``other`` (the table of a run with another master seed), a verdict that differs there is
    said to: ``"...; with other seeds or fold draws: indistinguishable"``.
    """
    row = table.loc[rid]
    a, _, b = row["quantity"].partition(" / ")
    unit = {"seeds": "seeds", "repeated k-fold": "fold draws"}.get(row["scheme"], "points")
    if row["verdict"] == "":
        return f"{row['quantity']}: {render('{r:' + rid + '}', table)}, {int(row['n'])} {unit}"
    words = {"lower": lower, "higher": higher, "indistinguishable": same}
    text = f"{a} {words[row['verdict']]} {b}: ratio {render('{r:' + rid + '}', table)}, {int(row['n'])} {unit}"
    if other is not None and other.loc[rid, "verdict"] != row["verdict"]:
        text += f" (not robust: with other seeds or fold draws, {words[other.loc[rid, 'verdict']]} {b})"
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
