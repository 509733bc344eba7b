"""Growing text files as a live source (``[source] format = "tail"``): ``[imu]`` an EuRoC IMU
CSV, ``[gnss]`` an RTKLIB ``.pos`` file, both still being written.

Every poll reads what was appended, up to the last complete line (a line being written is left
for the next poll), and parses those lines with the file readers' own line parsers
(:mod:`slamnav.io.readers.euroc`, :mod:`slamnav.io.readers.rtklib`): the same checks, with
errors naming the file and its line. The streams are put on one clock as the file manifest does
(GPS seconds; ``time_ref_s`` is the first whole second seen), the IMU rotated into body FRD
(``axes`` / ``R_body_imu``) and the GNSS sigmas filled as in a file manifest.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..errors import LogFormatError
from ..io.manifest import GnssSection, gnss_fixes
from ..io.readers import euroc, rtklib
from ..io.readers.streams import ReadOptions
from ..io.readers.text import decode_text
from .samples import Arrival, GnssSample, ImuSample

MAX_READ_BYTES = 16 << 20  #: read at most this much per poll


class GrowingFile:
    """The complete lines appended to a file since the last call."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.offset = 0
        self.n_lines = 0

    def new_lines(self) -> tuple[int, list[str]]:
        """``(number of the first line, lines)``; no lines when nothing complete was added."""
        try:
            size = os.stat(self.path).st_size
        except FileNotFoundError:
            return self.n_lines + 1, []
        if size < self.offset:
            raise LogFormatError(f"the file shrank from {self.offset} to {size} bytes while it "
                                 f"was followed (truncated or replaced)", path=self.path)
        if size == self.offset:
            return self.n_lines + 1, []
        with open(self.path, "rb") as f:
            f.seek(self.offset)
            data = f.read(min(size - self.offset, MAX_READ_BYTES))
        cut = data.rfind(b"\n")
        if cut < 0:
            return self.n_lines + 1, []
        self.offset += cut + 1
        lines = decode_text(data[:cut + 1], self.path).splitlines()
        first = self.n_lines + 1
        self.n_lines += len(lines)
        return first, lines


def _renumbered(e: LogFormatError, shift: int) -> LogFormatError:
    """``e`` with its line moved by ``shift`` (the lines parsed were a tail of the file)."""
    prefix = f"{e.path}:{e.line}: " if e.line is not None else f"{e.path}: "
    msg = str(e)[len(prefix):] if str(e).startswith(prefix) else str(e)
    return LogFormatError(msg, path=e.path, line=None if e.line is None else e.line + shift)


class Clock:
    """The live clock of file sources: GPS seconds minus the first whole second seen."""

    def __init__(self):
        self.ref_s: int | None = None

    def t(self, t0_s: int, t: np.ndarray) -> np.ndarray:
        if self.ref_s is None:
            self.ref_s = int(t0_s)
        return (t0_s - self.ref_s) + t


class EurocTail:
    def __init__(self, path: Path, R_body_imu: np.ndarray, clock: Clock):
        self.f, self.R, self.clock = GrowingFile(path), np.asarray(R_body_imu, float), clock

    def poll(self) -> list[ImuSample]:
        first, lines = self.f.new_lines()
        if not any(s.strip() and not s.lstrip().startswith("#") for s in lines):
            return []
        try:
            _, ns, vals = euroc.parse_rows(lines, self.f.path)
        except LogFormatError as e:
            raise _renumbered(e, first - 1) from None
        whole, rem = np.divmod(ns, euroc.NS)
        t = self.clock.t(int(whole[0]), (whole - whole[0]).astype(float) + rem / euroc.NS)
        g, a = vals[:, 0:3] @ self.R.T, vals[:, 3:6] @ self.R.T
        return [ImuSample(float(t[k]), g[k], a[k]) for k in range(t.size)]


class RtklibTail:
    def __init__(self, path: Path, sec: GnssSection, clock: Clock):
        self.f, self.sec, self.clock = GrowingFile(path), sec, clock
        self.header: list[str] = []

    def poll(self) -> list[GnssSample]:
        first, lines = self.f.new_lines()
        while lines and first == len(self.header) + 1 and lines[0].lstrip().startswith("%"):
            self.header.append(lines.pop(0))  # the leading comment block names the columns
            first += 1
        if not any(s.strip() and not s.lstrip().startswith(("%", "#")) for s in lines):
            return []
        try:
            gs = rtklib.parse_pos_lines(self.f.path, self.header + lines, ReadOptions())
        except LogFormatError as e:
            raise _renumbered(e, first - 1 - len(self.header)) from None
        g = gnss_fixes(gs, self.sec, self.clock.t(gs.t0_s, gs.t), self.f.path)
        return [GnssSample(float(g.t[j]), g.lla[j], g.vel_n[j], g.pos_sigma_n[j],
                           g.vel_sigma_n[j], int(g.quality[j])) for j in range(len(g))]


#: a file that has not grown for this long (wall clock, s) no longer holds the other back
HOLD_S = 1.0


class _Merge:
    """Time order across two growing files. Each file is in time order, but the two are read
    one after the other while a writer appends to both: a poll may find the GNSS file a batch
    ahead of the IMU file just read. So a sample is released only when every file that is
    still growing has reached its time (a file idle for :data:`HOLD_S` -- a GNSS outage, the
    end -- does not hold the other back): the streams then come out merged as the finished
    files would, however fast or irregularly they are written."""

    def __init__(self, n: int):
        self.pending: list = []
        self.last_t = [-np.inf] * n
        self.grew = [time.monotonic()] * n

    def add(self, i: int, samples: list, now: float) -> None:
        if samples:
            self.pending += samples
            self.last_t[i] = max(self.last_t[i], samples[-1].t)
            self.grew[i] = now

    def release(self, now: float, final: bool = False) -> list:
        active = [t for t, g in zip(self.last_t, self.grew) if now - g < HOLD_S]
        horizon = np.inf if final or len(active) < len(self.last_t) else min(active)
        self.pending.sort(key=lambda s: (s.t, s.kind))
        k = len(self.pending) if horizon == np.inf else \
            next((i for i, s in enumerate(self.pending) if s.t > horizon), len(self.pending))
        out, self.pending = self.pending[:k], self.pending[k:]
        return out


def tail_arrivals(imu: EurocTail, gnss: RtklibTail | None, *, idle_timeout_s: float,
                  start_timeout_s: float, stop: Callable[[], bool],
                  poll_s: float = 0.05) -> Iterator[Arrival | None]:
    """New samples of both files in time order (:class:`_Merge`); ends after
    ``idle_timeout_s`` without growth once started (``start_timeout_s`` before, 0: never) or
    when ``stop()``."""
    t_last, started = time.monotonic(), False
    files = [imu] + ([gnss] if gnss is not None else [])
    merge = _Merge(len(files))
    while not stop():
        now = time.monotonic()
        grew = False
        for i, f in enumerate(files):
            new = f.poll()
            merge.add(i, new, now)
            grew |= bool(new)
        if grew:
            t_last, started = now, True
        out = merge.release(now)
        if not out:
            limit = idle_timeout_s if started else start_timeout_s
            if limit > 0 and now - t_last > limit:
                break
            yield None
            time.sleep(poll_s)
            continue
        for s in out:
            yield Arrival(s, now)
    for s in merge.release(time.monotonic(), final=True):  # the end: what the files hold
        yield Arrival(s, time.monotonic())


def _R_body_imu(imu_sec, path: Path) -> np.ndarray:
    from ..frames import R_body_from_axes
    from ..io.manifest import manifest_error
    if imu_sec.R_body_imu is not None:
        R = np.array(imu_sec.R_body_imu, float)
        if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
            raise manifest_error("must be a rotation matrix (orthonormal, det +1)", path,
                                 "imu.R_body_imu")
        return R
    if imu_sec.axes is None:
        raise manifest_error("an EuRoC file is in the IMU's own axes: say how they sit in the "
                             "body with axes = \"frd\" (or \"flu\", ...) or R_body_imu", path,
                             "imu.axes")
    try:
        return R_body_from_axes(imu_sec.axes)
    except ValueError as e:
        raise manifest_error(str(e), path, "imu.axes") from None


def tail_source(setup, stop: Callable[[], bool]) -> tuple[Iterator[Arrival | None], Clock]:
    """The arrivals of a ``format = "tail"`` manifest and the clock they are on."""
    m, base = setup.manifest, setup.path.parent
    clock = Clock()
    imu = EurocTail(base / Path(m.imu.path).expanduser(), _R_body_imu(m.imu, setup.path), clock)
    gnss = None
    if m.gnss.path is not None:
        g = m.gnss
        sec = GnssSection(g.path, g.format, g.lever_arm_m, g.use_velocity, None, g.sigma_m,
                          g.vel_sigma_mps, g.max_q)
        gnss = RtklibTail(base / Path(g.path).expanduser(), sec, clock)
    s = setup.source
    return tail_arrivals(imu, gnss, idle_timeout_s=s.idle_timeout_s,
                         start_timeout_s=s.start_timeout_s, stop=stop), clock
