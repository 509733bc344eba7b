"""Factors of the aircraft sensors:

- **barometer** (at the keyframes: the sample nearest each keyframe, at most one every
  ``aircraft.baro_interval_s``): gtsam's ``BarometricFactor`` on the pose and a baro-offset
  variable ``z_k`` (one per keyframe from the first baro factor on, chained by a random walk). Its
  model is ``t_z + z - h(P)`` with ``t_z`` the pose's third coordinate; n0 is NED (down), so the
  offset variable holds minus the baro offset and the measured pressure ``P`` is the
  standard-atmosphere pressure of ``h0 + c_k - h_baro`` (``h0`` the origin's height, ``c_k`` the
  Earth's curvature below the keyframe's initial position), so that the factor says
  ``h0 - t_z + c_k = h_baro - b``;
- **magnetic heading** (the tilt-compensated heading at the current estimate) and **airspeed +
  zero sideslip** (wind variables ``w_k``, N/E, one per keyframe, chained likewise): every sample,
  one stacked ``gtsam.CustomFactor`` per sensor and window of ``aircraft.graph_window_s``
  (:mod:`.air_window`), on the variables of the window's anchor keyframe, listed at the
  keyframe of its last sample (the online solvers add it when all its samples have come).

Each factor is kept with its :class:`AirRecord` so that the batch's gate
(:mod:`.aircraft_gate`) can test its samples at the solution and rebuild it without the bad ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gtsam
import numpy as np

from ..config.aircraft import AircraftConfig, fused_sensors
from ..geomag import flight_year, wmm_declination_rad
from .air_window import AirWindow, ImuTrack
from .keys import V, X

#: iSAM2 relinearisation thresholds of the variables: symbol -> (dimension, threshold): the
#: baro offset (m) and the wind (m/s)
ISAM2_THRESHOLDS = {"z": (1, 0.05), "w": (2, 0.05)}


def Z(j: int) -> int:
    return gtsam.symbol("z", int(j))


def W(j: int) -> int:
    return gtsam.symbol("w", int(j))


@dataclass(frozen=True)
class AirRecord:
    """One aircraft-sensor factor: its sensor, keyframe (a window's anchor), the gtsam factor,
    and either the window of samples it stacks (mag, airspeed) or the baro sample's sigma (m)."""

    sensor: str  #: "baro" | "mag" | "airspeed"
    k: int
    factor: object
    window: AirWindow | None = None
    sigma: float = 0.0

    @property
    def samples(self) -> int:
        return 1 if self.window is None else int(self.window.dt.size)


@dataclass
class AircraftFactors:
    factors: list  #: per keyframe
    values: list  #: per keyframe: the variables first used there
    counters: dict = field(default_factory=dict)
    records: list = field(default_factory=list)  #: AirRecord of every factor


def nearest_samples(t_s, ok, kf_t, step_s: float, period_s: float):
    """``(k, j)``: keyframe ``k`` gets sample ``j`` (within half a sample period, one every
    ``step_s`` at most)."""
    t_s = np.asarray(t_s, float)
    good = np.flatnonzero(ok)
    if good.size == 0:
        return []
    ts = t_s[good]
    i = np.clip(np.searchsorted(ts, kf_t), 1, ts.size - 1)
    i = np.where(np.abs(ts[i - 1] - kf_t) <= np.abs(ts[i] - kf_t), i - 1, i)
    out, last = [], -np.inf
    for k, ii in enumerate(i):
        if abs(ts[ii] - kf_t[k]) <= 0.5 * period_s + 1e-9 and kf_t[k] - last >= step_s - 1e-9:
            out.append((k, int(good[ii])))
            last = kf_t[k]
    return out


class _Chain:
    """The per-keyframe variables of one kind (baro offset or wind), from the first keyframe
    that needs one to the last, chained by their random walk (a banded problem, as the IMU
    biases are)."""

    def __init__(self, key, kf_t, prior, between, facs, values):
        self.key, self.kf_t, self.prior, self.between = key, kf_t, prior, between
        self.facs, self.values = facs, values

    def start(self, k0: int, init) -> None:
        self.values[k0].insert(self.key(k0), init)
        self.facs[k0].append(self.prior(self.key(k0), init))
        for k in range(k0 + 1, self.kf_t.size):
            self.values[k].insert(self.key(k), init)
            self.facs[k].append(self.between(self.key(k - 1), self.key(k),
                                             float(self.kf_t[k] - self.kf_t[k - 1])))



@dataclass(frozen=True)
class _Ctx:
    log: object
    cfg: AircraftConfig
    kf_t: np.ndarray
    frame: object
    ps: np.ndarray  #: (K, 3) initial keyframe positions in n0
    track: ImuTrack | None
    anchors: np.ndarray  #: the windows' anchor keyframes

    def R_n0n(self, k: int) -> np.ndarray:
        return self.frame.R_n0n(self.frame.to_lla(self.ps[k]))

    def due(self, t_last: float) -> int:
        """The keyframe a window factor belongs to: the first at or after its last sample, so
        that the online solvers add it when all its samples have come (causal)."""
        return int(min(np.searchsorted(self.kf_t, t_last - 1e-9), self.kf_t.size - 1))


def window_anchors(kf_t: np.ndarray, window_s: float) -> np.ndarray:
    """The anchor keyframes of the windows: the first keyframe, then each first keyframe at
    least ``window_s`` after the anchor before."""
    out, last = [], -np.inf
    for k, t in enumerate(kf_t):
        if t - last >= window_s - 1e-9:
            out.append(k)
            last = t
    return np.array(out, int)


def _windows(c: _Ctx, t_s, ok):
    """``[(k, sample indices)]``: the finite samples inside the keyframe span, by the anchor
    keyframe ``k`` at or before them."""
    t_s = np.asarray(t_s, float)
    idx = np.flatnonzero(ok & (t_s >= c.kf_t[0]) & (t_s <= c.kf_t[-1]))
    w = np.searchsorted(c.kf_t[c.anchors], t_s[idx], side="right") - 1
    cuts = np.flatnonzero(np.diff(w)) + 1
    return [(int(c.anchors[w[g[0]]]), g_idx) for g, g_idx in
            zip(np.split(np.arange(idx.size), cuts), np.split(idx, cuts)) if g.size]


def _window(c: _Ctx, kind, keys, k, idx, t_s, z, sigma, decl=0.0) -> AirWindow:
    dR, dv, dt = c.track.increments(float(c.kf_t[k]), np.asarray(t_s, float)[idx])
    return AirWindow(kind, keys, idx, dR, dv, dt, z, sigma, c.R_n0n(k),
                     c.frame.gravity_n0(c.ps[k]), decl, c.cfg.graph_correlated_fraction)


def _baro(c: _Ctx, facs, vals, counters, records):
    b, cfg, kf_t, ps = c.log.baro, c.cfg, c.kf_t, c.ps
    h0 = float(c.frame.origin_lla[2])
    iso = lambda s: gtsam.noiseModel.Isotropic.Sigma(1, s)
    chain = _Chain(Z, kf_t, lambda key, v: gtsam.PriorFactorDouble(key, v, iso(cfg.baro_bias_sigma0_m)),
                   lambda a, e, dt: gtsam.BetweenFactorDouble(
                       a, e, 0.0, iso(cfg.baro_bias_rw_m_per_sqrt_s * np.sqrt(dt))), facs, vals)
    conv = gtsam.BarometricFactor()
    pairs = nearest_samples(b.t, np.isfinite(b.height_m), kf_t, cfg.baro_interval_s,
                            float(np.median(np.diff(b.t))) if len(b) > 1 else 1.0)
    for n, (k, j) in enumerate(pairs):
        h_k = float(c.frame.to_lla(ps[k])[2])
        if n == 0:
            chain.start(k, -(float(b.height_m[j]) - h_k))
        sig = max(float(b.sigma_m[j]), cfg.baro_sigma_floor_m)
        p_in = conv.baroOut(h0 + (h_k - (h0 - ps[k][2])) - float(b.height_m[j]))
        f = gtsam.BarometricFactor(X(k), Z(k), p_in, iso(sig))
        facs[k].append(f)
        records.append(AirRecord("baro", k, f, sigma=sig))
    counters["baro_factors"] = len(pairs)
    counters["baro_skipped"] = int(len(b) - np.isfinite(b.height_m).sum())


def _mag(c: _Ctx, facs, counters, records):
    m, cfg = c.log.mag, c.cfg
    ok = np.isfinite(m.field_b).all(axis=1)
    o = c.frame.origin_lla
    decl = wmm_declination_rad(o[0], o[1], o[2], flight_year(c.log, cfg.mag_date_year))
    sig = np.radians(cfg.mag_heading_sigma_deg)
    for k, idx in _windows(c, m.t, ok):
        w = _window(c, "mag", (X(k),), k, idx, m.t, np.asarray(m.field_b, float)[idx],
                    np.full((idx.size, 1), sig), decl)
        records.append(AirRecord("mag", k, w.factor(), w))
        facs[c.due(float(m.t[idx[-1]]))].append(records[-1].factor)
    counters["mag_factors"] = sum(r.sensor == "mag" for r in records)
    counters["mag_skipped"] = int(len(m) - ok.sum())


def _airspeed(c: _Ctx, facs, vals, counters, records):
    a, cfg = c.log.airspeed, c.cfg
    ok = np.isfinite(a.tas_mps)
    iso = lambda s: gtsam.noiseModel.Isotropic.Sigma(2, s)
    chain = _Chain(W, c.kf_t, lambda key, v: gtsam.PriorFactorVector(key, v, iso(cfg.wind_sigma0_mps)),
                   lambda p, e, dt: gtsam.BetweenFactorVector(
                       p, e, np.zeros(2), iso(cfg.wind_rw_mps_per_sqrt_s * np.sqrt(dt))),
                   facs, vals)
    groups = _windows(c, a.t, ok)
    if groups:
        chain.start(groups[0][0], np.zeros(2))
    for k, idx in groups:
        sig = np.maximum(np.asarray(a.sigma_mps, float)[idx], cfg.airspeed_sigma_floor_mps)
        sigma = np.column_stack([sig, np.full(idx.size, cfg.sideslip_sigma_mps)])
        w = _window(c, "airspeed", (X(k), V(k), W(k)), k, idx, a.t,
                    np.asarray(a.tas_mps, float)[idx], sigma[:, :2 if cfg.sideslip else 1])
        records.append(AirRecord("airspeed", k, w.factor(), w))
        facs[c.due(float(a.t[idx[-1]]))].append(records[-1].factor)
    counters["airspeed_factors"] = sum(r.sensor == "airspeed" for r in records)
    counters["airspeed_skipped"] = int(len(a) - ok.sum())


def aircraft_factors(log, cfg: AircraftConfig, kf_t, frame, ps, seg,
                     max_window_s: float = np.inf) -> AircraftFactors:
    """The factors of the fused sensors per keyframe (``ps``: the keyframes' initial positions
    in n0; ``seg``: the graph's IMU pieces), the variables they introduce, and their counts.
    The windows span ``min(cfg.graph_window_s, max_window_s)``."""
    K = kf_t.size
    facs, vals, counters, records = [[] for _ in range(K)], [gtsam.Values() for _ in range(K)], {}, []
    used = fused_sensors(log, cfg)
    track = ImuTrack.from_segments(seg, log.imu.gyro, log.imu.accel) \
        if {"mag", "airspeed"} & set(used) else None
    c = _Ctx(log, cfg, kf_t, frame, ps, track, window_anchors(kf_t, min(cfg.graph_window_s, max_window_s)))
    if "baro" in used:
        _baro(c, facs, vals, counters, records)
    if "mag" in used:
        _mag(c, facs, counters, records)
    if "airspeed" in used:
        _airspeed(c, facs, vals, counters, records)
    for s in used:
        counters[f"{s}_samples"] = sum(r.samples for r in records if r.sensor == s)
    return AircraftFactors(facs, vals, counters, records)
