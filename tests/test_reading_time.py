"""tools/reading_time.py, and every notebook states the reading time its words and figures give."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import reading_time  # noqa: E402

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _notebook(tmp_path, cells):
    path = tmp_path / "n.ipynb"
    path.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    return path


def test_words_tables_and_figures_are_counted_apart(tmp_path):
    """400 words of markdown (2 min), 100 of printed text (1 min), a rendered-markdown output of 200
    words (1 min), two figures (2 min): 6 minutes, stated as 5. One-letter words and numbers do not
    count."""
    cells = [
        {"cell_type": "markdown", "source": ["**About 5 minutes to read** ", "word " * 400, "a 1 2.5 x"]},
        {"cell_type": "code", "source": "", "outputs": [
            {"output_type": "stream", "name": "stdout", "text": "printed " * 60},
            {"output_type": "execute_result", "data": {"text/plain": "table " * 40}},
            {"output_type": "display_data", "data": {"text/markdown": "rendered " * 200, "text/plain": "<md>"}},
            {"output_type": "display_data", "data": {"image/png": "AAAA", "text/plain": "<Figure>"}},
            {"output_type": "display_data", "data": {"image/png": "AAAA", "text/plain": "<Figure>"}},
        ]},
    ]
    c = reading_time.counts(_notebook(tmp_path, cells))
    assert (c["prose"], c["tables"], c["figures"]) == (604, 100, 2)  # + "About", "minutes", "to", "read"
    assert c["exact"] == pytest.approx(604 / 200 + 100 / 100 + 2)
    assert c["minutes"] == 5 and reading_time.stated_minutes(_notebook(tmp_path, cells)) == 5


def test_minutes_round_to_the_nearest_five_and_never_below_five(tmp_path):
    for words, minutes in ((100, 5), (1400, 5), (1600, 10), (2400, 10), (2600, 15)):
        path = _notebook(tmp_path, [{"cell_type": "markdown", "source": "word " * words}])
        assert reading_time.counts(path)["minutes"] == minutes


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_each_notebook_states_its_reading_time(path):
    stated = reading_time.stated_minutes(path)
    assert stated is not None, f"{path.name}: no 'About N minutes to read' in its first cells"
    assert stated == reading_time.counts(path)["minutes"]


def test_the_study_keeps_its_word_budget():
    """Issue 22's budget, in words of two or more letters of markdown cells and rendered markdown
    (link targets included): the study path under 12,600 (10,000 before the lab notebook 08 of issue 31, which
    added 1,175, and the radial first step, Soloff and OpenPTV of issues 28-29, about 1,000; 12,200 before
    issue 32 item 6, whose lineage section in notebook 01 added 470; issue 32 re-sets it with a reading-time
    count that includes code, numbers and equations), appendix A1 under 1,600, A2 under
    500; and the path reads in about two hours and ten minutes (the README says so)."""
    counts = {p.stem: reading_time.counts(p) for p in NOTEBOOKS}
    study = {k: c for k, c in counts.items() if not k.startswith("A")}
    assert len(study) >= 9
    assert sum(c["prose"] for c in study.values()) < 12_600
    assert counts["A1_audit"]["prose"] < 1_600 and counts["A2_cost"]["prose"] < 500
    assert sum(c["exact"] for c in study.values()) < 135
