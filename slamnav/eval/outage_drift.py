"""The paper's "systematic errors reduced about tenfold with >= 150 s of GNSS", as measured by
``scripts/reproduce_paper.py`` section 3: free-inertial navigation over a GNSS outage, started
from the forward filter's state (or the true state) at the outage start, once with the raw
instrument errors ("unaided") and once with those the filter estimated before the outage
("aided"); the same IMU data and the same initial state, so the difference is the systematic
(instrument) error left. Needs the log's truth (simulated flights only)."""

from __future__ import annotations

import numpy as np

from .. import frames, geo
from ..config import SlamnavConfig
from ..ekf.estimator import forward_filter
from ..ins.mechanization import ImuErrorParams, NavState, increments_from_rates, mechanize
from ..sim.ablation import with_imu_errors

UNAIDED = "unaided (raw instrument errors)"
AIDED = "aided (estimates from the GNSS session)"
#: paper_uav's GNSS outage, s
PAPER_OUTAGE_S = (200.0, 260.0)


def free_inertial(log, k0: int, k1: int, par: np.ndarray, method: str, nav0: NavState, imu=None):
    """Free-inertial navigation over samples k0..k1 of ``imu`` (default the log's own) with the
    instrument errors ``par`` (the 18-vector) removed, and its errors against the log's truth:
    ``(dp_ned (m), dv_n (m/s), dtheta_n (rad))``, each (k1 - k0 + 1, 3)."""
    tr = log.truth
    imu = log.imu if imu is None else imu
    t = imu.t[k0:k1 + 1]
    dth, dvel, dt = increments_from_rates(t, imu.gyro[k0:k1 + 1], imu.accel[k0:k1 + 1], method)
    out = mechanize(nav0, dth, dvel, dt, ImuErrorParams.from_vector(par))
    dp = geo.lla_diff_to_ned(out[:, 0:3], tr.lla[k0:k1 + 1])
    dv = out[:, 3:6] - tr.vel_n[k0:k1 + 1]
    da = frames.attitude_error_n(frames.quat_to_dcm(out[:, 6:10]), tr.R_nb[k0:k1 + 1])
    return dp, dv, da


def noise_free(sc):
    """The scenario with the IMU's white noise (ARW, VRW) switched off: the same seed then gives
    the same flight, the same drawn instrument errors and in-run bias, the same GNSS."""
    return with_imu_errors(sc, {"gyro_arw_deg_per_sqrt_h": 0.0, "accel_vrw_mps_per_sqrt_h": 0.0})


def params_at(fwd, t: np.ndarray, k: int) -> np.ndarray:
    """The filter's instrument-error estimate (18-vector) in force at IMU sample ``k``."""
    ks = np.searchsorted(fwd.par_k, np.arange(t.size), side="right") - 1
    return fwd.par_hist[ks[k]]


def outage_drifts(log, t, fwd, cfg: SlamnavConfig, k0: int, k1: int, imu=None) -> dict:
    """Free-inertial drift over samples k0..k1 (horizontal position, vertical position,
    horizontal velocity at k1), from the filter's state and from the true state at k0, with the
    raw and with the estimated instrument errors: ``{start: {UNAIDED: (3,), AIDED: (3,)}}``.
    ``imu``: the IMU data to navigate on (default the log's; the noise-free twin for the
    systematic part)."""
    tr = log.truth
    par0 = params_at(fwd, t, k0)
    starts = (("filter@200s", NavState.from_vector(fwd.nav[k0])),
              ("truth@200s", NavState(tr.lla[k0], tr.vel_n[k0], tr.q_nb[k0])))
    out = {}
    for sname, nav0 in starts:
        out[sname] = {}
        for label, par in ((UNAIDED, np.zeros(18)), (AIDED, par0)):
            p, v, _th = free_inertial(log, k0, k1, par, cfg.ekf.rate_integration, nav0, imu)
            out[sname][label] = np.array([np.hypot(p[-1, 0], p[-1, 1]), abs(p[-1, 2]),
                                          np.hypot(v[-1, 0], v[-1, 1])])
    return out


def outage_samples(t: np.ndarray, outage_s: tuple[float, float]) -> tuple[int, int]:
    """IMU samples of the outage: the last before its start, the first at or after its end."""
    return (int(np.searchsorted(t, outage_s[0], side="right")) - 1,
            int(np.searchsorted(t, outage_s[1])))


def ensemble_drifts(sc, cfg: SlamnavConfig, seeds, outage_s: tuple[float, float] = PAPER_OUTAGE_S,
                    twin: bool = True):
    """The outage drifts of :func:`outage_drifts` for each seed of scenario ``sc``: ``({(IMU
    data, start): [(unaided (3,), aided (3,)), ...]}, [the filter's predicted horizontal
    variance at the outage end])``; ``twin`` adds the noise-free twin's rows."""
    from ..sim import simulate
    rows: dict = {}
    pred = []
    sc0 = noise_free(sc)
    for seed in seeds:
        log = simulate(sc, seed=seed)
        inp, fwd = forward_filter(log.without_truth(), cfg.ekf, cfg.aircraft)
        t = inp.t
        k0, k1 = outage_samples(t, outage_s)
        kinds = [("recorded IMU", None)]
        if twin:
            kinds.append(("noise-free twin", simulate(sc0, seed=seed).imu))
        for kind, imu in kinds:
            for sname, drift in outage_drifts(log, t, fwd, cfg, k0, k1, imu).items():
                rows.setdefault((kind, sname), []).append((drift[UNAIDED], drift[AIDED]))
        e = int(np.searchsorted(t[fwd.ep_k], outage_s[1]))  # first fix after the outage
        pred.append(fwd.P_minus[e][0, 0] + fwd.P_minus[e][1, 1])
    return rows, pred


def rms_ratio(pairs) -> np.ndarray:
    """Ratio of the RMS over the flights, unaided / aided, of (horizontal position, vertical
    position, horizontal velocity)."""
    un = np.array([a for a, _ in pairs])
    ai = np.array([b for _, b in pairs])
    return np.sqrt(np.mean(un ** 2, 0)) / np.sqrt(np.mean(ai ** 2, 0))
