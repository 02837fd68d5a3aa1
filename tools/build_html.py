"""Render the executed study as static HTML pages that a student can read without Python.

Usage: .venv/bin/python tools/build_html.py [--student] [OUTDIR]   (default build/html)

``--student`` builds the pages a course hands to students: everything but the solutions.

Converts, without executing anything, every study notebook ``notebooks/[0-9]*.ipynb`` and
every appendix ``notebooks/A[0-9]*.ipynb``,
every solution notebook ``notebooks/solutions/*.ipynb`` (if the folder exists; not with
``--student``), ``notebooks/GLOSSARY.md`` and ``notebooks/MISTAKES.md`` with nbconvert's "lab" template, outputs included, into
OUTDIR, keeping the layout of ``notebooks/`` (solutions go to ``OUTDIR/solutions/``).
``OUTDIR/index.html`` lists the study notebooks in order, then the appendices, each with its
title (its first markdown heading) and its solutions (the solution notebooks whose name starts
with the same number, ``A1`` for an appendix), then the glossary and the common mistakes.

Links between the study's own files (``03_polynomial_correction.ipynb#The-sweep``,
``../GLOSSARY.md``) are rewritten to the corresponding ``.html`` page, relative, so the
pages link to each other from the file system. A link to a notebook that does not exist
stops the build; links to other ``.md`` files (``../README.md``), which are not part of the
build, are reported on stderr and left as they are. Images in the outputs are embedded by
nbconvert already; images that markdown cells reference by a relative path
(``../figures/00_method_pipeline.png``) are embedded too, so that every page stands alone;
a referenced image that does not exist is reported on stderr. The output has no
timestamps: a rebuild of unchanged notebooks writes the same bytes. Files of OUTDIR that
the build does not write are left alone.

Exits with status 1 and a one-line message on stderr, before writing anything, if there are
no study notebooks, a notebook is unreadable, a study notebook is not executed, a page links
to a notebook that is missing, or the glossary is missing or unreadable.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import posixpath
import re
import sys
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from urllib.parse import quote, unquote, urlsplit

import nbformat
from nbconvert import HTMLExporter

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUTDIR = ROOT / "build" / "html"
GLOSSARY = "GLOSSARY.md"
#: Markdown pages of the notebooks folder built beside the glossary (reference pages of the index).
REFERENCE_PAGES = ("MISTAKES.md",)
_HEADING = re.compile(r"^ {0,3}#{1,6}[ \t]+(?P<text>.+?)(?:[ \t]+#+)?[ \t]*$", re.M)
_HREF = re.compile(r"""(?P<lead>\bhref=)(?P<q>["'])(?P<target>.*?)(?P=q)""")
_IMG_SRC = re.compile(r"""(?P<lead><img\b[^>]*?\bsrc=)(?P<q>["'])(?P<src>.*?)(?P=q)""")
_NUMBER = re.compile(r"^A?\d+")
#: The study notebooks of a folder, in reading order: the numbered path, then the appendices (A1_, A2_).
STUDY_PATTERNS = ("[0-9]*.ipynb", "A[0-9]*.ipynb")


def _href(path: str) -> str:
    """A relative path as the value of an ``href`` attribute (URL-quoted, HTML-escaped)."""
    return html.escape(quote(path))


class BuildError(Exception):
    """A source the pages need is missing or unreadable (the message is one line)."""


@dataclass(frozen=True)
class Page:
    """One HTML page of the build: where it comes from, where it goes, its title."""

    source: PurePosixPath  # relative to the notebooks folder, e.g. solutions/01_x.ipynb
    title: str
    nb: nbformat.NotebookNode

    @property
    def output(self) -> PurePosixPath:
        return self.source.with_suffix(".html")

    @property
    def number(self) -> str | None:
        """The leading number of the file name ("03" of 03_polynomial_correction, "A1" of A1_audit), if any."""
        match = _NUMBER.match(self.source.name)
        return match.group(0) if match else None


def read_notebook(path: Path, *, executed: bool) -> nbformat.NotebookNode:
    """The notebook at ``path``, validated; if ``executed``, every code cell must have run."""
    try:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
    # A damaged file can fail anywhere in the reader (bad JSON, a list instead of an
    # object, an unknown format version): every failure means the same to the user.
    except Exception as exc:  # noqa: BLE001
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise BuildError(f"{path}: unreadable notebook ({type(exc).__name__}: {first})") from None
    if executed and any(c.cell_type == "code" and c.get("execution_count") is None for c in nb.cells):
        raise BuildError(f"{path}: not executed (code cells without stored outputs); run `make reproduce` first")
    return nb


def notebook_title(nb: nbformat.NotebookNode, fallback: str) -> str:
    """Text of the first markdown heading of ``nb``, or ``fallback`` if it has none."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            match = _HEADING.search(cell.source)
            if match:
                return match.group("text")
    return fallback


def _markdown_page(path: Path, name: str, fallback: str, *, required: bool) -> Page | None:
    """A markdown file of the notebooks folder as a one-cell notebook page (the notebooks' template, styles
    and maths; a fixed cell id keeps the page identical from one build to the next)."""
    if not path.is_file():
        if required:
            raise BuildError(f"{path}: {fallback.lower()} missing")
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BuildError(f"{path}: unreadable ({type(exc).__name__})") from None
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(text, id=path.stem.lower())])
    return Page(PurePosixPath(name), notebook_title(nb, fallback), nb)


def collect_pages(folder: Path, *, solutions: bool = True) -> tuple[list[Page], list[Page], Page, list[Page]]:
    """Study notebooks (the numbered path, then the appendices), solution notebooks (sorted by name; none
    without ``solutions``), the glossary and the other reference pages of ``folder``."""
    study_paths = [p for pattern in STUDY_PATTERNS for p in sorted(folder.glob(pattern))]
    if not study_paths:
        raise BuildError(f"{folder}: no study notebooks ([0-9]*.ipynb, A[0-9]*.ipynb) found")
    solution_paths = sorted((folder / "solutions").glob("*.ipynb")) if solutions else []

    def page(path: Path, executed: bool) -> Page:
        nb = read_notebook(path, executed=executed)
        return Page(PurePosixPath(path.relative_to(folder).as_posix()), notebook_title(nb, path.stem), nb)

    glossary = _markdown_page(folder / GLOSSARY, GLOSSARY, "Glossary", required=True)
    found = (_markdown_page(folder / name, name, name[:-3].title(), required=False) for name in REFERENCE_PAGES)
    references = [ref for ref in found if ref is not None]
    return ([page(p, True) for p in study_paths], [page(p, False) for p in solution_paths], glossary, references)


def rewrite_links(body: str, page: Page, outputs: dict[PurePosixPath, PurePosixPath]) -> tuple[str, list[str]]:
    """``body`` with relative links to the study's sources pointed at their pages.

    ``outputs`` maps each source (relative to the notebooks folder) to its page.
    Returns the new HTML and the relative ``.ipynb``/``.md`` targets that match
    no source (links that will not work in the built pages).
    """
    here = page.source.parent
    dangling = []

    def replace(match: re.Match) -> str:
        target = html.unescape(match.group("target"))
        parts = urlsplit(target)
        if parts.scheme or parts.netloc or not parts.path or parts.path.startswith("/"):
            return match.group(0)
        source = PurePosixPath(posixpath.normpath(str(here / unquote(parts.path))))
        if source not in outputs:
            if source.suffix in (".ipynb", ".md"):
                dangling.append(target)
            return match.group(0)
        new = _href(posixpath.relpath(str(outputs[source]), str(here)))
        if parts.fragment:
            new += "#" + html.escape(parts.fragment)
        return f"{match.group('lead')}{match.group('q')}{new}{match.group('q')}"

    return _HREF.sub(replace, body), dangling


def embed_images(body: str, source_dir: Path, project: Path) -> tuple[str, list[str]]:
    """``body`` with its relative ``<img>`` sources inside ``project`` replaced by data URIs.

    nbconvert embeds only the images under the notebook's own folder, and the
    study's markdown shows figures from ``../figures``. Returns the new HTML and
    the sources that name no file of the project (images that will not show).
    """
    missing = []

    def replace(match: re.Match) -> str:
        src = html.unescape(match.group("src"))
        parts = urlsplit(src)
        if parts.scheme or parts.netloc or not parts.path:
            return match.group(0)
        path = (source_dir / unquote(parts.path)).resolve()
        if not path.is_file() or not path.is_relative_to(project.resolve()):
            missing.append(src)
            return match.group(0)
        mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f"{match.group('lead')}{match.group('q')}data:{mime};base64,{data}{match.group('q')}"

    return _IMG_SRC.sub(replace, body), missing


def navigation(page: Page, previous: Page | None, following: Page | None) -> str:
    """A line of links at the top of a page: previous, index, next (as they exist)."""
    here = str(page.source.parent)

    def link(target: PurePosixPath, text: str) -> str:
        return f'<a href="{_href(posixpath.relpath(str(target), here))}">{html.escape(text)}</a>'

    items = [link(previous.output, f"\u2190 {previous.title}")] if previous else []
    items.append(link(PurePosixPath("index.html"), "Index of the study"))
    if following:
        items.append(link(following.output, f"{following.title} \u2192"))
    return ('<nav style="font-family: sans-serif; font-size: 0.9em; margin: 0.5em 0 1em;">'
            + " &middot; ".join(items) + "</nav>\n")


def render_page(exporter: HTMLExporter, folder: Path, page: Page, nav: str,
                outputs: dict[PurePosixPath, PurePosixPath]) -> tuple[str, list[str], list[str]]:
    """The page's HTML (images embedded, links rewritten, navigation inserted), its dangling
    links and its missing images."""
    source_dir = folder / page.source.parent
    body, _ = exporter.from_notebook_node(page.nb, resources={"metadata": {"path": str(source_dir),
                                                                          "name": page.title}})
    body, missing = embed_images(body, source_dir, folder.parent)
    body, dangling = rewrite_links(body, page, outputs)
    return body.replace("<main>", "<main>\n" + nav, 1), dangling, missing


def index_html(study: list[Page], solutions: list[Page], glossary: Page, references: tuple = ()) -> str:
    """The index: study notebooks in order with their solutions, then the appendices with theirs, other
    solutions, the glossary."""

    def link(page: Page) -> str:
        return f'<a href="{_href(str(page.output))}">{html.escape(page.title)}</a>'

    def row(page: Page) -> str:
        own = "".join(f"\n<li>{link(s)}</li>" for s in solutions if s.number == page.number)
        return f"<li>{link(page)}" + (f'\n<ul class="sol">{own}\n</ul>' if own else "") + "</li>"

    appendix = [p for p in study if p.number and p.number.startswith("A")]
    rows = [row(p) for p in study if p not in appendix]
    appendices = ("<h2>Appendices</h2>\n<ul>\n" + "\n".join(row(p) for p in appendix) + "\n</ul>\n") if appendix else ""
    orphans = [s for s in solutions if s.number not in {p.number for p in study}]
    other = ("<h2>Other solutions</h2>\n<ul>\n" + "\n".join(f"<li>{link(s)}</li>" for s in orphans)
             + "\n</ul>\n") if orphans else ""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\" />\n"
            "<title>stereocal: the study</title>\n<style>body { font-family: sans-serif; max-width: 50em; "
            "margin: 2em auto; line-height: 1.5; padding: 0 1em; } .sol { font-size: 0.9em; }</style>\n"
            "</head>\n<body>\n<h1>stereocal: a reproducible study of polynomial stereo calibration</h1>\n"
            "<p>Guo, Jiang &amp; Wu (2008), <em>A New Method of Calibration for Non-Linear Camera Model</em>, "
            "re-examined. The notebooks are shown as they were last executed; read them in order.</p>\n"
            "<h2>The notebooks</h2>\n<ul>\n" + "\n".join(rows) + "\n</ul>\n" + appendices + other
            + "<h2>Reference</h2>\n<ul>\n" + "".join(f"<li>{link(p)}</li>\n" for p in [glossary, *references])
            + "</ul>\n</body>\n</html>\n")


def _neighbours(i: int, page: Page, study: list[Page]) -> tuple[Page | None, Page | None]:
    """Previous and next page of ``page`` (number ``i`` of the build) for its navigation line.

    They follow the reading order of the study notebooks; a solution leads back to its notebook.
    """
    if i < len(study):
        return (study[i - 1] if i else None), (study[i + 1] if i + 1 < len(study) else None)
    return next((s for s in study if page.number and s.number == page.number), None), None


def build(folder: Path, outdir: Path, *, student: bool = False) -> list[Path]:
    """Write every page of ``folder`` (a notebooks folder) and ``index.html`` into ``outdir``.

    Returns the paths written, the index last. Raises :class:`BuildError`, before
    writing anything, if a source is missing or unreadable or a page links to a
    notebook that does not exist; warns on stderr about links to other ``.md``
    files, which are not part of the build, and about images that do not exist.
    """
    study, solutions, glossary, references = collect_pages(folder, solutions=not student)
    pages = study + solutions + [glossary] + references
    outputs = {p.source: p.output for p in pages}
    exporter = HTMLExporter(template_name="lab")
    rendered = []
    for i, page in enumerate(pages):
        nav = navigation(page, *_neighbours(i, page, study))
        body, dangling, missing = render_page(exporter, folder, page, nav, outputs)
        for target in dangling:
            if urlsplit(target).path.endswith(".ipynb"):
                raise BuildError(f"{folder / page.source}: links to {target}, a notebook that is missing")
            print(f"build_html: warning: {page.source} links to {target}, which is not part of the build",
                  file=sys.stderr)
        for src in missing:
            print(f"build_html: warning: {page.source} shows the image {src}, which is not a file of the project",
                  file=sys.stderr)
        rendered.append((outdir / page.output, body))
    rendered.append((outdir / "index.html", index_html(study, solutions, glossary, references)))
    for path, body in rendered:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(body, encoding="utf-8", newline="\n")
    return [path for path, _ in rendered]


def main(argv: list[str]) -> int:
    if argv in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    student = argv[:1] == ["--student"]
    argv = argv[1:] if student else argv
    if len(argv) > 1 or (argv and argv[0].startswith("-")):
        print("usage: build_html.py [--student] [OUTDIR]", file=sys.stderr)
        return 2
    outdir = Path(argv[0]) if argv else DEFAULT_OUTDIR
    try:
        written = build(ROOT / "notebooks", outdir, student=student)
    except (BuildError, OSError) as exc:
        print(f"build_html: {exc}", file=sys.stderr)
        return 1
    print(f"{outdir / 'index.html'}: {len(written) - 1} pages and the index")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
