"""``--publish URL``: the estimate sent as MAVLink ``GLOBAL_POSITION_INT`` (lat/lon degE7,
ellipsoidal height mm, NED velocity cm/s, heading cdeg) and ``ODOMETRY`` (position in metres
NED from the first published point, ``frame_id`` MAV_FRAME_LOCAL_NED; attitude ``q`` body FRD ->
NED (w, x, y, z); velocity in the body FRD frame, ``child_frame_id`` MAV_FRAME_BODY_FRD), with
``time_usec`` the estimate's time on the stream's clock. ``GLOBAL_POSITION_INT``'s
``time_boot_ms`` is that time in ms (mod 2^32)."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from .. import geo
from ..frames import quat_to_dcm, quat_to_euler
from .source import open_connection

_UNKNOWN_COV = [float("nan")] * 21  #: ODOMETRY pose / velocity covariance: not given


class Publisher:
    def __init__(self, url: str):
        self.conn = open_connection(url, sending=True)
        self._origin: np.ndarray | None = None
        self.sent = 0

    def send(self, t: float, nav: np.ndarray) -> None:
        lla, v_n, q = nav[0:3], nav[3:6], nav[6:10]
        if self._origin is None:
            self._origin = lla.copy()
        yaw = float(quat_to_euler(q)[2])
        m = self.conn.mav
        m.send(mav.MAVLink_global_position_int_message(
            int(round(t * 1e3)) % (1 << 32), int(round(math.degrees(lla[0]) * 1e7)),
            int(round(math.degrees(lla[1]) * 1e7)), int(round(lla[2] * 1e3)), 0,
            *[int(round(x * 100)) for x in v_n], int(round(math.degrees(yaw) * 100)) % 36000))
        p_n = geo.lla_to_ned(lla[None, :], self._origin)[0]
        v_b = quat_to_dcm(q).T @ v_n
        m.send(mav.MAVLink_odometry_message(
            int(round(t * 1e6)), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD,
            *[float(x) for x in p_n], [float(x) for x in q], *[float(x) for x in v_b],
            float("nan"), float("nan"), float("nan"), _UNKNOWN_COV, _UNKNOWN_COV, 0,
            mav.MAV_ESTIMATOR_TYPE_NAIVE, 100))
        self.sent += 1

    def close(self) -> None:
        self.conn.close()
