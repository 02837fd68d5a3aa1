"""tools/reading_time.py, and every notebook states the reading time its words, code, printed numbers,
equations and figures give (issue 32, item 4)."""

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import reading_time  # noqa: E402

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
RATES = ("PROSE_WPM", "TABLE_WPM", "SECONDS_PER_CODE_LINE", "SECONDS_PER_NUMBER", "SECONDS_PER_DISPLAY",
         "SECONDS_PER_INLINE", "MINUTES_PER_FIGURE")


def _notebook(tmp_path, cells):
    path = tmp_path / "n.ipynb"
    path.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    return path


def test_words_tables_and_figures_are_counted_apart(tmp_path):
    """400 words of markdown (2 min), 100 of printed text (1 min), a rendered-markdown output of 200
    words (1 min), two figures (2 min): 6 minutes, stated as 5. One-letter words and numbers do not
    count as words, and a number of a markdown cell is not a printed one."""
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
    assert (c["code"], c["numbers"], c["display"], c["inline"]) == (0, 0, 0, 0)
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


def _code_numbers_and_math(tmp_path):
    cells = [
        {"cell_type": "markdown", "source": ["Some words here $x$ and $y_1$ and\n", "$$a = b + 2$$\n"]},
        {"cell_type": "code", "source": ["import numpy as np\n", "\n", "# a comment\n", "x = 1\n",
                                          "    # an indented comment\n", "print(x)\n"], "outputs": [
            {"output_type": "stream", "name": "stdout", "text": "1.5 2 -3e-06 [0.1, 0.2]\n"},
            {"output_type": "execute_result", "data": {"text/html": "<td>99</td><td>98</td>",
                                                        "text/plain": "   a    b\n0  1.0  2.0\n"}},
            {"output_type": "display_data", "data": {"image/png": "AAAA", "text/plain": "<Figure size 640x480>"}},
            {"output_type": "display_data", "data": {"text/markdown": "ratio 1.47 [1.31, 1.66] and $k_1$",
                                                      "text/plain": "<md>"}},
        ]},
    ]
    return _notebook(tmp_path, cells)


def test_code_lines_printed_numbers_and_equations_are_counted(tmp_path):
    """By hand: prose 5 words of the markdown cell (math left out) and 2 of the markdown output; 3
    code lines (a blank line and two comments do not count); numbers 5 of the stream, 3 of the
    plain-text table (not the HTML's 99 and 98, nor the figure's 640x480) and 3 of the markdown
    output (not the 1 of $k_1$); a display equation, 3 inline expressions, a figure. At the stated
    rates: 7/200 + 1 + (3*6 + 11*2 + 1*30 + 3*5)/60 = 2.45 minutes, stated as 5."""
    c = reading_time.counts(_code_numbers_and_math(tmp_path))
    assert {k: c[k] for k in ("prose", "tables", "code", "numbers", "display", "inline", "figures")} == \
        {"prose": 7, "tables": 0, "code": 3, "numbers": 11, "display": 1, "inline": 3, "figures": 1}
    assert c["exact"] == pytest.approx(7 / 200 + 1 + (3 * 6 + 11 * 2 + 30 + 3 * 5) / 60)
    assert c["minutes"] == 5


def test_the_stated_rates_are_the_ones_used(tmp_path, monkeypatch):
    """The module's constants are the rates: the issue-32 values, and doubling any one of them moves
    the count by what it weighs (a rate in words a minute halves its part, a time doubles its)."""
    assert [getattr(reading_time, r) for r in RATES] == [200, 100, 6, 2, 30, 5, 1]
    path = _code_numbers_and_math(tmp_path)
    base = reading_time.counts(path)
    parts = {"PROSE_WPM": -7 / 400, "TABLE_WPM": 0.0, "SECONDS_PER_CODE_LINE": 3 * 6 / 60,
             "SECONDS_PER_NUMBER": 11 * 2 / 60, "SECONDS_PER_DISPLAY": 30 / 60, "SECONDS_PER_INLINE": 3 * 5 / 60,
             "MINUTES_PER_FIGURE": 1.0}
    for rate, change in parts.items():
        with monkeypatch.context() as m:
            m.setattr(reading_time, rate, 2 * getattr(reading_time, rate))
            assert reading_time.counts(path)["exact"] - base["exact"] == pytest.approx(change), rate
    code = _notebook(tmp_path, [{"cell_type": "code", "source": "x = 1\n" * 100, "outputs": []}])
    assert reading_time.counts(code)["minutes"] == 10  # 100 lines at 6 s
    monkeypatch.setattr(reading_time, "SECONDS_PER_CODE_LINE", 12)
    assert reading_time.counts(code)["minutes"] == 20


def _hours_and_minutes(minutes: float) -> str:
    h, m = divmod(5 * round(minutes / 5), 60)
    words = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine"]
    return f"{words[h]} hours and {m} minutes" if m else f"{words[h]} hours"


def test_the_study_keeps_its_budget_and_the_readme_states_its_time():
    """The word budget of issue 22, in words of two or more letters of markdown cells and rendered
    markdown outside the math (link targets included): the study path under 14,100, appendix A1
    under 1,600, A2 under 600 (issue 32 re-set them: 12,200 and 500 before, when math counted as words;
    the exercises' working times added about 40 words a notebook, the lineage of notebook 01 about 470 and
    the opening questions' answers and rendered sentences of items 1-2 about 600, item 7's figure and
    derivations about 330, so 13,947 and 525 now).
    The minutes, with code, printed numbers and equations (issue 32): the path's unrounded total is 356.2
    minutes, held under 365 (a margin of about 3 %), the appendices' 80.5, under 85; the README states both,
    rounded to 5 minutes."""
    counts = {p.stem: reading_time.counts(p) for p in NOTEBOOKS}
    study = {k: c for k, c in counts.items() if not k.startswith("A")}
    appendices = {k: c for k, c in counts.items() if k.startswith("A")}
    assert len(study) >= 9
    assert sum(c["prose"] for c in study.values()) < 14_100
    assert counts["A1_audit"]["prose"] < 1_600 and counts["A2_cost"]["prose"] < 600
    path_minutes = sum(c["exact"] for c in study.values())
    appendix_minutes = sum(c["exact"] for c in appendices.values())
    assert path_minutes < 365 and appendix_minutes < 85
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert f"about {_hours_and_minutes(path_minutes)} for the path" in readme
    assert f"about {5 * round(appendix_minutes / 5)} minutes for the appendices" in readme


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS], ids=lambda p: p.name)
def test_each_exercise_states_a_students_time_then_its_solutions(path):
    """An exercise's time is a student's working time in minutes, then its solution's run time in
    seconds (issue 32, item 4), not the run time alone."""
    import exercises

    stated = re.compile(r"about (\d+) minutes[;,] the solution run(?:s|ning) in (?:under|about) \d+ s\)")
    for n, text in exercises.exercises(path).items():
        m = stated.search(" ".join(text.split()))
        assert m, f"{path.name}, exercise {n}: no '(about N minutes; the solution runs in ...)'"
        assert 10 <= int(m.group(1)) <= 120, f"{path.name}, exercise {n}"
