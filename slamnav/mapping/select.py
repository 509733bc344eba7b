"""Choice of landmark observations for the graph (pure numpy)."""

from __future__ import annotations

import numpy as np


def thin_by_interval(t: np.ndarray, landmark_id: np.ndarray, min_interval_s: float) -> np.ndarray:
    """Mask keeping, per landmark id, observations at least ``min_interval_s`` apart (the first
    sighting always kept; each next one the first at least ``min_interval_s`` after the last
    kept). ``min_interval_s <= 0`` keeps everything. Vectorised over the landmarks: each
    sighting's successor is found by a search in its landmark's sorted times, then all chains
    are followed from the first sightings at once."""
    t = np.asarray(t, float)
    ids = np.asarray(landmark_id)
    keep = np.ones(t.size, bool)
    if min_interval_s <= 0 or t.size == 0:
        return keep
    order = np.lexsort((t, ids))
    ts, gs = t[order], ids[order]
    start = np.flatnonzero(np.r_[True, gs[1:] != gs[:-1]])
    end = np.r_[start[1:], t.size]
    nxt = _successors(ts, start, end, min_interval_s - 1e-9)
    kept = np.zeros(t.size, bool)
    cur = start
    while cur.size:
        kept[cur] = True
        cur = nxt[cur]
        cur = cur[cur >= 0]
    keep[order] = kept
    return keep


def _successors(ts: np.ndarray, start: np.ndarray, end: np.ndarray, gap: float) -> np.ndarray:
    """For each sorted time, the index of the first one of its group (``start[g]:end[g]``) with
    ``ts[j] - ts[i] >= gap`` (the difference, as the sequential rule computes it), or -1."""
    cand = np.empty(ts.size, np.intp)
    last = np.empty(ts.size, np.intp)  # one past each element's group
    for s, e in zip(start.tolist(), end.tolist()):
        cand[s:e] = s + np.searchsorted(ts[s:e], ts[s:e] + gap, "left")
        last[s:e] = e
    i = np.arange(ts.size)
    first = np.repeat(start, end - start)
    while True:  # ``ts + gap`` rounds: move to the exact boundary of the difference rule
        down = (cand > first) & (cand - 1 > i)
        down[down] = ts[cand[down] - 1] - ts[i[down]] >= gap
        up = cand < last
        up[up] = ts[cand[up]] - ts[i[up]] < gap
        if not (down.any() or up.any()):
            break
        cand = cand - down + up
    return np.where(cand < last, cand, -1)
    order = np.lexsort((t, ids))
    last_id, last_t = None, -np.inf
    for i in order:
        if ids[i] != last_id:
            last_id, last_t = ids[i], t[i]
            continue
        if t[i] - last_t < min_interval_s - 1e-9:
            keep[i] = False
        else:
            last_t = t[i]
    return keep
