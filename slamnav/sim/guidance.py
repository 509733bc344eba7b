"""Terminal guidance: the modified method of required accelerations (docs/simulator.md, "Guidance").

The required acceleration is the minimum-effort (E-guidance / ZEM-ZEV) solution that brings the
point mass from ``(r, v)`` to ``(r_f, v_f)`` in the time to go ``t_go``::

    a_req = 6 [r_f - (r + v t_go)] / t_go^2 - 2 (v_f - v) / t_go

The modifications used here (documented in ``docs/simulator.md``):

1. ``a_req`` is the *kinematic* acceleration; the airframe produces the specific force
   ``f = a_req - g_n``, whose magnitude is clamped to ``max_load_g * g0`` (|a| limited to the
   load limit), so ``a = clamp(f) + g_n``;
2. the speed target ``V_f`` is the speed at the start of the terminal phase clipped into the
   allowed range (no thrust spent on a speed that is already acceptable);
3. below ``t_freeze`` the last command is held (``t_go -> 0`` makes the gains blow up);
4. the command is split into along-track (thrust/drag) and normal (lift and bank) parts, i.e.
   into rates of speed, heading and flight-path angle; the speed rate is limited so the speed
   stays inside the airframe's range (approached with a 2 s time constant), and the heading rate
   to what ``max_bank_deg`` allows.

All vectors are NED (m, m/s, m/s^2) in the local frame of the current position.
"""

from __future__ import annotations

import math

import numpy as np


def required_acceleration(r_rel_n, v_n, v_f_n, t_go: float) -> np.ndarray:
    """E-guidance acceleration (NED m/s^2); ``r_rel_n`` = target minus current position."""
    r_rel_n = np.asarray(r_rel_n, float)
    v_n = np.asarray(v_n, float)
    v_f_n = np.asarray(v_f_n, float)
    return 6.0 * (r_rel_n - v_n * t_go) / t_go**2 - 2.0 * (v_f_n - v_n) / t_go


def clamp_specific_force(a_n, g_n, f_max: float) -> np.ndarray:
    """Kinematic acceleration whose specific force ``a - g`` is limited to ``|f| <= f_max``."""
    a_n = np.asarray(a_n, float)
    f = a_n - g_n
    nf = float(np.linalg.norm(f))
    if nf > f_max:
        f = f * (f_max / nf)
    return f + g_n


def velocity_from_path(speed, heading, gamma) -> np.ndarray:
    """NED velocity of speed ``speed`` (m/s), heading and flight-path angle (rad, climb > 0)."""
    cg = np.cos(gamma)
    return np.stack([speed * cg * np.cos(heading), speed * cg * np.sin(heading),
                     -speed * np.sin(gamma)], axis=-1)


def path_rates(v_n, a_n) -> tuple[float, float, float]:
    """(dV/dt, dpsi/dt, dgamma/dt) of a NED acceleration ``a_n`` at velocity ``v_n``."""
    vn, ve, vd = v_n
    V = math.sqrt(vn * vn + ve * ve + vd * vd)
    vh2 = vn * vn + ve * ve
    vdot = float(np.dot(v_n, a_n)) / V
    psidot = (vn * a_n[1] - ve * a_n[0]) / vh2
    sg = -vd / V
    gamdot = -(a_n[2] + vdot * sg) / math.sqrt(vh2)
    return vdot, psidot, gamdot


SPEED_LIMIT_TAU_S = 2.0


def limit_path_rates(u, speed: float, gamma: float, v_min: float, v_max: float,
                     psi_dot_max: float) -> np.ndarray:
    """Limit (dV/dt, dpsi/dt, dgamma/dt): speed kept in ``[v_min, v_max]``, |dpsi/dt| at most
    ``psi_dot_max`` (the bank limit)."""
    vdot = min(max(u[0], (v_min - speed) / SPEED_LIMIT_TAU_S), (v_max - speed) / SPEED_LIMIT_TAU_S)
    psidot = min(max(u[1], -psi_dot_max), psi_dot_max)
    return np.array([vdot, psidot, u[2]])
