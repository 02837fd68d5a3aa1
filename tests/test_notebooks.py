"""The committed notebooks are executed: nbval can only compare outputs that are stored."""

import re
from pathlib import Path

import nbformat
import pytest

FOLDER = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(FOLDER.glob("[0-9]*.ipynb")) + sorted(FOLDER.glob("A[0-9]*.ipynb"))  # the path, the appendices
SOLUTIONS = sorted((FOLDER / "solutions").glob("[0-9]*.ipynb")) + sorted((FOLDER / "solutions").glob("A[0-9]*.ipynb"))


def test_every_notebook_of_the_readme_is_there():
    """The README's table of notebooks and the notebooks folder list the same study."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    listed = re.findall(r"^\| `((?:\d\d|A\d)_[a-z0-9_]+)` \|", readme, flags=re.M)
    assert listed == [p.stem for p in NOTEBOOKS]  # in reading order: 01, 02, ..., then the appendices


def test_the_study_path_is_numbered_without_a_gap_and_the_appendices_follow():
    """01, 02, ... with no number missing, then the appendices A1, A2, ... (issue 22, item 1)."""
    numbers = [p.name.split("_", 1)[0] for p in NOTEBOOKS]
    path = [n for n in numbers if not n.startswith("A")]
    appendices = numbers[len(path):]
    assert path == [f"{k:02d}" for k in range(1, len(path) + 1)]
    assert appendices and appendices == [f"A{k}" for k in range(1, len(appendices) + 1)]


def test_every_study_notebook_has_its_solutions_and_exercises():
    """One executed solution notebook per study notebook, each for an Exercises section."""
    assert [p.name for p in SOLUTIONS] == [p.name for p in NOTEBOOKS]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert any("## Exercises" in c.source for c in nb.cells if c.cell_type == "markdown"), path.name


@pytest.mark.parametrize("path", NOTEBOOKS + SOLUTIONS, ids=lambda p: str(p.relative_to(FOLDER)))
def test_notebook_is_committed_executed_top_to_bottom(path):
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    counts = [c.execution_count for c in code]
    assert all(isinstance(n, int) for n in counts), f"{path.name}: cells without stored execution"
    assert counts == sorted(counts), f"{path.name}: cells were not run top to bottom"
    assert sum(len(c.outputs) for c in code) >= len(code) // 2, f"{path.name}: outputs missing"
    assert not any(o.get("output_type") == "error" for c in code for o in c.outputs)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_opens_with_goals_prerequisites_and_time(path):
    """What a student needs before starting: learning goals, prerequisites, minutes to read."""
    first = nbformat.read(path, as_version=4).cells[0].source
    assert "**Learning goals.**" in first and "**Prerequisites.**" in first, path.name
    assert re.search(r"\*\*Time\.\*\* About \d+ minutes", first), path.name


def test_the_solutions_and_the_collection_restate_each_exercise_as_its_notebook_states_it():
    """tools/exercises.py: the study notebook's "## Exercises" cell is the one source; the solution
    notebooks and notebooks/solutions/EXERCISES.md copy it word for word (`--write` rewrites them)."""
    import sys

    sys.path.insert(0, str(FOLDER.parent / "tools"))
    import exercises

    assert exercises.problems() == []
    first = exercises.exercises(FOLDER / "04_fig4.ipynb")
    assert sorted(first) == [1, 2, 3, 4] and first[4].startswith("4. **One Fig. 4 point by hand.**")
    assert exercises.from_solutions("[DLT](GLOSSARY.md#dlt), [02](02_linear_fit.ipynb), [w](https://x.org/a)") == \
        "[DLT](../GLOSSARY.md#dlt), [02](../02_linear_fit.ipynb), [w](https://x.org/a)"
