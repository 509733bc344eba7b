"""Typed errors. Every user-facing failure is a :class:`SlamnavError`.

The command line catches ``SlamnavError`` and prints its one-line ``str()`` on stderr with a
non-zero exit; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path


class SlamnavError(Exception):
    """Base class of every error slamnav raises on purpose."""


class ConfigError(SlamnavError):
    """A configuration or scenario file is wrong (unknown key, bad value, ...)."""

    def __init__(self, message: str, *, source: str | Path | None = None, key: str | None = None):
        self.message = message
        self.source = str(source) if source is not None else None
        self.key = key
        where = ""
        if self.source:
            where += f"{self.source}: "
        if key:
            where += f"[{key}] "
        super().__init__(f"{where}{message}")


class LogFormatError(SlamnavError):
    """A log file could not be parsed. Names the file and, where known, the line."""

    def __init__(self, message: str, *, path: str | Path | None = None, line: int | None = None):
        self.path = str(path) if path is not None else None
        self.line = line
        where = ""
        if self.path is not None:
            where = self.path
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(f"{where}{message}")


class DataValidationError(SlamnavError):
    """A data stream violates an invariant (non-finite value, time going backwards, ...).

    Names the stream and the offending index and time.
    """

    def __init__(self, message: str, *, stream: str, index: int | None = None,
                 t: float | None = None):
        self.stream = stream
        self.index = index
        self.t = t
        where = f"{stream}"
        if index is not None:
            where += f"[{index}]"
        if t is not None:
            where += f" (t={t:.6f} s)"
        super().__init__(f"{where}: {message}")


class FormatVersionError(SlamnavError):
    """A native file has a format version this build cannot read."""


class EstimatorError(SlamnavError):
    """An estimator could not produce a result (e.g. unobservable system)."""


class UnknownEstimatorError(SlamnavError):
    """The estimator name is not one of the registered estimators."""


class OutputError(SlamnavError):
    """An output path cannot be written (an existing file where a folder is wanted, no
    permission, disk full, ...). Names the path and the operating system's reason."""

    def __init__(self, message: str, *, path: str | Path | None = None):
        self.path = str(path) if path is not None else None
        super().__init__(f"{self.path}: {message}" if self.path is not None else message)
