"""The canonical results table: what it holds, that it follows from its runs, that a rerun reproduces
its runs, that the README's findings are rendered from it, and that a reseeded run keeps every verdict
the README states."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from stereocal.findings import (ROW_COLUMNS, compute_rows, load, load_runs, render, row_specs, run_all, seeds_of,
                                stated_ids, statements_markdown)
from stereocal.findings.text import field_ids

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def table():
    return load()


@pytest.fixture(scope="module")
def runs():
    return load_runs()


def test_the_table_has_its_columns_and_enough_draws(table):
    """Every row names its finding, quantity, setting, statistic and scheme; seeds rows rest on at least
    20 seeds, repeated k-fold rows on at least 10 fold draws; a verdict only where a ratio is judged."""
    assert list(table.reset_index().columns) == ROW_COLUMNS
    assert set(table["scheme"]) <= {"seeds", "repeated k-fold", "loo", "fixed split"}
    assert (table.loc[table["scheme"] == "seeds", "n"] >= 20).all()
    assert (table.loc[table["scheme"] == "repeated k-fold", "n"] >= 10).all()
    assert (table.loc[table["scheme"].isin(["loo", "fixed split"]), "n"] >= 10).all()  # points
    judged = table["verdict"] != ""
    assert set(table.loc[judged, "verdict"]) <= {"lower", "higher", "equivalent", "not resolved"}
    counts = table["low"].isna() & table["high"].isna()  # a count of tests (within_3se) has no interval
    assert set(table.index[counts].str.rsplit(".", n=1).str[-1]) <= {"pt:within_3se"}
    assert ((table["low"] <= table["estimate"]) & (table["estimate"] <= table["high"]) | counts).all()
    ratio = table.loc[judged]
    assert (ratio.loc[ratio["verdict"] == "lower", "high"] < 1).all()
    assert (ratio.loc[ratio["verdict"] == "higher", "low"] > 1).all()
    assert list(table.index) == [s.id for s in row_specs()]


def test_the_rows_follow_from_the_committed_runs(table, runs):
    """Recomputing every row from the committed per-seed, per-point and per-draw values gives the table."""
    again = compute_rows(runs).set_index("id")
    numbers = ["estimate", "low", "high", "n", "draw_low", "draw_high", "n_points"]
    assert np.allclose(again[numbers].to_numpy(float), table[numbers].to_numpy(float), rtol=1e-9, equal_nan=True)
    assert (again["verdict"].fillna("") == table["verdict"]).all()


def test_a_rerun_reproduces_the_committed_runs(runs, table):
    """Three seeds of a few synthetic settings, rerun, give the committed per-seed errors; with them in
    place of the committed ones, the rows come out as committed. (A 3-seed estimate need not lie inside
    the 30-seed interval: a bootstrap over 3 seeds underestimates the spread, and 9 of these 40 rows
    would fall outside. What the rerun can promise is that the table is what the code computes.)"""
    keys = ["fig4", "lens-0.2", "off-20"]
    fresh = run_all(0, n_seeds=3, synthetic=keys, selection=[], real=[], uncertainty=[], jobs=1)["seeds"]
    committed = runs["seeds"]
    key = ["setting", "seed", "method", "statistic"]
    merged = fresh.merge(committed, on=key, suffixes=("", "_committed"))
    assert len(merged) == len(fresh) > 0
    assert np.allclose(merged["value"], merged["value_committed"], rtol=1e-6, atol=1e-9, equal_nan=True)
    replaced = pd.concat([fresh, committed]).drop_duplicates(subset=key, keep="first")
    specs = [s for s in row_specs() if s.setting in keys]
    again = compute_rows({"seeds": replaced}, specs).set_index("id")
    numbers = ["estimate", "low", "high"]
    assert np.allclose(again[numbers].to_numpy(float), table.loc[again.index, numbers].to_numpy(float), rtol=1e-5)
    assert (again["verdict"].fillna("") == table.loc[again.index, "verdict"]).all()


def test_the_real_runs_are_what_calibrate_computes(runs):
    """bailus's 26 labelled corners (leave-one-out: no fold draw to vary): a rerun of the calibrate
    command's evaluation gives the committed per-point errors of every method."""
    from stereocal.findings.runs import real_records

    points, _ = real_records("real-bailus", 0)
    fresh = pd.DataFrame(points)
    committed = runs["points"][runs["points"]["setting"] == "real-bailus"]
    merged = fresh.merge(committed, on=["setting", "point", "method"], suffixes=("", "_committed"))
    from stereocal.real import REAL_METHODS

    assert set(committed["method"]) == set(REAL_METHODS)  # every method of the study ran on the 26 corners
    assert len(merged) == len(committed) == 26 * len(REAL_METHODS)
    # cv2.calibrateCamera's tilted-sensor model is not deterministic in its last digits: two runs in one process
    # differ by up to 2e-6 relative (measured); every other method repeats to 1e-9
    tilted = merged["method"] == "opencv_tilted"
    assert np.allclose(merged.loc[~tilted, "value"], merged.loc[~tilted, "value_committed"], rtol=1e-6)
    assert np.allclose(merged.loc[tilted, "value"], merged.loc[tilted, "value_committed"], rtol=1e-4)


def test_seeds_of_master_seeds_are_disjoint():
    assert set(seeds_of(0)).isdisjoint(seeds_of(1)) and len(seeds_of(0)) == 30


def test_the_readme_findings_are_rendered_from_the_table(table):
    """The README's "What the study found" is the statements rendered from data/findings.csv
    (python tools/findings.py --readme writes it)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- findings: begin[^>]*-->\n(.*?)\n<!-- findings: end -->", readme, flags=re.S)
    assert block is not None
    assert block.group(1) == statements_markdown(table)


def test_every_stated_row_keeps_its_verdict_in_a_reseeded_run(table):
    """make findings with master seed 1 (other seeds, other fold draws): every row the statements cite has
    the same verdict (the note of the findings issue gives how many rows changed anywhere)."""
    other = load(1)
    stated = sorted(stated_ids())
    assert stated and set(stated) <= set(table.index)
    changed = [rid for rid in stated if table.loc[rid, "verdict"] != other.loc[rid, "verdict"]]
    assert changed == []


def test_the_renderer_fills_numbers_and_words_from_rows(table):
    rid = "lens-0:paper/linear"
    row = table.loc[rid]
    text = render("{e:" + rid + "} {r:" + rid + ";.3f} {v:" + rid + "|less|more|same|open} {n:" + rid + "}", table)
    words = {"lower": "less", "higher": "more", "equivalent": "same", "not resolved": "open"}[row["verdict"]]
    assert text == (f"{row['estimate']:.2f} {row['estimate']:.3f} [{row['low']:.3f}, {row['high']:.3f}] {words} "
                    f"{int(row['n'])}")
    assert field_ids("{v:a:b|x|y|z|w} and {r:c:d;.1f}") == ["a:b", "c:d"]
    with pytest.raises(Exception, match="no row"):
        render("{e:nothing:here}", table)


def test_the_findings_tool_compares_master_seeds(capsys):
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import findings as tool
    finally:
        sys.path.pop(0)
    assert tool.compare(1) == 0
    out = capsys.readouterr().out
    assert re.match(r"\d+ of \d+ rows change verdict between master seeds 0 and 1; 0 of the \d+ stated rows", out)


@pytest.mark.parametrize("key, image_size", [("bailus_dense", (3000, 3000)), ("myptv", (1280, 1024))])
def test_calibrate_with_its_defaults_prints_the_held_out_rms_of_the_table(key, image_size, runs, capsys):
    """The command line and notebook 07 evaluate a file the same way: calibrate's default evaluation
    (5 folds drawn 10 times) prints, for every default method, the held-out RMS of data/findings_points.csv."""
    from stereocal.cli import main
    from stereocal.real import REAL_DATA_SETS

    ds = REAL_DATA_SETS[key]
    assert main(["calibrate", str(ds.path(ds.csv)), "--image-size", *map(str, image_size),
                 "--pixel-centre", str(ds.pixel_centre)]) == 0
    out = capsys.readouterr().out
    assert "5-fold x 10" in out
    points = runs["points"][runs["points"]["setting"] == f"real-{key}"]
    for method in ("linear", "paper", "tsai", "opencv"):
        line = next(row for row in out.splitlines() if row.startswith(f"{method} "))
        printed = float(line.split()[3])
        values = points.loc[points["method"] == method, "value"].to_numpy()
        assert printed == pytest.approx(np.sqrt(np.nanmean(values ** 2)), abs=6e-5), method


def test_every_verdict_a_notebook_states_survives_a_reseeded_run(table):
    """Each direction a notebook renders from a row ({v:ROW|...} fields in its code) is that row's verdict
    in the run with master seed 1 too, or the sentence says it is not robust."""
    import json

    other = load(1)
    field = re.compile(r"\{v:([^{}|;\s]+)\|")
    for path in sorted((ROOT / "notebooks").glob("[0-9A]*.ipynb")) + sorted((ROOT / "notebooks" / "solutions").glob("*.ipynb")):
        code = "".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
        for rid in field.findall(code):
            assert table.loc[rid, "verdict"] == other.loc[rid, "verdict"], f"{path.name}: {rid}"


def _block_sums(errors: np.ndarray, cov: np.ndarray, block: int) -> pd.DataFrame:
    """The per-block, per-point sums of :func:`stereocal.findings.runs.uncertainty_records` for
    errors ``(draws, P, 3)`` and one propagated covariance ``(P, 3, 3)`` for every draw."""
    rows = []
    for b in range(len(errors) // block):
        e = errors[b * block:(b + 1) * block]
        for p in range(errors.shape[1]):
            row = {"setting": "s", "method": "m", "block": b, "point": p, "n": block, "inside95": 0}
            row.update({f"e{i}": e[:, p, i].sum() for i in range(3)})
            row.update({f"ee{i}{j}": (e[:, p, i] * e[:, p, j]).sum() for i in range(3) for j in range(i, 3)})
            row.update({f"cov{i}{j}": block * cov[p, i, j] for i in range(3) for j in range(i, 3)})
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_interval_of_a_variance_ratio_resamples_draws_not_points():
    """Errors of 30 test points that share their draws (one common factor per draw, as a calibration
    moves every point together), with exactly the propagated covariance: the trace ratio's 95 %
    interval holds 1 in about 95 % of 40 repetitions. An interval that resampled the points would
    treat 30 copies of one draw as 30 draws and hold 1 far less often."""
    from stereocal.findings.rows import mean_over_blocks

    rng = np.random.default_rng(7)
    P, draws = 30, 200
    L = rng.normal(size=(P, 3, 3))
    cov = np.einsum("pij,pkj->pik", L, L)
    held = 0
    for _ in range(40):
        z = rng.normal(size=(draws, 3))  # the same for every point of a draw
        errors = np.einsum("pij,nj->npi", L, z)
        estimate, low, high, n, n_points = mean_over_blocks(_block_sums(errors, cov, 10), "trace_ratio", n_boot=400)
        assert (n, n_points) == (draws, P) and low <= estimate <= high
        held += low <= 1.0 <= high
    assert 33 <= held <= 40, held
