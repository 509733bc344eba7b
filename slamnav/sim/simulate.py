"""Scenario -> FlightLog (:func:`simulate`) and the output folder (:func:`write_simulation`).

Randomness: one ``numpy.random.Generator`` seeded with ``seed`` is the root; it spawns one child
stream per sensor (IMU, GNSS, landmark field, each landmark sensor), so switching a sensor option
does not change the noise of the others. Same seed -> identical log.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import ConfigError
from ..frames import dcm_to_quat
from ..io.atomic import atomic_path
from ..io.native import write_flightlog
from ..io.run_files import write_json
from ..io.trajectory_csv import write_trajectory_csv
from ..progress import NULL_PROGRESS
from ..types import FlightLog, FlightMeta, ImuSamples, Trajectory
from ..units import DPH_TO_RPS, MG_TO_MPS2
from . import imu_errors
from .dynamics import fly, start_lla
from .gnss import simulate_gnss
from .imu_synth import ideal_imu
from .aircraft import simulate_aircraft_sensors
from .landmarks import make_field, observe
from .scenario import Scenario
from .scenario_io import load_scenario, scenario_path
from .truth import TruthModel
from .validate import validate_scenario
from .wind import make_wind

log = logging.getLogger(__name__)
CHUNK = 100_000


def simulate(scenario: Scenario, *, seed: int = 0, duration_s: float | None = None,
             progress=NULL_PROGRESS) -> FlightLog:
    """Simulate the flight of ``scenario``; ``duration_s`` cuts it short (it may not be longer
    than the scenario's planned flight)."""
    plan = validate_scenario(scenario)
    t_end = plan.duration_s
    if duration_s is not None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ConfigError(f"must be > 0, got {duration_s}", key="duration")
        if duration_s > t_end + 1e-9:
            raise ConfigError(f"{duration_s} s is longer than the scenario's flight "
                              f"({t_end:.1f} s)", key="duration")
        t_end = float(duration_s)
    root = np.random.default_rng(seed)
    rng_imu, rng_gnss, rng_field, rng_sensors = root.spawn(4)
    rng_aircraft = root.spawn(4)  # baro, mag, airspeed, wind: after the four above, unchanged
    imu = scenario.imu
    dt = 1.0 / imu.rate_hz
    n = int(math.floor(t_end * imu.rate_hz + 1e-9)) + 1
    t = np.arange(n) * dt
    with progress.task("flight path", total=2, unit="step") as task:
        knots = fly(scenario, plan)
        task.advance(1)
        lla0 = start_lla(scenario)
        wind = (make_wind(scenario.wind, t_end + 1.0, scenario.start.speed_mps, rng_aircraft[3])
                if scenario.wind is not None else None)
        truth_model = TruthModel(knots, lla0, t, wind)
        task.advance(1)
    mag = imu_errors.magnitudes(imu)
    drawn = imu_errors.draw(mag, rng_imu)
    inrun_g = imu_errors.bias_process(n, dt, mag.gyro_bias_instability_dph * DPH_TO_RPS,
                                      mag.bias_corr_time_s, imu.bias_model, rng_imu)
    inrun_a = imu_errors.bias_process(n, dt, mag.accel_bias_instability_mg * MG_TO_MPS2,
                                      mag.bias_corr_time_s, imu.bias_model, rng_imu)
    noise_g = imu_errors.white_noise(n, dt, mag.gyro_arw_deg_per_sqrt_h * math.pi / 180 / 60,
                                     rng_imu)
    noise_a = imu_errors.white_noise(n, dt, mag.accel_vrw_mps_per_sqrt_h / 60, rng_imu)
    jitter = rng_imu.standard_normal(n) * imu.jitter_s
    bias_g = drawn.b_g + inrun_g
    bias_a = drawn.b_a + inrun_a
    del inrun_g, inrun_a
    gyro = np.empty((n, 3))
    accel = np.empty((n, 3))
    v_n = np.empty((n, 3))
    q_nb = np.empty((n, 4))
    with progress.task("IMU", total=n, unit="sample") as task:
        for i0 in range(0, n, CHUNK):
            sl = slice(i0, min(n, i0 + CHUNK))
            st = truth_model.state(t[sl], on_grid=sl)
            v_n[sl] = st.v_n
            q_nb[sl] = dcm_to_quat(st.R_nb)
            if imu.jitter_s > 0:
                tj = np.clip(t[sl] + jitter[sl], 0.0, truth_model.t_max)
                st = truth_model.state(tj)
            w, f = ideal_imu(st)
            g, a = imu_errors.apply(w, f, drawn, bias_g[sl], bias_a[sl], noise_g[sl], noise_a[sl])
            gyro[sl], accel[sl] = imu_errors.limit(g, a, mag, saturation=imu.saturation,
                                                   quantization=imu.quantization)
            task.advance(sl.stop - sl.start)
    del noise_g, noise_a
    truth = Trajectory(t=t, lla=truth_model.lla_grid, vel_n=v_n, q_nb=q_nb, gyro_bias=bias_g,
                       accel_bias=bias_a, label="truth")
    samples = ImuSamples(t, gyro, accel)
    del gyro, accel, v_n, q_nb
    gnss = None
    if scenario.gnss.enabled:
        with progress.task("GNSS", total=1, unit="stream") as task:
            gnss = simulate_gnss(scenario.gnss, truth_model, t_end, rng_gnss)
            task.advance(1)
    lm_truth = None
    obs = []
    lms = scenario.landmarks
    if lms.count > 0:
        from .. import geo
        with progress.task("landmarks", total=len(lms.sensor), unit="sensor") as task:
            track = geo.lla_to_ned(truth_model.lla_grid[:: max(1, int(imu.rate_hz))], lla0)
            lm_truth = make_field(lms, scenario.terrain, lla0, track, rng_field)
            for cfg, r in zip(lms.sensor, rng_sensors.spawn(len(lms.sensor))):
                obs.append(observe(cfg, lm_truth, truth_model, t_end, lla0, r))
                task.advance(1)
    sensors, sensor_truth = simulate_aircraft_sensors(scenario, truth_model, t_end,
                                                      rng_aircraft[:3])
    noise = imu_errors.belief(imu, mag)
    meta = FlightMeta(
        name=scenario.name, imu_noise=noise, lever_arm_b=np.asarray(scenario.gnss.lever_arm_m),
        time_system="sim", time_ref_s=0.0,
        provenance=f"slamnav {__version__} simulator (scenario {scenario.name!r}, seed {seed})",
        scenario=scenario.toml_text, seed=int(seed),
        extra={"imu_grade": imu.grade, "duration_s": repr(t_end),
               "planned_duration_s": repr(plan.duration_s),
               **_date_extra(scenario)})
    log.info("simulated %s: %d IMU samples, %d GNSS fixes, %d landmark observations", scenario.name,
             n, 0 if gnss is None else len(gnss), sum(len(o) for o in obs))
    return FlightLog(meta=meta, imu=samples, gnss=gnss, landmarks=tuple(obs), truth=truth,
                     landmarks_truth=lm_truth,
                     imu_errors_truth={**imu_errors.truth_dict(imu, mag, drawn), **sensor_truth},
                     **sensors)


def _date_extra(sc: Scenario) -> dict:
    """The flight's date for the estimators' WMM declination, when it carries a magnetometer."""
    if sc.mag is None:
        return {}
    from .aircraft_specs import resolve
    return {"mag_date_year": repr(resolve(sc.mag, sc.source).date_year)}


def write_simulation(log_: FlightLog, out_dir) -> dict[str, Path]:
    """Write ``flight.h5``, ``truth.csv``, ``landmarks_truth.csv`` (when the log has landmarks)
    and ``imu_errors_truth.json`` into ``out_dir`` (created), each atomically."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"flight": write_flightlog(log_, out / "flight.h5")}
    if log_.truth is not None:
        paths["truth"] = write_trajectory_csv(log_.truth, out / "truth.csv", log_.meta.time_ref_s)
    if log_.landmarks_truth is not None:
        p = out / "landmarks_truth.csv"
        lm = log_.landmarks_truth
        with atomic_path(p) as tmp:
            with open(tmp, "w", encoding="ascii", newline="\n") as fh:
                fh.write("id,lat_deg,lon_deg,h_m\n")
                for i, (la, lo, h) in zip(lm.landmark_id, lm.lla):
                    fh.write(f"{int(i)},{math.degrees(la):.12f},{math.degrees(lo):.12f},{h:.4f}\n")
        paths["landmarks_truth"] = p
    if log_.imu_errors_truth is not None:
        p = out / "imu_errors_truth.json"
        write_json(p, dict(log_.imu_errors_truth))
        paths["imu_errors_truth"] = p
    return paths


def simulate_scenario(scenario: str, seed: int, out_dir: Path, progress, *,
                      duration_s: float | None = None):
    """Simulate a shipped scenario into ``out_dir``; returns (log, path of the native log)."""
    sc = load_scenario(scenario_path(scenario))
    log = simulate(sc, seed=seed, duration_s=duration_s, progress=progress)
    paths = write_simulation(log, out_dir)
    vals = list(paths.values()) if isinstance(paths, dict) else list(paths)
    flight = next((Path(p) for p in vals if Path(p).suffix == ".h5"), Path(out_dir) / "flight.h5")
    return log, flight
