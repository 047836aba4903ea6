"""The references in the code's comments and docstrings resolve to something the repository holds.

A comment or docstring in ``hit_sim/`` or ``tests/`` cites the paper, a section of ``docs/`` or
the README (the file, then the section's heading in quotes: ``docs/speed.md, "Versions"``), or
the code. These tests read every .py file's text: each cited ``docs/<name>.md`` must exist, each
quoted section must be a heading of the file it follows, and nothing may cite a document that
lives outside the repository or a tracker's issue number.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted([*(ROOT / "hit_sim").rglob("*.py"), *(ROOT / "tests").rglob("*.py")])

# A cited document: docs/<name>.md, or the top-level README.md (not e.g. assets/.../README.md).
DOC = r"(?<![\w./-])(?P<path>docs/[\w.-]+\.md|README\.md)"
# A section named right after it, in double (or single) quotes: `docs/<name>.md, "Heading"`,
# `docs/<name>.md "Heading"`, or with the quote starting the next comment line (the styles are
# test_the_section_pattern_reads_the_citation_styles). The quoted text stays on one line. The path
# must be followed by a comma or a space, so a string literal `"docs/<name>.md"` followed by
# `, "other"` names no section.
SECTION = DOC + r"""(?:,?[ \t]+|,|,?[ \t]*\n[ \t]*(?:\#[ \t]*)?)(?P<q>["'])(?P<section>[^"'\n]+)(?P=q)"""

# What no comment may cite: the outside design notes, and issue or pull-request numbers.
OUTSIDE_DOC = "DESIGN" + ".md"
ISSUE = re.compile(r"\bissues?\s*#?\s*\d+|(?<![\w&])#\d+\b", re.IGNORECASE)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _line(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _citations(pattern: str) -> list[tuple[str, re.Match[str]]]:
    """(file:line, match) of every match of ``pattern`` in the sources."""
    found = []
    for path in SOURCES:
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(pattern, text):
            found.append((f"{_rel(path)}:{_line(text, m.start())}", m))
    return found


def headings(doc: Path) -> set[str]:
    """The markdown headings of ``doc`` (lines starting with #, outside code fences), each both as
    written and without a trailing parenthetical: ``## Robot (`hit_sim/robot/`)`` is cited as
    "Robot"."""
    out: set[str] = set()
    fenced = False
    for line in doc.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        m = re.match(r"#+\s+(.*?)\s*#*\s*$", line)
        if fenced or not m:
            continue
        title = m.group(1)
        out.add(title)
        out.add(re.sub(r"\s*\(.*\)$", "", title))
    return out


DOC_CITATIONS = _citations(DOC)
SECTION_CITATIONS = _citations(SECTION)


def test_the_sources_cite_docs_and_sections() -> None:
    # The patterns find the citations the code is known to hold, so the tests below check something.
    assert len({m.group("path") for _, m in DOC_CITATIONS}) >= 3
    assert any(m.group("section") == "Versions" for _, m in SECTION_CITATIONS)
    assert any(m.group("section") == "The person" for _, m in SECTION_CITATIONS)


@pytest.mark.parametrize("where, path", sorted({(w, m.group("path")) for w, m in DOC_CITATIONS}))
def test_a_cited_doc_exists(where: str, path: str) -> None:
    assert (ROOT / path).is_file(), f"{where} cites {path}, which the repository lacks"


@pytest.mark.parametrize("where, path, section",
                         sorted({(w, m.group("path"), m.group("section")) for w, m in SECTION_CITATIONS}))
def test_a_cited_section_is_a_heading_of_its_doc(where: str, path: str, section: str) -> None:
    doc = ROOT / path
    assert doc.is_file(), f"{where} cites {path}, which the repository lacks"
    assert section in headings(doc), (
        f'{where} cites {path}, "{section}", which is no heading there; its headings: '
        f"{sorted(headings(doc))}")


def test_headings_drop_a_trailing_parenthetical(tmp_path: Path) -> None:
    doc = tmp_path / "x.md"
    doc.write_text("# Top\n\n## Robot (`a/`, `b/`)\n\n```bash\n# not a heading\n```\n"
                   "Text # not a heading either\n", encoding="utf-8")
    assert headings(doc) == {"Top", "Robot (`a/`, `b/`)", "Robot"}


def test_the_section_pattern_reads_the_citation_styles() -> None:
    styles = {
        'see docs/speed.md, "Versions".': ("docs/speed.md", "Versions"),
        '(docs/models.md "Work cell")': ("docs/models.md", "Work cell"),
        "(docs/models.md, 'The person')": ("docs/models.md", "The person"),
        '# ... (docs/models.md,\n# "Robot").': ("docs/models.md", "Robot"),
        '(README.md, "What a trial is")': ("README.md", "What a trial is"),
    }
    for text, cited in styles.items():
        m = re.search(SECTION, text)
        assert m and (m.group("path"), m.group("section")) == cited, text
    for text in ('open("docs/ssm.md", "r")', "docs/ssm.md's table", "assets/ur5e_handE/README.md, \"Sources\""):
        assert re.search(SECTION, text) is None, text


@pytest.mark.parametrize("path", SOURCES, ids=_rel)
def test_no_outside_doc_or_issue_number_is_cited(path: Path) -> None:
    bad = []
    for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if OUTSIDE_DOC in line or ISSUE.search(line):
            bad.append(f"{_rel(path)}:{k}: {line.strip()}")
    assert not bad, "cite the paper, docs/ or the code instead:\n" + "\n".join(bad)


def test_the_issue_pattern_finds_issue_numbers() -> None:
    n = 18  # (the examples are built at run time, so that this file's own text cites no number)
    for text in (f"(issue {n})", f"Issue {n}, item 3", f"(#{n})", f"issues {n} and 15", f"issue #{n}"):
        assert ISSUE.search(text), text
    for text in ("the monitor issues a protective stop", "# 1.5 s", "colour '#1f77b4'"):
        assert ISSUE.search(text) is None, text


# A cited source file of the repository: hit_sim/<...>.py or tests/<...>.py (a path, not a dotted name).
SOURCE_FILE = r"(?<![\w./-])(?P<path>(?:hit_sim|tests)/[\w/]+\.py)\b"
SOURCE_CITATIONS = _citations(SOURCE_FILE)


def test_the_sources_cite_source_files() -> None:
    assert any(m.group("path") == "tests/test_kernels.py" for _, m in SOURCE_CITATIONS)


@pytest.mark.parametrize("where, path", [(w, m.group("path")) for w, m in SOURCE_CITATIONS],
                         ids=[w for w, _ in SOURCE_CITATIONS])
def test_a_cited_source_file_exists(where: str, path: str) -> None:
    assert (ROOT / path).is_file(), f"{where} cites {path}, which the repository does not hold"
