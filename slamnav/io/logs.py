"""Open a flight log by path: a native log, a folder holding ``flight.h5``, or a dataset
manifest (what ``slamnav run``, ``slamnav eval`` and the fleet workers accept)."""

from __future__ import annotations

from pathlib import Path

from ..errors import LogFormatError
from ..types import FlightLog
from .native import is_native_log, read_flightlog


def input_summary(log: FlightLog) -> dict[str, int]:
    """How many measurements of each stream the log delivered to the estimator (run.json
    ``inputs``); the onboard estimate and the truth are counted as epochs, for evaluation."""
    streams = {"imu": log.imu, "gnss": log.gnss, "baro": log.baro, "mag": log.mag,
               "airspeed": log.airspeed, "onboard": log.onboard, "truth": log.truth}
    out = {k: (0 if s is None else len(s)) for k, s in streams.items()}
    out["landmark_obs"] = sum(len(o) for o in log.landmarks)
    return out


def load_log(path: str | Path) -> FlightLog:
    """A native log (``.h5`` written by simulate/import) or a dataset manifest (``.toml``)."""
    p = Path(path)
    if not p.exists():
        raise LogFormatError("file not found", path=p)
    if p.is_dir():
        cand = p / "flight.h5"
        if cand.exists():
            return read_flightlog(cand)
        raise LogFormatError("is a folder without flight.h5 (give a log file or a manifest)", path=p)
    if is_native_log(p):
        return read_flightlog(p)
    if p.suffix.lower() == ".toml":
        from .manifest import load_manifest
        return load_manifest(p)
    raise LogFormatError("neither a slamnav native log (.h5) nor a dataset manifest (.toml)", path=p)
