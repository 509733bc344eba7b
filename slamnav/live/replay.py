"""``slamnav replay LOG --to URL``: a native log or a manifest's data sent as MAVLink
(``HIGHRES_IMU`` + ``GPS_INPUT`` or ``GPS_RAW_INT``), ``time_usec`` = the log's own clock t,
paced at ``speed`` x real time, with seeded packet loss and reordering (a packet picked for
reordering is sent after the next one)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from ..errors import ConfigError
from ..types import FlightLog
from .mavlink_codec import ENCODERS, encode_imu
from .samples import GnssSample, ImuSample, Sample
from .source import open_connection

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReplayOptions:
    speed: float = 1.0  #: x real time (inf: as fast as the socket takes them)
    drop: float = 0.0  #: probability that a packet is not sent
    reorder: float = 0.0  #: probability that a packet is swapped with the next one
    seed: int = 0
    gnss_message: str = "GPS_INPUT"

    def __post_init__(self):
        if not self.speed > 0:
            raise ConfigError(f"--speed must be > 0, got {self.speed!r}")
        for k in ("drop", "reorder"):
            v = getattr(self, k)
            if not 0.0 <= v < 1.0:
                raise ConfigError(f"--{k} must be in [0, 1), got {v!r}")
        if self.gnss_message not in ENCODERS:
            raise ConfigError(f"--gnss-message must be one of {', '.join(ENCODERS)}")


@dataclass(frozen=True)
class ReplaySummary:
    sent: int
    dropped: int
    reordered: int
    wall_s: float
    t_span_s: tuple[float, float]


def log_samples(lg: FlightLog) -> Iterator[Sample]:
    """The log's IMU samples and GNSS fixes in time order (an IMU sample before a fix at the
    same time)."""
    imu, g = lg.imu, lg.gnss
    t_g = g.t if g is not None else np.zeros(0)
    order = np.lexsort((np.r_[np.zeros(imu.t.size), np.ones(t_g.size)], np.r_[imu.t, t_g]))
    n = imu.t.size
    for i in order:
        if i < n:
            yield ImuSample(float(imu.t[i]), imu.gyro[i], imu.accel[i])
        else:
            j = i - n
            yield GnssSample(float(g.t[j]), g.lla[j], g.vel_n[j], g.pos_sigma_n[j],
                             g.vel_sigma_n[j], int(g.quality[j]))


def replay(lg: FlightLog, url: str, opts: ReplayOptions, stop=lambda: False) -> ReplaySummary:
    conn = open_connection(url, sending=True)
    rng = np.random.default_rng(opts.seed)
    enc_gnss = ENCODERS[opts.gnss_message]
    held: bytes | None = None
    sent = dropped = reordered = 0
    wall0, t0, t_last = time.monotonic(), None, None
    try:
        for s in log_samples(lg):
            if stop():
                break
            t0 = s.t if t0 is None else t0
            t_last = s.t
            _pace(wall0 + (s.t - t0) / opts.speed)
            msg = encode_imu(s) if isinstance(s, ImuSample) else enc_gnss(s)
            buf = msg.pack(conn.mav)
            conn.mav.seq = (conn.mav.seq + 1) % 256
            if rng.random() < opts.drop:
                dropped += 1
                continue
            if held is None and rng.random() < opts.reorder:
                held, reordered = buf, reordered + 1
                continue
            conn.write(buf)
            sent += 1
            if held is not None:
                conn.write(held)
                held, sent = None, sent + 1
        if held is not None:
            conn.write(held)
            sent += 1
    finally:
        conn.close()
    return ReplaySummary(sent, dropped, reordered, time.monotonic() - wall0,
                         (t0 or 0.0, t_last or 0.0))


def _pace(wall_target: float) -> None:
    d = wall_target - time.monotonic()
    if d > 0.0005:
        time.sleep(d)
