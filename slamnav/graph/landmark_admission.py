"""Causal cap on the landmarks an online solver (isam2, fixed-lag) tracks at a time.

Each landmark observed across many keyframes couples them all: in an incremental Bayes tree the
landmarks in view form one dense separator, so an update costs ~(3 x active landmarks)^3. On
``survey_grid`` (~270 landmarks active at once: legs re-observe the previous leg's field) one
iSAM2 update took ~2 s. Online solvers therefore track at most ``max_active`` landmarks: a
landmark is *active* while it was observed within the last ``window_s`` seconds; an observation
of a landmark that is not active is admitted only while fewer than ``max_active`` are. The rule
looks only at observation times and ids up to the current time (causal, deterministic). Batch
smoothing uses every landmark. Pure numpy (no gtsam).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np


def admission_masks(times: list[np.ndarray], ids: list[np.ndarray], candidate: list[np.ndarray],
                    max_active: int, window_s: float) -> list[np.ndarray]:
    """Per observation set (sensor), the observations kept by the cap.

    ``times``/``ids``: observation times (s) and landmark ids of each set (ids are shared across
    sets: the same id is the same landmark); ``candidate``: observations eligible at all
    (identified, thinned). Observations are visited in time order over all sets (ties: set
    order, then index). ``max_active`` <= 0 keeps every candidate.
    """
    out = [np.asarray(c, bool).copy() for c in candidate]
    if max_active <= 0:
        return out
    set_idx = np.concatenate([np.full(int(c.sum()), s, int) for s, c in enumerate(out)]) \
        if out else np.zeros(0, int)
    if set_idx.size == 0:
        return out
    obs_idx = np.concatenate([np.flatnonzero(c) for c in out])
    t_all = np.concatenate([np.asarray(t, float)[c] for t, c in zip(times, out)])
    id_all = np.concatenate([np.asarray(i)[c] for i, c in zip(ids, out)])
    order = np.lexsort((obs_idx, set_idx, t_all))
    active: OrderedDict[int, float] = OrderedDict()  # landmark -> latest kept time, oldest first
    for n in order:
        t, j = float(t_all[n]), int(id_all[n])
        horizon = t - window_s
        while active and next(iter(active.values())) < horizon:
            active.popitem(last=False)
        if j not in active and len(active) >= max_active:
            out[set_idx[n]][obs_idx[n]] = False
            continue
        active[j] = t
        active.move_to_end(j)
    return out
