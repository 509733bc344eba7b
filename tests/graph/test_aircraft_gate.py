"""The batch's gate on the aircraft-sensor factors (slamnav/graph/aircraft_gate.py): injected
baro, magnetometer and airspeed faults in a GNSS denial are rejected and counted, and the
errors stay at the clean level; without the gate they do not."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from slamnav.config import SlamnavConfig
from slamnav.eval.denial import denial_maxima
from slamnav.graph.estimator import make_estimator
from slamnav.types import AirspeedSamples, BaroSamples, MagSamples

from aircraft_kit import DENIAL, short_denial as _log

BARO_STEP = (80.0, 82.0)  #: +50 m
MAG_SPIKE = (95.0, 96.0)  #: the field turned 60 deg about the body z axis
AIR_STEP = (105.0, 107.0)  #: +8 m/s


def _inside(t, span):
    return (t >= span[0]) & (t < span[1])


def _faulty(log):
    b, m, a = log.baro, log.mag, log.airspeed
    h = np.array(b.height_m) + 50.0 * _inside(b.t, BARO_STEP)
    f = np.array(m.field_b)
    s = _inside(m.t, MAG_SPIKE)
    f[s] = Rotation.from_euler("z", 60.0, degrees=True).apply(f[s])
    tas = np.array(a.tas_mps) + 8.0 * _inside(a.t, AIR_STEP)
    return log.replace(baro=BaroSamples(b.t, h, b.sigma_m), mag=MagSamples(m.t, f, m.sigma),
                       airspeed=AirspeedSamples(a.t, tas, a.sigma_mps))


@lru_cache(maxsize=None)
def _run(faulty: bool, gate: bool):
    log = _faulty(_log()) if faulty else _log()
    cfg = SlamnavConfig()
    if not gate:
        cfg = dataclasses.replace(cfg, aircraft=dataclasses.replace(cfg.aircraft, gate_probability=0.0))
    res = make_estimator("batch").run(log.without_truth(), cfg)
    return res.diagnostics.counters, denial_maxima(res.trajectory, _log().truth, *DENIAL)


def test_injected_faults_are_rejected_and_counted():
    c, _ = _run(True, True)
    log = _log()
    n_mag = int(_inside(log.mag.t, MAG_SPIKE).sum())
    n_air = int(_inside(log.airspeed.t, AIR_STEP).sum())
    n_baro = 2.0 / 0.25  # the baro factors sit at the keyframes (4 Hz in the denial)
    assert c["mag_rejected"] >= 0.9 * n_mag and c["airspeed_rejected"] >= 0.9 * n_air, c
    assert c["baro_rejected"] >= n_baro - 1, c
    clean, _ = _run(False, True)
    for s, n in (("baro", n_baro), ("mag", n_mag), ("airspeed", n_air)):
        # only the faults (and a few of their neighbours) are taken out
        assert c[f"{s}_rejected"] - clean[f"{s}_rejected"] <= 1.5 * n + 2, (s, c, clean)
        assert c[f"{s}_used"] + c[f"{s}_rejected"] == c[f"{s}_samples"]


def test_errors_stay_at_the_clean_level():
    _, clean = _run(False, True)
    _, gated = _run(True, True)
    _, open_ = _run(True, False)
    assert gated.vertical_m <= clean.vertical_m + 0.2, (gated, clean)
    assert gated.yaw_deg <= clean.yaw_deg + 0.1, (gated, clean)
    assert gated.horizontal_m <= 1.1 * clean.horizontal_m + 1.0, (gated, clean)
    # the same faults without the gate: the test can fail
    assert (open_.vertical_m > clean.vertical_m + 1.0 or open_.yaw_deg > clean.yaw_deg + 0.5
            or open_.horizontal_m > 2.0 * clean.horizontal_m), (open_, clean)
