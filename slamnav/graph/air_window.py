"""Window factors of the high-rate aircraft sensors (magnetometer 25 Hz, pitot 20 Hz): every
sample is used, at a bounded cost.

One ``gtsam.CustomFactor`` per sensor and *window* (``aircraft.graph_window_s``, 1 s: the
keyframes from an anchor keyframe ``a`` to the next anchor) stacks all samples of the window.
The attitude and velocity at a sample time ``t_i`` are predicted from the anchor's state with the
IMU increments from ``t_a`` to ``t_i`` (zero-order hold of the IMU samples, as the graph's
preintegration):

    R_i = R_a dR_i,    v_i = v_a + g_n0 dt_i + R_a dv_i

so the Python callback count is one per window and linearisation, whatever the sensor rate
(measured in docs/aircraft.md), and the errors and Jacobians of the samples are vectorised
(:mod:`.aircraft_errors`). With the right perturbation of the anchor's pose
``R_a Exp(omega)``: ``dR_i/domega`` enters as ``J_rot,i dR_i^T`` and ``dv_i/domega = -R_a [dv_i x]``.
Left out of the prediction, with their size over a 1.25 s window: the IMU biases (the
industrial MEMS preset's 10 deg/h and 1 mg: 6e-5 rad and 12 mm/s; consumer MEMS, 180 deg/h and
10 mg: 1e-3 rad and 0.12 m/s), the Earth rate (9e-5 rad) and the Coriolis term (6 mm/s at
25 m/s), all well below the sensors' sigmas (1 deg = 0.017 rad, 0.5 m/s).

Noise: each sample's sigma ``s_i`` is split into a part common to the samples of the window (the
residual iron and declination error, the pitot scale and lag, gust sideslip: slow against 1 s)
and a white part: ``Cov_ij = (1 - f^2) s_i^2 delta_ij + f^2 s_i s_j`` per row kind, with
``f = aircraft.graph_correlated_fraction``. A window then carries at most the information of one
sample of sigma ``f s`` however high the rate: the high rate averages the white noise and lets
the gate (:mod:`.aircraft_gate`) drop single bad samples, it does not shrink the common error.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from .aircraft_errors import air_errors, heading_errors



def _rotvec_to_dcm(rv: np.ndarray) -> np.ndarray:
    """scipy's ``Rotation.from_rotvec(rv).as_matrix()``, scipy.spatial imported at the first
    call: its import costs 0.3-1 s of CPU per process, and a graph run without aircraft sensors
    (which imports this module all the same) never calls it (docs/performance.md)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_rotvec(rv).as_matrix()

@dataclass(frozen=True)
class ImuTrack:
    """The attitude and velocity increments of the whole flight, cumulated over the graph's IMU
    pieces: ``R_cum[j]`` (body at ``t[j]`` in the body at ``t[0]``) and ``V_cum[j]`` (the
    integral of ``R f dt``, same frame), at the piece starts ``t`` (and the flight's end)."""

    t: np.ndarray
    R_cum: np.ndarray
    V_cum: np.ndarray
    gyro: np.ndarray  #: per piece: the held gyro (rad/s) and specific force (m/s^2)
    accel: np.ndarray

    @classmethod
    def from_segments(cls, seg, gyro, accel) -> "ImuTrack":
        w, f = gyro[seg.sample], accel[seg.sample]
        dR = _rotvec_to_dcm(w * seg.dt[:, None])
        P = seg.dt.size
        R_cum, V_cum = np.empty((P + 1, 3, 3)), np.zeros((P + 1, 3))
        R_cum[0] = np.eye(3)
        for j in range(P):
            R_cum[j + 1] = R_cum[j] @ dR[j]
        V_cum[1:] = np.cumsum(np.einsum("nij,nj->ni", R_cum[:-1], f) * seg.dt[:, None], axis=0)
        return cls(np.r_[seg.t0, seg.t0[-1] + seg.dt[-1]], R_cum, V_cum, w, f)

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(R_cum, V_cum)`` at times ``t`` inside the track (within a piece: its held input)."""
        t = np.asarray(t, float)
        j = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        h = t - self.t[j]
        R0 = self.R_cum[j]
        R = R0 @ _rotvec_to_dcm(self.gyro[j] * h[:, None])
        return R, self.V_cum[j] + np.einsum("nij,nj->ni", R0, self.accel[j]) * h[:, None]

    def increments(self, t_a: float, t):
        """``(dR (n, 3, 3), dv (n, 3), dt (n,))`` from ``t_a`` to each of ``t``, in the body at
        ``t_a``."""
        Ra, Va = self.at(np.array([t_a]))
        R, V = self.at(t)
        RaT = Ra[0].T
        return RaT @ R, (V - Va[0]) @ RaT.T, np.asarray(t, float) - t_a


def window_cov(sigmas: np.ndarray, fraction: float) -> np.ndarray:
    """The covariance of the samples of one row kind in a window (module doc)."""
    s = np.asarray(sigmas, float)
    return (1.0 - fraction ** 2) * np.diag(s ** 2) + fraction ** 2 * np.outer(s, s)


@dataclass(frozen=True)
class AirWindow:
    """The samples of one sensor in one window and what their factor needs."""

    kind: str  #: "mag" (rows: heading) or "airspeed" (rows: airspeed[, sideslip])
    keys: tuple  #: mag: (X(a),); airspeed: (X(a), V(a), W(a))
    samples: np.ndarray  #: (n,) indices into the sensor's stream
    dR: np.ndarray  #: (n, 3, 3), (n, 3), (n,): IMU increments from the anchor (ImuTrack)
    dv: np.ndarray
    dt: np.ndarray
    z: np.ndarray  #: (n, 3) field m_b, or (n,) true airspeed
    sigma: np.ndarray  #: (n, rows) per-sample sigma of each row kind
    R_n0n: np.ndarray
    g_n0: np.ndarray
    declination: float = 0.0
    fraction: float = 0.0

    def subset(self, keep: np.ndarray) -> "AirWindow":
        k = np.asarray(keep, bool)
        return AirWindow(self.kind, self.keys, self.samples[k], self.dR[k], self.dv[k], self.dt[k],
                         self.z[k], self.sigma[k], self.R_n0n, self.g_n0, self.declination,
                         self.fraction)

    def errors(self, R_a, v_a=None, wind=None):
        """``(e (n, rows), J_omega (n, rows, 3), J_v, J_w)`` at the anchor's state (J_v, J_w:
        None for the heading)."""
        R = R_a @ self.dR
        if self.kind == "mag":
            e, J_rot = heading_errors(R, self.R_n0n, self.z, self.declination)
            return e[:, None], (J_rot[:, None, :] @ np.transpose(self.dR, (0, 2, 1))), None, None
        rows = self.sigma.shape[1]
        v = v_a + np.outer(self.dt, self.g_n0) + self.dv @ R_a.T
        e, J_rot, J_vel, J_w = air_errors(R, v, wind, self.R_n0n, self.z)
        J_om = J_rot @ np.transpose(self.dR, (0, 2, 1)) - J_vel @ (R_a @ skew_rows(self.dv))
        return e[:, :rows], J_om[:, :rows], J_vel[:, :rows], J_w[:, :rows]

    def residuals_at(self, values: gtsam.Values) -> np.ndarray:
        """(n, rows) residuals at ``values``."""
        R_a = values.atPose3(self.keys[0]).rotation().matrix()
        if self.kind == "mag":
            return self.errors(R_a)[0]
        return self.errors(R_a, values.atVector(self.keys[1]), values.atVector(self.keys[2]))[0]

    def factor(self) -> gtsam.CustomFactor:
        rows = self.sigma.shape[1]
        cov = np.zeros((rows * self.dt.size,) * 2)
        n = self.dt.size
        for r in range(rows):
            cov[r * n:(r + 1) * n, r * n:(r + 1) * n] = window_cov(self.sigma[:, r], self.fraction)
        return gtsam.CustomFactor(gtsam.noiseModel.Gaussian.Covariance(cov),
                                  gtsam.KeyVector(list(self.keys)), _callback(self))


def skew_rows(a: np.ndarray) -> np.ndarray:
    """(n, 3, 3) cross-product matrices of the rows of ``a``."""
    S = np.zeros((a.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    return S - np.transpose(S, (0, 2, 1))


def _callback(w: AirWindow):
    """The factor's error function: rows ordered by kind, then sample."""
    mag = w.kind == "mag"

    def fn(this, values, H):
        keys = this.keys()
        R_a = values.atPose3(keys[0]).rotation().matrix()
        if mag:
            e, J_om, _, _ = w.errors(R_a)
        else:
            e, J_om, J_v, J_w = w.errors(R_a, values.atVector(keys[1]), values.atVector(keys[2]))
        if H is not None:
            Jp = np.zeros((e.size, 6))
            Jp[:, :3] = np.transpose(J_om, (1, 0, 2)).reshape(-1, 3)
            H[0] = Jp
            if not mag:
                H[1] = np.transpose(J_v, (1, 0, 2)).reshape(-1, 3)
                H[2] = np.transpose(J_w, (1, 0, 2)).reshape(-1, 2)
        return e.T.reshape(-1)
    return fn
