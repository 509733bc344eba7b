"""The post-run time-tag check: the fixes' apparent latency against a trajectory, and its steps."""

import re
from pathlib import Path

import numpy as np
import pytest

from slamnav.eval.time_tags import apparent_latency, latency_steps, residual_step_warning
from slamnav.sim import loads_scenario, simulate
from slamnav.sim.nav_faults import random_spikes, shift_gnss_time

REPO = Path(__file__).resolve().parents[2]


def _flight(latency_s=0.0, duration_s=90.0):
    txt = (REPO / "datasets" / "paper_uav.toml").read_text()
    txt = txt.replace("[gnss]\n", f"[gnss]\nlatency_s = {latency_s}\n", 1)
    return simulate(loads_scenario(txt), seed=3, duration_s=duration_s)


def test_apparent_latency_against_truth_is_the_simulated_latency():
    """Fixes 0.3 s late (the simulator's output delay) against the true trajectory: the median
    apparent latency is 0.3 s, and the spread matches the sigma the fixes claim."""
    log = _flight(0.3)
    t, tau, sig = apparent_latency(log.truth, log.gnss, log.meta.lever_arm_b)
    assert t.size > 100
    assert np.median(tau) == pytest.approx(0.3, abs=0.01)
    assert np.std(tau - 0.3) == pytest.approx(np.median(sig), rel=0.25)


def _series(rng, n=600, rate=5.0, sigma=0.04, step_at=None, step=0.0):
    t = np.arange(n) / rate
    tau = rng.normal(0.0, sigma, n) + np.where(t >= (step_at if step_at is not None else np.inf), step, 0.0)
    return t, tau, np.full(n, sigma)


@pytest.mark.parametrize("step", [0.1, -0.15, 0.4])
def test_a_step_is_found_where_it_is(step):
    t, tau, sig = _series(np.random.default_rng(1), step_at=61.3, step=step)
    j = latency_steps(t, tau, sig)
    assert j.t.size == 1 and abs(j.t[0] - 61.4) <= 1.5  # medians over 5 s: located to ~1 s
    assert j.jump_s[0] == pytest.approx(step, abs=0.03)


def test_noise_and_spikes_make_no_step():
    rng = np.random.default_rng(2)
    for _ in range(5):
        assert latency_steps(*_series(rng)).t.size == 0
    t, tau, sig = _series(rng)
    tau[rng.choice(t.size, 30, replace=False)] += rng.choice([-1, 1], 30) * 20.0  # 25 m at 1.2 m/s
    tau[300:305] += 20.0  # a burst
    assert latency_steps(t, tau, sig).t.size == 0


def test_a_clock_jump_on_metre_level_fixes_is_flagged_against_the_truth():
    """+0.2 s from t = 41.3 s on fixes of 1.5 m at 40 m/s: within one interval the jump (8 m) is
    inside the noise, so the fix-to-fix check misses it; the apparent latency steps by 0.2 s."""
    from slamnav.ins.gnss_timing import time_tag_jumps
    log = _flight()
    g = shift_gnss_time(log.gnss, 41.3, 0.2)
    assert time_tag_jumps(g).t.size == 0
    w = residual_step_warning(log.truth, g, log.meta.lever_arm_b)
    assert w is not None and "+0.2" in w
    assert abs(float(re.search(r"near t=([0-9.]+) s", w).group(1)) - 41.4) <= 1.5
    assert residual_step_warning(log.truth, log.gnss, log.meta.lever_arm_b) is None
    spiky, _ = random_spikes(log.gnss, np.random.default_rng(0), 10, 25.0, np.arange(20, 400))
    assert residual_step_warning(log.truth, spiky, log.meta.lever_arm_b) is None


def test_the_run_warns_of_a_clock_jump_the_fixes_alone_do_not_show(tmp_path):
    """The whole pipeline, ekf: the jump is in run.json's warnings."""
    import json

    from slamnav.config import default_config
    from slamnav.pipeline import run_log_to_dir
    log = _flight()
    jumped = log.replace(gnss=shift_gnss_time(log.gnss, 41.3, 0.2))
    run_log_to_dir(jumped, "ekf", tmp_path / "jump", default_config())
    run_log_to_dir(log, "ekf", tmp_path / "clean", default_config())
    warn = json.loads((tmp_path / "jump" / "run.json").read_text())["warnings"]
    assert any("apparent latency against the estimate steps" in w for w in warn), warn
    clean = json.loads((tmp_path / "clean" / "run.json").read_text())["warnings"]
    assert not any("GNSS time tags" in w for w in clean), clean


def test_window_medians_are_numpys_medians_bit_for_bit():
    """The vectorised windows (odd and even counts, NaN, ties, chunked) against np.median."""
    from slamnav.eval import time_tags
    rng = np.random.default_rng(7)
    x = np.round(rng.normal(size=500), 2)  # ties
    x[[17, 301]] = np.nan
    start = rng.integers(0, 450, 300)
    count = rng.integers(1, 50, 300)
    want = np.array([np.median(x[s:s + c]) for s, c in zip(start, count)])
    got = time_tags.window_medians(x, start, count)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(got).any() and (count % 2 == 0).any()


def test_window_medians_in_chunks(monkeypatch):
    from slamnav.eval import time_tags
    monkeypatch.setattr(time_tags, "_CHUNK", 64)  # a few rows per sort
    rng = np.random.default_rng(8)
    x = rng.normal(size=200)
    start, count = rng.integers(0, 150, 120), rng.integers(1, 40, 120)
    want = np.array([np.median(x[s:s + c]) for s, c in zip(start, count)])
    assert np.array_equal(time_tags.window_medians(x, start, count), want)


@pytest.fixture(scope="module")
def walk_ekf():
    """The real walk log (RTK 1 cm fixes at 4 Hz, a walker's 0.5 m/s velocity swings between
    fixes) and its clean ekf trajectory."""
    from slamnav.config import default_config
    from slamnav.estimator import get_estimator
    from slamnav.io.manifest import load_manifest
    from slamnav.resources import walk_manifest
    lg = load_manifest(walk_manifest())
    return lg, get_estimator("ekf").run(lg, default_config()).trajectory


@pytest.mark.parametrize("t_jump, tau", [(48.999, 0.2), (50.499, 0.2), (75.499, 0.2), (75.499, -0.2)])
def test_a_walkers_clock_jump_the_doppler_check_misses_shows_against_the_estimated_path(
        walk_ekf, t_jump, tau):
    """Where the walker's velocity swings inside the jump's interval, the mean of the two Doppler
    velocities misses the path by as much as the jump; the estimate's velocity follows it."""
    from slamnav.eval.time_tags import estimated_path_jumps
    from slamnav.ins.gnss_timing import time_tag_jumps
    lg, tr = walk_ekf
    g = shift_gnss_time(lg.gnss, t_jump, tau)
    assert time_tag_jumps(g).t.size == 0
    j = estimated_path_jumps(tr, g, lg.meta.lever_arm_b)
    first_late = g.t[np.searchsorted(lg.gnss.t, t_jump)]
    assert j.t.size == 1 and j.t[0] == pytest.approx(first_late)
    assert j.jump_s[0] == pytest.approx(tau, abs=0.05)


def test_a_constant_latency_or_spikes_are_no_jump_against_the_estimated_path(walk_ekf):
    """All fixes 0.2 s late (a latency, not a jump: the fixes lag the path by L dv where the
    velocity changes) and 25 m spikes: no jump."""
    from slamnav.eval.time_tags import estimated_path_jumps
    lg, tr = walk_ekf
    for g in (lg.gnss, shift_gnss_time(lg.gnss, lg.gnss.t[0], 0.2), shift_gnss_time(lg.gnss, lg.gnss.t[0], -0.2),
              random_spikes(lg.gnss, np.random.default_rng(4), 10, 25.0, np.arange(60, 420))[0]):
        assert estimated_path_jumps(tr, g, lg.meta.lever_arm_b).t.size == 0


def test_the_walk_run_warns_of_a_clock_jump_while_walking(tmp_path):
    """The pipeline, ekf re-run on the jumped fixes (it follows them within a second, and its
    velocity is off while it does, so later intervals are flagged too): run.json names the
    onset, the first late fix."""
    import json

    from slamnav.config import default_config
    from slamnav.io.manifest import load_manifest
    from slamnav.pipeline import run_log_to_dir
    from slamnav.resources import walk_manifest
    lg = load_manifest(walk_manifest())
    g = shift_gnss_time(lg.gnss, 50.499, 0.2)
    run_log_to_dir(lg.replace(gnss=g), "ekf", tmp_path / "jump", default_config())
    warn = json.loads((tmp_path / "jump" / "run.json").read_text())["warnings"]
    hits = [w for w in warn if "against the estimated motion between fixes" in w]
    assert hits, warn
    first = re.search(r"the first ([-+0-9.]+) s at t=([0-9.]+) s", hits[0])
    assert float(first.group(1)) == pytest.approx(0.2, abs=0.05)
    assert float(first.group(2)) == pytest.approx(50.499 + 0.2)  # the first late fix's tag
