"""The batch's gate on the aircraft-sensor factors, every rejection counted.

As for the GNSS fixes (:mod:`.batch_outliers`), each sample is tested at the solution: its
residual, normalised by its sigma, against the chi-square quantile of
``aircraft.gate_probability`` (1 dof for a baro height or a heading, 2 for airspeed + sideslip).
The failing samples are taken out of their factor (a window factor is rebuilt from the samples
left, :meth:`~.air_window.AirWindow.subset`) and the graph is solved again; every sample is
tested again at the new solution (good samples next to a fault, pulled at first, come back).

Why at the solution and not at the initial values: in a GNSS denial the initial values are the
air data themselves (:mod:`.air_initial`: the baro height, the compass heading), so a faulty
sample agrees with them. At the solution the IMU (a 50 m baro step in 0.25 s is 1 600 m/s^2;
a 60 deg heading spike is 60 deg of gyro nobody measured) and the neighbouring samples outvote
it. The residual at the solution is smaller than the innovation would be (the solution also
fits the sample), so the test is conservative.
"""

from __future__ import annotations

import numpy as np

from ..chi2 import chi2_ppf

SENSORS = ("baro", "mag", "airspeed")


def sample_d2(rec, values) -> np.ndarray:
    """The squared normalised residual of each sample of ``rec`` at ``values``."""
    if rec.window is None:
        return np.array([(float(rec.factor.unwhitenedError(values)[0]) / rec.sigma) ** 2])
    r = rec.window.residuals_at(values) / rec.window.sigma
    return (r ** 2).sum(axis=1)


def rejected(records, values, prob: float) -> dict[int, np.ndarray]:
    """``{record index: mask of the rejected samples}`` for the records with any rejected
    (``prob`` 0: none)."""
    if prob <= 0.0:
        return {}
    out = {}
    for i, rec in enumerate(records):
        dof = 1 if rec.window is None else rec.window.sigma.shape[1]
        bad = sample_d2(rec, values) > chi2_ppf(prob, dof)
        if bad.any():
            out[i] = bad
    return out


def replacements(records, rejected_masks: dict) -> dict[int, object]:
    """``{id(original factor): replacement factor or None (dropped)}``."""
    out = {}
    for i, bad in rejected_masks.items():
        rec = records[i]
        keep = ~bad
        out[id(rec.factor)] = (rec.window.subset(keep).factor()
                               if rec.window is not None and keep.any() else None)
    return out


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def counts(records, rejected_masks: dict) -> dict[str, int]:
    """``<sensor>_used`` / ``<sensor>_rejected`` (samples) of the sensors with factors."""
    out = {}
    for s in SENSORS:
        idx = [i for i, r in enumerate(records) if r.sensor == s]
        if not idx:
            continue
        n = sum(records[i].samples for i in idx)
        bad = sum(int(rejected_masks[i].sum()) for i in idx if i in rejected_masks)
        out[f"{s}_used"], out[f"{s}_rejected"] = n - bad, bad
    return out
