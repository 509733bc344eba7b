"""The run folder's life cycle (docs/architecture.md): checked before any work, written
into a fresh temporary sibling, swapped in at the end.

- :func:`open_run_folder` checks ``--out`` (a folder or nothing yet) and the recording path (a
  file name in a writable folder) *before* the log is loaded, removes what interrupted runs left
  (``.NAME.tmp-PID-*`` whose process is gone; a backup of a finished run is put back when the
  swap itself was interrupted) and creates the staging folder ``.NAME.tmp-PID-*`` beside ``out``.
- Every file of the run is written into the staging folder; ``run.json`` last.
- :func:`commit_run_folder` swaps it in: ``out`` is renamed to a backup, the staging folder to
  ``out``, the backup removed. A folder that holds anything besides run outputs (or is the
  working folder, or a symbolic link) is never renamed: the new files are moved into it one by one, ``run.json``
  last. A failed or interrupted run (:func:`discard_run_folder`) leaves ``out`` as it was.
- Every ``OSError`` becomes an :class:`~slamnav.errors.OutputError` naming the path.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..errors import OutputError
from .atomic import default_dir_mode, is_stale_temp, is_temp_name, temp_prefix

log = logging.getLogger(__name__)

RUN_JSON = "run.json"
#: the files a run writes (and ``trajectory_<name>.csv`` per extra trajectory)
RUN_FILES = frozenset({"trajectory.csv", RUN_JSON, "metrics.json", "map.csv", "map.ply",
                       "run.rrd"})
_EXTRA_TRAJECTORY = re.compile(r"trajectory_[a-z0-9_-]+\.csv")


def extra_trajectory_file(name: str) -> str:
    """The file name of the extra trajectory ``name`` (e.g. ``trajectory_smoothed.csv``)."""
    f = f"trajectory_{name}.csv"
    if not _EXTRA_TRAJECTORY.fullmatch(f):
        raise ValueError(f"extra trajectory name {name!r} is not a plain lower-case word")
    return f


def is_run_file(name: str) -> bool:
    return name in RUN_FILES or _EXTRA_TRAJECTORY.fullmatch(name) is not None


@dataclass(frozen=True)
class RunFolder:
    out: Path  #: the final folder (absolute)
    staging: Path  #: where the run is written meanwhile
    recording: Path | None = None  #: the checked final path of the recording, if any

    def staged(self, path: Path) -> Path | None:
        """Where a file that belongs under ``out`` is written meanwhile (None: not under out)."""
        return _staged(self.out, self.staging, Path(path).absolute())

    @property
    def recording_target(self) -> Path | None:
        """Where the recording is written: in the staging folder when it belongs under ``out``,
        else at its final path (atomically, beside it)."""
        if self.recording is None:
            return None
        return self.staged(self.recording) or self.recording

    @property
    def recording_is_external(self) -> bool:
        return self.recording is not None and self.staged(self.recording) is None


def _staged(out: Path, staging: Path, p: Path) -> Path | None:
    try:
        rel = p.relative_to(out)
    except ValueError:
        return None
    return staging / rel if rel.parts else None


@contextmanager
def output_errors(path: Path, what: str = "cannot write") -> Iterator[None]:
    """Turn an OSError into an OutputError naming the file and the reason (``path`` when the
    file is a temporary or lies in the staging folder: the user never named those)."""
    try:
        yield
    except OSError as e:
        inside_temp = e.filename and any(is_temp_name(x) for x in Path(str(e.filename)).parts)
        where = e.filename if e.filename and not inside_temp else path
        raise OutputError(f"{what}: {os_reason(e)}", path=where) from None


#: pyarrow's I/O errors carry no errno, only "... Detail: [errno 27] File too large"
_ARROW_ERRNO = re.compile(r"\[errno (\d+)\]")


def os_reason(e: OSError) -> str:
    """The OS's reason of ``e`` ("File too large"), also for pyarrow's errno-less OSErrors."""
    m = _ARROW_ERRNO.search(str(e))
    if m:
        return os.strerror(int(m.group(1)))
    return e.strerror or str(e)


def _existing_ancestor(p: Path) -> Path:
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise OutputError("exists and is not a folder (give a folder for the run)", path=out)
    anc = _existing_ancestor(out.parent)
    if not anc.is_dir():
        raise OutputError("is not a folder", path=anc)


def check_recording_path(rec: str | Path, out: Path | None = None) -> Path:
    """The absolute recording path, after checking that a file can be written there (a path
    under the run folder ``out`` is written in its staging folder: only its shape is checked)."""
    p = Path(rec).absolute()
    if p.is_dir():
        clean_stale(p.parent, p.name)  # what older versions stranded beside such a folder
        raise OutputError("is a folder: give the recording's file name, e.g. "
                          f"{p / 'run.rrd'}", path=p)
    if p.exists() and not p.is_file():
        raise OutputError("exists and is not a regular file", path=p)
    anc = _existing_ancestor(p.parent)
    if not anc.is_dir():
        raise OutputError("is not a folder", path=anc)
    if out is not None and _staged(out, out, p) is not None:
        return p
    with output_errors(p):
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=temp_prefix(p.name), dir=p.parent)
        os.close(fd)
        os.unlink(probe)
    return p


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        p.unlink(missing_ok=True)


def clean_stale(folder: Path, name: str | None = None) -> None:
    """Remove stale slamnav temporaries in ``folder`` (only those beside ``name`` if given)."""
    if not folder.is_dir():
        return
    pattern = f".{name}.*" if name is not None else ".*"
    for e in folder.glob(pattern):
        if is_stale_temp(e):
            log.info("removing %s, left by an interrupted run", e)
            _remove(e)


def _restore_interrupted_swap(out: Path) -> None:
    if out.exists():
        return
    for e in sorted(out.parent.glob(f".{out.name}.old-*")):
        if is_stale_temp(e) and (e / RUN_JSON).is_file():
            log.warning("%s: restoring the finished run an interrupted swap left in %s", out, e)
            os.rename(e, out)
            return


def open_run_folder(out: str | Path, recording: str | Path | None = None) -> RunFolder:
    """Check the outputs, clean what interrupted runs left and create the staging folder."""
    o = Path(out).absolute()
    _check_out(o)
    if recording is not None and Path(recording).absolute() == o:
        raise OutputError("the recording cannot be the run folder itself", path=o)
    rec = check_recording_path(recording, o) if recording is not None else None
    with output_errors(o):
        o.parent.mkdir(parents=True, exist_ok=True)
        _restore_interrupted_swap(o)
        clean_stale(o.parent, o.name)
        clean_stale(o)
        if rec is not None and rec.parent.is_dir():
            clean_stale(rec.parent, rec.name)
        staging = Path(tempfile.mkdtemp(prefix=temp_prefix(o.name), dir=o.parent))
        os.chmod(staging, default_dir_mode())
    return RunFolder(out=o, staging=staging, recording=rec)


def _swappable(out: Path) -> bool:
    if not out.exists():
        return True
    cwd = Path.cwd().absolute()
    if out.is_symlink() or out == cwd or out in cwd.parents:
        return False  # never replace the user's link or the folder a shell sits in
    return all(is_run_file(e.name) or is_stale_temp(e) for e in out.iterdir())


def _swap(rf: RunFolder) -> None:
    if not rf.out.exists():
        os.rename(rf.staging, rf.out)
        return
    # a fresh empty folder as the backup's name: rename() replaces an empty folder atomically
    backup = Path(tempfile.mkdtemp(prefix=temp_prefix(rf.out.name, "old"), dir=rf.out.parent))
    os.rename(rf.out, backup)
    try:
        os.rename(rf.staging, rf.out)
    except BaseException:
        os.rename(backup, rf.out)
        raise
    shutil.rmtree(backup, ignore_errors=True)


def _merge(rf: RunFolder) -> None:
    new = sorted(os.listdir(rf.staging), key=lambda n: n == RUN_JSON)  # run.json last
    (rf.out / RUN_JSON).unlink(missing_ok=True)  # incomplete from here on
    for e in rf.out.iterdir():
        if is_run_file(e.name) and e.name not in new:
            e.unlink()  # e.g. the map.csv of an older run with landmarks
    for n in new:
        os.replace(rf.staging / n, rf.out / n)
    os.rmdir(rf.staging)


def commit_run_folder(rf: RunFolder) -> None:
    """Put the staged run in place of ``out`` (see the module doc)."""
    with output_errors(rf.out):
        if _swappable(rf.out):
            _swap(rf)
        else:
            _merge(rf)


def discard_run_folder(rf: RunFolder) -> None:
    """Remove the staging folder of a run that failed or was interrupted."""
    shutil.rmtree(rf.staging, ignore_errors=True)
