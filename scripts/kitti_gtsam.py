"""KITTI check of the graph backend on the gtsam wheel's real car data, scored in the same run
against gtsam's own ``IMUKittiExampleGPS`` (the copy shipped in the wheel, run with QR).

Fix selection (``--selection``; file row ``i``, row 0 being a garbage start sample):

- ``example`` (default): exactly the information the example uses -- the fixes with
  ``i % skip == 0`` (sigma sqrt(0.07) m per axis) and fix 1 with sigma 1 m (the example's
  start-up position prior); held out: every other fix from row 1 on (422 for skip 10);
- ``offset1``: the fixes with ``i % skip == 1`` (the selection of this script before
  2026-12-13); the example cannot be run on it (its schedule is fixed), it scored 0.842 m there
  with a copy of its loop (docs/graph.md).

Score: 3D RMS of the estimate (interpolated at the fix times) against the held-out fixes.

    .venv/bin/python scripts/kitti_gtsam.py [--estimator batch|isam2|fixed-lag] [--skip 10]
        [--selection example|offset1] [--no-reference] [--graph KEY=VALUE ...]

The two text files are parsed here (IMU FLU -> FRD; GPS X, Y, Z = local east, north, up about
the reader's default origin) so that the script needs nothing but numpy, gtsam and slamnav.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import os
import sys
import time
import tomllib
import types

import gtsam
import numpy as np

from slamnav import frames, geo
from slamnav.config import default_config
from slamnav.graph.estimator import make_estimator
from slamnav.progress import Progress
from slamnav.types import FlightLog, FlightMeta, GnssFixes, ImuNoiseSpec, ImuSamples

ORIGIN_DEG = (49.011, 8.424, 112.0)  # as slamnav.io.readers.kitti.DEFAULT_ORIGIN_LLA_DEG
SIGMA_M = math.sqrt(0.07)  # the example's GPS sigma (precision 1/0.07 per axis)
START_SIGMA_M = 1.0  # the example's start-up position prior at fix 1 (precision 1)
SELECTIONS = ("example", "offset1")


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


def imu_noise(n_gps_steps: int) -> ImuNoiseSpec:
    """White noise and bias random walk from ``KittiEquivBiasedImu_metadata.txt`` as the shipped
    example uses them. Its bias between-factor over GPS step ``s`` (1 s) has the sigma
    ``sqrt(N_s) * bias_sigma`` with ``N_s`` the CUMULATIVE IMU sample count (the counter is not
    reset per step in the wheel's copy), i.e. a random walk whose density grows along the run. We
    take the constant density that accumulates the same total bias variance over the run:
    ``sqrt(rate * (n + 1) / 2) * bias_sigma`` (an ImuNoiseSpec random walk reaches its
    bias_sigma in one hour, hence the factor 60)."""
    rate = 1.0 / 0.0100395199348279
    k = math.sqrt(rate * (n_gps_steps + 1) / 2.0)
    rw_a, rw_g = 1.67e-4 * k, 2.91e-6 * k
    return ImuNoiseSpec(gyro_arw=1.75e-4, accel_vrw=0.01, gyro_bias_sigma=rw_g * 60.0,
                        accel_bias_sigma=rw_a * 60.0, bias_corr_time_s=math.inf)


def load(skip: int = 10, selection: str = "example") -> KittiCase:
    imu = np.loadtxt(gtsam.findExampleDataFile("KittiEquivBiasedImu.txt"), skiprows=1)
    gps = np.loadtxt(gtsam.findExampleDataFile("KittiGps_converted.txt"), skiprows=1, delimiter=",")
    t_ref = gps[1, 0]
    imu = imu[imu[:, 0] >= t_ref - 1e-9]
    # a row's sample covers the interval that ENDS at its time stamp (dt column; the example
    # integrates it so): stamp it at the interval's start for slamnav's zero-order hold
    t_imu = np.r_[imu[0, 0], imu[:-1, 0]] - t_ref
    t_imu[0] = t_imu[1] - (imu[1, 0] - imu[0, 0]) if imu.shape[0] > 1 else t_imu[0]
    acc_b = frames.flu_to_frd(imu[:, 2:5])
    gyr_b = frames.flu_to_frd(imu[:, 5:8])
    o = np.array([math.radians(ORIGIN_DEG[0]), math.radians(ORIGIN_DEG[1]), ORIGIN_DEG[2]])
    lla = geo.enu_to_lla(gps[:, 1:4], o)
    t_gps = gps[:, 0] - t_ref
    used = used_rows(gps.shape[0], skip, selection)
    held = ~used
    held[0] = False
    rows = np.flatnonzero(used)
    sig = np.where(rows == 1, START_SIGMA_M, SIGMA_M)
    fixes = GnssFixes(t=t_gps[used], lla=lla[used], pos_sigma_n=np.repeat(sig[:, None], 3, axis=1))
    log = FlightLog(meta=FlightMeta(name="kitti-gtsam", imu_noise=imu_noise(gps.shape[0] - 1),
                                    time_system="sim"),
                    imu=ImuSamples(t_imu, gyr_b, acc_b), gnss=fixes)
    return KittiCase(log, t_gps[held], lla[held], np.flatnonzero(held), float(t_ref))


def held_out_rms(t, lla, t_held, lla_held) -> tuple[float, int]:
    """3D RMS (m) of a trajectory (t, lla) interpolated at the held-out fixes inside its span."""
    m = (t_held >= t[0]) & (t_held <= t[-1])
    est = np.stack([np.interp(t_held[m], t, lla[:, i]) for i in range(3)], -1)
    e = geo.lla_diff_to_ned(est, lla_held[m])
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), int(m.sum())


@contextlib.contextmanager
def _quiet_fd1():
    """Silence stdout at the file-descriptor level (the example prints from C++ too)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def run_reference(skip: int, rows_held: np.ndarray) -> tuple[float, float]:
    """gtsam's own IMUKittiExampleGPS (the wheel's copy: its ``optimize`` with the noise models
    of its ``main``), with its iSAM2 factorization switched from CHOLESKY (which raises on
    4.3.0) to QR. Returns (3D RMS of its states at the held-out rows, wall s)."""
    from gtsam.examples import IMUKittiExampleGPS as ex

    class _QrParams(gtsam.ISAM2Params):
        def setFactorization(self, _name):  # the only change to the example
            super().setFactorization("QR")

    noise = gtsam.noiseModel
    t0 = time.perf_counter()
    saved = ex.gtsam
    ex.gtsam = types.SimpleNamespace(**{k: getattr(gtsam, k) for k in dir(gtsam)
                                        if not k.startswith("__")})
    ex.gtsam.ISAM2Params = _QrParams
    try:
        with _quiet_fd1():
            calib, imu_m, gps_m = ex.loadKittiData()
            isam = ex.optimize(
                gps_m, imu_m,
                noise.Diagonal.Precisions(np.asarray([0, 0, 0, 1, 1, 1])),
                noise.Diagonal.Sigmas(np.ones(3) * 1000.0),
                noise.Diagonal.Sigmas(np.asarray([0.1] * 3 + [5.00e-05] * 3)),
                noise.Diagonal.Precisions(np.asarray([0, 0, 0] + [1.0 / 0.07] * 3)),
                calib, 1, skip)
    finally:
        ex.gtsam = saved
    wall = time.perf_counter() - t0
    res = isam.calculateEstimate()
    from gtsam.symbol_shorthand import X
    e = np.array([res.atPose3(X(int(i))).translation() - gps_m[int(i)].position for i in rows_held])
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), wall


def example_config(overrides: dict | None = None):
    """slamnav's default config with the example's start-up bias prior (sigma_init_b: accel
    0.1 m/s^2, gyro 5e-5 rad/s), separately from the bias random walk of the metadata."""
    cfg = default_config()
    g = dict(prior_accel_bias_sigma=0.1, prior_gyro_bias_sigma=5.0e-5)
    g.update(overrides or {})
    return dataclasses.replace(cfg, graph=dataclasses.replace(cfg.graph, **g))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--estimator", default="batch")
    ap.add_argument("--skip", type=int, default=10)
    ap.add_argument("--selection", default="example", choices=SELECTIONS)
    ap.add_argument("--no-reference", action="store_true", help="do not run gtsam's example")
    ap.add_argument("--graph", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override [graph] config fields (values parsed as TOML)")
    a = ap.parse_args()
    case = load(a.skip, a.selection)
    cfg = example_config(tomllib.loads("\n".join(a.graph)) if a.graph else None)
    t0 = time.perf_counter()
    r = make_estimator(a.estimator).run(case.log, cfg, Progress())
    wall = time.perf_counter() - t0
    for label, tr in [("main", r.trajectory)] + list(r.extra_trajectories.items()):
        rms, n = held_out_rms(tr.t, tr.lla, case.t_held, case.lla_held)
        print(f"{a.estimator}[{label}]: 3D RMS vs {n} held-out fixes = {rms:.3f} m")
    d = r.diagnostics
    print(f"wall {wall:.2f} s; factorization {d.values.get('factorization')}; fallbacks "
          f"{d.counters.get('solver_fallbacks')}; unobservable '{d.values.get('unobservable')}'; "
          f"keyframes {d.counters.get('keyframes')}, GNSS factors {d.counters.get('gnss_factors')}")
    if a.selection == "example" and not a.no_reference:
        ref, ref_wall = run_reference(a.skip, case.rows_held)
        print(f"gtsam IMUKittiExampleGPS (QR): 3D RMS vs {case.rows_held.size} held-out fixes = "
              f"{ref:.3f} m (wall {ref_wall:.2f} s)")


if __name__ == "__main__":
    main()
