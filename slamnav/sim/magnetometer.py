"""Simulated 3-axis magnetometer (body FRD, gauss).

``field_b = (I + S) R_nb^T B_n(p, date) + h + n``: the Earth's field ``B_n`` (NED) from the World
Magnetic Model (:mod:`pygeomag`) at the true position and the flight's date, rotated into the
body, with the residual soft iron ``S`` (each element ``N(0, soft_iron)``), hard iron ``h``
(each axis ``N(0, hard_iron_gauss)``) and white noise ``N(0, noise_gauss)`` per axis. The WMM is
evaluated every ``FIELD_STEP_S`` along the track and interpolated linearly (the field changes
by well under a milligauss over that distance).
"""

from __future__ import annotations

import numpy as np

from ..geomag import wmm_field_n
from ..types import MagSamples
from .aircraft_specs import MagParams
from .truth import TruthModel

FIELD_STEP_S = 10.0


def field_along(truth: TruthModel, t: np.ndarray, date_year: float) -> np.ndarray:
    """(n, 3) WMM field (gauss, NED) at the true positions at ``t``."""
    tk = np.arange(t[0], t[-1] + FIELD_STEP_S, FIELD_STEP_S)
    tk = np.clip(tk, t[0], t[-1])
    lla = truth.position(tk)
    bk = np.array([wmm_field_n(p[0], p[1], p[2], date_year) for p in lla])
    return np.column_stack([np.interp(t, tk, bk[:, i]) for i in range(3)])


def simulate_mag(par: MagParams, truth: TruthModel, t_end: float,
                 rng: np.random.Generator) -> tuple[MagSamples, dict]:
    t = np.arange(0.0, t_end + 1e-9, 1.0 / par.rate_hz)
    n = t.size
    B_n = field_along(truth, t, par.date_year)
    R_nb = truth.state(t).R_nb
    S = rng.standard_normal((3, 3)) * par.soft_iron
    h_b = rng.standard_normal(3) * par.hard_iron_gauss
    noise = rng.standard_normal((n, 3)) * par.noise_gauss
    m_b = np.einsum("ij,nkj,nk->ni", np.eye(3) + S, R_nb, B_n) + h_b + noise
    truth_d = {"model": "field_b = (I + S) R_nb^T B_n + hard_iron + noise (gauss, FRD)",
               "hard_iron_gauss": h_b.tolist(), "soft_iron": S.tolist(),
               "date_year": par.date_year, "field_n_start_gauss": B_n[0].tolist()}
    return MagSamples(t, m_b, np.full((n, 3), par.noise_gauss)), truth_d
