"""``run_metrics``: every scalar score of one run against the truth, as a flat JSON-able dict.

Keys (units in the name; error = estimate − truth; RMS over the estimate epochs inside the
truth's span):

- position: ``pos_n/e/d_rmse_m``, ``pos_h_rmse_m`` (horizontal), ``pos_v_rmse_m`` (vertical),
  ``pos_3d_rmse_m``, ``pos_h_max_m``; the paper's terms ``dlat_rmse_arcsec``,
  ``dlon_rmse_arcsec``, ``dh_rmse_m``;
- velocity: ``vel_rmse_mps`` (3-D norm), ``vel_n/e/d_rmse_mps``; the paper's ΔV_x, ΔV_y, ΔV_z
  (north, up, east) are ``vel_n``, ``-vel_d``, ``vel_e``;
- attitude: ``att_rmse_deg`` (norm of the nav-frame rotation error), ``roll/pitch/yaw_rmse_deg``;
- consistency: ``nees_mean`` (9-dof, needs ``nav_cov``), ``nees_pos_mean`` (3-dof),
  ``nees_frac_in_95`` (per-epoch fraction inside the 95 % χ² interval), ``nees_dof``;
  ``nees_diag_mean`` from per-axis sigmas where there is no full covariance;
- ATE/RPE: ``ate_m``, ``ate_aligned_m``, ``rpe_<Δ>s_trans_m``, ``rpe_<Δ>s_rot_deg``;
- GNSS outages: see :mod:`.outage` (``outage_count``, ``outage_max_h_rms_m`` ...);
- map: ``map_rmse_m``, ``map_h_rmse_m``, ``map_v_rmse_m``, ``map_matched``, ``map_size``,
  ``map_nees_mean`` (3-dof, where the map has covariances);
- instrument errors: ``gyro_bias_err_dph``, ``accel_bias_err_mg`` (norm of estimated − true
  bias, constant plus in-run part, estimate averaged over the last 10 % of the run) and per axis;
  ``gyro_bias_level_err_dph``, ``accel_bias_level_err_mg`` the same against the level-flight
  effective bias (:func:`level_flight_bias`: what a biases-only model can see);
- extra trajectories (``smoothed``, ``forward``...): ``<name>/pos_h_rmse_m`` and friends;
- diagnostics: ``<series>_mean`` for NIS-like series (name containing ``nis``).

A truth that lacks velocity or attitude (``nan`` in its file, e.g. RTK positions only;
:attr:`Trajectory.partial`) is scored on what it has: RMS values are over the epochs where the
truth has the quantity; a quantity the truth lacks at every evaluated epoch is not reported
(its keys, the 9-dof NEES and, without attitude, the RPE, which needs the true attitude, are
absent) and ``truth_lacks`` names it (``"attitude"``, ``"velocity, attitude"``). A ground truth
logged without altitude (PX4 SITL leaves it at 0: ``FlightMeta.extra["truth_height"] ==
"unknown"``) lacks ``"height"``: the vertical, 3-D and NEES keys are absent.
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import SlamnavError
from ..types import FlightLog, LandmarkMap, Trajectory
from ..units import MPS2_TO_MG, PPM_TO_RATIO, RAD_TO_ARCSEC, RPS_TO_DPH
from .consistency import NAV_DOF, fraction_inside, nees_diag_series, nees_quadratic, nees_series
from .align import match_truth
from .errors import NavErrors, nav_errors, nav_errors_matched, rms
from .outage import find_outages, outage_errors, outage_summary
from .trajectory_metrics import ate, local_positions, rpe

#: time steps of the relative-pose error (s)
RPE_DELTAS_S = (10.0,)
#: nearest-neighbour gate for landmarks whose id is not in the true map (m)
MAP_GATE_M = 10.0


#: metrics keys that need the truth's velocity / attitude (absent when the truth lacks it)
NEEDS = {
    "velocity": ("vel_rmse_mps", "vel_n_rmse_mps", "vel_e_rmse_mps", "vel_d_rmse_mps",
                 "nees_mean", "nees_frac_in_95", "nees_dof", "nees_epochs", "nees_diag_mean"),
    "attitude": ("att_rmse_deg", "roll_rmse_deg", "pitch_rmse_deg", "yaw_rmse_deg",
                 "nees_mean", "nees_frac_in_95", "nees_dof", "nees_epochs", "nees_diag_mean"),
    # a ground truth without altitude (PX4 SITL: FlightMeta.extra["truth_height"] = "unknown")
    "height": ("pos_d_rmse_m", "pos_v_rmse_m", "pos_3d_rmse_m", "dh_rmse_m", "ate_m",
               "nees_mean", "nees_pos_mean", "nees_frac_in_95", "nees_dof", "nees_epochs",
               "nees_diag_mean"),
}


def truth_height_unknown(log: FlightLog) -> bool:
    """Whether the log's truth carries no height (its vertical is then not scored)."""
    return log.meta.extra.get("truth_height") == "unknown"


def truth_lacks(err: NavErrors) -> tuple[str, ...]:
    """What the truth lacks at every epoch of ``err``: ``"velocity"``, ``"attitude"``."""
    have = {"velocity": np.isfinite(err.dv_n).any(), "attitude": np.isfinite(err.dtheta_n).any()}
    return tuple(k for k, ok in have.items() if not ok)


def _rms_present(x: np.ndarray) -> float:
    """RMS over the finite entries (the epochs where the truth has the quantity)."""
    x = np.asarray(x, float)
    return float(rms(x[np.isfinite(x)]))


def drop_lacking(d: dict, lacks: tuple[str, ...], prefix: str = "") -> dict:
    """``d`` without the keys that need what the truth lacks (see :data:`NEEDS`)."""
    gone = {prefix + k for q in lacks for k in NEEDS[q]}
    if "attitude" in lacks:
        gone |= {k for k in d if k.startswith(prefix + "rpe_")}
    return {k: v for k, v in d.items() if k not in gone}


def error_metrics(err: NavErrors) -> dict[str, float]:
    """RMS position / velocity / attitude metrics of an error series."""
    dp, dv = err.dp_n, err.dv_n
    d = {
        "n_epochs": len(err),
        "pos_n_rmse_m": float(rms(dp[:, 0])), "pos_e_rmse_m": float(rms(dp[:, 1])),
        "pos_d_rmse_m": float(rms(dp[:, 2])),
        "pos_h_rmse_m": float(rms(err.horizontal_m)),
        "pos_v_rmse_m": float(rms(dp[:, 2])),
        "pos_3d_rmse_m": float(rms(np.linalg.norm(dp, axis=1))),
        "pos_h_max_m": float(err.horizontal_m.max()) if len(err) else float("nan"),
        "dlat_rmse_arcsec": float(rms(err.dlla[:, 0]) * RAD_TO_ARCSEC),
        "dlon_rmse_arcsec": float(rms(err.dlla[:, 1]) * RAD_TO_ARCSEC),
        "dh_rmse_m": float(rms(err.dlla[:, 2])),
        "vel_rmse_mps": _rms_present(np.linalg.norm(dv, axis=1)),
        "vel_n_rmse_mps": _rms_present(dv[:, 0]), "vel_e_rmse_mps": _rms_present(dv[:, 1]),
        "vel_d_rmse_mps": _rms_present(dv[:, 2]),
        "att_rmse_deg": float(np.degrees(_rms_present(np.linalg.norm(err.dtheta_n, axis=1)))),
        "roll_rmse_deg": float(np.degrees(_rms_present(err.deuler[:, 0]))),
        "pitch_rmse_deg": float(np.degrees(_rms_present(err.deuler[:, 1]))),
        "yaw_rmse_deg": float(np.degrees(_rms_present(err.deuler[:, 2]))),
    }
    if len(err):
        d["eval_t0_s"] = float(err.t[0])
        d["eval_t1_s"] = float(err.t[-1])
    return d


def consistency_metrics(err: NavErrors, est: Trajectory) -> dict[str, float | int]:
    out: dict[str, float | int] = {}
    if est.nav_cov is not None:
        ns = nees_series(err, est.cov_t, est.nav_cov)
        ok = None if ns is None else np.isfinite(ns.nees)  # where the truth has v and attitude
        if ok is not None and ok.any():
            out.update(nees_mean=float(np.mean(ns.nees[ok])),
                       nees_pos_mean=float(np.mean(ns.nees_pos)),
                       nees_frac_in_95=fraction_inside(ns.nees, NAV_DOF), nees_dof=NAV_DOF,
                       nees_epochs=int(ok.sum()))
    diag = nees_diag_series(err)
    if diag is not None and np.isfinite(diag).any():
        out["nees_diag_mean"] = float(np.nanmean(diag))
    return out


def trajectory_metrics(err: NavErrors, est: Trajectory, truth_at: Trajectory | None = None,
                       truth: Trajectory | None = None) -> dict[str, float | int]:
    """ATE (plain and aligned) and RPE."""
    from .align import interpolate_trajectory
    idx = err.index
    tr = truth_at if truth_at is not None else interpolate_trajectory(truth, err.t)
    p_e, p_t = local_positions(est.lla[idx], tr.lla)
    out: dict[str, float | int] = {"ate_m": ate(p_e, p_t), "ate_aligned_m": ate(p_e, p_t, align=True)}
    for delta in RPE_DELTAS_S:
        tt, rr, n = rpe(err.t, p_e, est.q_nb[idx], p_t, tr.q_nb, delta)
        tag = f"{delta:g}s"
        out[f"rpe_{tag}_trans_m"] = tt
        out[f"rpe_{tag}_rot_deg"] = float(np.degrees(rr))
        out[f"rpe_{tag}_pairs"] = n
    return out


def match_landmarks(est: LandmarkMap, truth: LandmarkMap,
                    gate_m: float = MAP_GATE_M) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i_est, i_true): by identical id first, then the remaining estimated
    landmarks by optimal assignment (nearest in 3-D) within ``gate_m``."""
    from scipy.optimize import linear_sum_assignment
    from ..geo import lla_to_ned
    pos_true = {int(k): i for i, k in enumerate(truth.landmark_id)}
    ie, it = [], []
    for i, k in enumerate(est.landmark_id):
        j = pos_true.get(int(k))
        if j is not None:
            ie.append(i)
            it.append(j)
    rest_e = np.setdiff1d(np.arange(len(est)), ie)
    rest_t = np.setdiff1d(np.arange(len(truth)), it)
    if rest_e.size and rest_t.size:
        o = truth.lla[0]
        pe = lla_to_ned(est.lla[rest_e], o)
        pt = lla_to_ned(truth.lla[rest_t], o)
        C = np.linalg.norm(pe[:, None, :] - pt[None, :, :], axis=2)
        r, c = linear_sum_assignment(C)
        ok = C[r, c] <= gate_m
        ie += rest_e[r[ok]].tolist()
        it += rest_t[c[ok]].tolist()
    return np.asarray(ie, int), np.asarray(it, int)


def map_metrics(est: LandmarkMap, truth: LandmarkMap) -> dict[str, float | int]:
    from ..geo import lla_diff_to_ned
    out: dict[str, float | int] = {"map_size": len(est), "map_truth_size": len(truth)}
    ie, it = match_landmarks(est, truth)
    out["map_matched"] = int(ie.size)
    if ie.size == 0:
        return out
    d = lla_diff_to_ned(est.lla[ie], truth.lla[it])
    out["map_rmse_m"] = float(rms(np.linalg.norm(d, axis=1)))
    out["map_h_rmse_m"] = float(rms(np.hypot(d[:, 0], d[:, 1])))
    out["map_v_rmse_m"] = float(rms(d[:, 2]))
    if est.cov_n is not None:
        P = est.cov_n[ie]
        out["map_nees_mean"] = float(np.mean(nees_quadratic(d, P)))
    elif est.sigma_n is not None:
        out["map_nees_mean"] = float(np.mean(np.sum((d / est.sigma_n[ie]) ** 2, axis=1)))
    return out


def level_flight_bias(imu_errors_truth) -> tuple[np.ndarray, np.ndarray] | None:
    """The constant biases an estimator without scale/misalignment/g-sensitivity states sees in
    level 1-g flight (``f_b = (0, 0, -g0)``, rates ~0), from the drawn instrument errors (boundary
    units: deg/h, mg; body FRD): gyro ``b_g + G_g f/g0 = b_g - G_g[:, 2]`` (the anisoelastic
    products vanish), accelerometer ``b_a + (S_a + M_a) f = b_a - g0 (M_a[:, 2] + S_a,z e_z)``.
    None when the truth lacks a term."""
    try:
        b_g = np.asarray(imu_errors_truth["gyro_bias_dph"], float).reshape(3)
        G_g = np.asarray(imu_errors_truth["gyro_g_sensitivity_dph_per_g"], float).reshape(3, 3)
        b_a = np.asarray(imu_errors_truth["accel_bias_mg"], float).reshape(3)
        M_a = np.asarray(imu_errors_truth["accel_misalignment_mrad"], float).reshape(3, 3) * 1e-3
        S_a = np.asarray(imu_errors_truth["accel_scale_factor_ppm"], float).reshape(3) * PPM_TO_RATIO
    except (KeyError, TypeError, ValueError):
        return None
    gyro = b_g - G_g[:, 2]
    accel = b_a - 1e3 * (M_a[:, 2] + np.array([0.0, 0.0, S_a[2]]))
    return gyro, accel


def bias_metrics(est: Trajectory, imu_errors_truth, truth_at: Trajectory | None = None,
                 idx: np.ndarray | None = None) -> dict[str, float]:
    """Estimated IMU biases, averaged over the last 10 % of the run, against the truth (boundary
    units: deg/h, mg; keys in the module doc).

    ``*_bias_err_*``: against the drawn bias itself — the constant part plus, where the truth
    trajectory carries it (``truth_at``, the truth at the estimate epochs ``idx``), the in-run
    part at the same epochs. ``*_bias_level_err_*``: against the level-flight effective bias
    (:func:`level_flight_bias` plus the same in-run part), what a biases-only model can estimate
    when misalignment, scale-factor and g-sensitivity terms are not separable from the bias."""
    out: dict[str, float] = {}
    if not imu_errors_truth:
        return out
    sel = np.arange(len(est)) if idx is None else np.asarray(idx)
    tail_n = max(1, sel.size // 10)
    tail_est, tail_truth = sel[-tail_n:], np.arange(sel.size)[-tail_n:]
    level = level_flight_bias(imu_errors_truth)
    for j, (field, key, scale, unit) in enumerate((
            ("gyro_bias", "gyro_bias_dph", RPS_TO_DPH, "dph"),
            ("accel_bias", "accel_bias_mg", MPS2_TO_MG, "mg"))):
        v = getattr(est, field)
        const = imu_errors_truth.get(key)
        if v is None or const is None:
            continue
        const = np.asarray(const, float).reshape(3)
        inrun = np.zeros(3)
        series = None if truth_at is None else getattr(truth_at, field)
        if series is not None:
            inrun = series[tail_truth].mean(axis=0) * scale - const
        mean_est = v[tail_est].mean(axis=0) * scale
        name = field.replace("_bias", "")
        refs = [("err", const + inrun)]
        if level is not None:
            refs.append(("level_err", level[j] + inrun))
        for tag, ref in refs:
            e = mean_est - ref
            out[f"{name}_bias_{tag}_{unit}"] = float(np.linalg.norm(e))
            for ax, val in zip("xyz", e):
                out[f"{name}_bias_{tag}_{ax}_{unit}"] = float(val)
    return out


def _sanitize(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_").lower()


def diagnostics_metrics(result) -> dict[str, float]:
    out = {}
    for name, ts in result.diagnostics.series.items():
        if "nis" in name.lower():
            v = np.asarray(ts.values, float)
            v = v[np.isfinite(v)]
            if v.size:
                out[f"{_sanitize(name)}_mean"] = float(v.mean())
    return out


def run_metrics(log: FlightLog, result) -> dict[str, float | int | str]:
    """All metrics of ``result`` (a :class:`slamnav.estimator.RunResult`) against
    ``log.truth``. Raises :class:`SlamnavError` if the log has no truth."""
    if log.truth is None:
        raise SlamnavError(f"log {log.meta.name!r} has no truth: metrics need a simulated log "
                           "or a dataset manifest with a [truth] section")
    est = result.trajectory
    idx, truth_at = match_truth(est, log.truth)
    err = nav_errors_matched(est, idx, truth_at)
    out: dict[str, float | int | str] = {"estimator": result.estimator}
    lacks = truth_lacks(err) + (("height",) if truth_height_unknown(log) else ())
    out.update(error_metrics(err))
    if not lacks:
        out.update(consistency_metrics(err, est))
    else:
        out["truth_lacks"] = ", ".join(lacks)
        ns = None if est.nav_cov is None else nees_series(err, est.cov_t, est.nav_cov)
        if ns is not None:
            out["nees_pos_mean"] = float(np.mean(ns.nees_pos))
    out.update(trajectory_metrics(err, est, truth_at=truth_at))
    gnss_t = None if log.gnss is None else log.gnss.t
    out.update(outage_summary(outage_errors(err, find_outages(gnss_t, log.t_span))))
    if result.landmark_map is not None and log.landmarks_truth is not None \
            and len(result.landmark_map):
        out.update(map_metrics(result.landmark_map, log.landmarks_truth))
    out.update(bias_metrics(est, log.imu_errors_truth, truth_at, idx))
    for name, tr in result.extra_trajectories.items():
        try:
            e2 = error_metrics(nav_errors(tr, log.truth))
        except SlamnavError:
            continue
        for k in ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "att_rmse_deg", "yaw_rmse_deg"):
            out[f"{name}/{k}"] = e2[k]
    out.update(diagnostics_metrics(result))
    out = drop_lacking(out, lacks)
    for name in result.extra_trajectories:
        out = drop_lacking(out, lacks, prefix=f"{name}/")
    return {k: _clean(v) for k, v in out.items()}


def _clean(v):
    """JSON-safe scalars: numpy -> python; non-finite floats stay floats (json writes NaN)."""
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    return v
