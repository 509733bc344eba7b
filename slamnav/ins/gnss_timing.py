"""GNSS time-tag consistency (pure numpy): a fix's time tag against its own motion.

Between consecutive fixes ``j-1, j`` with Doppler velocities, the displacement along the mean
velocity ``v`` says how much time really passed: ``dt_motion = (dp . v) / |v|^2``. The
difference to the tag interval, ``tau_j = (t_j - t_{j-1}) - dt_motion``, is 0 for consistent
tags (a data gap included: the displacement grows with it) and the size of the jump where the
receiver's clock jumped. It is trusted only where ``|v| tau`` stands out of the fixes' position
sigmas (``SIGMAS`` of the along-track noise, plus ``|dv| dt / 4`` for the path the mean
velocity misses in a manoeuvre) and the speed is at least ``MIN_SPEED_MPS``; a position
spike (multipath) is told apart by its cross-track part and by a neighbouring interval undoing
it. The time that really passed, ``dt - tau``, must be a possible interval: not negative (the
displacement against the velocity) and not beyond ``MAX_INTERVAL_S`` (where the mean velocity no
longer gives the path) -- the first and last step of a burst of offset fixes (a 25 m along-track
offset at 0.7 m/s reads as a 37 s "jump") fail it, a clock jump of the tags does not. A
constant latency leaves every ``tau_j`` at 0 (position and velocity are both late): that needs
the inertial prediction (``graph.estimate_gnss_latency``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geo import lla_diff_to_ned
from ..types import GnssFixes

MIN_JUMP_S = 0.1
MIN_SPEED_MPS = 0.5
SIGMAS = 5.0
MAX_INTERVAL_S = 2.0  #: longer intervals: the mean Doppler velocity no longer gives the path


@dataclass(frozen=True, eq=False)
class TimeTagJumps:
    t: np.ndarray  #: tag of the fix after each jump
    jump_s: np.ndarray  #: apparent jump (s; > 0: tags ahead of the motion)


def time_tag_jumps(g: GnssFixes | None) -> TimeTagJumps:
    """Apparent time-tag jumps between consecutive fixes (see the module doc)."""
    if g is None or len(g) < 2:
        return TimeTagJumps(np.zeros(0), np.zeros(0))
    dt = np.diff(g.t)
    v = 0.5 * (g.vel_n[1:] + g.vel_n[:-1])  # NaN where a fix has no velocity
    speed2 = np.sum(v * v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u2 = v * v / speed2[:, None]  # squared direction cosines of the track
        sig_v = np.sqrt(np.sum(u2 * (g.vel_sigma_n[1:] ** 2 + g.vel_sigma_n[:-1] ** 2), axis=1) / 4.0)
        dp = lla_diff_to_ned(g.lla[1:], g.lla[:-1])
        dt_m = np.clip(dt - (dt - np.sum(dp * v, axis=1) / speed2), 0.0, dt)
        # the mean of the end velocities misses the path when the velocity changes unevenly
        # inside the interval (a walker's steps and turns): up to |dv| dt / 4
        # over the time that really passed (the motion's, not the tags')
        sig_m = np.linalg.norm(g.vel_n[1:] - g.vel_n[:-1], axis=1) * dt_m / 4.0
    return interval_jumps(g, v * dt[:, None], v, np.sqrt((sig_v * dt_m) ** 2 + sig_m ** 2))


def interval_jumps(g: GnssFixes, path_n: np.ndarray, v_n: np.ndarray,
                   sig_path_m: np.ndarray) -> TimeTagJumps:
    """The jumps of the tags of ``g`` against a predicted path: ``path_n[j]`` the displacement
    (m, NED) over the tagged interval from fix ``j`` to ``j+1``, ``v_n[j]`` the velocity at its
    end (the along-track direction and speed), ``sig_path_m[j]`` the path's 1-sigma along the
    track. A jump ``tau`` shortens the true interval: the fixes' displacement falls ``v tau``
    short of the path. NaN in the path or velocity: no test on that interval."""
    dt = np.diff(g.t)
    dp = lla_diff_to_ned(g.lla[1:], g.lla[:-1])
    speed2 = np.sum(v_n * v_n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = path_n - dp  # the path the fixes miss: v tau along the track for a jump
        tau = np.sum(r * v_n, axis=1) / speed2
        speed = np.sqrt(speed2)
        u2 = v_n * v_n / speed2[:, None]
        sig_p = np.sqrt(np.sum(u2 * (g.pos_sigma_n[1:] ** 2 + g.pos_sigma_n[:-1] ** 2), axis=1))
        sig_tau = np.sqrt(sig_p ** 2 + sig_path_m ** 2) / speed
        dt_true = dt - tau  # the time the motion says passed
        ok = (speed >= MIN_SPEED_MPS) & (dt <= MAX_INTERVAL_S) & np.isfinite(tau) & np.isfinite(sig_tau)
        ok &= (dt_true > -SIGMAS * sig_tau) & (dt_true <= MAX_INTERVAL_S)
        jump = ok & (np.abs(tau) >= MIN_JUMP_S) & (np.abs(tau) > SIGMAS * sig_tau)
        # a position spike is not a clock jump: it also moves the fix across the track, and
        # the neighbouring interval undoes it (tau_j + tau_j+-1 ~ 0); a jump leaves them clean
        cross = np.linalg.norm(r - tau[:, None] * v_n, axis=1)
        jump &= cross <= np.maximum(0.5 * speed * np.abs(tau), SIGMAS * sig_p)
        # (the interval out of a spike undoes it even where its own tau is no possible interval)
        tau0 = np.where(np.isfinite(tau) & (speed >= MIN_SPEED_MPS) & (dt <= MAX_INTERVAL_S), tau, 0.0)
        for other in (np.r_[tau0[1:], 0.0], np.r_[0.0, tau0[:-1]]):  # next and previous interval
            jump &= np.abs(tau + other) > 0.5 * np.abs(tau)
    return TimeTagJumps(t=np.asarray(g.t[1:][jump]), jump_s=tau[jump])


def time_tag_warning(j: TimeTagJumps) -> str | None:
    """One line for run.json, or None."""
    if j.t.size == 0:
        return None
    i = int(np.argmax(np.abs(j.jump_s)))
    return (f"GNSS time tags: {j.t.size} apparent jumps >= {MIN_JUMP_S:g} s (fix-to-fix displacement "
            f"against the Doppler velocity), largest {j.jump_s[i]:+.3f} s at t={j.t[i]:.3f} s")
