"""Docstrings explain what the code does and point to the documentation for
the why: the README (`README, "Section"`) or a page under docs/
(`docs/<page>.md, "Section"`); a pointer to a section that was renamed,
moved or removed, or a Markdown link to a file or heading that is not
there, sends the reader nowhere."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("core", "records", "datasets", "algorithms", "evaluation", "reports", "pipelines", "tests", "docs")
TOP_FILES = ("Makefile", "Snakefile")
SUFFIXES = (".py", ".smk", ".yaml")
# README, "Section" or docs/<page>.md, "Section", or either with "Section: paragraph"
# (a paragraph opening "Paragraph:"), the quoted part possibly wrapped over lines (and a
# comment's `#`); single quotes where the pointer sits in a double-quoted string.
POINTER = re.compile(r'(README|docs/[\w.-]+\.md),\s*(?:#\s*)?(?:"([^"]+)"|\'([^\']+)\')')
# docs/architecture.md is generated from the code and added on its own; until it is
# there, a link to it is allowed (its headings are checked once it exists).
NOT_YET_THERE = {"docs/architecture.md"}
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"(?ms)^```.*?^```")
HEADING = re.compile(r"(?m)^#{1,6} (.+)$")


def prose(markdown: str) -> str:
    """The text outside code blocks (a `#` line inside one is no heading)."""
    return FENCE.sub("", markdown)


def sections(markdown: str) -> dict[str, str]:
    """Heading -> its text up to the next heading."""
    parts = HEADING.split(prose(markdown))
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def resolves(target: str, heads: dict[str, str]) -> bool:
    head, _, paragraph = target.partition(": ")
    for name in (target, head):
        for heading, text in heads.items():
            if heading == name or heading.startswith(name + ":"):
                if name == target or re.search(rf"(?im)^{re.escape(paragraph)}:", text):
                    return True
    return False


def scanned(root: Path, folders: tuple[str, ...] = SOURCES) -> list[Path]:
    files = [root / name for name in TOP_FILES if (root / name).is_file()]
    for folder in folders:
        for f in sorted((root / folder).rglob("*")):
            if "__pycache__" in f.parts or f.resolve() == Path(__file__).resolve():
                continue
            if f.suffix in SUFFIXES or (folder == "docs" and f.suffix == ".md"):
                files.append(f)
    return files


def pointers(root: Path, files: list[Path]) -> list[tuple[str, str, str]]:
    """(file:line, the page pointed at, the section) of every pointer in `files`."""
    found = []
    for f in files:
        text = f.read_text()
        for m in POINTER.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            page = "README.md" if m.group(1) == "README" else m.group(1)
            target = " ".join((m.group(2) or m.group(3)).replace("#", " ").split())
            found.append((f"{f.relative_to(root)}:{line}", page, target))
    return found


def broken_pointers(root: Path, found: list[tuple[str, str, str]]) -> list[str]:
    broken, heads = [], {}
    for where, page, target in found:
        if page not in heads:
            heads[page] = sections((root / page).read_text()) if (root / page).is_file() else None
        if heads[page] is None:
            broken.append(f"{where}: {page} does not exist")
        elif not resolves(target, heads[page]):
            broken.append(f"{where}: {page} has no section {target!r}")
    return broken


def anchors(markdown: str) -> set[str]:
    """The anchors GitHub gives the headings: lower case, punctuation dropped,
    spaces to hyphens, a repeated one numbered -1, -2, ..."""
    seen: dict[str, int] = {}
    out = set()
    for heading in HEADING.findall(prose(markdown)):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        out.add(slug if slug not in seen else f"{slug}-{seen[slug]}")
        seen[slug] = seen.get(slug, 0) + 1
    return out


def outside_code(markdown: str) -> str:
    """`markdown` with its code blocks and code spans blanked out, line count
    kept: a link shown as code is no link."""
    blocks = FENCE.sub(lambda block: "\n" * block[0].count("\n"), markdown)
    return re.sub(r"`[^`]*`", lambda span: re.sub(r"[^\n]", " ", span[0]), blocks)


def broken_links(root: Path, files: list[Path]) -> list[str]:
    """Every relative link of the Markdown `files` that names no file of the
    repository, or an anchor no heading of that file has."""
    broken = []
    for f in files:
        shown = outside_code(f.read_text())
        for m in LINK.finditer(shown):
            path, _, anchor = m.group(1).partition("#")
            if re.match(r"[a-z][a-z0-9+.-]*:", path):
                continue  # https:, mailto:
            where = f"{f.relative_to(root)}:{shown.count(chr(10), 0, m.start()) + 1}"
            target = (f.parent / path if path else f).resolve()
            if not target.is_relative_to(root.resolve()):
                broken.append(f"{where}: {m.group(1)}: outside the repository")
                continue
            name = target.relative_to(root.resolve()).as_posix()
            if not target.exists():
                if name not in NOT_YET_THERE:
                    broken.append(f"{where}: {m.group(1)}: no such file")
            elif anchor and (not target.is_file() or anchor not in anchors(target.read_text())):
                broken.append(f"{where}: {m.group(1)}: no heading {name} gives #{anchor}")
    return broken


def test_the_pattern_finds_wrapped_pointers():
    wrapped = 'see (README,\n    "Evaluation:\n    adding a metric")\n# and (docs/methods.md,\n# "Merge\n# safeguard")'
    assert [m.group(1, 2) for m in POINTER.finditer(wrapped)] == [
        ("README", "Evaluation:\n    adding a metric"),
        ("docs/methods.md", "Merge\n# safeguard"),
    ]
    assert POINTER.search("\"(docs/external.md, 'Evaluating your own SLAM system')\"").group(3)
    assert POINTER.search('see the README ("Methods")') is None
    heads = sections("# A\ntext\nParagraph: x\n```\n# not a heading\n```\nMore: y\n# B: long\n")
    assert set(heads) == {"A", "B: long"}
    assert resolves("A: more", heads) and resolves("B", heads)
    assert not resolves("A: less", heads) and not resolves("C", heads)


def test_a_pointer_to_a_missing_page_or_section_is_broken(tmp_path):
    (tmp_path / "README.md").write_text("# Intro\n")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("One line.\n\n## Alpha\n\nParagraph: why.\n")
    code = tmp_path / "core" / "m.py"
    code.parent.mkdir()
    code.write_text(
        '"""(docs/a.md, "Alpha: paragraph")\n(README, "Intro")\n(docs/b.md, "Alpha")\n'
        '(README, "Alpha")\n(docs/a.md, "Alpha: other")"""\n'
    )
    found = pointers(tmp_path, scanned(tmp_path, ("core", "docs")))
    assert [where for where, _, _ in found] == [f"core/m.py:{n}" for n in range(1, 6)]
    assert broken_pointers(tmp_path, found) == [
        "core/m.py:3: docs/b.md does not exist",
        "core/m.py:4: README.md has no section 'Alpha'",
        "core/m.py:5: docs/a.md has no section 'Alpha: other'",
    ]


def test_every_pointer_names_a_section():
    found = pointers(REPO, scanned(REPO))
    assert len(found) > 20
    assert any(page.startswith("docs/") for _, page, _ in found)
    assert broken_pointers(REPO, found) == []


def test_the_anchor_rule_is_githubs():
    text = "# The RBPF engine's particle maps\n## Merge safeguard: hybrid and hybrid_literal\n## Re-runs\n## Re-runs\n"
    assert anchors(text) == {
        "the-rbpf-engines-particle-maps",
        "merge-safeguard-hybrid-and-hybrid_literal",
        "re-runs",
        "re-runs-1",
    }
    assert anchors("```\n# a comment\n```\n") == set()


def test_a_link_to_a_missing_file_or_heading_is_broken(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("## Alpha beta\n")
    (tmp_path / "README.md").write_text(
        "[a](docs/a.md) [b](docs/a.md#alpha-beta) [c](https://example.org/x.md)\n"
        "[d](docs/architecture.md) `[e](docs/none.md)` [f](#intro)\n"
        "[g](docs/none.md)\n[h](docs/a.md#alpha)\n[i](#nowhere)\n"
        "```\n[j](docs/none.md)\n```\n# Intro\n"
    )
    (tmp_path / "docs" / "b.md").write_text("[k](../README.md#intro) [l](a.md#alpha-beta) [m](../a.md) [n](../../x)\n")
    assert broken_links(tmp_path, [tmp_path / "README.md", tmp_path / "docs" / "b.md"]) == [
        "README.md:3: docs/none.md: no such file",
        "README.md:4: docs/a.md#alpha: no heading docs/a.md gives #alpha",
        "README.md:5: #nowhere: no heading README.md gives #nowhere",
        "docs/b.md:1: ../a.md: no such file",
        "docs/b.md:1: ../../x: outside the repository",
    ]


def test_every_link_of_the_documentation_names_a_file_and_heading():
    pages = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    assert len(pages) > 5
    assert broken_links(REPO, pages) == []
