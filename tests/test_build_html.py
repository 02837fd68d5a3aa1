"""tools/build_html.py: the study as static pages whose links work from the file system."""

from __future__ import annotations

import base64
import importlib.util
import re
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
_SPEC = importlib.util.spec_from_file_location("build_html", ROOT / "tools" / "build_html.py")
build_html = importlib.util.module_from_spec(_SPEC)
sys.modules["build_html"] = build_html  # dataclasses look their module up while the tool is loaded
_SPEC.loader.exec_module(build_html)

PNG = b"\x89PNG\r\n\x1a\n stands in for a figure"
HREF = re.compile(r"""href=["']([^"'#]+)(?:#[^"']*)?["']""")
IMG_SRC = re.compile(r"""<img\b[^>]*?\bsrc=["']([^"']*)["']""")


def local_links(page: Path) -> list[str]:
    """Relative link targets of a page (no scheme, no pure fragment), without their fragment."""
    return [t for t in HREF.findall(page.read_text(encoding="utf-8")) if ":" not in t and not t.startswith("/")]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The real study, built once (a few seconds: nbconvert only, nothing executed)."""
    out = tmp_path_factory.mktemp("html")
    build_html.build(ROOT / "notebooks", out)
    return out


def test_index_links_every_study_notebook_and_the_glossary(site):
    links = local_links(site / "index.html")
    expected = [p.with_suffix(".html").name for pattern in ("[0-9]*.ipynb", "A[0-9]*.ipynb")
                for p in sorted((ROOT / "notebooks").glob(pattern))]  # the path, then the appendices
    assert [link for link in links if link in expected] == expected  # all of them, in order
    assert "GLOSSARY.html" in links and "MISTAKES.html" in links
    solutions = sorted((ROOT / "notebooks" / "solutions").glob("*.ipynb"))
    assert {f"solutions/{p.stem}.html" for p in solutions} <= set(links)


def test_every_local_link_of_every_page_resolves(site):
    pages = sorted(site.rglob("*.html"))
    assert len(pages) >= 13  # eleven notebooks (appendices included), the glossary, the index
    for page in pages:
        for target in local_links(page):
            assert (page.parent / target).is_file(), f"{page.relative_to(site)} links to missing {target}"
            assert not target.endswith((".ipynb", ".md")), f"{page.relative_to(site)}: {target} not rewritten"
        for src in IMG_SRC.findall(page.read_text(encoding="utf-8")):
            assert src.startswith(("data:", "http")), f"{page.relative_to(site)}: image {src[:60]} not embedded"


def _notebook(path: Path, markdown: str, *, executed: bool = True) -> None:
    code = nbformat.v4.new_code_cell("1 + 1", id="code", execution_count=1 if executed else None)
    if executed:
        code.outputs = [nbformat.v4.new_output("execute_result", {"text/plain": "2"}, execution_count=1)]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(markdown, id="md"), code]), path)


@pytest.fixture
def tiny(tmp_path):
    """Two study notebooks, a solution and a glossary that link to each other, and a figure."""
    folder = tmp_path / "notebooks"
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "f.png").write_bytes(PNG)
    _notebook(folder / "01_first.ipynb", "# 01. First\n\nSee [the second](02_second.ipynb#Part-two), "
              "[the glossary](GLOSSARY.md), [a solution](solutions/01_first_solutions.ipynb), "
              "[the web](https://example.org/x.ipynb) and [the README](../README.md).\n\n"
              "![a figure](../figures/f.png)")
    _notebook(folder / "02_second.ipynb", "# 02. Second\n\n## Part two")
    _notebook(folder / "solutions" / "01_first_solutions.ipynb", "# Solutions to 01\n\n[back](../01_first.ipynb)",
              executed=False)
    (folder / "GLOSSARY.md").write_text("# Glossary\n\n### Oracle\n\nSee [01](01_first.ipynb).\n", encoding="utf-8")
    return folder


def test_links_are_rewritten_relative_and_the_build_is_deterministic(tiny, tmp_path, capsys):
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    written = build_html.build(tiny, out_a)
    assert "README.md" in capsys.readouterr().err  # a link out of the build is reported, not fatal
    first = (out_a / "01_first.html").read_text(encoding="utf-8")
    for target in ('href="02_second.html#Part-two"', 'href="GLOSSARY.html"',
                   'href="solutions/01_first_solutions.html"', 'href="https://example.org/x.ipynb"'):
        assert target in first
    assert f'src="data:image/png;base64,{base64.b64encode(PNG).decode()}"' in first  # the page stands alone
    assert 'href="../01_first.html"' in (out_a / "solutions" / "01_first_solutions.html").read_text(encoding="utf-8")
    assert 'href="01_first.html"' in (out_a / "GLOSSARY.html").read_text(encoding="utf-8")
    index = (out_a / "index.html").read_text(encoding="utf-8")
    assert index.index("01. First") < index.index("Solutions to 01") < index.index("02. Second")
    build_html.build(tiny, out_b)
    assert all(p.read_bytes() == (out_b / p.relative_to(out_a)).read_bytes() for p in written)



def test_appendices_follow_the_numbered_path_in_the_index_and_the_navigation(tmp_path):
    """``A1_...`` notebooks are built too, listed under "Appendices" after the numbered path, each with its
    solutions, and the navigation leads from the last numbered notebook to the first appendix."""
    folder = tmp_path / "notebooks"
    _notebook(folder / "01_first.ipynb", "# 01. First")
    _notebook(folder / "02_second.ipynb", "# 02. Second")
    _notebook(folder / "A1_extra.ipynb", "# A1. Extra")
    _notebook(folder / "solutions" / "A1_extra.ipynb", "# Solutions to A1", executed=False)
    (folder / "GLOSSARY.md").write_text("# Glossary\n", encoding="utf-8")
    out = tmp_path / "html"
    build_html.build(folder, out)
    index = (out / "index.html").read_text(encoding="utf-8")
    assert index.index("02. Second") < index.index("<h2>Appendices</h2>") < index.index("A1. Extra") \
        < index.index("Solutions to A1") < index.index("Glossary")
    assert "Other solutions" not in index
    assert 'href="A1_extra.html"' in (out / "02_second.html").read_text(encoding="utf-8")
    assert 'href="../A1_extra.html"' in (out / "solutions" / "A1_extra.html").read_text(encoding="utf-8")

@pytest.mark.parametrize("damage, message", [
    (lambda f: (f / "02_second.ipynb").write_text("{not json", encoding="utf-8"), "02_second.ipynb: unreadable"),
    (lambda f: (f / "GLOSSARY.md").unlink(), "glossary missing"),
    (lambda f: _notebook(f / "02_second.ipynb", "# 02", executed=False), "02_second.ipynb: not executed"),
    (lambda f: (f / "solutions" / "01_first_solutions.ipynb").write_text("[]", encoding="utf-8"), "unreadable"),
    (lambda f: _notebook(f / "02_second.ipynb", "# 02\n\n[next](03_third.ipynb)"),
     "03_third.ipynb, a notebook that is missing"),
], ids=["bad-json", "no-glossary", "not-executed", "bad-solution", "link-to-missing-notebook"])
def test_a_bad_source_stops_the_build_with_one_line(tiny, tmp_path, monkeypatch, capsys, damage, message):
    damage(tiny)
    monkeypatch.setattr(build_html, "ROOT", tiny.parent)
    assert build_html.main([str(tmp_path / "out")]) == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if "warning" not in line]
    assert len(errors) == 1 and message in errors[0]
    assert not (tmp_path / "out").exists()  # nothing written


def test_no_study_notebooks_is_an_error(tmp_path):
    with pytest.raises(build_html.BuildError, match="no study notebooks"):
        build_html.build(tmp_path, tmp_path / "out")


def test_the_student_build_has_no_solutions_and_every_link_resolves(tmp_path):
    """``--student``: the pages a course hands out, the common-mistakes page included, without the solutions
    (no page, no link to one), every local link still resolving."""
    out = tmp_path / "student"
    assert build_html.main(["--student", str(out)]) == 0
    assert not (out / "solutions").exists()
    assert (out / "MISTAKES.html").is_file() and "MISTAKES.html" in local_links(out / "index.html")
    for page in sorted(out.rglob("*.html")):
        for target in local_links(page):
            assert "solutions/" not in target, f"{page.name} links to a solution: {target}"
            assert (page.parent / target).is_file(), f"{page.name} links to missing {target}"
    assert build_html.main(["--student", "--student"]) == 2
