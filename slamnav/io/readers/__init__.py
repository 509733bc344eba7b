"""Readers of the log formats users have, by manifest ``format`` name.

Each entry of :data:`READERS` is a :class:`FormatReader` whose ``imu`` and/or ``gnss`` callables
take ``(path, ReadOptions)`` and return an :class:`~.streams.ImuStream` /
:class:`~.streams.GnssStream` on the stream's own clock (see each module for its layout, units
and time system); ``truth`` (for ``slamnav-csv``) returns a Trajectory given the log's
``time_ref_s``. Autopilot logs (``ulog``, ``dataflash``) carry more streams in one file:
``baro``, ``mag``, ``airspeed`` return a :class:`~.streams.SensorStream`; ``onboard`` (the
autopilot's own estimate) and ``ground_truth`` (a simulator's truth) a
:class:`~.streams.NavStream`; ``available(path)`` names the streams a file holds (what the
manifest reads from it by default). Malformed input raises :class:`~slamnav.errors.LogFormatError` with file:line;
suspicious units are reported with ``logging`` warnings.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping

from .euroc import read_euroc_imu
from .kfgins import read_kfgins_gnss, read_kfgins_imu
from .kitti import read_kitti_gnss, read_kitti_imu
from .nmea import read_nmea
from .rtklib import read_rtklib_pos
from .slamnav_csv import read_slamnav_truth
from .dataflash import available_dataflash, read_dataflash_gnss, read_dataflash_imu
from .dataflash_sensors import (read_dataflash_airspeed, read_dataflash_baro, read_dataflash_mag,
                                read_dataflash_onboard)
from .streams import GnssStream, ImuStream, NavStream, ReadOptions, SensorStream
from .ulog import read_ulog_gnss, read_ulog_imu
from .ulog_available import available_ulog
from .ulog_nav import read_ulog_ground_truth, read_ulog_onboard
from .ulog_sensors import read_ulog_airspeed, read_ulog_baro, read_ulog_mag

#: every stream a reader may have, in the order the manifest reads them
STREAMS = ("imu", "gnss", "truth", "baro", "mag", "airspeed", "onboard", "ground_truth")


@dataclass(frozen=True)
class FormatReader:
    name: str
    imu: Callable[..., ImuStream] | None = None
    gnss: Callable[..., GnssStream] | None = None
    truth: Callable | None = None
    description: str = ""
    baro: Callable[..., SensorStream] | None = None
    mag: Callable[..., SensorStream] | None = None
    airspeed: Callable[..., SensorStream] | None = None
    onboard: Callable[..., NavStream] | None = None
    ground_truth: Callable[..., NavStream] | None = None
    available: Callable[..., frozenset] | None = None

    @property
    def streams(self) -> tuple[str, ...]:
        return tuple(s for s in STREAMS if getattr(self, s) is not None)


READERS: Mapping[str, FormatReader] = MappingProxyType({
    "euroc": FormatReader("euroc", imu=read_euroc_imu,
                          description="EuRoC/ASL IMU CSV (timestamp_ns, gyro rad/s, accel m/s^2)"),
    "kfgins": FormatReader("kfgins", imu=read_kfgins_imu, gnss=read_kfgins_gnss,
                           description="KF-GINS IMU increments / GNSS text files"),
    "kitti-gtsam": FormatReader("kitti-gtsam", imu=read_kitti_imu, gnss=read_kitti_gnss,
                                description="KITTI IMU and GPS files of the gtsam wheel"),
    "rtklib-pos": FormatReader("rtklib-pos", gnss=read_rtklib_pos,
                               description="RTKLIB .pos solution (lat/lon/height)"),
    "nmea": FormatReader("nmea", gnss=read_nmea,
                         description="NMEA 0183 (GGA + RMC/ZDA dates + GST sigmas)"),
    "ulog": FormatReader("ulog", imu=read_ulog_imu, gnss=read_ulog_gnss, baro=read_ulog_baro,
                         mag=read_ulog_mag, airspeed=read_ulog_airspeed, onboard=read_ulog_onboard,
                         ground_truth=read_ulog_ground_truth, available=available_ulog,
                         description="PX4 ULog: sensor_combined + sensor_gps/vehicle_gps_position,"
                                     " baro, mag, airspeed, EKF2's estimate, SITL ground truth"),
    "dataflash": FormatReader("dataflash", imu=read_dataflash_imu, gnss=read_dataflash_gnss,
                              baro=read_dataflash_baro, mag=read_dataflash_mag,
                              airspeed=read_dataflash_airspeed, onboard=read_dataflash_onboard,
                              available=available_dataflash,
                              description="ArduPilot DataFlash .bin (pymavlink): IMU, GPS/GPA, "
                                          "BARO, MAG, ARSP, XKF1/NKF1 + POS/ATT"),
    "slamnav-csv": FormatReader("slamnav-csv", truth=read_slamnav_truth,
                                description="slamnav trajectory CSV (truth for evaluation)"),
})

__all__ = ["READERS", "STREAMS", "FormatReader", "ReadOptions", "ImuStream", "GnssStream",
           "SensorStream", "NavStream"]
