"""The study's canonical results: every finding the README, notebook 10 or a notebook's conclusion states.

``make findings`` runs every setting the findings need (:mod:`.settings`: synthetic
rigs over 30 seeds, the real data sets over 10 draws of 5 folds) in parallel
(:mod:`.runs`), computes one row per finding and quantity with the study's
verdict rule (:mod:`.rows`, :mod:`stereocal.verdict`) and writes

* ``data/findings.csv``: the rows (``id, finding, quantity, setting, statistic,
  estimate, low, high, n, scheme, verdict``, and for real data the ratio's range
  over the fold draws and the number of points);
* ``data/findings_seeds.csv``, ``data/findings_points.csv``,
  ``data/findings_draws.csv``: the per-seed, per-point and per-draw values every
  row is computed from.

The notebooks read these files (:func:`load`); a sentence that concludes renders
a row (:mod:`.text`), and a notebook's closing bullets are :func:`conclusion` (:mod:`.conclusions`). A run with another master seed writes its rows beside them
(``data/findings_master<k>.csv``) to show which verdicts survive a new draw.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..io import replacing, study_path
from .rows import ROW_COLUMNS, RowSpec, compute_rows, row_specs
from .conclusions import CONCLUSIONS, conclusion, conclusion_ids, fig4_words
from .runs import run_all
from .settings import N_SEEDS, REAL, SYNTHETIC, seeds_of
from .text import (STATEMENTS, describe, held_out_table, ratio_grid, render, rows_frame, seed_curve, seed_ranking,
                   seed_summary, stated_ids, statements_markdown)

__all__ = ["ROW_COLUMNS", "RowSpec", "row_specs", "compute_rows", "run_all", "N_SEEDS", "SYNTHETIC", "REAL",
           "seeds_of", "RUN_TABLES", "load", "load_runs", "write_findings", "describe", "render", "STATEMENTS",
           "statements_markdown", "stated_ids", "rows_frame", "seed_summary", "seed_curve", "seed_ranking", "ratio_grid",
           "held_out_table", "CONCLUSIONS", "conclusion", "conclusion_ids", "fig4_words"]

#: The run tables and their file names in ``data/``.
RUN_TABLES = {"seeds": "findings_seeds.csv", "points": "findings_points.csv", "draws": "findings_draws.csv",
              "uncertainty": "findings_uncertainty.csv"}


def _name(master_seed: int) -> str:
    return "findings.csv" if master_seed == 0 else f"findings_master{master_seed}.csv"


def load(master_seed: int = 0, folder=None) -> pd.DataFrame:
    """The committed findings table, indexed by row id."""
    folder = Path(folder) if folder is not None else study_path("data")
    return pd.read_csv(folder / _name(master_seed), keep_default_na=False,
                       na_values={c: [""] for c in ("estimate", "low", "high", "draw_low", "draw_high", "n_points")}
                       ).set_index("id")


def load_runs(folder=None) -> dict[str, pd.DataFrame]:
    """The committed run tables (master seed 0)."""
    folder = Path(folder) if folder is not None else study_path("data")
    return {k: pd.read_csv(folder / name) for k, name in RUN_TABLES.items()}


def _write(table: pd.DataFrame, path: Path) -> None:
    with replacing(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g", lineterminator="\n")


def write_findings(master_seed: int = 0, *, folder=None, jobs: int = 2, progress: bool = False) -> pd.DataFrame:
    """Run every setting for ``master_seed`` and write the tables (see the module docstring).

    The rows are computed from the run tables as written (10 significant
    digits), so that recomputing them from the committed files gives the
    committed rows exactly. Master seed 0 writes the run tables too; another
    master seed only its rows.
    """
    folder = Path(folder) if folder is not None else study_path("data")
    runs = run_all(master_seed, jobs=jobs, progress=progress)
    if master_seed == 0:
        for key, name in RUN_TABLES.items():
            _write(runs[key], folder / name)
        runs = load_runs(folder)
    else:
        scratch = study_path("build", f"findings_master{master_seed}")
        scratch.mkdir(parents=True, exist_ok=True)
        for key, name in RUN_TABLES.items():
            _write(runs[key], scratch / name)
        runs = load_runs(scratch)
    rows = compute_rows(runs)
    _write(rows, folder / _name(master_seed))
    return rows
