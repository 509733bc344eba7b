"""Standstill detection over a whole log, from IMU statistics and the GNSS speed.

The log is cut into blocks of ``window_s``. A block is *still* when

- the spread (standard deviation per axis) of the gyro is below ``gyro_factor`` times the
  white-noise spread the grade predicts at the sample rate, ``ARW sqrt(f_s)`` (rad/s), and the
  accelerometer spread below ``accel_factor`` times ``VRW sqrt(f_s)`` (m/s^2): vibration and
  hand-held wobble raise both by one to two orders of magnitude;
- the mean specific force has the magnitude of gravity within ``3 sigma_ba + 0.05`` m/s^2 (a
  steady turn or a steady acceleration has a low spread but not ``|f| = g``);
- every GNSS speed inside the block (the fix's velocity, or the position difference to the
  next fix within 2.5 s where the fix has none) is below ``max_speed_mps`` plus three sigmas
  of that speed (where the log gives no speed there, the IMU decides alone; the graph's
  factors take only standstills a GNSS speed confirms, :func:`gnss_confirmed`).

A block whose spreads exceed the white-noise bounds but stay within the vibration bounds
(``vibration_gyro_dps``, ``vibration_accel_mps2``: a car with its engine running, a hovering
rotorcraft on the ground) is still only where GNSS speeds inside it confirm the rest.

Runs of consecutive still blocks at least ``min_s`` long are the standstills, returned as
``(t_start, t_end)`` intervals on the log's clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import geo
from ..types import GnssFixes, ImuNoiseSpec


@dataclass(frozen=True)
class StillThresholds:
    window_s: float = 0.5  #: block length, s
    min_s: float = 1.0  #: shortest standstill reported, s
    gyro_factor: float = 4.0  #: gyro spread bound, in white-noise spreads
    accel_factor: float = 6.0  #: accelerometer spread bound, in white-noise spreads
    max_speed_mps: float = 0.2  #: GNSS horizontal speed bound, m/s
    #: spread bounds of a standstill on a shaking platform (an idling engine), deg/s and
    #: m/s^2: used only where GNSS speeds inside the block confirm the rest
    vibration_gyro_dps: float = 2.0
    vibration_accel_mps2: float = 1.5


@dataclass(frozen=True)
class Standstill:
    t_start: float
    t_end: float

    @property
    def duration_s(self) -> float:
        return self.t_end - self.t_start


def _block_edges(t: np.ndarray, window_s: float) -> np.ndarray:
    """Sample indices where the blocks start (and the end index ``t.size``)."""
    starts = np.arange(t[0], t[-1], window_s)
    return np.unique(np.append(np.searchsorted(t, starts, side="left"), t.size))


def _still_blocks(t, gyro, accel, noise: ImuNoiseSpec, lat: float, h: float,
                  th: StillThresholds, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per block: ``(quiet, shaking)``: quiet within the grade's white-noise bounds; still but
    shaking (spreads within the vibration bounds) -- both with ``|mean f| = g``."""
    fs = 1.0 / float(np.median(np.diff(t)))
    g_lim = th.gyro_factor * noise.gyro_arw * math.sqrt(fs)
    a_lim = th.accel_factor * noise.accel_vrw * math.sqrt(fs)
    g_mag = float(geo.normal_gravity(lat, h))
    f_tol = 3.0 * noise.accel_bias_total_sigma + 0.05
    quiet = np.zeros(edges.size - 1, dtype=bool)
    shaking = np.zeros(edges.size - 1, dtype=bool)
    for i in range(edges.size - 1):
        a, b = int(edges[i]), int(edges[i + 1])
        if b - a < 3:
            continue
        w, f = gyro[a:b], accel[a:b]
        if abs(float(np.linalg.norm(f.mean(axis=0))) - g_mag) >= f_tol:
            continue
        sw, sf = float(np.max(np.std(w, axis=0))), float(np.max(np.std(f, axis=0)))
        quiet[i] = sw < g_lim and sf < a_lim
        shaking[i] = sw < math.radians(th.vibration_gyro_dps) and sf < th.vibration_accel_mps2
    return quiet, shaking


def gnss_speeds(gnss: GnssFixes | None, max_pair_s: float = 2.5):
    """``(t, speed, sigma)`` of every horizontal GNSS speed the log gives: the fixes' velocities
    and, for fixes without one, the position difference to the next fix within ``max_pair_s``
    (at the pair's mid-time; sigma from the two position sigmas)."""
    if gnss is None or len(gnss) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    has = ~np.isnan(gnss.vel_n).any(axis=1)
    t = [gnss.t[has]]
    v = [np.hypot(gnss.vel_n[has, 0], gnss.vel_n[has, 1])]
    sg = [np.hypot(gnss.vel_sigma_n[has, 0], gnss.vel_sigma_n[has, 1])]
    if (~has).sum() > 1:
        i = np.flatnonzero(~has)
        a, b = i[:-1], i[1:]
        dt = gnss.t[b] - gnss.t[a]
        ok = (dt > 0) & (dt <= max_pair_s)
        a, b, dt = a[ok], b[ok], dt[ok]
        d = geo.lla_diff_to_ned(gnss.lla[b], gnss.lla[a])
        t.append(0.5 * (gnss.t[a] + gnss.t[b]))
        v.append(np.hypot(d[:, 0], d[:, 1]) / dt)
        sg.append(np.hypot(np.hypot(gnss.pos_sigma_n[a, 0], gnss.pos_sigma_n[a, 1]),
                           np.hypot(gnss.pos_sigma_n[b, 0], gnss.pos_sigma_n[b, 1])) / dt)
    return np.concatenate(t), np.concatenate(v), np.concatenate(sg)


def _gnss_blocks(t, edges, gnss: GnssFixes | None, max_speed: float):
    """Per block: ``(moving, slow)``: a GNSS speed inside it shows motion (beyond ``max_speed``
    plus three sigmas of the speed); it holds GNSS speeds and all are below ``max_speed``."""
    nb = edges.size - 1
    moving, seen = np.zeros(nb, dtype=bool), np.zeros(nb, dtype=bool)
    ts, speed, sig = gnss_speeds(gnss)
    if ts.size == 0:
        return moving, seen
    tb = t[np.minimum(edges, t.size - 1)]
    tb[-1] = np.inf
    blk = np.searchsorted(tb, ts, side="right") - 1
    inside = (blk >= 0) & (blk < nb)
    np.logical_or.at(moving, blk[inside], speed[inside] >= max_speed + 3.0 * sig[inside])
    fast = np.zeros(nb, dtype=bool)  # a confirmation needs every speed below max_speed itself
    np.logical_or.at(fast, blk[inside], speed[inside] >= max_speed)
    seen[blk[inside]] = True
    return moving, seen & ~fast


def gnss_confirmed(s: Standstill, gnss: GnssFixes | None, max_speed: float) -> bool:
    """A GNSS speed inside the standstill says the vehicle is slow (the IMU alone cannot tell
    rest from uniform motion without vibration, e.g. a filtered IMU output)."""
    ts, speed, sig = gnss_speeds(gnss)
    m = (ts >= s.t_start) & (ts <= s.t_end)
    return bool(m.any() and np.all(speed[m] < max_speed + 3.0 * sig[m]))


def detect_standstills(t, gyro, accel, noise: ImuNoiseSpec, gnss: GnssFixes | None = None,
                       thresholds: StillThresholds = StillThresholds()) -> tuple[Standstill, ...]:
    """The standstills of a log (see the module docstring). ``t`` (N,) s, ``gyro`` rad/s and
    ``accel`` m/s^2 (N, 3) body FRD; ``gnss`` gives the latitude for gravity and the speed."""
    t = np.asarray(t, float)
    if t.size < 10:
        return ()
    gyro, accel = np.asarray(gyro, float), np.asarray(accel, float)
    lat, h = (float(gnss.lla[0, 0]), float(gnss.lla[0, 2])) if gnss is not None and len(gnss) \
        else (0.0, 0.0)
    edges = _block_edges(t, thresholds.window_s)
    quiet, shaking = _still_blocks(t, gyro, accel, noise, lat, h, thresholds, edges)
    moving, slow = _gnss_blocks(t, edges, gnss, thresholds.max_speed_mps)
    still = (quiet | (shaking & slow)) & ~moving
    out = []
    i = 0
    while i < still.size:
        if not still[i]:
            i += 1
            continue
        j = i
        while j + 1 < still.size and still[j + 1]:
            j += 1
        t0, t1 = float(t[edges[i]]), float(t[edges[j + 1] - 1])
        if t1 - t0 >= thresholds.min_s - 1e-9:
            out.append(Standstill(t0, t1))
        i = j + 1
    return tuple(out)
