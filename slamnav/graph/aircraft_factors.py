"""Factors of the aircraft sensors at the keyframes (the sensor sample nearest each keyframe,
at most one every ``aircraft.<sensor>_interval_s``):

- **barometer**: gtsam's ``BarometricFactor`` on the pose and a baro-offset variable ``z_k``
  (one per keyframe from the first baro factor on, chained by a random walk). Its model is ``t_z + z - h(P)`` with
  ``t_z`` the pose's third coordinate; n0 is NED (down), so the offset variable holds minus the
  baro offset and the measured pressure ``P`` is the standard-atmosphere pressure of
  ``h0 + c_k - h_baro`` (``h0`` the origin's height, ``c_k`` the Earth's curvature below the
  keyframe's initial position), so that the factor says ``h0 - t_z + c_k = h_baro - b``;
- **magnetic heading** (the tilt-compensated heading at the current estimate) and **airspeed +
  zero sideslip** (wind variables ``w_k``, N/E, one per keyframe, chained likewise):
  ``gtsam.CustomFactor`` with the errors and Jacobians of :mod:`.aircraft_errors`, at most every
  ``aircraft.graph_mag_interval_s`` / ``graph_airspeed_interval_s`` (a Python callback per factor
  and linearisation: gtsam's threads contend for the interpreter, about 1 ms each on a busy
  machine).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gtsam
import numpy as np

from ..config.aircraft import AircraftConfig, fused_sensors
from ..geomag import flight_year, wmm_declination_rad
from .aircraft_errors import air_error, heading_error
from .keys import V, X

#: iSAM2 relinearisation thresholds of the variables: symbol -> (dimension, threshold): the
#: baro offset (m) and the wind (m/s)
ISAM2_THRESHOLDS = {"z": (1, 0.05), "w": (2, 0.05)}


def Z(j: int) -> int:
    return gtsam.symbol("z", int(j))


def W(j: int) -> int:
    return gtsam.symbol("w", int(j))


@dataclass
class AircraftFactors:
    factors: list  #: per keyframe
    values: list  #: per keyframe: the variables first used there
    counters: dict = field(default_factory=dict)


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


def _custom(keys, sigmas, fn):
    return gtsam.CustomFactor(gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, float)),
                              gtsam.KeyVector(keys), fn)


def _heading_fn(R_n0n, m_b, decl):
    def fn(this, values, H):
        e, J = heading_error(values.atPose3(this.keys()[0]).rotation().matrix(), R_n0n, m_b, decl)
        if H is not None:
            H[0] = J
        return e
    return fn


def _air_fn(R_n0n, tas, rows: int):
    """Airspeed (``rows`` = 1) or airspeed + zero sideslip (``rows`` = 2)."""
    def fn(this, values, H):
        k = this.keys()
        e, Jp, Jv, Jw = air_error(values.atPose3(k[0]).rotation().matrix(),
                                  values.atVector(k[1]), values.atVector(k[2]), R_n0n, tas)
        if H is not None:
            H[0], H[1], H[2] = Jp[:rows], Jv[:rows], Jw[:rows]
        return e[:rows]
    return fn


def _baro(log, cfg, kf_t, frame, ps, facs, vals, counters):
    b = log.baro
    h0 = float(frame.origin_lla[2])
    iso = lambda s: gtsam.noiseModel.Isotropic.Sigma(1, s)
    chain = _Chain(Z, kf_t, lambda key, v: gtsam.PriorFactorDouble(key, v, iso(cfg.baro_bias_sigma0_m)),
                   lambda a, c, dt: gtsam.BetweenFactorDouble(
                       a, c, 0.0, iso(cfg.baro_bias_rw_m_per_sqrt_s * np.sqrt(dt))), facs, vals)
    conv = gtsam.BarometricFactor()
    pairs = nearest_samples(b.t, np.isfinite(b.height_m), kf_t, cfg.baro_interval_s,
                            float(np.median(np.diff(b.t))) if len(b) > 1 else 1.0)
    for n, (k, j) in enumerate(pairs):
        h_k = float(frame.to_lla(ps[k])[2])
        if n == 0:
            chain.start(k, -(float(b.height_m[j]) - h_k))
        sig = max(float(b.sigma_m[j]), cfg.baro_sigma_floor_m)
        p_in = conv.baroOut(h0 + (h_k - (h0 - ps[k][2])) - float(b.height_m[j]))
        facs[k].append(gtsam.BarometricFactor(X(k), Z(k), p_in, iso(sig)))
    counters["baro_factors"] = len(pairs)
    counters["baro_skipped"] = int(len(b) - np.isfinite(b.height_m).sum())


def _mag(log, cfg, kf_t, frame, ps, facs, counters):
    m = log.mag
    ok = np.isfinite(m.field_b).all(axis=1)
    o = frame.origin_lla
    decl = wmm_declination_rad(o[0], o[1], o[2], flight_year(log, cfg.mag_date_year))
    sig = np.radians(cfg.mag_heading_sigma_deg)
    pairs = nearest_samples(m.t, ok, kf_t, max(cfg.mag_interval_s, cfg.graph_mag_interval_s),
                            float(np.median(np.diff(m.t))) if len(m) > 1 else 1.0)
    for k, j in pairs:
        R_n0n = frame.R_n0n(frame.to_lla(ps[k]))
        facs[k].append(_custom([X(k)], [sig], _heading_fn(R_n0n, np.array(m.field_b[j]), decl)))
    counters["mag_factors"] = len(pairs)
    counters["mag_skipped"] = int(len(m) - ok.sum())


def _airspeed(log, cfg, kf_t, frame, ps, facs, vals, counters):
    a = log.airspeed
    ok = np.isfinite(a.tas_mps)
    iso = lambda s: gtsam.noiseModel.Isotropic.Sigma(2, s)
    chain = _Chain(W, kf_t, lambda key, v: gtsam.PriorFactorVector(key, v, iso(cfg.wind_sigma0_mps)),
                   lambda p, c, dt: gtsam.BetweenFactorVector(
                       p, c, np.zeros(2), iso(cfg.wind_rw_mps_per_sqrt_s * np.sqrt(dt))),
                   facs, vals)
    pairs = nearest_samples(a.t, ok, kf_t, max(cfg.airspeed_interval_s, cfg.graph_airspeed_interval_s),
                            float(np.median(np.diff(a.t))) if len(a) > 1 else 1.0)
    rows = 2 if cfg.sideslip else 1
    if pairs:
        chain.start(pairs[0][0], np.zeros(2))
    for k, j in pairs:
        wk = W(k)
        R_n0n = frame.R_n0n(frame.to_lla(ps[k]))
        sig = max(float(a.sigma_mps[j]), cfg.airspeed_sigma_floor_mps)
        sigmas = [sig, cfg.sideslip_sigma_mps][:rows]
        facs[k].append(_custom([X(k), V(k), wk], sigmas, _air_fn(R_n0n, float(a.tas_mps[j]), rows)))
    counters["airspeed_factors"] = len(pairs)
    counters["airspeed_skipped"] = int(len(a) - ok.sum())


def aircraft_factors(log, cfg: AircraftConfig, kf_t, frame, ps) -> AircraftFactors:
    """The factors of the fused sensors per keyframe (``ps``: the keyframes' initial positions
    in n0), the variables they introduce, and their counts."""
    K = kf_t.size
    facs, vals, counters = [[] for _ in range(K)], [gtsam.Values() for _ in range(K)], {}
    used = fused_sensors(log, cfg)
    if "baro" in used:
        _baro(log, cfg, kf_t, frame, ps, facs, vals, counters)
    if "mag" in used:
        _mag(log, cfg, kf_t, frame, ps, facs, counters)
    if "airspeed" in used:
        _airspeed(log, cfg, kf_t, frame, ps, facs, vals, counters)
    return AircraftFactors(facs, vals, counters)
