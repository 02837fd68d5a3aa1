"""Reading time of each notebook, from everything a careful reader reads (issue 22, item 7; issue 32, item 4).

    python tools/reading_time.py [notebooks/*.ipynb]

What is counted:

- **prose**: words (runs of two or more letters) of the markdown cells and of the markdown a cell
  renders (``text/markdown`` outputs), math left out (it is counted below);
- **tables**: words of every other text output (printed lines, plain-text tables; a table shown
  as HTML is counted from its ``text/plain`` twin);
- **code**: lines of the code cells that are neither blank nor comments (a line starting ``#``);
- **numbers**: numbers in the text outputs (plain-text and markdown outputs, printed streams; not
  in images or HTML), such as ``1.47``, ``[1.31, 1.66]`` (two), ``3e-06``, a table's index; the
  numbers of markdown cells are read with their prose and not counted apart;
- **display** equations (``$$...$$`` blocks) and **inline** math (``$...$``) of the markdown cells
  and markdown outputs, counted apart;
- **figures**: the PNG outputs.

The rates (the module's constants): prose at ``PROSE_WPM`` = 200 words a minute, printed words at
``TABLE_WPM`` = 100, a code line ``SECONDS_PER_CODE_LINE`` = 6 s (10 lines a minute: read, not
typed), a printed number ``SECONDS_PER_NUMBER`` = 2 s (found in its row and column and compared
with the prose's), a display equation ``SECONDS_PER_DISPLAY`` = 30 s, an inline expression
``SECONDS_PER_INLINE`` = 5 s, a figure ``MINUTES_PER_FIGURE`` = 1 minute.

How they were calibrated: nobody was timed for this tool. The one measurement is issue 32's: a
careful read of notebook 02 (committed outputs, every line of code and every printed number
read) took about 20 minutes, where the old count (prose, printed words, figures only) gave 7.5.
Prose at 200 words a minute, printed words at 100 and a minute per figure were kept from issue
22; the four new rates are round, plausible figures for reading code and mathematics (not measured),
checked against 02 rather than fitted to it (no other set of rates was tried). With them notebook 02
counts 874 words of prose (4.4 min), 107 printed words (1.1), 75 code lines (7.5), 78 printed
numbers (2.6), 2 display equations (1.0), 36 inline expressions (3.0) and 2 figures (2.0):
21.5 minutes, stated as 20, against the issue's about 20 (the old count: 7.5).

One notebook is a thin calibration. In 02 code carries most of the change, and the rate of a
printed number is hardly tested (78 numbers, 2.6 minutes), while it dominates the notebooks with
large tables: 07 prints about 1,060 numbers (35 of its minutes), A1 about 950, 04 about 430. Every
number of a plain-text table counts, its index and columns included, so this count is higher than
the issue's rough one (about 590 in 07) and the path's total (about 5.6 hours, the appendices 1.3)
is higher than its estimate of 3.4 hours; at 1 s a number the path would take about 4.7 hours. The
times are those of a reader who checks every number, as the study asks; a reader who skims the
tables needs less.

The minutes are rounded to the nearest 5 (at least 5), the precision a notebook's "About N
minutes to read" states.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

WORD = re.compile(r"[A-Za-z]{2,}")
NUMBER = re.compile(r"(?<![\w.])[-+−]?\d+(?:\.\d+)?(?:[eE][-+−]?\d+)?(?![\w])")
DISPLAY = re.compile(r"\$\$.+?\$\$", re.S)
INLINE = re.compile(r"\$[^$\n]+?\$")
CODE_SPAN = re.compile(r"`[^`\n]*`")

PROSE_WPM = 200  # words of prose a minute
TABLE_WPM = 100  # words of printed text a minute
SECONDS_PER_CODE_LINE = 6  # a non-blank, non-comment line of a code cell
SECONDS_PER_NUMBER = 2  # a number printed in a text output
SECONDS_PER_DISPLAY = 30  # a $$...$$ equation
SECONDS_PER_INLINE = 5  # an inline $...$ expression
MINUTES_PER_FIGURE = 1
STATED = re.compile(r"About (\d+) minutes to read")


def _text(value) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def _markdown(text: str) -> tuple[int, int, int, int]:
    """Words, numbers, display equations and inline expressions of a markdown text (words and
    numbers outside the math and, for numbers, outside code spans)."""
    spans = CODE_SPAN.findall(text)  # a `$` inside a code span is not math
    rest = CODE_SPAN.sub(" ", text)
    display = len(DISPLAY.findall(rest))
    rest = DISPLAY.sub(" ", rest)
    inline = len(INLINE.findall(rest))
    rest = INLINE.sub(" ", rest)
    return len(WORD.findall(rest + " " + " ".join(spans))), len(NUMBER.findall(rest)), display, inline


def _code_lines(source: str) -> int:
    return sum(1 for line in source.splitlines() if line.strip() and not line.strip().startswith("#"))


def minutes_of(c: dict) -> float:
    """The unrounded reading minutes of a notebook's counts, at the module's rates."""
    return (c["prose"] / PROSE_WPM + c["tables"] / TABLE_WPM + MINUTES_PER_FIGURE * c["figures"]
            + (SECONDS_PER_CODE_LINE * c["code"] + SECONDS_PER_NUMBER * c["numbers"]
               + SECONDS_PER_DISPLAY * c["display"] + SECONDS_PER_INLINE * c["inline"]) / 60)


def counts(path) -> dict:
    """Prose words, printed-text words, code lines, printed numbers, display equations, inline math
    and figures of one notebook, and its reading minutes (``exact``, and ``minutes`` rounded)."""
    cells = json.loads(Path(path).read_text(encoding="utf-8"))["cells"]
    c = dict.fromkeys(("prose", "tables", "code", "numbers", "display", "inline", "figures"), 0)

    def markdown(text: str) -> int:
        words, numbers, display, inline = _markdown(text)
        c["prose"] += words
        c["display"] += display
        c["inline"] += inline
        return numbers

    for cell in cells:
        if cell["cell_type"] == "markdown":
            markdown(_text(cell["source"]))  # numbers in prose are read with it
            continue
        if cell["cell_type"] == "code":
            c["code"] += _code_lines(_text(cell["source"]))
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" in data:
                c["figures"] += 1
            if "text/markdown" in data:
                c["numbers"] += markdown(_text(data["text/markdown"]))
            elif "text/plain" in data and "image/png" not in data:
                text = _text(data["text/plain"])
                c["tables"] += len(WORD.findall(text))
                c["numbers"] += len(NUMBER.findall(text))
            if out.get("output_type") == "stream":
                text = _text(out.get("text", ""))
                c["tables"] += len(WORD.findall(text))
                c["numbers"] += len(NUMBER.findall(text))
    c["exact"] = minutes_of(c)
    c["minutes"] = max(5, 5 * round(c["exact"] / 5))
    return c


def stated_minutes(path) -> int | None:
    """The minutes the notebook's first markdown cells state ("About N minutes to read"), if any."""
    cells = json.loads(Path(path).read_text(encoding="utf-8"))["cells"]
    for cell in cells[:3]:
        m = STATED.search(_text(cell["source"]))
        if m:
            return int(m.group(1))
    return None


def main(argv: list[str]) -> int:
    paths = argv[1:] or sorted(str(p) for p in Path("notebooks").glob("*.ipynb"))
    keys = ("prose", "tables", "code", "numbers", "display", "inline", "figures")
    print(f"{'notebook':<34}" + "".join(f"{k:>8}" for k in keys) + f"{'exact':>8}{'minutes':>8}{'stated':>8}")
    totals = {"path": 0.0, "appendices": 0.0}
    for p in paths:
        c = counts(p)
        totals["appendices" if Path(p).name.startswith("A") else "path"] += c["exact"]
        print(f"{Path(p).name:<34}" + "".join(f"{c[k]:>8}" for k in keys)
              + f"{c['exact']:>8.1f}{c['minutes']:>8}{stated_minutes(p) or '-':>8}")
    for name, total in totals.items():
        print(f"{name:<34}{'':>{8 * len(keys)}}{total:>8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
