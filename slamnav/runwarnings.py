"""run.json ``warnings``: one line for every condition that does not stop a run.

The API is ``logging``: any part of slamnav (a reader, the manifest, an estimator, a detector of
outliers, saturation, time-tag jumps or IMU gaps) reports such a condition with
``logging.getLogger(__name__).warning(...)``; :func:`collect_warnings` gathers every WARNING
(and above) record of the ``slamnav`` loggers emitted by the running thread while it is open,
one line each. Code that does not log can put lines in ``RunDiagnostics.warnings`` instead; the
pipeline merges both (in order, without repeats). The CLI's logging handler prints them on
stderr as they happen.
"""

from __future__ import annotations

import logging
import threading
from contextlib import contextmanager
from typing import Iterable, Iterator

#: at most this many lines are kept; the rest are counted in one last line
MAX_WARNINGS = 200
#: each line is cut to this many characters
MAX_LINE = 400


def one_line(text: str) -> str:
    """The first line of ``text``, stripped and cut to :data:`MAX_LINE` characters."""
    s = str(text).strip().splitlines()[0].strip() if str(text).strip() else ""
    return s if len(s) <= MAX_LINE else s[: MAX_LINE - 3] + "..."


class _Collector(logging.Handler):
    def __init__(self, thread: int):
        super().__init__(logging.WARNING)
        self.thread = thread
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.thread != self.thread:
            return
        try:
            self.lines.append(one_line(record.getMessage()))
        except Exception:  # a malformed log call must not break the run
            self.handleError(record)


@contextmanager
def collect_warnings() -> Iterator[list[str]]:
    """Yield a list that fills with the one-line warnings logged under ``slamnav`` by this thread
    until the block ends (even when the root logger is set above WARNING)."""
    logger = logging.getLogger("slamnav")
    h = _Collector(threading.get_ident())
    old_level = logger.level
    if not logger.isEnabledFor(logging.WARNING):
        logger.setLevel(logging.WARNING)
    logger.addHandler(h)
    try:
        yield h.lines
    finally:
        logger.removeHandler(h)
        logger.setLevel(old_level)


def merge_warnings(*groups: Iterable[str]) -> list[str]:
    """The lines of ``groups`` in order, each once, at most :data:`MAX_WARNINGS` (then a count)."""
    out: list[str] = []
    seen: set[str] = set()
    for g in groups:
        for line in g:
            s = one_line(line)
            if s and s not in seen:
                seen.add(s)
                out.append(s)
    if len(out) > MAX_WARNINGS:
        extra = len(out) - (MAX_WARNINGS - 1)
        out = out[: MAX_WARNINGS - 1] + [f"... and {extra} more warnings (see the log)"]
    return out
