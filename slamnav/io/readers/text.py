"""Line-numbered reading of numeric text tables (CSV or whitespace separated).

Every malformed row becomes a :class:`LogFormatError` naming the file and its 1-based line;
non-finite numbers (``nan``, ``inf``) are malformed too: nothing else escapes. Every text reader
reads through :func:`parse_text_file`: regular files only, with a size guard, and an incomplete
last line (no newline) that the reader refuses is warned about and dropped.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Callable, Iterator, TypeVar

import numpy as np

from ...errors import LogFormatError
from ...file_guards import MAX_TEXT_LOG_BYTES, log_format_error, read_regular_bytes

log = logging.getLogger(__name__)
T = TypeVar("T")


def read_text_bytes(path: str | Path) -> bytes:
    """The bytes of a text file: missing, unreadable, non-regular (a device, a pipe), oversized
    or binary (NUL bytes) files raise LogFormatError."""
    p = Path(path)
    raw = read_regular_bytes(p, MAX_TEXT_LOG_BYTES, log_format_error)
    if b"\x00" in raw:
        raise LogFormatError("binary data (NUL bytes) in a text log", path=p)
    return raw


def decode_text(raw: bytes, path) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise LogFormatError("not UTF-8 text", path=Path(path), line=line) from None


def read_lines(path: str | Path) -> list[str]:
    """All lines of a text file (UTF-8, BOM tolerated), with the guards of
    :func:`read_text_bytes`."""
    return decode_text(read_text_bytes(path), path).splitlines()


def parse_text_file(path: str | Path, parse: Callable[[list[str]], T], *,
                    raw: bytes | None = None) -> T:
    """``parse(lines)`` of the text file ``path`` (``raw``: its bytes, when the caller has read
    them with :func:`read_text_bytes` already): the entry point of every text reader.

    Regular files only, with the size guard of :func:`read_text_bytes`. A logger killed
    mid-line leaves a last line without its newline; when ``parse`` refuses exactly that line,
    the line is dropped with a logged warning and the rest of the log is parsed again. Any other
    malformed line is an error as before."""
    p = Path(path)
    if raw is None:
        raw = read_text_bytes(p)
    lines = decode_text(raw, p).splitlines()
    try:
        return parse(lines)
    except LogFormatError as e:
        unterminated = bool(raw) and not raw.endswith((b"\n", b"\r"))
        if not (unterminated and e.line == len(lines) and e.path == str(p)):
            raise
        log.warning("%s:%d: last line is incomplete (no newline: the logger stopped mid-line; "
                    "%s); dropped", p, e.line, str(e).split(": ", 1)[-1][:80])
        return parse(lines[:-1])


def split_comment_header(raw: bytes, comment: bytes = b"#") -> tuple[int, memoryview] | None:
    """``(number of header lines, rest)`` when ``raw`` is ASCII, starts with ``comment`` lines
    and the rest has no blank or comment lines (so data row ``i`` is on line ``header + 1 + i``);
    else ``None`` (then parse line by line). ``rest`` is a view of ``raw`` (of a copy with
    ``\\n`` line ends for CRLF text)."""
    if not raw.isascii():
        return None
    if b"\r" in raw:
        raw = raw.replace(b"\r\n", b"\n")
        if b"\r" in raw:
            return None
    pos = n = 0
    while raw.startswith(comment, pos):
        nl = raw.find(b"\n", pos)
        if nl < 0:
            return None
        pos, n = nl + 1, n + 1
    end = len(raw)
    while end > pos and raw[end - 1] == 0x0A:  # trailing newlines (no copy, unlike rstrip)
        end -= 1
    if (raw.startswith(b"\n", pos) or raw.find(b"\n\n", pos, end) >= 0
            or raw.find(b"\n" + comment, pos) >= 0):
        return None
    return n, memoryview(raw)[pos:]




def iter_data_lines(lines: list[str], comment: tuple[str, ...] = ("#", "%")) -> Iterator[tuple[int, str]]:
    """(1-based line number, stripped text) of non-blank, non-comment lines."""
    for i, line in enumerate(lines):
        s = line.strip()
        if s and not s.startswith(comment):
            yield i + 1, s


def parse_floats(fields: list[str], path, line: int) -> list[float]:
    try:
        vals = [float(f) for f in fields]
    except ValueError:
        bad = next(f for f in fields if not _is_float(f))
        raise LogFormatError(f"not a number: {bad[:40]!r}", path=path, line=line) from None
    for v in vals:
        if not math.isfinite(v):
            raise LogFormatError("non-finite value (nan/inf)", path=path, line=line)
    return vals


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def split_fields(s: str, sep: str | None) -> list[str]:
    """Split on ``sep`` (``None``: any whitespace; ``","``: commas with surrounding blanks)."""
    if sep is None:
        return s.split()
    return [f.strip() for f in s.split(sep)]


def numeric_table(path, lines: list[str], *, ncols: int | tuple[int, ...], sep: str | None,
                  start: int = 0, comment: tuple[str, ...] = ("#", "%"),
                  min_rows: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Parse ``lines[start:]`` into a float table. Returns ``(line_numbers, data)``; every data
    row must have one of ``ncols`` fields (the first row fixes which)."""
    allowed = (ncols,) if isinstance(ncols, int) else tuple(ncols)
    rows: list[list[float]] = []
    nums: list[int] = []
    width = None
    for lineno, s in iter_data_lines(lines[start:], comment):
        lineno += start
        fields = split_fields(s, sep)
        if width is None:
            if len(fields) not in allowed:
                raise LogFormatError(f"expected {' or '.join(map(str, allowed))} fields, got "
                                     f"{len(fields)}", path=path, line=lineno)
            width = len(fields)
        elif len(fields) != width:
            raise LogFormatError(f"expected {width} fields like the rows above, got {len(fields)}",
                                 path=path, line=lineno)
        rows.append(parse_floats(fields, path, lineno))
        nums.append(lineno)
    if len(rows) < min_rows:
        raise LogFormatError(f"needs at least {min_rows} data rows, found {len(rows)}", path=path,
                             line=len(lines) if lines else None)
    return np.asarray(nums, dtype=np.int64), np.asarray(rows, dtype=float).reshape(len(rows), width or allowed[0])
