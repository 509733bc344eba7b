"""The typed samples of a live stream, on the stream's clock (``time_usec``, seconds)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

#: stream kinds, in the order samples with the same time are processed (an IMU sample at the
#: fix's time comes first, as in the offline filter: the fix is fused at the last sample <= it)
IMU, GNSS = 0, 1


@dataclass(frozen=True, eq=False)
class ImuSample:
    t: float  #: s, the message's own clock
    gyro_b: np.ndarray  #: (3,) rad/s, body FRD
    accel_b: np.ndarray  #: (3,) m/s^2, body FRD
    kind = IMU


@dataclass(frozen=True, eq=False)
class GnssSample:
    t: float
    lla: np.ndarray  #: (3,) antenna lat_rad, lon_rad, ellipsoidal h_m
    vel_n: np.ndarray  #: (3,) NED m/s; NaN when the message has none
    pos_sigma_n: np.ndarray  #: (3,) 1-sigma m
    vel_sigma_n: np.ndarray  #: (3,) 1-sigma m/s; NaN when no velocity
    quality: int  #: RTKLIB Q (1 fix, 2 float, 4 DGPS, 5 single, 6 PPP)
    kind = GNSS


Sample = Union[ImuSample, GnssSample]


@dataclass(frozen=True, eq=False)
class Arrival:
    """A decoded sample and when it arrived (``time.monotonic()`` of this process, s);
    ``dequeued_s``: when the estimator's loop took it from the reader's queue (NaN: not
    stamped), for the latency stages."""

    sample: Sample
    arrival_s: float
    dequeued_s: float = float("nan")
