"""The KITTI evaluation protocol of gtsam's ``IMUKittiExampleGPS``, on the files of the gtsam
wheel read through ``slamnav/io/readers/kitti.py`` (``scripts/kitti_gtsam.py``, docs/graph.md).

Fix selection (file row ``i``, row 0 being a garbage start sample):

- ``example``: exactly the information the example uses -- the fixes with ``i % skip == 0``
  (sigma sqrt(0.07) m per axis) and fix 1 with sigma 1 m (the example's start-up position
  prior); held out: every other fix from row 1 on (422 for skip 10);
- ``offset1``: the fixes with ``i % skip == 1`` (an older selection, docs/graph.md).

Score: 3D RMS of the estimate (interpolated at the fix times) against the held-out fixes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .. import geo
from ..config import SlamnavConfig
from ..frames import R_body_from_axes
from ..io.readers.kitti import read_kitti_gnss, read_kitti_imu
from ..types import FlightLog, FlightMeta, GnssFixes, ImuNoiseSpec, ImuSamples, VehicleSpec

START_SIGMA_M = 1.0  #: the example's start-up position prior at fix 1 (precision 1)
SELECTIONS = ("example", "offset1")
#: the example's start-up bias prior (sigma_init_b), separate from the metadata's random walk
EXAMPLE_PRIOR_BIAS_SIGMA = {"prior_accel_bias_sigma": 0.1, "prior_gyro_bias_sigma": 5.0e-5}
#: the car's configuration (docs/graph.md, "The car's non-holonomic constraint"): the constraint
#: with a 1-sigma that covers what this log's IMU shows of it -- the unconstrained batch, at the
#: given fixes only (within 1 s of one, where its velocity and attitude are best known), has
#: 0.39 m/s RMS lateral and 0.14 m/s vertical velocity in the IMU's axes, so 0.1 m/s (a car
#: with its IMU on the rear axle) contradicts the data and 0.5 m/s does not
CAR_GRAPH = {"nhc": True, "nhc_sigma_mps": 0.5}


@dataclasses.dataclass(frozen=True)
class KittiCase:
    log: FlightLog
    t_held: np.ndarray  #: held-out fix times (s after the log's reference)
    lla_held: np.ndarray  #: held-out fixes (rad, rad, m)
    rows_held: np.ndarray  #: their row indices in the GPS file
    t_ref_file: float  #: the files' time of the log's t = 0


def used_rows(n_rows: int, skip: int, selection: str) -> np.ndarray:
    """Boolean mask over the GPS file rows of the fixes given to the estimator (row 0 never)."""
    i = np.arange(n_rows)
    if selection == "example":
        m = (i % skip == 0) | (i == 1)
    elif selection == "offset1":
        m = i % skip == 1
    else:
        raise ValueError(f"selection must be one of {SELECTIONS}, got {selection!r}")
    m[0] = False
    return m


def imu_noise(n_gps_steps: int, imu_period_s: float) -> ImuNoiseSpec:
    """White noise and bias random walk from ``KittiEquivBiasedImu_metadata.txt`` as the shipped
    example uses them. Its bias between-factor over GPS step ``s`` (1 s) has the sigma
    ``sqrt(N_s) * bias_sigma`` with ``N_s`` the CUMULATIVE IMU sample count (the counter is not
    reset per step in the wheel's copy), i.e. a random walk whose density grows along the run. We
    take the constant density that accumulates the same total bias variance over the run:
    ``sqrt(rate * (n + 1) / 2) * bias_sigma`` (an ImuNoiseSpec random walk reaches its
    bias_sigma in one hour, hence the factor 60)."""
    k = math.sqrt((n_gps_steps + 1) / (2.0 * imu_period_s))
    rw_a, rw_g = 1.67e-4 * k, 2.91e-6 * k
    return ImuNoiseSpec(gyro_arw=1.75e-4, accel_vrw=0.01, gyro_bias_sigma=rw_g * 60.0,
                        accel_bias_sigma=rw_a * 60.0, bias_corr_time_s=math.inf)


#: the IMU period the example's metadata states (its noise densities are per sample of it), s
EXAMPLE_IMU_PERIOD_S = 0.0100395199348279


def load_case(imu_path: str | Path, gps_path: str | Path, skip: int = 10,
              selection: str = "example") -> KittiCase:
    """The example's case: the log starts at GPS row 1 (row 0 is garbage), with the IMU samples
    from the one stamped there (the reader's stamps); the used fixes as :func:`used_rows`. The
    log is a car's (``[vehicle] kind = "car"``, the OXTS unit in the car's axes, as the KITTI
    manifest of :mod:`slamnav.eval.real_data` says): the graph adds the non-holonomic
    constraint only when its configuration asks for it (:data:`CAR_GRAPH`)."""
    imu, gps = read_kitti_imu(imu_path), read_kitti_gnss(gps_path)
    t_imu_file = imu.t0_s + imu.t
    t_gps_file = gps.t0_s + gps.t
    t_ref = float(t_gps_file[1])
    k0 = int(np.searchsorted(t_imu_file, t_ref - 1e-9))
    R = R_body_from_axes(imu.axes)
    samples = ImuSamples(t_imu_file[k0:] - t_ref, imu.gyro[k0:] @ R.T, imu.accel[k0:] @ R.T)
    t_gps = t_gps_file - t_ref
    used = used_rows(len(gps), skip, selection)
    held = ~used
    held[0] = False
    rows = np.flatnonzero(used)
    sig = np.where(rows == 1, START_SIGMA_M, gps.pos_sigma_n[used, 0])
    fixes = GnssFixes(t=t_gps[used], lla=gps.lla[used], pos_sigma_n=np.repeat(sig[:, None], 3, 1))
    meta = FlightMeta(name="kitti-gtsam", imu_noise=imu_noise(len(gps) - 1, EXAMPLE_IMU_PERIOD_S),
                      R_body_imu=R, time_system="sim", extra=VehicleSpec("car").to_extra())
    return KittiCase(FlightLog(meta=meta, imu=samples, gnss=fixes), t_gps[held], gps.lla[held],
                     np.flatnonzero(held), t_ref)


def held_out_rms(t, lla, t_held, lla_held) -> tuple[float, int]:
    """3D RMS (m) of a trajectory (t, lla) interpolated at the held-out fixes inside its span."""
    m = (t_held >= t[0]) & (t_held <= t[-1])
    est = np.stack([np.interp(t_held[m], t, lla[:, i]) for i in range(3)], -1)
    e = geo.lla_diff_to_ned(est, lla_held[m])
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), int(m.sum())


def example_config(base: SlamnavConfig | None = None, overrides: dict | None = None,
                   car: bool = True) -> SlamnavConfig:
    """``base`` (the defaults) with the example's start-up bias prior (sigma_init_b: accel
    0.1 m/s^2, gyro 5e-5 rad/s), the car's configuration :data:`CAR_GRAPH` when ``car`` and the
    ``[graph]`` ``overrides``."""
    cfg = base or SlamnavConfig()
    g = {**EXAMPLE_PRIOR_BIAS_SIGMA, **(CAR_GRAPH if car else {}), **(overrides or {})}
    return dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, **g))
