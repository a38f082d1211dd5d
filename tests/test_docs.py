"""The README and docs/*.md stay true to the code: every command parses, every link resolves.

Every ``apf-mj ...`` command shown in README.md or docs/*.md, in a fenced code block or in inline
code, is parsed (never run) with the real parser. Three kinds are told apart:

- a command: ``apf-mj run --world gnron --json``. It is shlex-split (``\\`` line continuations
  joined, a leading ``$ `` prompt dropped) and parsed. A placeholder value in capitals (``N``,
  ``FILE``, ``X,Y``) is replaced by the first dummy its option's type accepts; concrete values
  are parsed as written.
- a command named in prose, such as ``apf-mj info``: its words must name a command.
- a synopsis: ``apf-mj bench [--jobs N] [--out DIR]``, recognised by its brackets or ``|``. Its
  command words must name commands, and every option it names must be an option of that command.

Every relative link ``[text](target)`` or ``![alt](target)`` must name an existing file or
folder.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from apf_mj.cli import build_parser
from apf_mj.cli.common import UsageError

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

FENCE = re.compile(r"^(\s*)(```|~~~)")
INLINE = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
OPTION = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*([.,=:|/-][A-Z0-9_.,=:|/-]*)?$|<[^>]+>")
COMMAND_WORD = re.compile(r"^[a-z][a-z-]*$|^-")
DUMMIES = ("2", "0.5", "0,0,0", "1,1", "modified", "classic,modified", "1,2", "eta=1",
           "eta=1,2", "0")


def _page_name(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _is_command(text: str) -> bool:
    words = text.split(maxsplit=2)
    return len(words) >= 2 and words[0] == "apf-mj" and bool(COMMAND_WORD.match(words[1]))


def shown_commands(page: Path, name: str | None = None) -> list[tuple[str, int, str]]:
    """Every ``apf-mj`` command of ``page``: (page name, line number, command text)."""
    name = name or _page_name(page)
    lines = page.read_text(encoding="utf-8").splitlines()
    found: list[tuple[str, int, str]] = []
    in_block = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if FENCE.match(line):
            in_block = not in_block
            i += 1
            continue
        if in_block:
            text = line.removeprefix("$ ")
            start = i
            if _is_command(text):
                synopsis = "[" in text
                # Join "\" continuations, and a synopsis's indented "[..." lines.
                while i + 1 < len(lines) and (
                        text.rstrip().endswith("\\")
                        or (synopsis and lines[i + 1][:1].isspace()
                            and lines[i + 1].lstrip().startswith(("[", "--")))):
                    text = text.rstrip().removesuffix("\\").rstrip() + " " + lines[i + 1].strip()
                    i += 1
                found.append((name, start + 1, text.strip()))
        else:
            for span in INLINE.findall(line):
                if _is_command(span.strip()):
                    found.append((name, i + 1, span.strip()))
        i += 1
    return found


COMMANDS = [c for page in PAGES for c in shown_commands(page)]


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def strict_parser() -> argparse.ArgumentParser:
    """:func:`build_parser`, where an option must be spelt out: no abbreviations accepted."""
    parser = build_parser()
    todo = [parser]
    while todo:
        one = todo.pop()
        one.allow_abbrev = False
        todo.extend(_subparsers(one).values())
    return parser


def _command_parser(words: list[str]) -> tuple[argparse.ArgumentParser, list[str], list[str]]:
    """The (sub)parser named by the leading command words, those words, and the rest."""
    parser = strict_parser()
    path: list[str] = []
    rest = list(words)
    while rest and rest[0] in _subparsers(parser):
        parser = _subparsers(parser)[rest[0]]
        path.append(rest.pop(0))
    return parser, path, rest


def _options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {flag: action for action in parser._actions for flag in action.option_strings}


def _accepts(action: argparse.Action, value: str) -> bool:
    if action.choices is not None and value not in action.choices:
        return False
    if action.type is None:
        return True
    try:
        action.type(value)
    except (argparse.ArgumentTypeError, ValueError, TypeError):
        return False
    return True


def with_dummies(words: list[str]) -> list[str]:
    """``words`` with each placeholder value replaced by a dummy its option accepts."""
    parser, path, rest = _command_parser(words)
    options = _options(parser)
    out = list(path)
    for k, word in enumerate(rest):
        action = options.get(rest[k - 1]) if k else None
        if action is not None and action.nargs != 0 and PLACEHOLDER.search(word) \
                and not _accepts(action, word):
            word = next((d for d in DUMMIES if _accepts(action, d)), word)
        out.append(word)
    return out


def parse(words: list[str]) -> argparse.Namespace:
    """Parse ``words`` (after ``apf-mj``) with the real parser; ``--help`` output is swallowed."""
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            return strict_parser().parse_args(words)
        except SystemExit as exc:  # --help, --version
            if exc.code not in (0, None):
                raise
            return argparse.Namespace()


def check_synopsis(text: str) -> None:
    """The command words of a synopsis name commands, and its options are that command's."""
    words = text.split()[1:]
    parser, path, _ = _command_parser(words)
    assert path, f"{text!r}: {words[0]!r} is not an apf-mj command"
    known = _options(parser)
    unknown = [o for o in OPTION.findall(text) if o not in known]
    assert not unknown, f"apf-mj {' '.join(path)} has no option {', '.join(unknown)}"


def check_command(text: str) -> None:
    """Parse a command as shown, placeholders replaced by dummies."""
    if "[" in text or " | " in text:
        check_synopsis(text)
        return
    words = shlex.split(text, comments=True)[1:]
    _, path, rest = _command_parser(words)
    if path and not rest:  # a command named in prose: `apf-mj info`, `apf-mj world random`
        return
    parse(with_dummies(words))


def test_the_pages_show_commands() -> None:
    """The scan finds commands at all: README and docs show every command somewhere."""
    assert len(PAGES) > 1
    shown = {c.split()[1] for _, _, c in COMMANDS}
    assert {"run", "info", "recover", "bench", "sweep", "world", "perf"} <= shown
    assert any(c.startswith("apf-mj bench barn ") for _, _, c in COMMANDS)


@pytest.mark.parametrize("page,line,command", COMMANDS,
                         ids=[f"{p}:{n}" for p, n, _ in COMMANDS])
def test_shown_command_parses(page: str, line: int, command: str) -> None:
    try:
        check_command(command)
    except Exception as exc:  # the parser's UsageError, or a failed synopsis check
        pytest.fail(f"{page}:{line}: {command!r} does not parse: {exc}")


def test_bench_barn_parses_as_barn() -> None:
    args = parse(with_dummies(shlex.split("bench barn DIR --worlds 1-49 --jobs N")))
    assert args.target == ["barn", "DIR"]
    assert args.worlds is not None


def test_the_check_fails_on_what_is_gone() -> None:
    """The checks can fail: a removed option, a bad value, an unknown command."""
    for text in ["apf-mj run --no-such-option", "apf-mj run --method nonsense",
                 "apf-mj bench --jobs zero", "apf-mj teleport --world gnron",
                 "apf-mj teleport", "apf-mj world teleport", "apf-mj run --no-rec"]:
        with pytest.raises(UsageError):
            check_command(text)
    for text in ["apf-mj sweep [--grid NAME=V1,V2] [--no-such-option]",
                 "apf-mj nonsense [--json]"]:
        with pytest.raises(AssertionError):
            check_command(text)
    for text in ["apf-mj world random", "apf-mj bench barn DIR",
                 "apf-mj run --world NAME --method M", "apf-mj recover IN.mcap OUT.mcap",
                 "apf-mj world random --seed S --density X -o FILE",
                 "apf-mj run [--world PATH|NAME] [--out PATH | --no-record]"]:
        check_command(text)


def test_a_removed_option_fails_a_page(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("Run `apf-mj run --gone-option 3`.\n\n```text\napf-mj perf \\\n"
                    "    --world W --also-gone\n```\n", encoding="utf-8")
    commands = [c for _, _, c in shown_commands(page, "page.md")]
    assert commands == ["apf-mj run --gone-option 3", "apf-mj perf --world W --also-gone"]
    for text in commands:
        with pytest.raises(UsageError, match="unrecognized arguments"):
            check_command(text)


def relative_links(page: Path) -> list[tuple[int, str]]:
    """Every relative link target of ``page`` outside code: (line number, target)."""
    found: list[tuple[int, str]] = []
    in_block = False
    for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
        if FENCE.match(line):
            in_block = not in_block
            continue
        if in_block:
            continue
        for target in LINK.findall(INLINE.sub("", line)):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # http:, https:, mailto:, an anchor on the same page
            found.append((number, target))
    return found


LINKS = [(page, number, target) for page in PAGES for number, target in relative_links(page)]


@pytest.mark.parametrize("page,line,target", LINKS,
                         ids=[f"{_page_name(p)}:{n}" for p, n, _ in LINKS])
def test_relative_link_resolves(page: Path, line: int, target: str) -> None:
    path = (page.parent / target.split("#", 1)[0]).resolve()
    assert path.exists(), f"{_page_name(page)}:{line}: link {target!r}: no such file"


def test_links_are_found_and_a_missing_one_fails(tmp_path: Path) -> None:
    assert len(LINKS) > 10
    page = tmp_path / "page.md"
    page.write_text("[there](page.md), [gone](nowhere.md#x), [web](https://example.org), "
                    "[here](#top), `[code](not-a-link.md)`\n", encoding="utf-8")
    targets = [t for _, t in relative_links(page)]
    assert targets == ["page.md", "nowhere.md#x"]
    assert not (page.parent / "nowhere.md").exists()


def leaf_commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
                  ) -> list[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every command that runs (``run``, ``world random``...), once each (aliases left out)."""
    subs = _subparsers(parser)
    if not subs:
        return [(path, parser)]
    found, seen = [], set()
    for name, sub in subs.items():
        if id(sub) not in seen:
            seen.add(id(sub))
            found.extend(leaf_commands(sub, (*path, name)))
    return found


def missing_from_synopses(page: Path, parser: argparse.ArgumentParser,
                          only: tuple[str, ...] | None = None,
                          exempt: tuple[str, ...] = ()) -> list[str]:
    """What the synopses of ``page`` leave out: commands, and each command's options.

    Args:
        page: The page whose synopses (``apf-mj CMD [--opt ...]``) are read.
        parser: The command line's parser.
        only: The commands the page is about (all if None).
        exempt: Options the page need not show.
    """
    synopses: dict[tuple[str, ...], list[str]] = {}
    for _, _, text in shown_commands(page):
        if "[" in text:
            sub, path, _ = _command_parser(text.split()[1:])
            synopses.setdefault(tuple(path), []).append(text)
    missing = []
    for path, sub in leaf_commands(parser):
        if only is not None and path not in [tuple(o.split()) for o in only]:
            continue
        name = "apf-mj " + " ".join(path)
        if path not in synopses:
            missing.append(name)
            continue
        shown = set(OPTION.findall(" ".join(synopses[path])))
        missing.extend(f"{name} {a.option_strings[0]}" for a in sub._actions
                       if a.option_strings and a.help != argparse.SUPPRESS
                       and not isinstance(a, argparse._HelpAction)
                       and not set(a.option_strings) & shown
                       and a.option_strings[0] not in exempt)
    return missing


def test_the_synopses_show_every_command_and_option() -> None:
    # docs/cli.md says --help prints the same; bench.md shows bench's (barn's is barn.md's).
    assert missing_from_synopses(ROOT / "docs" / "cli.md", build_parser()) == []
    assert missing_from_synopses(ROOT / "docs" / "bench.md", build_parser(), only=("bench",),
                                 exempt=("--worlds",)) == []


def test_a_new_option_without_its_docs_fails_the_synopsis_check() -> None:
    parser = build_parser()
    _subparsers(parser)["run"].add_argument("--brand-new", action="store_true")
    _subparsers(_subparsers(parser)["world"]).pop("random")  # gone: its synopsis only extra
    world = next(a for a in _subparsers(parser)["world"]._actions
                 if isinstance(a, argparse._SubParsersAction))
    world.add_parser("teleport").add_argument("--far")
    missing = missing_from_synopses(ROOT / "docs" / "cli.md", parser)
    assert missing == ["apf-mj run --brand-new", "apf-mj world teleport"]


def test_bench_md_lists_every_suite() -> None:
    from apf_mj.model.resources import suite_names

    text = (ROOT / "docs" / "bench.md").read_text(encoding="utf-8")
    section = text.split("## Suites", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"`([a-z][a-z-]*)`", section))
    assert set(suite_names()) <= listed, sorted(set(suite_names()) - listed)
