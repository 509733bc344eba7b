"""Atomic file writes: write beside the target, fsync, then rename over it.

A crash or Ctrl-C mid-write leaves at most a hidden ``.NAME.tmp-PID-*`` file, never a truncated
file under the final name; :func:`is_stale_temp` recognises such a file once its writer is gone
(the run folder cleans them up, :mod:`slamnav.io.run_dir`).
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _default_file_mode() -> int:
    """0o666 minus the process umask: what ``open(..., "w")`` would have given the file."""
    return 0o666 & ~_umask()


def default_dir_mode() -> int:
    """0o777 minus the umask: what ``mkdir`` would have given a folder (mkdtemp makes 0700)."""
    return 0o777 & ~_umask()


#: a temporary name without a writer's pid (older slamnav) is stale after this long, s
STALE_UNOWNED_AGE_S = 3600.0
_TEMP = re.compile(r"^\..+\.(?:tmp|old)-(?:(\d+)(?:-|\.rrd$))?")


def temp_prefix(name: str, kind: str = "tmp") -> str:
    """The hidden name prefix of a temporary (``kind="tmp"``) or backup (``"old"``) beside
    ``name``, carrying this process's pid: ``.NAME.tmp-PID-``."""
    return f".{name}.{kind}-{os.getpid()}-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def is_temp_name(name: str) -> bool:
    """``name`` is that of a slamnav temporary or backup (stale or not)."""
    return _TEMP.match(name) is not None


def is_stale_temp(path: Path) -> bool:
    """``path`` is a slamnav temporary or backup whose writer has gone (its pid is not running,
    or, for names without a pid, it is older than :data:`STALE_UNOWNED_AGE_S`)."""
    m = _TEMP.match(path.name)
    if m is None:
        return False
    if m.group(1) is not None:
        return int(m.group(1)) != os.getpid() and not _alive(int(m.group(1)))
    try:
        return time.time() - path.lstat().st_mtime > STALE_UNOWNED_AGE_S
    except OSError:
        return False


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success it is renamed to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path.name), dir=path.parent)
    os.fchmod(fd, _default_file_mode())  # mkstemp makes 0600 files
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        try:
            tmp_path.unlink()
        except FileNotFoundError:
            pass
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
