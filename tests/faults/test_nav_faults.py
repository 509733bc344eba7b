"""Navigation faults injected into the real walk log (consumer MEMS ~166 Hz, RTK 4 Hz), each
under seeded variants: GNSS spikes that claim 1 cm and a spiked burst. The error is the
horizontal antenna error against the log's own RTK-fixed epochs (the unspiked fixes), maximum
within +-5 s of each fault, compared with the clean run in the same windows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slamnav.config import default_config
from slamnav.estimator import get_estimator
from slamnav.io.manifest import load_manifest
from slamnav.resources import walk_manifest
from slamnav.sim import nav_faults as nf

REPO = Path(__file__).resolve().parents[2]


GRAPHS = ("batch", "isam2", "fixed-lag")
ALL = GRAPHS + ("ekf",)


def _walk_dir() -> Path:
    """The real walk log shipped with the package."""
    return walk_manifest().parent


@pytest.fixture(scope="module")
def walk():
    d = _walk_dir()
    assert (d / "flight.toml").is_file(), f"real walk log not found at {d}"
    return load_manifest(d / "flight.toml")


@pytest.fixture(scope="module")
def clean(walk):
    return {e: get_estimator(e).run(walk, default_config()) for e in ALL}


def _fault_candidates(g) -> np.ndarray:
    """RTK-fixed epochs with fixed epochs within +-5 s around them (a reference to score)."""
    q1 = np.flatnonzero(g.quality == 1)
    q1 = q1[(g.t[q1] > g.t[0] + 10) & (g.t[q1] < g.t[-1] - 10)]
    return q1[[np.all(g.quality[max(i - 20, 0):i + 21] == 1) for i in q1]]


def _window_max(tr, log, times) -> float:
    from slamnav.eval.align import interpolate_trajectory
    from slamnav.geo import lla_diff_to_ned
    g = log.gnss
    ref = np.flatnonzero(g.quality == 1)
    near = np.zeros(ref.size, bool)
    for tf in times:
        near |= np.abs(g.t[ref] - tf) <= 5.0
    est = interpolate_trajectory(tr, g.t[ref[near]])
    e = lla_diff_to_ned(est.lla, g.lla[ref[near]])  # the walk's lever arm is zero
    return float(np.hypot(e[:, 0], e[:, 1]).max())


def test_clean_walk_has_no_gnss_outliers_nor_warnings(clean):
    for e, r in clean.items():
        if e in GRAPHS:
            assert r.diagnostics.counters["gnss_outliers"] == 0, e
        assert r.diagnostics.counters["imu_saturated_samples"] == 0, e
        assert r.diagnostics.warnings == (), e


@pytest.mark.parametrize("magnitude_m", [25.0, 50.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_single_spikes_are_rejected_by_every_graph_estimator(walk, clean, seed, magnitude_m):
    rng = np.random.default_rng(seed)
    g, idx = nf.random_spikes(walk.gnss, rng, 6, magnitude_m, _fault_candidates(walk.gnss))
    bad = walk.replace(gnss=g)
    times = walk.gnss.t[idx]
    for e in GRAPHS:
        r = get_estimator(e).run(bad, default_config())
        c = r.diagnostics.counters
        assert c["gnss_outliers"] == idx.size, e
        w = r.diagnostics.series["gnss_kernel_weight"]
        assert np.all(w.values[np.isin(np.round(w.t, 3), np.round(times, 3))] == 0.0), e
        err, ref = _window_max(r.trajectory, walk, times), _window_max(clean[e].trajectory, walk, times)
        assert err <= 2.0 * ref, (e, err, ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_five_epoch_burst(walk, clean, seed):
    rng = np.random.default_rng(seed)
    i0 = int(rng.choice(_fault_candidates(walk.gnss)))
    az = rng.uniform(0, 2 * np.pi)
    bad = walk.replace(gnss=nf.spike_gnss(walk.gnss, np.arange(i0, i0 + 5),
                                          25.0 * np.array([np.cos(az), np.sin(az), 0.0])))
    times = walk.gnss.t[i0:i0 + 5]
    for e, bar in (("batch", 1.0), ("isam2", 2.0), ("fixed-lag", 2.0)):
        r = get_estimator(e).run(bad, default_config())
        assert r.diagnostics.counters["gnss_outliers"] == 5, e
        assert _window_max(r.trajectory, walk, times) <= bar, e


@pytest.mark.parametrize("seed", [0, 1])
def test_half_a_second_of_clipped_accelerometer(walk, clean, seed):
    """50 rows pinned at +-156.9 m/s^2 (16 g): a warning, and the horizontal error within +-5 s
    at most 5x the clean run's for ekf and batch."""
    rng = np.random.default_rng(seed)
    i0 = int(np.searchsorted(walk.imu.t, walk.gnss.t[rng.choice(_fault_candidates(walk.gnss))]))
    bad = walk.replace(imu=nf.clip_accel(walk.imu, i0, 50, 156.9))
    times = walk.imu.t[i0:i0 + 50]
    for e in ("ekf", "batch"):
        r = get_estimator(e).run(bad, default_config())
        assert r.diagnostics.counters["imu_saturated_samples"] == 50, e
        assert len(r.diagnostics.warnings) == 1 and "IMU saturation: 50 samples" in r.diagnostics.warnings[0]
        err, ref = _window_max(r.trajectory, walk, times), _window_max(clean[e].trajectory, walk, times)
        assert err <= 5.0 * ref, (e, err, ref)


@pytest.mark.parametrize("jump_s,seed", [(0.2, 0), (1.0, 1), (-0.5, 2)])
def test_gnss_time_tag_jump_is_a_warning_in_run_json(walk, tmp_path, jump_s, seed):
    import json
    import re

    from slamnav.pipeline import run_log_to_dir
    rng = np.random.default_rng(seed)
    t_jump = float(walk.gnss.t[rng.choice(_fault_candidates(walk.gnss))])
    bad = walk.replace(gnss=nf.shift_gnss_time(walk.gnss, t_jump, jump_s))
    for e in ("ekf", "batch"):
        run_log_to_dir(bad, e, tmp_path / e, default_config())
        run = json.loads((tmp_path / e / "run.json").read_text())
        assert run["counters"]["gnss_time_jumps"] == 1, e
        (w,) = [w for w in run["warnings"] if w.startswith("GNSS time tags")]
        m = re.search(r"largest ([+-][0-9.]+) s at t=([0-9.]+) s", w)
        # the size: the mean Doppler velocity of a walk (steps) misses ~20 % over 0.75 s
        assert float(m.group(1)) == pytest.approx(jump_s, abs=0.03 + 0.25 * abs(jump_s)), w
        assert abs(float(m.group(2)) - t_jump) <= abs(jump_s) + 0.5, w
