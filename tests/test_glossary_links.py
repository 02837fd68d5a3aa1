"""Every glossary term is linked to its entry where a notebook first uses it (tools/glossary_links.py)."""

import sys
from pathlib import Path

import nbformat
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import glossary_links as gl  # noqa: E402


def test_every_first_use_in_every_notebook_is_linked_and_every_anchor_exists():
    assert gl.problems() == []


def test_the_glossary_anchors_name_the_entries_they_stand_before():
    have = gl.anchors(gl.GLOSSARY.read_text(encoding="utf-8"))
    for anchor, heading, _ in gl.TERMS:
        assert have[anchor].startswith(heading), anchor


def _notebook(tmp_path, *cells):
    path = tmp_path / "01_x.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(c) for c in cells]), path)
    return path


@pytest.mark.parametrize("first, expected", [
    ("The DLT fits M.", "DLT"),                                        # plain prose: the first use
    ("## The DLT\n\n`fit_dlt` and $DLT$ and [DLT](02_x.ipynb). Then the DLT.", "DLT"),  # heading, code, maths, other link
])
def test_the_first_use_in_prose_is_found_and_reported_until_linked(tmp_path, first, expected):
    path = _notebook(tmp_path, first, "A later DLT.")
    (use,) = [u for u in gl.first_uses(path) if u[0] == "dlt"]
    anchor, cell, text, linked = use
    assert (cell, text, linked) == (0, expected, False)
    assert any("first use of 'DLT'" in p for p in gl.problems([path]))
    assert gl.link_first_uses(path) >= 1
    source = nbformat.read(path, as_version=4).cells[0].source
    assert source.count("[DLT](GLOSSARY.md#dlt)") == 1 and "A later DLT." in nbformat.read(path, as_version=4).cells[1].source
    assert not any("'DLT'" in p for p in gl.problems([path]))


def test_a_link_to_another_entry_does_not_count_and_a_longer_term_is_not_its_part(tmp_path):
    path = _notebook(tmp_path, "The [DLT](GLOSSARY.md#oracle) and [nested cross-validation](GLOSSARY.md#nested); "
                               "then cross-validation.")
    uses = {u[0]: u for u in gl.first_uses(path)}
    assert uses["dlt"][3] is False                      # linked, but to the wrong entry
    assert uses["nested"][3] is True
    assert uses["cv"][2:] == ("cross-validation", False)  # the use inside the nested term's link is not its own
    assert "not linked to GLOSSARY.md#cv" in " ".join(gl.problems([path]))


def test_a_term_the_glossary_lacks_is_reported(tmp_path):
    glossary = tmp_path / "GLOSSARY.md"
    glossary.write_text('# Glossary\n\n<a id="dlt"></a>\n### DLT (eq. 5)\n', encoding="utf-8")
    found = gl.problems([_notebook(tmp_path, "Nothing here.")], glossary=glossary)
    assert "GLOSSARY.md: no anchor 'oracle' before '### Oracle'" in found
    assert not any("'dlt'" in p for p in found)
