"""User-facing text cites only documentation the repository has.

The project's documentation is `docs/` (docs/README.md is its index). Text cites a page as its
path from the repository root, optionally with the anchor of a section (GitHub's form of its
heading), and the pages link each other with relative Markdown links. These tests read every
tracked text file and fail, listing the offenders, on a citation of a design document the
repository does not ship, on a cited page that does not exist, and on an anchor that matches no
heading of its page.
"""

from __future__ import annotations

import os
import re
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".smk", ".txt", ".toml", ".rst"}
TEXT_NAMES = {"Snakefile"}

#: Design documents the developers had beside the repository, which its users do not have. Built
#: from parts so that this file does not cite them itself.
ABSENT_DOCUMENTS = tuple(name + ".md" for name in ("SPEC", "DESIGN", "DATA_FORMATS", "STYLE"))
#: Their names as they were cited: "X.md", or "X s4" / "X/" without the suffix.
ABSENT_CITATION = re.compile(r"\b(?:SPEC|DESIGN|DATA_FORMATS|STYLE)(?:\.md\b|\s+s\d|/)")
#: A page of docs/ cited by its path from the repository root, with an optional anchor.
DOCS_CITATION = re.compile(r"\bdocs/([A-Za-z0-9_.-]+\.md)(?:#([A-Za-z0-9_-]+))?")
#: A relative Markdown link (inside docs/), e.g. `(method.md#falkon)` or `(#timing)`.
MARKDOWN_LINK = re.compile(r"\]\(([A-Za-z0-9_./-]*\.md)?(?:#([A-Za-z0-9_-]+))?\)")


def tracked_text_files() -> list[Path]:
    """Tracked files with a text suffix (or named Snakefile), relative to the repository root."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"not a git checkout ({exc})")
    paths = [Path(p) for p in listed.decode().split("\0") if p]
    return [p for p in paths if (p.suffix in TEXT_SUFFIXES or p.name in TEXT_NAMES) and (ROOT / p).is_file()]


def read(path: Path) -> str:
    return (ROOT / path).read_text(encoding="utf-8", errors="replace")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


@lru_cache(maxsize=None)
def anchors(page: Path) -> frozenset[str]:
    """The anchors of a Markdown page's headings (code blocks excluded)."""
    found, fenced = set(), False
    for line in read(page).splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            found.add(slug(line.lstrip("#")))
    return frozenset(found)


def line_number(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def test_no_text_cites_a_design_document_the_repository_lacks():
    offenders = []
    for path in tracked_text_files():
        text = read(path)
        for match in ABSENT_CITATION.finditer(text):
            offenders.append(f"{path}:{line_number(text, match.start())}: {match.group(0)!r}")
    assert not offenders, ("cites a file the repository does not contain (cite the docs/ page that "
                           "holds the fact instead):\n" + "\n".join(offenders))


def _check(page: Path, anchor: str | None, where: str, offenders: list[str]) -> None:
    if not (ROOT / page).is_file():
        offenders.append(f"{where}: {page} does not exist")
    elif anchor is not None and anchor not in anchors(page):
        offenders.append(f"{where}: {page} has no section #{anchor} (sections: {sorted(anchors(page))})")


def test_every_cited_docs_page_and_section_exists():
    offenders: list[str] = []
    cited = 0
    for path in tracked_text_files():
        text = read(path)
        for match in DOCS_CITATION.finditer(text):
            cited += 1
            _check(Path("docs") / match.group(1), match.group(2),
                   f"{path}:{line_number(text, match.start())}", offenders)
    assert cited > 0
    assert not offenders, "broken documentation references:\n" + "\n".join(offenders)


def test_links_between_the_docs_pages_resolve():
    offenders: list[str] = []
    pages = [p for p in tracked_text_files() if p.parts[0] == "docs" and p.suffix == ".md"]
    pages.append(Path("README.md"))
    for page in pages:
        text = read(page)
        for match in MARKDOWN_LINK.finditer(text):
            target, anchor = match.group(1), match.group(2)
            if target is None and anchor is None:
                continue
            resolved = page if target is None else Path(os.path.normpath(page.parent / target))
            _check(resolved, anchor, f"{page}:{line_number(text, match.start())}", offenders)
    assert not offenders, "broken links in the documentation:\n" + "\n".join(offenders)


def test_the_docs_index_lists_every_page():
    index = read(Path("docs/README.md"))
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md") if p.name != "README.md")
    missing = [name for name in pages if f"]({name})" not in index]
    assert not missing, f"docs/README.md does not list {missing}"


@pytest.mark.parametrize("heading, anchor", [
    ("Network and feature taps", "network-and-feature-taps"),
    ("On-line RPN", "on-line-rpn"),
    ("BOP (YCB-Video)", "bop-ycb-video"),
    ("AP conventions (`--ap-convention`)", "ap-conventions---ap-convention"),
])
def test_slug_follows_github(heading, anchor):
    assert slug(heading) == anchor
