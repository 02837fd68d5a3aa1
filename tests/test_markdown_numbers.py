"""Text that cannot drift from its results: every number a notebook's markdown states is shown by
one of that notebook's outputs (or is one of the paper's printed values), and so is every number of
the README's findings in some notebook's outputs.

Checked are the numbers that report results: decimals (``1.87``), percentages (``62 %``), multiples
(``5.1x``, ``5.1 times``), ranks (``35 of 81``) and powers of ten (``1e-9``, ``$10^{16}$``). Plain
integers (counts, orders, equation, section and notebook numbers, the method's 21 points and 81
combinations) are not. A stated number matches an output number that rounds to it at the stated
precision; a percentage also matches a fraction (``0.62``).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = (sorted((ROOT / "notebooks").glob("[0-9]*.ipynb")) + sorted((ROOT / "notebooks").glob("A[0-9]*.ipynb"))
             + sorted((ROOT / "notebooks" / "solutions").glob("*.ipynb")))

_NUMBER = r"[-−]?\d+(?:\.\d+)?(?:e[-+−]?\d+)?"
PATTERNS = {  # kind -> regex whose group "n" is the number to look for
    "power": re.compile(r"(?:(?P<m>\d+(?:\.\d+)?)\s*(?:\\times|×|x)\s*)?10\^\{?(?P<n>[-−]?\d+)\}?"),
    "percent": re.compile(rf"(?<![\w.])(?P<n>{_NUMBER})\s*(?:%|\\%|percent)"),
    "multiple": re.compile(rf"(?<![\w.])(?P<n>{_NUMBER})\s*(?:x|×|times)(?![\w])(?!\s*\d)"),
    "rank": re.compile(r"(?<![\w.])(?P<n>\d+) of (?:the )?\d+\b"),
    "decimal": re.compile(r"(?<![\w.^{])(?P<n>[-−]?\d+\.\d+(?:e[-+−]?\d+)?)(?![\w.])|(?<![\w.])(?P<e>\d+e[-+−]\d+)(?![\w.])"),
}
ANY_NUMBER = re.compile(rf"(?<![\w.])({_NUMBER})(?![\w])", re.IGNORECASE)


def _float(text: str) -> float:
    return float(text.replace("−", "-"))


def output_text(cell: dict) -> str:
    parts = []
    for out in cell.get("outputs", []):
        if "text" in out:
            parts.append("".join(out["text"]))
        for kind, value in out.get("data", {}).items():
            if kind.startswith("text/") and kind != "text/html":
                parts.append("".join(value))
    return "\n".join(parts)


def numbers_in(text: str) -> list[float]:
    return [_float(m.group(1)) for m in ANY_NUMBER.finditer(text)]


def stated_numbers(markdown: str) -> list[tuple[str, str, float, int]]:
    """``(kind, text, value, decimals)`` of every result-like number in a markdown text."""
    text = re.sub(r"`[^`]*`", " ", markdown)  # code spans: names and arguments, not results
    text = re.sub(r"\]\([^)]*\)", "]", text)  # link targets
    found, taken = [], []
    for kind, pattern in PATTERNS.items():
        for m in pattern.finditer(text):
            if any(a <= m.start() < b for a, b in taken):
                continue
            token = m.group("n") if m.groupdict().get("n") else m.group("e")
            if token is None:
                continue
            decimals = len(token.split(".")[1].split("e")[0]) if "." in token else 0
            if kind == "power":  # a power of ten, or a mantissa times one: 2.8 x 10^20
                mantissa = m.group("m")
                decimals = (len(mantissa.split(".")[1]) if "." in mantissa else 0) if mantissa else -1
                value = float(mantissa or 1.0) * 10.0 ** _float(token)
            else:
                value = _float(token)
            found.append((m.start(), kind, m.group(0), value, decimals))
            taken.append((m.start(), m.end()))
    return [hit[1:] for hit in sorted(found)]


def matches(kind: str, value: float, decimals: int, shown: list[float]) -> bool:
    tol = 0.51 * 10.0**-decimals
    candidates = [abs(x) for x in shown]
    target = abs(value)
    if kind == "power":
        exponent = np.floor(np.log10(target))
        if decimals < 0:  # a bare power of ten: the right order of magnitude
            return any(x > 0 and 0.5 < x / target < 2.0 for x in candidates)
        return any(x > 0 and abs(round(x / 10.0**exponent, decimals) - target / 10.0**exponent) < tol for x in candidates)
    if kind == "percent":
        return any(abs(round(x, decimals) - target) < tol or abs(round(100 * x, decimals) - target) < tol
                   for x in candidates)
    if "e" in f"{value}" and kind == "decimal" and target != 0 and (target < 1e-3 or target > 1e5):
        return any(x > 0 and abs(x / target - 1) < 0.05 for x in candidates)
    return any(abs(round(x, decimals) - target) < tol for x in candidates)


def paper_values() -> list[float]:
    with (ROOT / "data" / "paper_values.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    out = []
    for row in rows:
        out += numbers_in(row["value"] or "") + numbers_in(row["printed_text"].replace(" & ", "").replace("~", ""))
        out += numbers_in(row.get("alternatives") or "")
    return out


def unmatched(markdown_cells: list[str], shown: list[float]) -> list[str]:
    missing = []
    for text in markdown_cells:
        for kind, token, value, decimals in stated_numbers(text):
            if not matches(kind, value, decimals, shown):
                missing.append(token.strip())
    return missing


def _notebook(path: Path) -> tuple[list[str], list[float]]:
    nb = json.loads(path.read_text(encoding="utf-8"))
    markdown = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown"]
    shown = [x for c in nb["cells"] if c["cell_type"] == "code" for x in numbers_in(output_text(c))]
    return markdown, shown


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT / "notebooks")))
def test_every_number_in_the_markdown_is_an_output(path):
    markdown, shown = _notebook(path)
    missing = unmatched(markdown, shown + paper_values())
    assert not missing, f"{path.name}: numbers stated in the text but shown by no output: {missing}"


def test_the_readme_findings_come_from_the_notebooks():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    findings = readme.split("## What the study found", 1)[1].split("\n## ", 1)[0]
    shown = [x for path in NOTEBOOKS for x in _notebook(path)[1]]
    missing = unmatched([findings], shown + paper_values())
    assert not missing, f"README findings state numbers no notebook output shows: {missing}"


@pytest.mark.parametrize("text, expected", [
    ("mean 1.87 mm, 62 % of it, 5.1x smaller, rank 35 of 81, above $10^{16}$, eq. (5), notebook 05",
     [("decimal", 1.87), ("percent", 62.0), ("multiple", 5.1), ("rank", 35.0), ("power", 1e16)]),
    ("`fit_dlt(..., 1.5)` and [a](x_1.2.ipynb) and 21 points", []),
])
def test_the_checker_finds_what_it_should(text, expected):
    assert [(k, v) for k, _, v, _ in stated_numbers(text)] == expected


def test_the_checker_reads_a_mantissa_times_a_power_of_ten():
    assert [(k, v) for k, _, v, _ in stated_numbers("up to $9\\times10^{-5}$ px and $2.8\\times 10^{20}$")] == [
        ("power", pytest.approx(9e-5)), ("power", pytest.approx(2.8e20))]
    assert unmatched(["$9\\times10^{-5}$ px"], [8.7e-5]) == []
    assert unmatched(["$9\\times10^{-5}$ px"], [1.2e-4]) != []


def test_the_checker_can_fail():
    assert unmatched(["the error is 1.87 mm"], [1.8684]) == []
    assert unmatched(["the error is 1.87 mm"], [1.8612]) == ["1.87"]
    assert unmatched(["a third (33 %) of them"], [0.334]) == []
    assert unmatched(["5.1x smaller"], [4.9]) == ["5.1x"]
