"""The causal cap on active landmarks of the online solvers, checked against a brute-force
recount of the rule on random observation streams, for causality, and in isam2 itself."""

import dataclasses

import numpy as np
import pytest

from graph_simkit import simulate
from slamnav.config import default_config
from slamnav.graph.estimator import make_estimator
from slamnav.graph.landmark_admission import admission_masks


def _stream(rng, n_sets=2, n=600, n_lm=60, t_end=60.0):
    """Random sightings: each landmark visible over a random span, seen at random times."""
    times, ids = [], []
    for _ in range(n_sets):
        j = rng.integers(0, n_lm, n)
        t0 = rng.uniform(0, t_end, n_lm)
        span = rng.uniform(1.0, 20.0, n_lm)
        t = np.round(t0[j] + rng.uniform(0, 1, n) * span[j], 1)  # ties across sets/ids
        o = np.argsort(t, kind="stable")
        times.append(t[o])
        ids.append(j[o])
    return times, ids


def _brute(times, ids, cand, cap, window):
    """The rule restated: visit in (t, set, index) order; a landmark is active if it has a kept
    sighting in [t - window, t]; a sighting of an inactive one is kept only under the cap."""
    ev = sorted((float(t), s, i) for s in range(len(times)) for i in np.flatnonzero(cand[s])
                for t in [times[s][i]])
    kept = [np.zeros(len(t), bool) for t in times]
    last: dict[int, float] = {}
    for t, s, i in ev:
        j = int(ids[s][i])
        active = {k for k, tt in last.items() if tt >= t - window}
        if j in active or len(active) < cap:
            kept[s][i] = True
            last[j] = t
    return kept


@pytest.mark.parametrize("seed,cap,window", [(0, 5, 3.0), (1, 12, 5.0), (2, 1, 2.0), (3, 40, 5.0)])
def test_matches_the_rule_and_never_exceeds_the_cap(seed, cap, window):
    rng = np.random.default_rng(seed)
    times, ids = _stream(rng)
    cand = [rng.uniform(size=len(t)) < 0.9 for t in times]
    got = admission_masks(times, ids, cand, cap, window)
    want = _brute(times, ids, cand, cap, window)
    for g, w, c in zip(got, want, cand):
        np.testing.assert_array_equal(g, w)
        assert not (g & ~c).any()  # only candidates are kept
    # at every kept sighting, at most ``cap`` landmarks have kept sightings in the window
    t_all = np.concatenate([t[g] for t, g in zip(times, got)])
    id_all = np.concatenate([i[g] for i, g in zip(ids, got)])
    for t in t_all:
        m = (t_all >= t - window) & (t_all <= t)
        assert np.unique(id_all[m]).size <= cap
    if cap < 40:
        assert sum(int((c & ~g).sum()) for g, c in zip(got, cand)) > 0  # the cap bites


def test_no_cap_keeps_every_candidate_and_the_rule_is_causal():
    rng = np.random.default_rng(7)
    times, ids = _stream(rng)
    cand = [np.ones(len(t), bool) for t in times]
    for g, c in zip(admission_masks(times, ids, cand, 0, 5.0), cand):
        np.testing.assert_array_equal(g, c)
    full = admission_masks(times, ids, cand, 6, 4.0)
    t_cut = 30.0
    cut = admission_masks([t[t <= t_cut] for t in times], [i[t <= t_cut] for t, i in zip(times, ids)],
                          [c[t <= t_cut] for t, c in zip(times, cand)], 6, 4.0)
    for f, c, t in zip(full, cut, times):
        np.testing.assert_array_equal(f[t <= t_cut], c)


def test_isam2_tracks_at_most_the_cap():
    log = simulate(duration=20.0, rate=100.0, gnss_rate=5.0, landmarks="range_bearing",
                   rng=np.random.default_rng(2))
    c = default_config()
    small = dataclasses.replace(c, graph=dataclasses.replace(c.graph, landmark_online_max_active=3))
    r = make_estimator("isam2").run(log, small, None)
    cnt = r.diagnostics.counters
    assert cnt["landmark_obs_over_online_cap"] > 0
    r_all = make_estimator("isam2").run(log, dataclasses.replace(
        c, graph=dataclasses.replace(c.graph, landmark_online_max_active=0)), None)
    assert r_all.diagnostics.counters["landmark_obs_over_online_cap"] == 0
    assert cnt["landmark_factors"] < r_all.diagnostics.counters["landmark_factors"]
    assert 0 < cnt["landmarks"] <= r_all.diagnostics.counters["landmarks"]


def test_fixed_lag_skips_new_landmarks_the_window_cannot_fix():
    """One pixel sighting leaves a landmark's depth free (gtsam: indeterminant); one range-
    bearing sighting or two pixel sightings fix it. A skipped landmark's later factors are
    dropped by the window test."""
    import gtsam

    from slamnav.graph.stepper import fixable_landmarks, inside_window
    from slamnav.graph.keys import L, X

    noise2, noise3 = gtsam.noiseModel.Isotropic.Sigma(2, 1.0), gtsam.noiseModel.Isotropic.Sigma(3, 1.0)
    cal = gtsam.Cal3_S2(500.0, 500.0, 0.0, 320.0, 240.0)

    def pix(k, j):
        return gtsam.GenericProjectionFactorCal3_S2(np.array([320.0, 240.0]), noise2, X(k), L(j), cal)

    def rb(k, j):
        return gtsam.BearingRangeFactor3D(X(k), L(j), gtsam.Unit3(np.array([1.0, 0, 0])), 10.0, noise3)

    new_l = {L(1): np.zeros(3), L(2): np.zeros(3), L(3): np.zeros(3)}
    lf = [pix(5, 1), rb(5, 2), pix(4, 3), pix(5, 3)]
    stamps: dict[int, float] = {}
    keep, fs, n_bad = fixable_landmarks(new_l, lf, stamps)
    assert n_bad == 1 and set(keep) == {L(2), L(3)}
    assert [tuple(f.keys()) for f in fs] == [tuple(f.keys()) for f in lf[1:]]
    cfg = default_config().graph
    kf_t = np.arange(10.0)
    assert not inside_window(pix(9, 1), stamps, kf_t, 9, cfg)
    assert inside_window(pix(9, 2), stamps, kf_t, 9, cfg)
