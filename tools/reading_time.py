"""Reading time of each notebook, from its words and figures (issue 22, item 7).

    python tools/reading_time.py [notebooks/*.ipynb]

A reader takes about a minute per 200 words of prose, per 100 words of printed tables and text
(read more slowly: columns, numbers), and a minute per figure. Words are runs of two or more
letters, so numbers and one-letter symbols do not count. Prose is the markdown cells and the
markdown a cell renders (``text/markdown`` outputs); printed text is every other text output
(printed lines, plain-text tables); figures are the PNG outputs. The minutes are rounded to the
nearest 5 (at least 5), the precision a notebook's "About N minutes to read" states.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

WORD = re.compile(r"[A-Za-z]{2,}")
PROSE_WPM, TABLE_WPM, MINUTES_PER_FIGURE = 200, 100, 1
STATED = re.compile(r"About (\d+) minutes to read")


def _text(value) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def counts(path) -> dict:
    """Prose words, printed-text words and figures of one notebook, and its reading minutes."""
    cells = json.loads(Path(path).read_text(encoding="utf-8"))["cells"]
    prose = tables = figures = 0
    for cell in cells:
        if cell["cell_type"] == "markdown":
            prose += len(WORD.findall(_text(cell["source"])))
            continue
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" in data:
                figures += 1
            if "text/markdown" in data:
                prose += len(WORD.findall(_text(data["text/markdown"])))
            elif "text/plain" in data and "image/png" not in data:
                tables += len(WORD.findall(_text(data["text/plain"])))
            if out.get("output_type") == "stream":
                tables += len(WORD.findall(_text(out.get("text", ""))))
    exact = prose / PROSE_WPM + tables / TABLE_WPM + MINUTES_PER_FIGURE * figures
    return {"prose": prose, "tables": tables, "figures": figures, "exact": exact,
            "minutes": max(5, 5 * round(exact / 5))}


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
    print(f"{'notebook':<40}{'prose':>7}{'tables':>8}{'figures':>8}{'minutes':>9}{'stated':>8}")
    total = 0.0
    for p in paths:
        c = counts(p)
        total += c["exact"]
        print(f"{Path(p).name:<40}{c['prose']:>7}{c['tables']:>8}{c['figures']:>8}{c['minutes']:>9}"
              f"{stated_minutes(p) or '-':>8}")
    print(f"{'all':<40}{'':>23}{total:>9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
