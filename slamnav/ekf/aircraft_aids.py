"""The aircraft sensors as aids of the forward filter (:mod:`slamnav.ekf.aids`): barometer,
magnetic heading, airspeed (+ zero sideslip), each a gated Schmidt update of the models in
:mod:`slamnav.ekf.aircraft_models` at the IMU sample just before the sensor sample, one sample
every ``aircraft.<sensor>_interval_s``. Each counts ``<name>_used`` / ``<name>_rejected``
(``baro``, ``mag``, ``airspeed``, ``sideslip``).
"""

from __future__ import annotations

import numpy as np

from ..config.aircraft import AircraftConfig
from ..chi2 import chi2_ppf
from ..ins._kernels import quat_to_dcm_s
from .aircraft_models import (airspeed_zhr, baro_zhr, heading_zhr, sideslip_zhr,
                              tilt_compensated_heading)
from .aircraft_states import par_slot
from .standstill_updates import gated_update
from .states import StateLayout


def sensor_schedule(t_imu, k0: int, t_s, ok, step_s: float):
    """``(k, j)``: for one sensor sample ``j`` every ``step_s`` after the alignment (finite
    samples ``ok`` only), the IMU index ``k`` it is fused at (the sample just before it; one
    sensor sample per IMU index)."""
    t_s = np.asarray(t_s, float)
    sel = np.flatnonzero(ok & (t_s > t_imu[k0]) & (t_s <= t_imu[-1]))
    if sel.size == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    slot = np.floor((t_s[sel] - t_s[sel[0]]) / step_s + 1e-9).astype(np.int64)
    sel = sel[np.concatenate([[True], slot[1:] != slot[:-1]])]
    k = np.searchsorted(t_imu, t_s[sel], side="right") - 1
    first = np.concatenate([[True], k[1:] != k[:-1]])
    return k[first].astype(np.int64), sel[first]


class _SensorAid:
    names: tuple[str, ...] = ()

    def __init__(self, t_imu, k0, t_s, ok, step_s, cfg: AircraftConfig, layout: StateLayout):
        self.k, j = sensor_schedule(t_imu, k0, t_s, ok, step_s)
        self._j = dict(zip(self.k.tolist(), j.tolist()))
        self.cfg, self.layout = cfg, layout
        self._R = np.empty((3, 3))
        self._thr = {d: chi2_ppf(cfg.gate_probability, d) if cfg.gate_probability > 0 else -1.0
                     for d in (1,)}

    def _fuse(self, zhr, nav, par, P, dx_ep, counters, name):
        z, H, Rd = zhr
        counters.setdefault(f"{name}_used", 0)
        counters.setdefault(f"{name}_rejected", 0)
        gated_update(z, H, Rd, nav, par, P, dx_ep, counters, name, self._thr[1], self.layout)


class BaroAid(_SensorAid):
    names = ("baro",)

    def __init__(self, t_imu, k0, baro, cfg: AircraftConfig, layout: StateLayout):
        super().__init__(t_imu, k0, baro.t, np.isfinite(baro.height_m), cfg.baro_interval_s,
                         cfg, layout)
        self.baro = baro
        self._s, self._p = par_slot(layout, "baro_bias")

    def update(self, b, nav, par, P, dx_ep, counters) -> None:
        j = self._j[b]
        sig = max(float(self.baro.sigma_m[j]), self.cfg.baro_sigma_floor_m)
        zhr = baro_zhr(nav[2], par[self._p.start], float(self.baro.height_m[j]), sig, P.shape[0],
                       self._s.start)
        self._fuse(zhr, nav, par, P, dx_ep, counters, "baro")


class MagAid(_SensorAid):
    names = ("mag",)

    def __init__(self, t_imu, k0, mag, declination_rad: float, cfg: AircraftConfig,
                 layout: StateLayout):
        ok = np.isfinite(mag.field_b).all(axis=1)
        super().__init__(t_imu, k0, mag.t, ok, cfg.mag_interval_s, cfg, layout)
        self.mag, self.decl = mag, float(declination_rad)
        self.sigma = np.radians(cfg.mag_heading_sigma_deg)

    def update(self, b, nav, par, P, dx_ep, counters) -> None:
        quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], self._R)
        psi = tilt_compensated_heading(self._R, self.mag.field_b[self._j[b]], self.decl)
        self._fuse(heading_zhr(self._R, psi, self.sigma, P.shape[0]), nav, par, P, dx_ep,
                   counters, "mag")


class AirspeedAid(_SensorAid):
    names = ("airspeed", "sideslip")

    def __init__(self, t_imu, k0, airspeed, cfg: AircraftConfig, layout: StateLayout):
        super().__init__(t_imu, k0, airspeed.t, np.isfinite(airspeed.tas_mps),
                         cfg.airspeed_interval_s, cfg, layout)
        self.air = airspeed
        self._s, self._p = par_slot(layout, "wind")

    def update(self, b, nav, par, P, dx_ep, counters) -> None:
        j, n, iw = self._j[b], P.shape[0], self._s.start
        sig = max(float(self.air.sigma_mps[j]), self.cfg.airspeed_sigma_floor_mps)
        zhr = airspeed_zhr(nav[3:6], par[self._p], float(self.air.tas_mps[j]), sig, n, iw)
        self._fuse(zhr, nav, par, P, dx_ep, counters, "airspeed")
        if self.cfg.sideslip:
            quat_to_dcm_s(nav[6], nav[7], nav[8], nav[9], self._R)
            zhr = sideslip_zhr(nav[3:6], par[self._p], self._R, self.cfg.sideslip_sigma_mps, n, iw)
            self._fuse(zhr, nav, par, P, dx_ep, counters, "sideslip")
