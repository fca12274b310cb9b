"""``.parm`` files as MAVProxy's ``param save`` and ``param load`` write and read them
("NAME VALUE" lines); the write is atomic, the read never raises on content."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

from .encoding import format_value
from .renames import RENAMED, renamed as _renamed
from .table import ParamTable

#: A parameter file larger than this is refused as not a parameter file.
MAX_FILE_BYTES = 1 << 20


def format_param_file(table: ParamTable) -> str:
    """The table as MAVProxy's ``param save`` lays it out: one ``%-16.16s VALUE`` line per
    parameter, sorted by name, no header (values: see ``format_value``)."""
    snap = table.snapshot()
    return "".join(f"{name:<16.16s} {format_value(snap[name])}\n" for name in sorted(snap))


@dataclass(frozen=True, slots=True)
class SaveReport:
    """``ok``; ``count`` parameters written; ``error`` says why not (the old file, if any,
    is then untouched)."""

    ok: bool
    path: str
    count: int = 0
    error: str = ""


def save_params(path: str | os.PathLike, table: ParamTable) -> SaveReport:
    """Write ``table`` to ``path`` atomically: a temporary file in the same directory is
    written, flushed and fsync'ed, then ``os.replace``d onto ``path`` (and the directory
    fsync'ed, best effort). Readers see the old file or the new one, never a mix. I/O
    failures are reported (``ok`` False, ``error``), the temporary file removed."""
    path = os.fspath(path)
    text = format_param_file(table)
    directory = os.path.dirname(os.path.abspath(path))
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="ascii", newline="\n") as f:
            try:
                os.fchmod(f.fileno(), os.stat(path).st_mode & 0o7777)
            except OSError:
                os.fchmod(f.fileno(), 0o644)
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        return SaveReport(False, path, 0, f"cannot save parameters to {path}: "
                                          f"{exc.strerror or exc}")
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    try:
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return SaveReport(True, path, len(table))


@dataclass(frozen=True, slots=True)
class LoadReport:
    """What ``load_params`` did. ``file_found`` False: no file, the table unchanged.
    ``errors``: the file is unreadable or not a parameter file (nothing applied);
    otherwise ``applied`` names were set, ``unknown`` names are not in the table,
    ``refused`` holds ``(name, reason)`` for values the table refused (neither applied) and
    ``renamed`` ``(old name, what it was read as)`` for old names mapped to their new
    parameters (``renames``; those are in ``applied``)."""

    path: str
    file_found: bool
    applied: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    refused: tuple[tuple[str, str], ...] = ()
    errors: tuple[str, ...] = ()
    renamed: tuple[tuple[str, str], ...] = ()

    @property
    def ok(self) -> bool:
        return not (self.errors or self.unknown or self.refused)

    def summary(self) -> str:
        """One line for a log."""
        if not self.file_found:
            return f"no parameter file {self.path}: defaults in force"
        if self.errors:
            return (f"parameter file {self.path} not loaded ({self.errors[0]}"
                    f"{'; ...' if len(self.errors) > 1 else ''}): table unchanged")
        text = f"parameter file {self.path}: {len(self.applied)} applied"
        if self.renamed:
            text += f", renamed: {'; '.join(t for _, t in self.renamed)}"
        if self.unknown:
            text += f", {len(self.unknown)} unknown ({', '.join(self.unknown[:5])})"
        if self.refused:
            text += f", {len(self.refused)} refused ({'; '.join(r for _, r in self.refused[:3])})"
        return text


def _clip(text: str, n: int = 40) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def parse_param_file(text: str) -> tuple[list[tuple[str, float | int]], list[str]]:
    """``(entries, errors)`` from a parameter file's text, read as MAVProxy ``param load``
    does: ``#`` starts a comment anywhere, commas count as spaces, blank lines are
    skipped, each other line is exactly ``NAME VALUE`` (a ``0x`` value is hexadecimal).
    ``errors`` name the line; ``entries`` keep file order."""
    entries: list[tuple[str, float | int]] = []
    errors: list[str] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        fields = line.split()
        if len(fields) != 2:
            errors.append(f"line {lineno}: expected 'NAME VALUE', got {_clip(line)}")
            continue
        name, vtext = fields
        try:
            value: float | int = int(vtext[2:], 16) if vtext.lower().startswith("0x") else float(vtext)
        except ValueError:
            errors.append(f"line {lineno}: {name[:20]} value {_clip(vtext, 20)} is not a number")
            continue
        entries.append((name, value))
    return entries, errors


def load_params(path: str | os.PathLike, table: ParamTable) -> LoadReport:
    """Load a "NAME VALUE" file into ``table``; never raises on the file's content.

    A missing file: ``file_found`` False, nothing changed. An unreadable file, one that is
    not UTF-8 text, contains NUL bytes, exceeds 1 MiB or has any malformed line: the errors
    are reported and *nothing* is applied (a damaged file is not trusted in part). Else
    every line is offered to ``table.set`` in file order (a repeated name: the last
    accepted value wins); an old name (``renames.RENAMED``) is offered as its new
    parameters; unknown names and refused values are reported, not applied. Applied values
    are queued in ``table.pending_changes()`` like any other change.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        return LoadReport(path, False)
    except OSError as exc:
        return LoadReport(path, True, errors=(f"cannot read {path}: {exc.strerror or exc}",))
    if len(data) > MAX_FILE_BYTES:
        return LoadReport(path, True, errors=(f"larger than {MAX_FILE_BYTES} bytes: "
                                              f"not a parameter file",))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return LoadReport(path, True, errors=(f"not a text file (byte 0x{data[exc.start]:02x} "
                                              f"at offset {exc.start} is not UTF-8)",))
    if "\x00" in text:
        return LoadReport(path, True, errors=(f"not a text file (NUL byte at offset "
                                              f"{text.index(chr(0))})",))
    entries, errors = parse_param_file(text)
    if errors:
        return LoadReport(path, True, errors=tuple(errors))
    applied: dict[str, None] = {}
    unknown: dict[str, None] = {}
    refused: list[tuple[str, str]] = []
    renames: list[tuple[str, str]] = []
    for name, value in entries:
        pairs: tuple = ((name, value),)
        if name not in table and name in RENAMED:
            try:
                pairs, text = _renamed(name, value)
            except ValueError as exc:
                refused.append((name, str(exc)))
                continue
            renames.append((name, text))
        for new_name, new_value in pairs:
            if new_name not in table:
                unknown[new_name] = None
                continue
            result = table.set(new_name, new_value)
            if result.ok:
                applied[new_name] = None
            else:
                refused.append((new_name, result.reason))
    return LoadReport(path, True, tuple(applied), tuple(unknown), tuple(refused), renamed=tuple(renames))
