"""Keep the exercises' statements in one place: the study notebooks (issue 22, item 5).

    python tools/exercises.py            # list the copies that differ from their notebook; exit 1 if any
    python tools/exercises.py --write    # rewrite them from the notebooks

Each study notebook's "## Exercises" cell numbers its exercises (``1. **Title.** ...``). Two
copies restate them word for word: its solution notebook (a markdown cell ``## Exercise N``
followed by the statement, before the solution's own cells) and ``notebooks/solutions/EXERCISES.md``
(one section per notebook). Both live in ``notebooks/solutions/``, so relative links of a statement
(``GLOSSARY.md#dlt``, ``02_linear_fit.ipynb``) get a ``../`` in the copies.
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
SOLUTIONS = NOTEBOOKS / "solutions"
COLLECTION = SOLUTIONS / "EXERCISES.md"
_ITEM = re.compile(r"(?m)^(?=\d+\. \*\*)")
_RELATIVE_LINK = re.compile(r"\]\((?!https?:|/|#|\.\./)([^)\s]+)\)")


def study_notebooks() -> list[Path]:
    """The study's notebooks in reading order: the numbered path, then the appendices."""
    return _in_reading_order([str(NOTEBOOKS)])


def exercises(path: Path) -> dict[int, str]:
    """A study notebook's exercises, by number, as written there."""
    for cell in nbformat.read(path, as_version=4).cells:
        if cell.cell_type == "markdown" and "## Exercises" in cell.source:
            body = cell.source.split("## Exercises", 1)[1]
            return {int(part.split(".", 1)[0]): part.strip() for part in _ITEM.split(body)
                    if re.match(r"\d+\. \*\*", part)}
    raise SystemExit(f"exercises: {path.name} has no '## Exercises' cell")


def from_solutions(text: str) -> str:
    """A statement as the copies in ``notebooks/solutions/`` write it (relative links one folder up)."""
    return _RELATIVE_LINK.sub(lambda m: f"](../{m.group(1)})", text)


def title(path: Path) -> str:
    first = nbformat.read(path, as_version=4).cells[0].source
    return first.split("\n", 1)[0].lstrip("# ").strip()


def collection_text(current: str) -> str:
    """EXERCISES.md with its sections written from the notebooks (its introduction kept)."""
    intro = current.split("\n---\n", 1)[0].rstrip("\n")
    sections = []
    for path in study_notebooks():
        items = "\n".join(from_solutions(t) for _, t in sorted(exercises(path).items()))
        sections.append(f"## {title(path)}\n\nStudy notebook: [`notebooks/{path.name}`](../{path.name}); "
                        f"solutions: [`notebooks/solutions/{path.name}`]({path.name}).\n\n{items}\n")
    return intro + "\n\n---\n\n" + "\n---\n\n".join(sections)


def solution_cells(path: Path):
    """The solution notebook of ``path`` and its ``## Exercise N`` cells, by number."""
    nb = nbformat.read(SOLUTIONS / path.name, as_version=4)
    cells = {}
    for cell in nb.cells:
        m = re.match(r"## Exercise (\d+)\s*\n", cell.source) if cell.cell_type == "markdown" else None
        if m:
            cells[int(m.group(1))] = cell
    return nb, cells


def problems() -> list[str]:
    out = []
    for path in study_notebooks():
        items = exercises(path)
        _, cells = solution_cells(path)
        if sorted(cells) != sorted(items):
            out.append(f"solutions/{path.name}: exercises {sorted(cells)}, the notebook has {sorted(items)}")
        for n, cell in cells.items():
            if n in items and cell.source.split("\n", 1)[1].strip() != from_solutions(items[n]):
                out.append(f"solutions/{path.name}: exercise {n} is not the notebook's statement")
    current = COLLECTION.read_text(encoding="utf-8")
    if current != collection_text(current):
        out.append(f"{COLLECTION.name}: not the notebooks' exercises")
    return out


def write() -> None:
    for path in study_notebooks():
        items = exercises(path)
        nb, cells = solution_cells(path)
        for n, cell in cells.items():
            if n in items:
                cell.source = f"## Exercise {n}\n\n{from_solutions(items[n])}"
        nbformat.write(nb, SOLUTIONS / path.name)
    COLLECTION.write_text(collection_text(COLLECTION.read_text(encoding="utf-8")), encoding="utf-8")


def main(argv: list[str]) -> int:
    return check_or_fix(argv, "--write", write, problems, "every copy of every exercise is its notebook's statement")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
