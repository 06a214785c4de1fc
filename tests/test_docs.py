"""The README and the pages under docs/: every documented `auvsim` invocation parses with the real
command-line parser, and every relative link points at a file (and heading) that exists."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from auvform.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

_FENCE = re.compile(r"^```([a-z]*)\n(.*?)^```", re.S | re.M)
_INLINE = re.compile(r"`(auvsim [^`]+)`")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
_SHELL_OPS = {"&&", "||", "|", ";", "&"}
# Words that stand for what a user fills in, as the pages write them.
_PLACEHOLDER = re.compile(r"^(FILE\.\.\.|[A-Z][A-Z0-9_.]*(\.\.\.)?)$")


def _commands(text: str) -> list[str]:
    """The `auvsim ...` command lines of a page: in shell blocks (after `$ ` in text blocks too),
    joined across backslash continuations, and in inline code."""
    found: list[str] = []
    for lang, block in _FENCE.findall(text):
        if lang not in ("sh", "text", "console", ""):
            continue
        joined = block.replace("\\\n", " ")
        for line in joined.splitlines():
            line = line.strip().removeprefix("$ ")
            if not line or line.startswith("#"):
                continue
            words = shlex.split(line, comments=True)
            # One shell line may chain several commands; take each that is auvsim.
            command: list[str] = []
            for w in [*words, ";"]:
                if w in _SHELL_OPS:
                    if command and command[0] == "auvsim":
                        found.append(" ".join(shlex.quote(w) if " " in w else w for w in command))
                    command = []
                elif not (w.startswith("#")):
                    command.append(w)
    for inline in _INLINE.findall(text):
        found.append(inline)
    return found


def _argv(command: str) -> list[str] | None:
    """The arguments of a documented command, optional parts `[...]` left out and placeholders
    (`FILE...`, `MISSION`) filled in; None where the text is a usage pattern with alternatives."""
    text = re.sub(r"\[[^\]]*\]", "", command)
    if "|" in text or len(command.split()) == 2:  # a usage pattern, or prose naming a verb
        return None
    words = shlex.split(text)[1:]
    return ["x" if _PLACEHOLDER.match(w) else w.removesuffix("...") for w in words]


def _all_commands() -> list[tuple[str, str]]:
    return [(p.relative_to(ROOT).as_posix(), c) for p in PAGES for c in _commands(p.read_text())]


def test_the_pages_document_commands() -> None:
    verbs = {c.split()[1] for _, c in _all_commands() if len(c.split()) > 1}
    # Every verb a user runs is shown somewhere (the service verbs are for deployment).
    assert {"run", "validate", "analyze", "check-fmu", "link-budget", "paper", "sweep", "study", "tune",
            "bench", "build-fmus", "router", "agent", "mission", "recorder"} <= verbs


@pytest.mark.parametrize(("page", "command"), _all_commands())
def test_documented_command_parses(page: str, command: str) -> None:
    argv = _argv(command)
    if argv is None:
        # A usage pattern or a verb named in prose: the verb at least must exist.
        argv = [shlex.split(command)[1], "--help"]
        with pytest.raises(SystemExit) as exit_:
            build_parser().parse_args(argv)
        assert exit_.value.code == 0, f"{page}: `{command}`: unknown verb"
        return
    try:
        build_parser().parse_args(argv)
    except SystemExit as exc:
        pytest.fail(f"{page}: `{command}` does not parse (exit {exc.code})")
    for word in argv:
        if re.match(r"^(mission|tests|services|fmus)/", word):
            assert (ROOT / word).exists(), f"{page}: `{command}` names {word}, which does not exist"


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces as '-'."""
    anchors = set()
    in_code = False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            anchors.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return anchors


def _links() -> list[tuple[str, str]]:
    return [(p.relative_to(ROOT).as_posix(), link) for p in PAGES for link in _LINK.findall(p.read_text())
            if not re.match(r"^[a-z]+:", link)]


def test_pages_link_each_other() -> None:
    readme_links = {link.split("#")[0] for page, link in _links() if page == "README.md"}
    unlinked = [p.relative_to(ROOT).as_posix() for p in PAGES[1:]
                if p.relative_to(ROOT).as_posix() not in readme_links]
    assert not unlinked, f"docs pages the README does not link: {unlinked}"


def _link_problem(page: Path, link: str) -> str | None:
    """What is wrong with a relative link of `page`, or None."""
    path, _, anchor = link.partition("#")
    target = page.parent / path if path else page
    if not target.exists():
        return f"link {link} points at nothing"
    if anchor and not (target.suffix == ".md" and anchor in _anchors(target)):
        return f"no heading for {link}"
    return None


@pytest.mark.parametrize(("page", "link"), _links())
def test_relative_link_exists(page: str, link: str) -> None:
    problem = _link_problem(ROOT / page, link)
    assert problem is None, f"{page}: {problem}"


def test_the_checks_catch_mistakes(tmp_path: Path) -> None:
    """A misspelt option, a missing verb argument, a dead link and a missing heading are found."""
    bad = "```sh\nauvsim run mission/formation_change.yaml --trasnport inproc\nauvsim analyze\n```\n"
    commands = _commands(bad)
    assert len(commands) == 2
    for command in commands:
        with pytest.raises(SystemExit):
            build_parser().parse_args(_argv(command))
    page = tmp_path / "docs" / "page.md"
    page.parent.mkdir()
    (tmp_path / "README.md").write_text("# Title\n\n## A heading\n")
    page.write_text("[a](nowhere.md) [b](../README.md#no-such-heading) [c](../README.md#a-heading)\n")
    problems = [_link_problem(page, link) for link in _LINK.findall(page.read_text())]
    assert problems[0] and problems[1] and problems[2] is None
