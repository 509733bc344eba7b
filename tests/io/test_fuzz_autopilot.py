"""The autopilot-log readers (PX4 ULog aircraft topics and navigation solutions, ArduPilot
DataFlash) and the manifest that reads them, on corrupted files: truncated, bytes flipped,
sections spliced, topics missing. Nothing but a SlamnavError escapes; what is accepted is finite
with strictly increasing time; the CLI turns it into exit 2 and one line."""

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from click.testing import CliRunner

from slamnav.cli import app
from slamnav.errors import SlamnavError
from slamnav.io.manifest import load_manifest
from slamnav.io.readers import READERS
from slamnav.io.readers.streams import NavStream, SensorStream

import dataflash_data as D
import ulog_aircraft_data as A
from test_fuzz import FUZZ, _check
from ulog_writer import write_ulog

_NAMES = itertools.count()
STREAMS = ("imu", "gnss", "baro", "mag", "airspeed", "onboard", "ground_truth")


def _check_stream(s) -> None:
    if isinstance(s, SensorStream):
        assert np.isfinite(s.values).all() and (np.diff(s.t) > 0).all()
        assert np.isfinite(s.t).all() and s.values.shape[0] == s.t.size == s.sigma.shape[0]
    elif isinstance(s, NavStream):
        assert np.isfinite(s.lla).all() and (np.diff(s.t) > 0).all()
    else:
        _check(s)


def _every_stream(fmt: str, path) -> None:
    r = READERS[fmt]
    for name in STREAMS:
        fn = getattr(r, name)
        if fn is None:
            continue
        try:
            _check_stream(fn(path))
        except SlamnavError:  # the other allowed outcome: a typed refusal (anything else fails)
            continue


#: one corruption: (operation, position as a fraction of the file, byte, inserted bytes)
EDITS = st.lists(st.tuples(st.sampled_from(["flip", "truncate", "splice", "cut"]),
                           st.floats(0, 1, exclude_max=True), st.integers(0, 255),
                           st.binary(min_size=1, max_size=16)), min_size=1, max_size=4)


def _mutate(edits, raw: bytes) -> bytes:
    b = bytearray(raw)
    for op, where, byte, ins in edits:
        if not b:
            break
        i = int(where * len(b))
        if op == "flip":
            b[i] = byte
        elif op == "truncate":
            del b[i:]
        elif op == "cut":
            del b[i:i + 1 + byte // 4]
        else:
            b[i:i] = ins
    return bytes(b)


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    d = tmp_path_factory.mktemp("autopilot")
    return {"ulog": write_ulog(d / "ok.ulg", A.full_log()).read_bytes(),
            "dataflash": D.write(d / "ok.bin").read_bytes(), "dir": d}


@FUZZ
@given(edits=EDITS)
@pytest.mark.parametrize("fmt", ["ulog", "dataflash"])
def test_readers_on_corrupted_bytes(originals, fmt, edits):
    raw = _mutate(edits, originals[fmt])
    p = originals["dir"] / f"c{next(_NAMES)}.{fmt}"  # a new name: no parse-cache hit
    p.write_bytes(raw)
    _every_stream(fmt, p)


@FUZZ
@given(drop=st.sets(st.sampled_from(sorted(A.full_log())), max_size=8))
def test_manifest_with_missing_topics(originals, drop):
    topics = {k: v for k, v in A.full_log().items() if k not in drop}
    d = originals["dir"]
    name = f"m{next(_NAMES)}"
    write_ulog(d / f"{name}.ulg", topics)
    m = d / f"{name}.toml"
    m.write_text(f'[imu]\npath = "{name}.ulg"\nformat = "ulog"\n'
                 'noise = { preset = "consumer-mems" }\n')
    try:
        log = load_manifest(m)
    except SlamnavError:
        return
    # without the IMU there is no log; whatever else is missing is simply not read
    assert "sensor_combined" not in drop
    for stream, topics_of_it in (("baro", {"vehicle_air_data", "sensor_baro"}),
                                 ("mag", {"vehicle_magnetometer", "sensor_mag"}),
                                 ("airspeed", {"airspeed_validated", "airspeed"}),
                                 ("gnss", {"sensor_gps"})):
        assert (getattr(log, stream) is None) == (topics_of_it <= drop), stream
    for s in (log.baro, log.mag, log.airspeed):
        assert s is None or (np.diff(s.t) > 0).all()


@pytest.mark.parametrize("fmt, cut", [("ulog", 0.01), ("dataflash", 0.0005)])
def test_cli_exit_2_and_one_line_on_a_broken_log(originals, tmp_path, fmt, cut):
    raw = originals[fmt]
    ext = "ulg" if fmt == "ulog" else "bin"
    (tmp_path / f"f.{ext}").write_bytes(raw[: int(len(raw) * cut)])
    (tmp_path / "m.toml").write_text(f'[imu]\npath = "f.{ext}"\nformat = "{fmt}"\n'
                                     'noise = { preset = "consumer-mems" }\n')
    res = CliRunner().invoke(app, ["run", str(tmp_path / "m.toml"), "-e", "ekf",
                                   "--out", str(tmp_path / "out")])
    assert res.exit_code == 2, res.output
    lines = [x for x in res.output.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and f"f.{ext}" in lines[0] and "Traceback" not in res.output
