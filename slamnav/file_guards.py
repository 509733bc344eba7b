"""Safe reading of input files: only regular files, never more than a size limit.

A path to a device (``/dev/zero``), a pipe or a socket would make a plain ``read_bytes`` grow
memory without bound; a regular file larger than the limit is refused before it is read. The
caller passes the error type to raise (``LogFormatError`` for logs, ``ConfigError`` for TOML).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Callable

from .errors import LogFormatError, SlamnavError

#: largest text log read into memory (bytes): 2 GiB, far above any IMU/GNSS text log
MAX_TEXT_LOG_BYTES = 2 * 1024**3
#: largest binary log (ULog) handed to its parser
MAX_BINARY_LOG_BYTES = 8 * 1024**3
#: largest configuration / manifest / scenario TOML
MAX_CONFIG_BYTES = 16 * 1024**2

ErrorFactory = Callable[[str, Path], SlamnavError]


def log_format_error(message: str, path: Path) -> LogFormatError:
    """The error factory for logs (see :func:`check_regular_file`)."""
    return LogFormatError(message, path=path)


def check_regular_file(path: str | Path, max_bytes: int, error: ErrorFactory) -> int:
    """The size of ``path`` in bytes; raises ``error(message, path)`` when it is missing, not a
    regular file, or larger than ``max_bytes``."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error("file not found", p) from None
    except OSError as e:
        raise error(f"cannot read: {e.strerror}", p) from None
    if stat.S_ISDIR(st.st_mode):
        raise error("is a folder, not a file", p)
    if not stat.S_ISREG(st.st_mode):
        raise error("not a regular file (a device, pipe or socket cannot be read as a log)", p)
    if st.st_size > max_bytes:
        raise error(f"file of {st.st_size} bytes is larger than the {max_bytes} bytes slamnav "
                    "reads", p)
    return st.st_size


def read_regular_bytes(path: str | Path, max_bytes: int, error: ErrorFactory) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (see :func:`check_regular_file`);
    a file that grows past the limit while it is read is refused too."""
    p = Path(path)
    size = check_regular_file(p, max_bytes, error)
    try:
        with open(p, "rb") as fh:
            # the size seen, then whatever the file grew by: read(max_bytes + 1) at once would
            # reserve 2 GiB of address space for every 5 MB log
            raw = fh.read(size + 1)
            if len(raw) > size:
                raw += fh.read(max_bytes + 1 - len(raw))
    except OSError as e:
        raise error(f"cannot read: {e.strerror}", p) from None
    if len(raw) > max_bytes:
        raise error(f"file grew past the {max_bytes} bytes slamnav reads", p)
    return raw
