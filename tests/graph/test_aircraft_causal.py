"""The window factors of the aircraft sensors (slamnav/graph/air_window.py) stack samples up to
1.25 s after their anchor keyframe; they enter the online solvers at the keyframe of their
last sample, so iSAM2's trajectory up to a time still depends only on the data up to it:
truncating the log (IMU, baro, magnetometer, airspeed) inside the GNSS denial leaves the
output before the truncation unchanged."""

import numpy as np

from slamnav.config import SlamnavConfig
from slamnav.graph.estimator import make_estimator
from slamnav.types import AirspeedSamples, BaroSamples, MagSamples

from aircraft_kit import short_denial

T_CUT = 100.0  #: inside the denial (60-120 s)


def _cut(log, t_cut):
    b, m, a = log.baro, log.mag, log.airspeed
    kb, km, ka = b.t <= t_cut, m.t <= t_cut, a.t <= t_cut
    return log.replace(imu=log.imu.slice(log.imu.t[0], t_cut), truth=None,
                       baro=BaroSamples(b.t[kb], b.height_m[kb], b.sigma_m[kb]),
                       mag=MagSamples(m.t[km], m.field_b[km], m.sigma[km]),
                       airspeed=AirspeedSamples(a.t[ka], a.tas_mps[ka], a.sigma_mps[ka]))


def test_isam2_with_aircraft_sensors_ignores_later_data():
    full = short_denial().without_truth()
    rf = make_estimator("isam2").run(full, SlamnavConfig())
    rc = make_estimator("isam2").run(_cut(full, T_CUT), SlamnavConfig())
    assert rc.diagnostics.counters["mag_samples"] < rf.diagnostics.counters["mag_samples"]
    kf_c = rc.diagnostics.series["update_latency"].t
    t_end = float(kf_c[-2])  # the cut log's last keyframe interval ends at its last sample
    a, b = (tr.select(tr.t <= t_end + 1e-9) for tr in (rf.trajectory, rc.trajectory))
    assert a.t.size == b.t.size and a.t[-1] > 95.0
    np.testing.assert_allclose(a.lla[:, :2], b.lla[:, :2], rtol=0, atol=1e-11)  # rad: 60 µm
    np.testing.assert_allclose(a.lla[:, 2], b.lla[:, 2], rtol=0, atol=1e-5)
    np.testing.assert_allclose(a.vel_n, b.vel_n, rtol=0, atol=1e-5)
    np.testing.assert_allclose(np.abs(np.sum(a.q_nb * b.q_nb, axis=1)), 1.0, rtol=0, atol=1e-10)
