"""Link each glossary term to its entry where a notebook first uses it (issue 22, item 3).

    python tools/glossary_links.py            # list the first uses that are not linked; exit 1 if any
    python tools/glossary_links.py --apply    # link them (markdown cells only; outputs untouched)

A term is a pattern of :data:`TERMS` and names an anchor of ``notebooks/GLOSSARY.md`` (an
``<a id="..."></a>`` line before the entry's heading; ``--apply`` writes missing ones). In each
notebook of the study (the numbered path and the appendices), the first use of a term in a markdown
cell's prose must be the text of a link ``[...](GLOSSARY.md#anchor)`` to its entry. Prose excludes
headings, inline code, maths, link targets and the text of links that are not to the glossary (a
term's whole link text counts as a use, so one linked to the wrong entry is found). Rendered outputs are not
prose the notebook's author writes, so they are not searched.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import nbformat

from checks import check_or_fix
from run_notebooks import notebooks as _in_reading_order

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
GLOSSARY = NOTEBOOKS / "GLOSSARY.md"

#: (anchor, the start of the entry's heading in GLOSSARY.md, the pattern of the term's uses).
#: More specific terms come first: "nested cross-validation" before "cross-validation".
TERMS: list[tuple[str, str, str]] = [
    ("nested", "Nested cross-validation", r"nested cross-validation"),
    ("kfold", "k-fold cross-validation", r"(?:repeated )?(?:k|\d+)-fold(?: cross-validation)?"),
    ("loo", "Leave-one-out", r"leave-one-out"),
    ("cv", "Cross-validation", r"cross-validat(?:ion|ed)"),
    ("condition", "Condition number", r"(?:inverse condition|condition numbers?)"),
    ("distortion", "Brown-Conrady distortion", r"Brown-Conrady"),
    ("central", "Central points", r"central points"),
    ("corrected", "Corrected (ideal) pixels", r"(?:corrected|ideal) pixels"),
    ("coverage", "Coverage", r"coverage"),
    ("covariance", "Covariance propagation", r"covariances?"),
    ("dlt", "DLT", r"DLT"),
    ("extrapolation", "Extrapolation", r"extrapolat(?:es|ed|ion|ing|e)"),
    ("gauge", "Gauge", r"gauge"),
    ("heldout", "Held-out error", r"held[- ]out"),
    ("homogeneous", "Homogeneous vs inhomogeneous", r"inhomogeneous"),
    ("imaging", "Imaging error", r"imaging errors?"),
    ("improved", "Improved variant", r"improved variant"),
    ("insample", "In-sample error", r"in-sample"),
    ("intrinsics", "Intrinsics", r"intrinsics"),
    ("lefthanded", "Left-handed world frame", r"left-handed"),
    ("verdict", "Verdict words", r"not resolved"),
    ("mahalanobis", "Mahalanobis distance", r"Mahalanobis"),
    ("montecarlo", "Monte Carlo run", r"Monte Carlo"),
    ("bias", "Noise and bias", r"squared bias"),
    ("floor", "Noise floor", r"noise floor"),
    ("opencv", "OpenCV's `calibrateCamera`", r"calibrateCamera"),
    ("oracle", "Oracle", r"oracle"),
    ("sweep", "Order sweep", r"(?:order )?sweep"),
    ("bootstrap", "Paired bootstrap", r"(?:paired[- ])?bootstrap"),
    ("rule", "Paper's rule", r"paper's rule"),
    ("projection", "Projection matrix", r"projection matri(?:x|ces)"),
    ("rac", "RAC", r"radial alignment constraint"),
    ("reprojection", "Reprojection error", r"reprojection errors?"),
    ("scaling", "Scaling of eq. (7)", r"scaling"),
    ("optimism", "Selection bias", r"(?:selection bias|optimistic|optimism)"),
    ("skew", "Skew angle", r"skew"),
    ("basis", "Tensor basis and total-degree basis", r"(?:tensor|total-degree) basis"),
    ("triangulation", "Triangulation", r"triangulat(?:ion|ed|es|e)"),
    ("tsai", "Tsai's two-step method", r"Tsai's two-step method|Tsai"),
]

_LINK = re.compile(r"\[((?:[^\[\]]|\[[^\[\]]*\])*)\]\(([^()\s]*(?:\([^()]*\))?[^()\s]*)\)")
#: Spans that are not prose: fenced and inline code, display and inline maths, HTML tags.
_NOT_PROSE = re.compile(r"```.*?```|`[^`\n]*`|\$\$.*?\$\$|\$[^$\n]*\$|<[^<>\n]*>", re.S)


def notebooks(folder: Path = NOTEBOOKS) -> list[Path]:
    """The study's notebooks in reading order: the numbered path, then the appendices."""
    return _in_reading_order([str(folder)])


def _blank(text: str, spans) -> str:
    out = list(text)
    for start, end in spans:
        out[start:end] = " " * (end - start)
    return "".join(out)


def uses(source: str, pattern: str, anchor: str) -> list[tuple[int, int, bool]]:
    """The uses of a term in one markdown cell: (start, end, linked to ``anchor``) for each match in
    prose or in the text of a link to the term's own entry, in order."""
    hidden = [m.span() for m in _NOT_PROSE.finditer(source)]  # blanked, so offsets stay those of source
    own, other = [], []
    for m in _LINK.finditer(source):
        target = m.group(2)
        hidden.append(m.span(2))
        if target.split("#", 1)[0].endswith("GLOSSARY.md") and "#" in target:
            (own if target.endswith("#" + anchor) else other).append(m.span(1))
        else:
            hidden.append(m.span(1))
    masked = _blank(source, hidden)
    masked = "\n".join(" " * len(line) if line.lstrip().startswith("#") else line for line in masked.split("\n"))
    found = []
    pattern = pattern.replace(" ", r"\s+")  # a term may break across lines
    for m in re.finditer(r"(?<![\w-])(?:" + pattern + r")(?![\w-])", masked, flags=0 if any(c.isupper() for c in pattern) else re.I):
        inside = [(a, b) for a, b in other if a <= m.start() and m.end() <= b]
        if inside and inside[0] != m.span():
            continue  # part of another term's link text ("cross-validation" in "nested cross-validation")
        linked = any(a <= m.start() and m.end() <= b for a, b in own)
        found.append((m.start(), m.end(), linked))
    return found


def _first_uses(cells):
    """Per term the cells use, in the order of TERMS: (anchor, cell index, start, end, linked?) of its
    first use. Lazy: each term is looked up in the cells as they are when it is reached."""
    for anchor, _, pattern in TERMS:
        for i, cell in enumerate(cells):
            found = uses(cell.source, pattern, anchor) if cell.cell_type == "markdown" else []
            if found:
                yield (anchor, i, *found[0])
                break


def first_uses(path: Path) -> list[tuple[str, int, str, bool]]:
    """Per term a notebook uses: (anchor, cell index, the text of its first use, linked?)."""
    cells = nbformat.read(path, as_version=4).cells
    return [(anchor, i, cells[i].source[start:end], linked) for anchor, i, start, end, linked in _first_uses(cells)]


def source_is_link(source: str, start: int) -> bool:
    """Whether ``start`` lies in the text of a link (a use linked to the wrong entry: fixed by hand)."""
    return any(m.start(1) <= start < m.end(1) for m in _LINK.finditer(source))


def link_first_uses(path: Path) -> int:
    """Link every term's first unlinked use in ``path`` to its entry; returns how many were linked."""
    nb = nbformat.read(path, as_version=4)
    count = 0
    for anchor, i, start, end, linked in _first_uses(nb.cells):
        source = nb.cells[i].source
        if not linked and not source_is_link(source, start):
            nb.cells[i].source = f"{source[:start]}[{source[start:end]}](GLOSSARY.md#{anchor}){source[end:]}"
            count += 1
    if count:
        nbformat.write(nb, path)
    return count


def anchors(text: str) -> dict[str, str]:
    """The glossary's anchors: id -> the heading that follows it."""
    found = {}
    lines = text.split("\n")
    for i, line in enumerate(lines):
        m = re.fullmatch(r'<a id="([a-z]+)"></a>', line.strip())
        if m and i + 1 < len(lines) and lines[i + 1].startswith("### "):
            found[m.group(1)] = lines[i + 1][4:]
    return found


def write_anchors(text: str) -> str:
    """The glossary with an anchor line before each entry of :data:`TERMS` that lacks one."""
    have = anchors(text)
    lines = text.split("\n")
    for anchor, heading, _ in TERMS:
        if anchor in have:
            continue
        at = next((i for i, line in enumerate(lines) if line.startswith("### " + heading)), None)
        if at is None:
            raise SystemExit(f"glossary_links: no entry '### {heading}...' in {GLOSSARY.name}")
        lines.insert(at, f'<a id="{anchor}"></a>')
    return "\n".join(lines)


def problems(paths=None, glossary: Path = GLOSSARY) -> list[str]:
    """Every first use that is not linked, and every anchor of TERMS the glossary lacks."""
    have = anchors(glossary.read_text(encoding="utf-8"))
    out = [f"{glossary.name}: no anchor {a!r} before '### {h}'" for a, h, _ in TERMS
           if not have.get(a, "").startswith(h)]
    for path in paths or notebooks():
        for anchor, cell, text, linked in first_uses(path):
            if not linked:
                out.append(f"{path.name}, cell {cell}: first use of {text!r} is not linked to GLOSSARY.md#{anchor}")
    return out


def apply() -> None:
    """Write the missing anchors into the glossary, then link every notebook's unlinked first uses."""
    GLOSSARY.write_text(write_anchors(GLOSSARY.read_text(encoding="utf-8")), encoding="utf-8")
    for path in notebooks():
        print(f"{path.name}: {link_first_uses(path)} links")


def main(argv: list[str]) -> int:
    return check_or_fix(argv, "--apply", apply, problems, "every first use of a glossary term is linked")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
