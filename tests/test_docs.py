"""The README and docs/ stay true: every repository path they name exists, every command
line they print parses with the real parsers, every page is reachable from the index
(docs/README.md), and no link leaves the repository (a clone has no ``../shared``).

The commands are parsed, never run: ``usv ...``, ``python -m autopilot|sitl ...`` and
``python -m tools.X`` lines go through the parser of that program (``parse_args``), with
its converters; a synopsis line (``[--flag VALUE]``, ``A | B``, placeholders in capitals)
only has its flags checked against the parser's.
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import importlib
import importlib.util
import io
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
INDEX = ROOT / "docs" / "README.md"
TOP = ("autopilot", "sitl", "core", "drivers", "tools", "tests", "docs", "build_support", ".ci")
#: paths a page names as examples of files a user writes, not files of the repository
EXAMPLES = {"autopilot/control/my_law.py"}

_FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```", re.S | re.M)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_TOPS = "|".join(re.escape(t) for t in TOP)
_PATH = re.compile(rf"(?<![\w./~-])((?:{_TOPS})/[\w./*-]*)")
_TEST_FILE = re.compile(r"(?<![\w/.-])(test_\w+\.py)\b")


def _rel(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _fenced(text: str) -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in _FENCE.finditer(text)]


def _prose(text: str) -> str:
    return _FENCE.sub("", text)


# -- paths -------------------------------------------------------------------------------------


def _exists(path: str) -> bool:
    path = path.rstrip(".,;:)")
    if path in EXAMPLES:
        return True
    # a placeholder in capitals (core/scenarios/X.toml, out/NAME/) stands for any name
    path = "/".join(
        re.sub(r"^(?!README\b)[A-Z][A-Z0-9_]*(?=\.\w+$|$)", "*", c) for c in path.split("/")
    )
    if "*" in path:
        return bool(glob.glob(str(ROOT / path)))
    return (ROOT / path).exists()


def _tree_paths(block: str) -> list[str]:
    """The paths of a directory tree drawn in a fenced block: a line's first word at an
    indentation of 2 per level, a name ending in ``/`` a folder; further ``name.py``
    words on the line are that folder's files (or, after a file, its siblings)."""
    paths: list[str] = []
    stack: list[tuple[int, str]] = []
    for line in block.splitlines():
        m = re.match(r"( *)(\S+)", line)
        if not m:
            continue
        indent, name = len(m.group(1)), m.group(2)
        if not re.fullmatch(r"[\w*-]+(?:/[\w*-]+)*(?:/|\.\w+)", name):
            continue  # a description's continuation line
        while stack and stack[-1][0] >= indent:
            stack.pop()
        parent = "/".join(s[1].rstrip("/") for s in stack)
        full = f"{parent}/{name}".lstrip("/")
        paths.append(full.rstrip("/"))
        rest = line[m.end() :]
        base = full if name.endswith("/") else parent
        for extra in re.findall(r"(?<![\w./(-])([\w*-]+\.(?:py|toml|md))\b", rest):
            paths.append(f"{base.rstrip('/')}/{extra}".lstrip("/"))
        if name.endswith("/"):
            stack.append((indent, name))
    return paths


def _is_tree(block: str) -> bool:
    first = next((ln for ln in block.splitlines() if ln.strip()), "")
    return bool(re.match(rf"({_TOPS})/\s{{2,}}", first))


def _named_paths(text: str) -> list[str]:
    found = _PATH.findall(text)
    for _lang, block in _fenced(text):
        if _is_tree(block):
            found += _tree_paths(block)
    return found


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_named_paths_exist(page):
    text = page.read_text()
    missing = sorted({p for p in _named_paths(text) if not _exists(p)})
    assert not missing, f"{_rel(page)} names paths the repository does not have: {missing}"


def test_tree_parser_reads_a_tree():
    block = (
        "core/         shared\n  vessels/     data\n    otter.toml  a hull\n"
        "  scenario/    file.py (the file), views.py\ndrivers/      wires\n"
    )
    assert _tree_paths(block) == [
        "core",
        "core/vessels",
        "core/vessels/otter.toml",
        "core/scenario",
        "core/scenario/file.py",
        "core/scenario/views.py",
        "drivers",
    ]


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_named_test_files_exist(page):
    """A test file named without its folder exists somewhere under tests/."""
    names = {p.name for p in (ROOT / "tests").rglob("test_*.py")}
    missing = sorted(set(_TEST_FILE.findall(page.read_text())) - names)
    assert not missing, f"{_rel(page)} names test files that do not exist: {missing}"


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_links_resolve_inside_the_repository(page):
    text = page.read_text()
    bad = []
    for target in _LINK.findall(_prose(text)):
        if re.match(r"[a-z]+:", target):
            continue  # https:, mailto:
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.is_relative_to(ROOT):
            bad.append(f"{target} (outside the repository)")
        elif not dest.exists():
            bad.append(f"{target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest.read_text()):
            bad.append(f"{target} (no such heading)")
    assert not bad, f"{_rel(page)}: broken links: {bad}"


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_no_reference_outside_the_repository(page):
    """A clone has no ``../shared`` and no ``/work``: a page cites such sources by name."""
    hits = re.findall(r"[^\s`(]*(?:\.\./shared|/work/)[^\s`)]*", page.read_text())
    assert not hits, f"{_rel(page)} points outside the repository: {hits}"


def _anchors(text: str) -> set[str]:
    """GitHub's heading anchors (lower case, punctuation dropped, spaces to hyphens) and
    explicit ``<a id="...">`` anchors."""
    out: set[str] = set(re.findall(r"<a (?:id|name)=\"([^\"]+)\"", text))
    for m in re.finditer(r"^#{1,6} +(.+?) *$", _prose(text), re.M):
        slug = re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-")
        n = 1
        base = slug
        while slug in out:
            slug = f"{base}-{n}"
            n += 1
        out.add(slug)
    return out


# -- the index ---------------------------------------------------------------------------------


def _links(page: Path) -> set[Path]:
    out = set()
    for target in _LINK.findall(_prose(page.read_text())):
        path = target.partition("#")[0]
        if path and not re.match(r"[a-z]+:", path):
            out.add((page.parent / path).resolve())
    return out


def test_index_links_every_page_once():
    linked = [p for p in _LINK.findall(_prose(INDEX.read_text())) if p.endswith(".md")]
    pages = {p.name for p in (ROOT / "docs").glob("*.md")} - {"README.md"}
    assert pages <= set(linked), f"docs/README.md does not link {sorted(pages - set(linked))}"
    assert (ROOT / "docs" / "README.md").resolve() in _links(ROOT / "README.md"), (
        "README.md does not link the docs index"
    )


def test_every_page_is_reachable_from_the_readme():
    seen, todo = set(), [ROOT / "README.md"]
    while todo:
        page = todo.pop()
        if page in seen or page.suffix != ".md" or not page.exists():
            continue
        seen.add(page)
        todo += _links(page)
    unreached = sorted(_rel(p) for p in PAGES if p.resolve() not in seen)
    assert not unreached, f"pages no link reaches from README.md: {unreached}"


# -- commands ----------------------------------------------------------------------------------


def _programs() -> dict[str, argparse.ArgumentParser]:
    from tools.cli import build_parser

    usv = build_parser()
    sub = next(a for a in usv._actions if isinstance(a, argparse._SubParsersAction))
    return {"usv": usv, **{f"usv {name}": p for name, p in sub.choices.items()}}


def _command_lines(text: str) -> list[str]:
    """The command lines of the fenced shell blocks (continuations joined, the page's
    shell variables and loop variables substituted)."""
    out = []
    shell_vars: dict[str, str] = {}
    for lang, block in _fenced(text):
        if lang not in ("", "bash", "sh", "shell", "console"):
            continue
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = re.sub(r"^\s*(?:\$ |# or: ?|# or with [^:]*: +)", "", line).strip()
            if m := re.fullmatch(r"(\w+)=\"([^\"]*)\"", line):  # G="--set ..."
                shell_vars[m.group(1)] = m.group(2)
            if m := re.match(r"for (\w+) in (\S+)", line):  # for sw in a b; do
                shell_vars[m.group(1)] = m.group(2)
            for part in re.split(r"\s(?:&&|;|\|\||&)\s", line):
                part = re.sub(
                    r"\$\{?(\w+)\}?", lambda v: shell_vars.get(v.group(1), v.group(0)), part
                )
                part = " ".join(part.split()).removesuffix(" &")
                if re.match(r"(usv|python3? -m (autopilot|sitl|tools\.\w+))(\s|$)", part):
                    out.append(part)
    return out


def _is_synopsis(words: list[str]) -> bool:
    return any(
        w.startswith("[") or w == "|" or re.fullmatch(r"[A-Z][A-Z_]+", w) or "|" in w for w in words
    )


def _tool_parser(module: str) -> argparse.ArgumentParser | None:
    """The parser a ``python -m tools.X`` module builds in ``main`` (captured, not run)."""
    mod = importlib.import_module(module)
    captured: list[argparse.ArgumentParser] = []

    class _Stop(Exception):
        pass

    original = argparse.ArgumentParser.parse_args

    def grab(self, *a, **k):
        captured.append(self)
        raise _Stop

    argparse.ArgumentParser.parse_args = grab
    try:
        with contextlib.suppress(_Stop):
            mod.main([])
    finally:
        argparse.ArgumentParser.parse_args = original
    return captured[0] if captured else None


def _parser_for(words: list[str], programs) -> tuple[argparse.ArgumentParser | None, list[str]]:
    if words[0] == "usv":
        if len(words) > 1 and f"usv {words[1]}" in programs:
            return programs[f"usv {words[1]}"], words[2:]
        return programs["usv"], words[1:]
    module = words[2]
    if module in ("autopilot", "sitl"):
        return programs[f"usv {module}"], words[3:]
    return _tool_parser(module), words[3:]


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def _check_command(line: str, programs) -> str | None:
    words = shlex.split(line, comments=True)
    while words and words[-1] in ("&",):
        words.pop()
    parser, args = _parser_for(words, programs)
    if parser is None:
        return f"{line!r}: no parser found"
    if _is_synopsis(args):
        unknown = sorted(
            {f for f in re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", " ".join(args))}
            - _flags(parser)
        )
        return f"{line!r}: unknown flags {unknown}" if unknown else None
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args(args)
    except SystemExit as exc:
        if exc.code:
            return f"{line!r}: {err.getvalue().strip().splitlines()[-1]}"
    return None


@pytest.fixture(scope="module")
def programs():
    return _programs()


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_printed_commands_parse(page, programs):
    errors = [
        e for line in _command_lines(page.read_text()) if (e := _check_command(line, programs))
    ]
    assert not errors, f"{_rel(page)}: commands that do not parse:\n" + "\n".join(errors)


def test_command_check_catches_a_bad_flag(programs):
    assert _check_command("usv run paper_circle --no-such-flag", programs)
    assert _check_command("usv run [SCENARIO] [--no-such-flag]", programs)
    assert _check_command("usv run paper_circle --tf 5", programs) is None
    assert _command_lines("```bash\nusv sweep a \\\n    --tf 5 --out x\n```\n") == [
        "usv sweep a --tf 5 --out x"
    ]


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_inline_commands_name_real_flags(page, programs):
    """A command quoted in prose (`usv run --mission`, often a fragment) names a real
    subcommand and only flags that subcommand has."""
    errors = []
    for span in re.findall(
        r"`((?:usv|python3? -m (?:autopilot|sitl)) [^`]*)`", _prose(page.read_text())
    ):
        words = shlex.split(span)
        if words[0] == "usv" and not words[1].startswith("-") and f"usv {words[1]}" not in programs:
            errors.append(f"{span!r}: no subcommand {words[1]!r}")
            continue
        parser, args = _parser_for(words, programs)
        unknown = sorted({w.split("=")[0] for w in args if w.startswith("--")} - _flags(parser))
        if unknown:
            errors.append(f"{span!r}: unknown flags {unknown}")
    assert not errors, f"{_rel(page)}: " + "; ".join(errors)


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_python_modules_named_exist(page):
    """``python -m X`` names a module that can be run."""
    missing = sorted(
        {
            m
            for m in re.findall(r"python3? -m ([\w.]+)", page.read_text())
            if importlib.util.find_spec(m) is None
        }
    )
    assert not missing, f"{_rel(page)} runs modules that do not exist: {missing}"
