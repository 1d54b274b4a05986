"""The command examples of the project's Markdown files, as a test reads them.

An example is a line of a fenced block marked ``sh``, ``bash``, ``shell`` or ``console`` (a ``$ ``
prompt is dropped, ``\\`` continues a line, ``#`` starts a comment), or an inline code span that
starts with a program users type (``flexjoint``, ``fj-drive``, ``tools/...``). A line is split into
its simple commands at ``&&``, ``||``, ``;`` and ``|``.

A command with a placeholder (an upper-case word such as ``SCENARIO`` or ``tcp://HOST:8786``,
``[...]``, ``a|b``, ``...``) is a synopsis, not an example: its options must still exist.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SHELL_LANGUAGES = {"sh", "bash", "shell", "console"}
INLINE_PROGRAMS = ("flexjoint ", "fj-drive ", "tools/", ".venv/bin/flexjoint ")
SEPARATORS = {"&&", "||", ";", "|", "&"}
PLACEHOLDER = re.compile(r"(.*[/:=.])?[A-Z][A-Z0-9_]*([/:=.].*)?|.*[\[\]].*|.*\.\.\..*|.*\w\|\w.*|<[a-z]+>")
"""A word that is or holds an upper-case name (SCENARIO, FILE, N, tcp://HOST:8786, plant.NAME,
NAME=VALUE), [...], ..., a|b or <name>; not Kt, R=3.38, 123#DEADBEEF or -D."""


@dataclass(frozen=True)
class Example:
    path: Path
    line: int
    words: tuple[str, ...]
    synopsis: bool = False  # has a placeholder: its options must exist, it does not run
    inline: bool = False  # from a code span in prose (``flexjoint hil`` there names the command)

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}: {' '.join(self.words)}"

    @property
    def program(self) -> str:
        return self.words[0].removeprefix(".venv/bin/")

    @property
    def is_mention(self) -> bool:
        """``flexjoint hil`` in prose: the command's name, not a command line."""
        return self.inline and len(self.words) <= 2


def _is_synopsis(text: str) -> bool:
    command = re.sub(r"\s#\s.*$", "", text)  # without its comment
    return any(PLACEHOLDER.fullmatch(word) for word in command.split()[1:])


def doc_files() -> list[Path]:
    """README.md, docs/*.md and the READMEs beside the code (not the build or venv folders)."""
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for folder in ("protocol", "firmware", "tools", "emulator", "tests"):
        files += sorted(p for p in (ROOT / folder).rglob("README.md") if "build" not in p.parts)
    return files


def _simple_commands(text: str) -> list[list[str]]:
    lexer = shlex.shlex(text, posix=True, punctuation_chars="|&;")
    lexer.whitespace_split = True
    lexer.commenters = "#"
    commands: list[list[str]] = [[]]
    for token in lexer:
        if token in SEPARATORS:
            commands.append([])
        else:
            commands[-1].append(token)
    return [c for c in commands if c]


def _strip_env(words: list[str]) -> list[str]:
    """``A=1 B=2 cmd ...`` -> ``cmd ...``; ``sudo cmd`` -> ``cmd``."""
    while words and (re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=\S*", words[0]) or words[0] == "sudo"):
        words = words[1:]
    return words


def _commands_of(path: Path, line: int, text: str, inline: bool) -> list[Example]:
    if _is_synopsis(text):
        words = _strip_env(re.sub(r"\s#\s.*$", "", text).split())
        return [Example(path, line, tuple(words), synopsis=True, inline=inline)] if words else []
    found = []
    for words in _simple_commands(text):
        if words := _strip_env(words):
            found.append(Example(path, line, tuple(words), inline=inline))
    return found


def examples(path: Path) -> list[Example]:
    """The examples of one file, in order; a synopsis may span indented lines."""
    found: list[Example] = []
    fence: str | None = None
    block: list[tuple[int, str]] = []  # (first line, text) of each command of a shell block
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith("```"):
            if fence in SHELL_LANGUAGES:
                for first, text in block:
                    found += _commands_of(path, first, text, inline=False)
            fence = None if fence is not None else (stripped[3:].strip().lower() or "text")
            block = []
            continue
        if fence in SHELL_LANGUAGES:
            text = stripped.removeprefix("$ ")
            if block and (block[-1][1].endswith("\\") or (line[:1].isspace() and text)):
                first, previous = block[-1]
                block[-1] = (first, previous.removesuffix("\\") + " " + text)
            elif text and not text.startswith("#"):  # a comment line is not a command
                block.append((number, text))
        elif fence is None:
            for span in re.findall(r"`([^`]+)`", line):
                words = span.split()
                if span.startswith(INLINE_PROGRAMS) and not (words[0] == "fj-drive" and not words[-1].startswith("-")):
                    found += _commands_of(path, number, span, inline=True)  # not "fj-drive exited (-9) ..."
    return found


def all_examples() -> list[Example]:
    return [e for path in doc_files() for e in examples(path)]
