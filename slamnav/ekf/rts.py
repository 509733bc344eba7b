"""Rauch-Tung-Striebel backward pass over the stored forward epochs of the closed-loop filter.

The forward filter resets its error state to zero after every feedback, so at epoch i the
posterior error mean relative to the corrected nominal state ``X_i^+`` is 0 and the prior
relative to ``X_i^-`` is 0 too; the correction applied there is ``dx_i`` (``X^+ = X^- - dx``,
so an error relative to ``X^-`` is the error relative to ``X^+`` plus ``dx_i``). With
``C_i = P_i^+ Phi_{i+1}^T (P_{i+1}^-)^-1``::

    e_s(i)   = C_i (e_s(i+1) + dx_{i+1})              # smoothed error relative to X_i^+
    P_s(i)   = P_i^+ + C_i (P_s(i+1) - P_{i+1}^-) C_i^T

``e_minus_s(i+1) = e_s(i+1) + dx_{i+1}`` is the smoothed error at the *end* of the forward
segment (i, i+1] (relative to ``X_{i+1}^-``): inside the segment the error is interpolated
linearly in time between ``e_s(i)`` and it.
"""

from __future__ import annotations

import numpy as np


def rts_backward(P_plus, P_minus, Phi, dx, restart=None):
    """Returns ``(e_s (E, n), e_minus_s (E, n), P_s (E, n, n))`` (see the module docstring);
    ``e_minus_s[0]`` equals ``e_s[0] + dx[0]``. ``restart`` (E,) bool: epochs at which the
    forward pass re-initialised part of its state (a heading reset from the GNSS course: a jump
    far outside the linearisation); the backward pass does not cross them, so the epochs
    before keep the forward solution."""
    E, n, _ = P_plus.shape
    e_s = np.zeros((E, n))
    e_m = np.zeros((E, n))
    P_s = np.empty_like(P_plus)
    P_s[-1] = P_plus[-1]
    e_m[-1] = dx[-1]
    for i in range(E - 2, -1, -1):
        if restart is not None and restart[i + 1]:
            P_s[i] = P_plus[i]
            continue
        Pm = 0.5 * (P_minus[i + 1] + P_minus[i + 1].T)
        # C = P+ Phi^T Pm^-1  <=>  Pm C^T = Phi P+
        try:
            C = np.linalg.solve(Pm, Phi[i + 1] @ P_plus[i]).T
        except np.linalg.LinAlgError:
            C = (np.linalg.pinv(Pm) @ (Phi[i + 1] @ P_plus[i])).T
        e_m[i + 1] = e_s[i + 1] + dx[i + 1]
        e_s[i] = C @ e_m[i + 1]
        Ps = P_plus[i] + C @ (P_s[i + 1] - Pm) @ C.T
        P_s[i] = 0.5 * (Ps + Ps.T)
    e_m[0] = e_s[0] + dx[0]
    return e_s, e_m, P_s
