"""Every Markdown document the project cites exists in the repository, with the cited section.

The README, the docstrings, the configs and the committed results cite documents such as
``docs/peers.md#li`` or ``docs/paper-notes.md``; a user must be able to open each one. The scan
covers every tracked text file (code, configs, docs, ``results/*.md`` and ``*.csv``) and fails
on a citation of a file that is not in the repository, or of a ``#section`` (or ``§ Section``)
that is not a heading of the cited file.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from .conftest import ROOT

TEXT = (".md", ".py", ".yaml", ".yml", ".csv", ".toml", ".txt", ".json", ".cfg", ".ini")
#: A cited document: a path ending in .md, optionally ``#anchor`` or `` § Heading words``.
CITATION = re.compile(r"(?<![\w/.-])((?:[\w.-]+/)*[\w-]+\.md)(?![\w/])"
                      r"(?:#([A-Za-z0-9_-]+)|\s*§\s*([A-Za-z0-9][\w ,'-]*\w))?")
#: A Markdown link to a document or a section: ``[text](path.md#anchor)``, ``[text](#anchor)``.
LINK = re.compile(r"\]\(((?:[\w.-]+/)*[\w.-]+\.md)?(?:#([A-Za-z0-9_-]+))?\)")


def tracked_text_files(root: Path) -> list[Path]:
    """The repository's tracked text files (``git ls-files``), relative to ``root``."""
    out = subprocess.run(["git", "-C", str(root), "ls-files", "--cached", "--others",
                          "--exclude-standard"], capture_output=True, text=True, check=True)
    return sorted(Path(p) for p in out.stdout.splitlines()
                  if p.endswith(TEXT) and (root / p).is_file())


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as '-'."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def headings(path: Path) -> list[str]:
    """The headings (``#`` lines outside code fences) of a Markdown file."""
    found, fenced = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            found.append(line.lstrip("#").strip())
    return found


def _resolve(root: Path, citing: Path, target: str, files: list[Path]) -> Path | None:
    """The cited file: relative to the citing file, to the root, or (a bare name) any tracked
    file of that name, such as the REPRODUCTION.md each run writes."""
    for base in (root / citing.parent, root):
        if (base / target).is_file():
            return base / target
    if "/" not in target:
        return next((root / p for p in files if p.name == target), None)
    return None


def _citations(rel: Path, line: str):
    """``(target, anchor, section, file)`` of each citation in ``line`` of file ``rel``;
    ``file`` is set for a Markdown link to a section of the same document."""
    plain = line
    if rel.suffix == ".md":
        for m in LINK.finditer(line):
            if m.group(1) or m.group(2):
                yield m.group(1) or rel.name, m.group(2), None, None if m.group(1) else rel
        plain = LINK.sub("]()", line)
    for m in CITATION.finditer(plain):
        yield m.group(1), m.group(2), m.group(3), None


def broken_citations(root: Path, files: list[Path]) -> list[str]:
    """``file:line: cited-document`` for every citation whose file or section does not exist."""
    bad = []
    for rel in files:
        text = (root / rel).read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for target, anchor, section, same in _citations(rel, line):
                where = f"{rel}:{lineno}: {target}"
                path = root / same if same else _resolve(root, rel, target, files)
                if path is None:
                    bad.append(f"{where} (no such file in the repository)")
                    continue
                if anchor and anchor.lower() not in {slug(h) for h in headings(path)}:
                    bad.append(f"{where}#{anchor} (no such section)")
                if section and not any(h.lower().startswith(section.lower().strip())
                                       for h in headings(path)):
                    bad.append(f"{where} § {section} (no such section)")
    return bad


#: Markdown files that commands write into a run directory (named bare, as outputs, not cited).
WRITTEN_BY_RUNS = ("metrics.md", "ROBUSTNESS.md")


def test_every_cited_document_and_section_exists():
    """The reference notes on the peers and on the paper were cited about twenty times but were
    never in the repository; docs/peers.md and docs/paper-notes.md hold them now."""
    # the tests name Markdown files they write themselves (fixtures, exported tables)
    files = [p for p in tracked_text_files(ROOT) if p.parts[0] != "tests"]
    bad = [b for b in broken_citations(ROOT, files)
           if b.split(": ", 1)[1] not in {f"{n} (no such file in the repository)"
                                          for n in WRITTEN_BY_RUNS}]
    assert not bad, "cited documents missing:\n" + "\n".join(bad)


def test_the_project_documents_are_cited():
    """The derivations live in the repository, and the code points there."""
    files = tracked_text_files(ROOT)
    for doc in ("docs/peers.md", "docs/paper-notes.md"):
        assert Path(doc) in files, doc
        assert sum(doc in (ROOT / p).read_text(encoding="utf-8", errors="replace")
                   for p in files if p.suffix == ".py") >= 1, doc


def test_nothing_cites_a_file_outside_the_repository():
    """No tracked file names the shared folder the paper came from."""
    shared = "/work/" + "shared"
    hits = [str(p) for p in tracked_text_files(ROOT)
            if shared in (ROOT / p).read_text(encoding="utf-8", errors="replace")]
    assert not hits


#: Bare names of documents that no tree holds (split, so that this file cites neither).
GONE, ALSO_GONE = "GONE" ".md", "ALSO_GONE" ".md"


@pytest.mark.parametrize("text, expected", [
    (f"see {GONE} for the choice", [f"a.py:1: {GONE} (no such file in the repository)"]),
    (f"derived bound ({ALSO_GONE})", [f"a.py:1: {ALSO_GONE} (no such file in the repository)"]),
    ("docs/peers.md#li and docs/peers.md § Li", []),
    ("docs/peers.md#zuo", ["a.py:1: docs/peers.md#zuo (no such section)"]),
    ("docs/peers.md § Bounds", ["a.py:1: docs/peers.md § Bounds (no such section)"]),
    ("docs/missing.md", ["a.py:1: docs/missing.md (no such file in the repository)"]),
    ("the run writes REPRODUCTION.md", []),
])
def test_broken_citations_are_found(tmp_path, text, expected):
    """The scan on a small tree: a missing file, a missing section, a present one, a bare name
    of a file elsewhere in the tree."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "peers.md").write_text("# Peers\n\n## Li\n\n```\n## Zuo\n```\n")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "REPRODUCTION.md").write_text("# Run\n")
    (tmp_path / "a.py").write_text(f'"""{text}"""\n')
    files = [Path("a.py"), Path("docs/peers.md"), Path("results/REPRODUCTION.md")]
    assert broken_citations(tmp_path, files) == expected


def test_markdown_links_are_checked(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "peers.md").write_text("# Peers\n\n## How it was done\n")
    (tmp_path / "docs" / "notes.md").write_text(
        "# Notes\n\n## Ranges\n\n[ok](peers.md#how-it-was-done) [self](#ranges) "
        "[bad](peers.md#nothing) [gone](#gone) [file](other.md)\n")
    files = [Path("docs/notes.md"), Path("docs/peers.md")]
    assert broken_citations(tmp_path, files) == [
        "docs/notes.md:5: peers.md#nothing (no such section)",
        "docs/notes.md:5: notes.md#gone (no such section)",
        "docs/notes.md:5: other.md (no such file in the repository)",
    ]
