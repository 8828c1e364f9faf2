"""The project's prose: short paragraphs in the README and docs, results dated by day and commit, not by ordinal."""

import re
import subprocess

import pytest

from tests.conftest import REPO

PROSE = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
MAX_LINES = 6  # "no paragraph longer than about six lines"
ORDINAL = re.compile(
    r"\b(first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth|\d+(st|nd|rd|th)|"
    r"previous|last|next|this|that|an earlier|a later|earlier|later)\s+(session|work period|sitting|round of work)s?\b",
    re.IGNORECASE,
)


def paragraphs(text: str):
    """(first line number, lines) of each paragraph outside code fences, tables and headings; list items apart."""
    inside, start, block = False, 0, []
    for number, line in enumerate(text.splitlines() + [""], 1):
        if line.startswith("```"):
            inside = not inside
            line = ""
        if inside:
            continue
        stripped = line.strip()
        item = re.match(r"\s*([-*]|\d+\.)\s", line)
        if not stripped or stripped.startswith(("|", "#", "<", "!")) or item:
            if block:
                yield start, block
            block = []
            if not item:
                continue
        if not block:
            start = number
        block.append(line)


@pytest.mark.parametrize("path", PROSE, ids=[p.name for p in PROSE])
def test_no_paragraph_is_longer_than_six_lines(path):
    long = [(n, len(b)) for n, b in paragraphs(path.read_text()) if len(b) > MAX_LINES]
    assert not long, f"{path.name}: paragraphs at lines {long} are longer than {MAX_LINES} lines"


def test_the_checker_sees_a_long_paragraph():
    assert [len(b) for _, b in paragraphs("a\nb\nc\n\n```\nx\ny\n```\n- one\n  two\n- three\n")] == [3, 2, 1]


def tracked_text_files():
    listed = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    suffixes = (".md", ".py", ".yaml", ".yml", ".txt", ".csv", ".toml", ".ipynb")
    return [REPO / f for f in listed.splitlines() if f.endswith(suffixes) and (REPO / f).is_file()]


def test_no_text_dates_a_result_by_an_ordinal_or_speaks_of_sessions():
    this = REPO / "tests" / "test_documents.py"
    found = []
    for path in tracked_text_files():
        if path == this:
            continue
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if ORDINAL.search(line) or re.search(r"\bsessions?\b", line, re.IGNORECASE):
                found.append(f"{path.relative_to(REPO)}:{number}: {line.strip()[:80]}")
    assert not found, "date results by day and commit (YYYY-MM-DD, hash):\n" + "\n".join(found)


def test_the_ordinal_check_catches_one():
    assert ORDINAL.search("trained in the third session") and ORDINAL.search("the previous session's table")
    assert not ORDINAL.search("the first version of the option") and not ORDINAL.search("2026-12-15, 440dc03")
