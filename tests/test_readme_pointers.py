"""Docstrings explain what the code does and point to the README for the
why (`README, "Section"`); a pointer to a section that was renamed or
removed sends the reader nowhere."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("core", "algorithms", "datasets", "pipelines", "reports", "tests")
# README, "Section" or README, "Section: paragraph" (a paragraph opening "Paragraph:"),
# the quoted part possibly wrapped over lines (and a comment's `#`).
POINTER = re.compile(r'README,\s*(?:#\s*)?"([^"]+)"')


def sections(readme: str) -> dict[str, str]:
    """Heading -> its text up to the next heading (a `#` line inside a code
    block is no heading)."""
    prose = re.sub(r"(?ms)^```.*?^```", "", readme)
    parts = re.split(r"(?m)^#{1,6} (.+)$", prose)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def resolves(target: str, heads: dict[str, str]) -> bool:
    head, _, paragraph = target.partition(": ")
    for name in (target, head):
        for heading, text in heads.items():
            if heading == name or heading.startswith(name + ":"):
                if name == target or re.search(rf"(?im)^{re.escape(paragraph)}:", text):
                    return True
    return False


def pointers() -> list[tuple[str, str]]:
    found = []
    for folder in SOURCES:
        for f in sorted((REPO / folder).rglob("*")):
            if f.resolve() == Path(__file__).resolve():
                continue
            if f.suffix in (".py", ".smk", ".yaml") and "__pycache__" not in f.parts:
                text = f.read_text()
                for m in POINTER.finditer(text):
                    line = text.count("\n", 0, m.start()) + 1
                    found.append((f"{f.relative_to(REPO)}:{line}", " ".join(m.group(1).replace("#", " ").split())))
    return found


def test_the_pattern_finds_wrapped_pointers():
    wrapped = 'see (README,\n    "Evaluation:\n    adding a metric")'
    assert POINTER.findall(wrapped) == ["Evaluation:\n    adding a metric"]
    heads = sections("# A\ntext\nParagraph: x\n```\n# not a heading\n```\nMore: y\n# B: long\n")
    assert set(heads) == {"A", "B: long"}
    assert resolves("A: more", heads) and resolves("B", heads)
    assert not resolves("A: less", heads) and not resolves("C", heads)


def test_every_readme_pointer_names_a_section():
    heads = sections((REPO / "README.md").read_text())
    found = pointers()
    assert len(found) > 20
    broken = [f"{where}: {target!r}" for where, target in found if not resolves(target, heads)]
    assert broken == []
