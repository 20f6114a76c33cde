"""Every code block of the README and of docs/ runs as written.

A ``python`` block runs in a fresh temporary folder holding copies of ``examples/`` and
``tests/data/`` (the sample files the blocks name); a ``bash`` block runs each of its
lines that is a ``tirering ...`` command there (other shell lines, such as ``pip``,
``cargo`` or ``mkdocs``, are not run: they install or build). A block too slow for CI is
marked on the line above it by an HTML comment that names its reduction::

    <!-- docs-test: replace "n=10**6" "n=2_000" -->

and runs with each OLD replaced by NEW (OLD must occur in the block). Text blocks
(output, diagrams, formulas) have no language or ``text``; data blocks are ``toml``,
``csv`` or ``json`` (file contents shown, not run).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PYTHON = ("python", "py")
SHELL = ("bash", "sh", "shell", "console")
TEXT = ("", "text", "toml", "csv", "json")
DIRECTIVE = re.compile(r"<!--\s*docs-test:(?P<body>.*?)-->", re.S)
REPLACE = re.compile(r'replace\s+"(?P<old>(?:[^"\\]|\\.)*)"\s+"(?P<new>(?:[^"\\]|\\.)*)"')


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # of the opening fence, 1-based
    language: str
    code: str
    replacements: tuple[tuple[str, str], ...]

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    def as_run(self) -> str:
        """The code with the block's reductions applied."""
        code = self.code
        for old, new in self.replacements:
            assert old in code, f"{self.id}: docs-test replaces {old!r}, not in the block"
            code = code.replace(old, new)
        return code


def blocks(page: Path) -> list[Block]:
    """The fenced code blocks of a Markdown page, with the directive above each."""
    lines = page.read_text(encoding="utf-8").splitlines()
    found = []
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)(`{3,})(\S*)", lines[i])
        if not m:
            i += 1
            continue
        indent, fence, language = m.group(1), m.group(2), m.group(3).lower()
        j = i + 1
        while j < len(lines) and not lines[j].startswith(indent + fence):
            j += 1
        body = "\n".join(line.removeprefix(indent) for line in lines[i + 1 : j]) + "\n"
        k = i - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        above = lines[k] if k >= 0 else ""
        d = DIRECTIVE.search(above)
        reps = tuple(
            (r.group("old").replace('\\"', '"'), r.group("new").replace('\\"', '"'))
            for r in REPLACE.finditer(d.group("body") if d else "")
        )
        found.append(Block(page, i + 1, language, body, reps))
        i = j + 1
    return found


ALL = [b for page in PAGES for b in blocks(page)]
CODE = [b for b in ALL if b.language in PYTHON + SHELL]


def tirering_commands(block: Block) -> list[list[str]]:
    """The ``tirering ...`` lines of a shell block, split into words (comments off)."""
    out = []
    for line in block.as_run().splitlines():
        for part in re.split(r"&&|;", line):
            words = shlex.split(part, comments=True)
            if words[:1] == ["tirering"]:
                out.append(words[1:])
    return out


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    shutil.copytree(ROOT / "tests" / "data", tmp_path / "tests" / "data")
    return tmp_path


def _run(argv: list[str], cwd: Path, what: str) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    p = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, f"{what} failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr}"


@pytest.mark.parametrize("block", CODE, ids=[b.id for b in CODE])
def test_block_runs(block: Block, workdir: Path) -> None:
    if block.language in PYTHON:
        _run([sys.executable, "-c", block.as_run()], workdir, block.id)
        return
    commands = tirering_commands(block)
    for argv in commands:
        _run([sys.executable, "-m", "tirering.cli", *argv], workdir, f"{block.id}: {argv}")


def test_every_block_is_code_or_text():
    """A block is python, a shell block, text or data: a typo in a language name (or
    code in a language this test cannot run) would otherwise silently exempt a block."""
    for b in ALL:
        assert b.language in PYTHON + SHELL + TEXT, f"{b.id}: language {b.language!r}"


def test_unlabelled_blocks_hold_no_commands():
    """A text block holds no ``tirering`` command or Python import: those are labelled
    and run."""
    for b in ALL:
        if b.language in TEXT:
            for line in b.code.splitlines():
                assert not line.startswith(("tirering ", "import ", "from tirering")), (
                    f"{b.id}: unlabelled code: {line}"
                )


def test_directives_apply():
    """The directive parser: quotes, several replacements, OLD must occur."""
    page = ROOT / "README.md"
    b = Block(page, 1, "python", "run(n=10**6, out='x')\n", (("n=10**6", "n=5"), ("'x'", "'y'")))
    assert b.as_run() == "run(n=5, out='y')\n"
    with pytest.raises(AssertionError):
        Block(page, 1, "python", "run()\n", (("n=1", "n=2"),)).as_run()
    m = DIRECTIVE.search('<!-- docs-test: replace "a \\"b\\"" "c" replace "d" "e" -->')
    assert m is not None
    got = [(r.group("old"), r.group("new")) for r in REPLACE.finditer(m.group("body"))]
    assert got == [('a \\"b\\"', "c"), ("d", "e")]
