"""Landmark variables and factors (C++ factors only).

- ``range_bearing``: ``BearingRangeFactor3D`` between the body pose and the landmark. The sensor's
  mounting (``R_body_sensor``, ``lever_arm_b``) is folded into the measurement: the sensor-frame
  point is moved to the body frame (``p_b = l_b + R_bs p_s``, one-to-one) and its first-order
  covariance is mapped into the factor's [Unit3 tangent at the measured bearing, range] error.
  Initialised from the first sighting.
- ``pixel``: ``GenericProjectionFactorCal3_S2`` with ``body_P_sensor``; initialised by
  triangulating the first sightings once their parallax reaches the configured minimum.
Robust kernel (config ``landmark_robust``) on every landmark factor. Anonymous detections
(id -1) are not associated here and are counted as dropped.
"""

from __future__ import annotations

import math
from collections import defaultdict

import gtsam
import numpy as np

from ..estimator import TimeSeries
from ..mapping import geometry as geom
from ..mapping.select import thin_by_interval
from ..mapping.triangulate import max_parallax, triangulate_rays
from ..types import ANONYMOUS, LM_PIXEL, LM_RANGE_BEARING, FlightLog, LandmarkMap
from ..config.graph import GraphConfig
from .factors import gaussian, kernel_weight, m_estimator, with_estimator
from .keys import L, X
from .landmark_admission import admission_masks

_TOL = 1e-6


def used_mask(o, cfg: GraphConfig) -> np.ndarray:
    """Observations the graph uses: identified, thinned to ``landmark_min_interval_s``."""
    ident = np.asarray(o.landmark_id) != ANONYMOUS
    keep = np.zeros(len(o), bool)
    idx = np.flatnonzero(ident)
    keep[idx] = thin_by_interval(o.t[idx], o.landmark_id[idx], cfg.landmark_min_interval_s)
    return keep


def used_masks(obs_sets, cfg: GraphConfig, online: bool = False) -> list[np.ndarray]:
    """:func:`used_mask` of each set; ``online`` (isam2, fixed-lag) also applies the causal cap
    on active landmarks (``landmark_online_max_active``, :mod:`.landmark_admission`)."""
    masks = [used_mask(o, cfg) for o in obs_sets]
    if online:
        masks = admission_masks([o.t for o in obs_sets], [o.landmark_id for o in obs_sets], masks,
                                cfg.landmark_online_max_active, cfg.landmark_online_window_s)
    return masks


def landmark_epochs(log: FlightLog, cfg: GraphConfig, online: bool = False) -> np.ndarray:
    """Epochs with used landmark observations (they become keyframes)."""
    sets = [o for o in log.landmarks if len(o)]
    ts = [o.t[m] for o, m in zip(sets, used_masks(sets, cfg, online))]
    return np.unique(np.concatenate(ts)) if ts else np.zeros(0)


def bearing_range_measurements(p_b: np.ndarray, cov_b: np.ndarray):
    """Batched: body-frame points (N, 3) with covariances (N, 3, 3) -> (list of N Unit3, ranges
    (N,), covariances (N, 3, 3) of [bearing tangent (2), range]), the tangent in gtsam's own
    ``Unit3.basis()`` at the measured bearing."""
    p_b = np.asarray(p_b, float).reshape(-1, 3)
    r = np.linalg.norm(p_b, axis=1)
    u3 = [gtsam.Unit3(p) for p in p_b]
    Bm = np.array([u.basis() for u in u3]).reshape(-1, 3, 2)
    J = np.concatenate([np.swapaxes(Bm, 1, 2) / r[:, None, None], (p_b / r[:, None])[:, None, :]], 1)
    return u3, r, J @ np.asarray(cov_b, float).reshape(-1, 3, 3) @ np.swapaxes(J, 1, 2)


def bearing_range_measurement(p_b: np.ndarray, cov_b: np.ndarray):
    """(Unit3, range, covariance 3x3 of [bearing tangent (2), range]) of a body-frame point."""
    u3, r, cov = bearing_range_measurements(p_b, cov_b)
    return u3[0], float(r[0]), cov[0]


class _SetMeasurements:
    """What the factors of one observation set need, computed once for its used observations
    (vectorised): range/bearing sets their body-frame points, Unit3 bearings, ranges and
    [tangent, range] covariances; pixel sets their calibration and mounting. ``row[i]`` is the
    row of observation ``i`` (-1: not used)."""

    def __init__(self, o, use: np.ndarray):
        s = o.sensor
        idx = np.flatnonzero(use)
        self.row = np.full(len(o), -1, int)
        self.row[idx] = np.arange(idx.size)
        if s.kind == LM_RANGE_BEARING:
            self.p_b, cov_b = geom.rb_to_body(np.asarray(o.values, float)[idx],
                                              np.asarray(o.sigma, float)[idx],
                                              s.R_body_sensor, s.lever_arm_b)
            self.u3, self.r, self.cov = bearing_range_measurements(self.p_b, cov_b)
        else:
            self.cal = gtsam.Cal3_S2(s.fx, s.fy, 0.0, s.cx, s.cy)
            self.bPs = gtsam.Pose3(gtsam.Rot3(s.R_body_sensor), np.asarray(s.lever_arm_b, float))
            sig = np.asarray(o.sigma, float)[idx]
            self.sigma = sig
            self.cov = sig[:, :, None] ** 2 * np.eye(sig.shape[1])
            # one noise model per distinct pixel sigma pair, shared by its factors
            self._sigmas, self._sigma_of = np.unique(sig.reshape(-1, sig.shape[-1]), axis=0,
                                                     return_inverse=True)
            self._models: dict[int, gtsam.noiseModel.Base] = {}

    def pixel_model(self, row: int, est) -> gtsam.noiseModel.Base:
        """The (robust, ``est``) diagonal noise model of pixel row ``row``: one gtsam object per
        distinct sigma pair, shared by the factors that have it (noise models are immutable)."""
        u = int(self._sigma_of.ravel()[row])
        if u not in self._models:
            self._models[u] = with_estimator(gtsam.noiseModel.Diagonal.Sigmas(self._sigmas[u]), est)
        return self._models[u]


class LandmarkBuilder:
    """Turns landmark observations into variables and factors in keyframe order."""

    def __init__(self, obs_sets, cfg: GraphConfig, online: bool = False):
        self.obs_sets = tuple(obs_sets)
        self.cfg = cfg
        self.online = online
        self.initialized: dict[int, int] = {}  # landmark id -> key
        self.pending: dict[int, list] = defaultdict(list)
        self.by_k: dict[int, list] = defaultdict(list)
        self.records: list = []  # (t, factor, cov)
        self.sightings: list[tuple[int, int, int, int]] = []  # per factor: (id, k, set, index)
        self.counters = {"landmark_factors": 0, "landmarks": 0, "landmark_obs_anonymous_dropped": 0,
                         "landmark_obs_outside_graph": 0, "landmark_obs_untriangulated": 0,
                         "landmark_obs_thinned": 0, "landmark_obs_over_online_cap": 0}
        self._kf_t = None
        self._meas: list[_SetMeasurements] = []
        self._masks: list[np.ndarray] | None = None
        self._est = m_estimator(cfg.landmark_robust, cfg.landmark_robust_k)

    def masks(self) -> list[np.ndarray]:
        """:func:`used_masks` of the builder's sets, computed once."""
        if self._masks is None:
            self._masks = used_masks(self.obs_sets, self.cfg, self.online)
        return self._masks

    def epochs(self) -> np.ndarray:
        """:func:`landmark_epochs` of the builder's sets, from the masks :meth:`attach` uses."""
        ts = [o.t[m] for o, m in zip(self.obs_sets, self.masks()) if len(o)]
        return np.unique(np.concatenate(ts)) if ts else np.zeros(0)

    def attach(self, prob) -> None:
        kf_t = prob.kf_t
        self._kf_t = kf_t
        self._meas = []
        masks = self.masks()
        for si, o in enumerate(self.obs_sets):
            k = np.clip(np.searchsorted(kf_t, o.t), 0, kf_t.size - 1)
            km = np.clip(k - 1, 0, kf_t.size - 1)
            k = np.where(np.abs(kf_t[km] - o.t) < np.abs(kf_t[k] - o.t), km, k)
            ok = np.abs(kf_t[k] - o.t) <= _TOL
            anon = np.asarray(o.landmark_id) == ANONYMOUS
            thin = used_mask(o, self.cfg) if self.online else masks[si]  # batch: no cap
            use = masks[si]
            self.counters["landmark_obs_anonymous_dropped"] += int(anon.sum())
            self.counters["landmark_obs_thinned"] += int((~thin & ~anon).sum())
            self.counters["landmark_obs_over_online_cap"] += int((thin & ~use).sum())
            self.counters["landmark_obs_outside_graph"] += int((use & ~ok).sum())
            self._meas.append(_SetMeasurements(o, use))
            for i in np.flatnonzero(ok & use):
                self.by_k[int(k[i])].append((si, int(i)))

    # ------------------------------------------------------------------ factor makers
    def _factor(self, k: int, si: int, i: int):
        o = self.obs_sets[si]
        m = self._meas[si]
        row = int(m.row[i])
        j = int(o.landmark_id[i])
        cov = m.cov[row]
        if o.sensor.kind == LM_RANGE_BEARING:
            model = with_estimator(gaussian(cov), self._est)
            f = gtsam.BearingRangeFactor3D(X(k), L(j), m.u3[row], float(m.r[row]), model)
        else:
            model = m.pixel_model(row, self._est)
            f = gtsam.GenericProjectionFactorCal3_S2(np.asarray(o.values[i], float), model, X(k),
                                                     L(j), m.cal, False, False, m.bPs)
        self.records.append((float(o.t[i]), f, cov))
        self.sightings.append((j, k, si, i))
        self.counters["landmark_factors"] += 1
        return f

    def measurements(self, si: int) -> _SetMeasurements:
        """The precomputed measurements of observation set ``si`` (after :meth:`attach`)."""
        return self._meas[si]

    def process(self, k: int, R_n0b: np.ndarray, p_n0: np.ndarray):
        """New landmark values and factors that become available at keyframe ``k``, given the
        current estimate of that keyframe's pose."""
        new_vals: dict[int, gtsam.Point3] = {}
        facs = []
        for si, i in self.by_k.get(k, ()):
            o = self.obs_sets[si]
            s = o.sensor
            j = int(o.landmark_id[i])
            if j in self.initialized:
                facs.append(self._factor(k, si, i))
                continue
            if s.kind == LM_RANGE_BEARING:
                p_b = self._meas[si].p_b[self._meas[si].row[i]]
                new_vals[L(j)] = np.asarray(p_n0 + R_n0b @ p_b, float)
                self.initialized[j] = L(j)
                self.counters["landmarks"] += 1
                facs.append(self._factor(k, si, i))
                continue
            # pixel: collect rays until the parallax allows a triangulation
            c = p_n0 + R_n0b @ s.lever_arm_b
            d = R_n0b @ s.R_body_sensor @ geom.pixel_ray_s(o.values[i], s.fx, s.fy, s.cx, s.cy)
            self.pending[j].append((k, si, i, c, d))
            pend = self.pending[j]
            if len(pend) < 2:
                continue
            D = np.array([q[4] for q in pend])
            if max_parallax(D) < math.radians(self.cfg.landmark_min_parallax_deg):
                continue
            x = triangulate_rays(np.array([q[3] for q in pend]), D)
            if x is None:
                continue
            new_vals[L(j)] = x
            self.initialized[j] = L(j)
            self.counters["landmarks"] += 1
            for (kk, ssi, ii, _, _) in pend:
                facs.append(self._factor(kk, ssi, ii))
            del self.pending[j]
        return new_vals, facs

    def finish_counters(self) -> None:
        self.counters["landmark_obs_untriangulated"] = sum(len(v) for v in self.pending.values())

    # ------------------------------------------------------------------ results
    def landmark_keys(self, values: gtsam.Values) -> list[int]:
        """The keys of the landmarks in the solution (the map's rows)."""
        return [key for _, key in sorted(self.initialized.items()) if values.exists(key)]

    def landmark_map(self, values: gtsam.Values, marg, frame) -> LandmarkMap | None:
        self.finish_counters()
        ids = sorted(j for j, key in self.initialized.items() if values.exists(key))
        if not ids:
            return None
        p = np.array([values.atPoint3(L(j)) for j in ids])
        lla = frame.to_lla(p)
        cov = sig = None
        if marg is not None:
            try:
                C = np.array([marg.marginalCovariance(L(j)) for j in ids])
            except RuntimeError as e:  # an unobservable landmark: no map covariances
                if "ndetermina" not in str(e):
                    raise
                self.counters["landmark_covariance_failed"] = 1
                C = None
            if C is not None:
                R_nn0 = np.swapaxes(frame.R_n0n(lla), -1, -2)
                cov = R_nn0 @ C @ np.swapaxes(R_nn0, -1, -2)
                sig = np.sqrt(np.maximum(np.diagonal(cov, axis1=-2, axis2=-1), 0.0))
        return LandmarkMap(landmark_id=np.array(ids), lla=lla, sigma_n=sig, cov_n=cov)

    def residual_series(self, values: gtsam.Values) -> dict[str, TimeSeries]:
        if not self.records:
            return {}
        present = {int(k) for k in values.keys()}
        recs = [r for r in self.records if all(k in present for k in r[1].keys())]
        if not recs:
            return {}
        t = [r[0] for r in recs]
        d = np.empty(len(recs))
        for dim in {r[2].shape[0] for r in recs}:  # one batched solve per residual size
            sel = [n for n, r in enumerate(recs) if r[2].shape[0] == dim]
            e = np.array([recs[n][1].unwhitenedError(values) for n in sel], float)
            C = np.array([recs[n][2] for n in sel])
            q = np.einsum("ni,ni->n", e, np.linalg.solve(C, e[..., None])[..., 0])
            d[sel] = np.sqrt(np.maximum(q, 0.0))
        o = np.argsort(t, kind="stable")
        t, d = np.asarray(t)[o], np.asarray(d)[o]
        w = kernel_weight(self.cfg.landmark_robust, self.cfg.landmark_robust_k, d)
        return {"landmark_whitened_residual": TimeSeries(t=t, values=d, columns=("d",), unit="sigma"),
                "landmark_kernel_weight": TimeSeries(t=t, values=w, columns=("w",), unit="")}
