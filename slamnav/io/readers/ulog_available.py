"""Which streams a PX4 ULog file holds (what a manifest reads from it when no section names it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .ulog import GPS_TOPICS, IMU_TOPIC, topics_of
from .ulog_nav import GROUNDTRUTH, ONBOARD
from .ulog_sensors import AIRSPEED_TOPICS, BARO_TOPICS, MAG_TOPICS

#: stream -> the topics any one of which provides it
STREAM_TOPICS = {"imu": (IMU_TOPIC,), "gnss": GPS_TOPICS, "baro": BARO_TOPICS,
                 "mag": MAG_TOPICS, "airspeed": AIRSPEED_TOPICS, "onboard": ONBOARD[:2],
                 "ground_truth": GROUNDTRUTH[:2]}


def available_ulog(path: str | Path) -> frozenset:
    """The streams of :data:`STREAM_TOPICS` with at least one message in the log."""
    topics = topics_of(Path(path))

    def has(name: str) -> bool:
        return name in topics and np.asarray(topics[name].get("timestamp", ())).size > 0

    return frozenset(s for s, names in STREAM_TOPICS.items() if any(has(n) for n in names))
