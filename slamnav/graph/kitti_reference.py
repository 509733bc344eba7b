"""gtsam's own ``IMUKittiExampleGPS`` (the copy shipped in the wheel) as the reference of the KITTI
check (``scripts/kitti_gtsam.py``, ``slamnav/eval/kitti_example.py``, docs/graph.md), and where
the wheel keeps the KITTI files it reads."""

from __future__ import annotations

import contextlib
import os
import sys
import time
import types
from pathlib import Path

import gtsam
import numpy as np


def example_data_files() -> tuple[Path, Path]:
    """(IMU, GPS) text files of the KITTI example shipped in the gtsam wheel."""
    return (Path(gtsam.findExampleDataFile("KittiEquivBiasedImu.txt")),
            Path(gtsam.findExampleDataFile("KittiGps_converted.txt")))


@contextlib.contextmanager
def _quiet_fd1():
    """Silence stdout at the file-descriptor level (the example prints from C++ too, and it
    is a reference run, not the product: nothing of it is for the user)."""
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


