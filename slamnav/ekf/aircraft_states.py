"""Optional state blocks of the aircraft sensors, appended to the filter's layout
(:func:`slamnav.ekf.states.build_layout`) only when the sensor is fused:

==========  ====  ====================  =========================================
block       size  parameter (``par``)   model
==========  ====  ====================  =========================================
baro_bias   1     ``par[18]``, m        random walk (``aircraft.baro_bias_rw_*``)
wind        2     ``par[19:21]``, m/s   random walk (``aircraft.wind_rw_*``), N, E
==========  ====  ====================  =========================================

Like the instrument states, each is the error of its parameter (true minus estimate), fed back
into ``par`` after every update; they drive no navigation error (no column in F). Without them
the layout is the paper's (25 states by default).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..config.aircraft import AircraftConfig
from .states import StateLayout

#: block -> (first parameter index, size)
AIRCRAFT_BLOCKS = {"baro_bias": (18, 1), "wind": (19, 2)}


def with_aircraft_blocks(layout: StateLayout, names, cfg: AircraftConfig) -> StateLayout:
    """``layout`` with the blocks ``names`` (of :data:`AIRCRAFT_BLOCKS`) after its estimated
    states (before the Schmidt consider states)."""
    names = [nm for nm in AIRCRAFT_BLOCKS if nm in set(names)]
    if not names:
        return layout
    model = {"baro_bias": (cfg.baro_bias_sigma0_m, cfg.baro_bias_rw_m_per_sqrt_s),
             "wind": (cfg.wind_sigma0_mps, cfg.wind_rw_mps_per_sqrt_s)}
    blocks, idx, qc, sig = list(layout.blocks), list(layout.par_index), [], []
    for nm in names:
        i0, s = AIRCRAFT_BLOCKS[nm]
        blocks.append((nm, s))
        idx.extend(range(i0, i0 + s))
        qc += [model[nm][1] ** 2] * s
        sig += [model[nm][0]] * s
    k = len(qc)
    return dataclasses.replace(
        layout, blocks=tuple(blocks), par_index=np.array(idx, dtype=np.int64),
        decay=np.concatenate([layout.decay, np.zeros(k)]),
        qc=np.concatenate([layout.qc, qc]), sigma0=np.concatenate([layout.sigma0, sig]))


def par_slot(layout: StateLayout, name: str) -> tuple[slice, slice]:
    """(state slice, ``par`` slice) of an aircraft block."""
    i0, s = AIRCRAFT_BLOCKS[name]
    return layout.slice(name), slice(i0, i0 + s)
