"""Native log and trajectory CSV: lossless round trips, clear refusals, atomic writes."""

import dataclasses
import os
from pathlib import Path

import h5py
import numpy as np
import pytest

from slamnav.errors import FormatVersionError, LogFormatError
from slamnav.io import native
from slamnav.io.atomic import atomic_path, write_text_atomic
from slamnav.io.trajectory_csv import BASE_COLUMNS, read_trajectory_csv, write_trajectory_csv
from slamnav.frames import euler_to_quat
from slamnav.types import Trajectory


def _arrays_equal(a, b):
    if a is None or b is None:
        return a is None and b is None
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def test_native_round_trip_is_bit_exact(tiny_log, tmp_path):
    p = native.write_flightlog(tiny_log, tmp_path / "f.h5")
    back = native.read_flightlog(p)
    for name in ("t", "gyro", "accel"):
        assert _arrays_equal(getattr(back.imu, name), getattr(tiny_log.imu, name))
    for name in ("t", "lla", "pos_sigma_n", "vel_n", "vel_sigma_n", "quality"):
        assert _arrays_equal(getattr(back.gnss, name), getattr(tiny_log.gnss, name)), name
    a, b = back.landmarks[0], tiny_log.landmarks[0]
    for name in ("t", "landmark_id", "values", "sigma"):
        assert _arrays_equal(getattr(a, name), getattr(b, name))
    for f in dataclasses.fields(a.sensor):
        va, vb = getattr(a.sensor, f.name), getattr(b.sensor, f.name)
        assert np.array_equal(va, vb) if isinstance(va, np.ndarray) else va == vb
    for f in dataclasses.fields(tiny_log.truth):
        va, vb = getattr(back.truth, f.name), getattr(tiny_log.truth, f.name)
        assert (_arrays_equal(va, vb) if isinstance(vb, np.ndarray) or vb is None else va == vb), f.name
    assert back.meta.imu_noise == tiny_log.meta.imu_noise
    assert _arrays_equal(back.meta.lever_arm_b, tiny_log.meta.lever_arm_b)
    assert (back.meta.name, back.meta.seed, back.meta.scenario, dict(back.meta.extra)) == \
           (tiny_log.meta.name, 7, tiny_log.meta.scenario, {"k": "v"})
    assert back.imu_errors_truth == tiny_log.imu_errors_truth
    assert _arrays_equal(back.landmarks_truth.lla, tiny_log.landmarks_truth.lla)


def test_unknown_version_is_refused(tiny_log, tmp_path):
    p = native.write_flightlog(tiny_log, tmp_path / "f.h5")
    with h5py.File(p, "a") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(FormatVersionError, match="version 99"):
        native.read_flightlog(p)


def test_other_files_are_refused(tmp_path):
    p = tmp_path / "x.h5"
    p.write_text("hello")
    with pytest.raises(LogFormatError, match="not an HDF5"):
        native.read_flightlog(p)
    with h5py.File(tmp_path / "y.h5", "w") as f:
        f.attrs["format"] = "other"
    with pytest.raises(LogFormatError, match="not a slamnav native log"):
        native.read_flightlog(tmp_path / "y.h5")
    with pytest.raises(LogFormatError, match="not found"):
        native.read_flightlog(tmp_path / "missing.h5")


def test_interrupted_write_leaves_nothing_under_final_name(tmp_path, tiny_log):
    target = tmp_path / "out.h5"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"partial")
            raise KeyboardInterrupt
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    # an existing good file survives a failed rewrite
    native.write_flightlog(tiny_log, target)
    before = target.read_bytes()
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"junk")
            raise RuntimeError("crash")
    assert target.read_bytes() == before
    write_text_atomic(tmp_path / "a.txt", "x")
    assert (tmp_path / "a.txt").read_text() == "x"


def _traj(n=50, extras=True):
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.1
    lla = np.column_stack([np.radians(50) + rng.normal(size=n) * 1e-6, np.radians(-120) + rng.normal(size=n) * 1e-6,
                           rng.normal(size=n) * 10])
    eul = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-3.1, 3.1, n)])
    kw = {}
    if extras:
        kw = dict(pos_sigma_n=np.abs(rng.normal(size=(n, 3))), gyro_bias=rng.normal(size=(n, 3)) * 1e-5,
                  accel_bias=rng.normal(size=(n, 3)) * 1e-2, att_sigma=np.abs(rng.normal(size=(n, 3))) * 1e-3)
    return Trajectory(t, lla, rng.normal(size=(n, 3)), euler_to_quat(eul), **kw), eul


def test_trajectory_csv_round_trip(tmp_path):
    tr, eul = _traj()
    p = write_trajectory_csv(tr, tmp_path / "trajectory.csv", time_ref_s=1.4e9)
    header = p.read_text().splitlines()[0].split(",")
    assert tuple(header[:10]) == BASE_COLUMNS
    assert {"sd_n", "bg_x", "ba_z", "sd_yaw"} <= set(header)
    back = read_trajectory_csv(p, time_ref_s=1.4e9)
    np.testing.assert_allclose(back.t, tr.t, atol=1e-6)
    np.testing.assert_allclose(back.lla[:, :2], tr.lla[:, :2], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(back.lla[:, 2], tr.lla[:, 2])
    np.testing.assert_array_equal(back.vel_n, tr.vel_n)
    np.testing.assert_allclose(back.euler, eul, atol=1e-9)
    np.testing.assert_allclose(back.gyro_bias, tr.gyro_bias, rtol=1e-12)
    np.testing.assert_allclose(back.accel_bias, tr.accel_bias, rtol=1e-12)
    assert back.vel_sigma_n is None


def test_trajectory_csv_units(tmp_path):
    n = 3
    tr = Trajectory(np.arange(n) * 1.0, np.tile([np.radians(10.0), np.radians(20.0), 5.0], (n, 1)),
                    np.zeros((n, 3)), euler_to_quat(np.tile([0.0, 0.0, -np.pi / 2], (n, 1))),
                    gyro_bias=np.tile([np.radians(1.0) / 3600.0, 0, 0], (n, 1)),
                    accel_bias=np.tile([0, 9.80665e-3, 0], (n, 1)))
    p = write_trajectory_csv(tr, tmp_path / "t.csv")
    lines = p.read_text().splitlines()
    cols = lines[0].split(",")
    row = dict(zip(cols, map(float, lines[1].split(","))))
    assert row["lat_deg"] == pytest.approx(10.0) and row["lon_deg"] == pytest.approx(20.0)
    assert row["yaw_deg"] == pytest.approx(270.0)  # heading in [0, 360)
    assert row["bg_x"] == pytest.approx(1.0)  # deg/h
    assert row["ba_y"] == pytest.approx(1.0)  # mg


@pytest.mark.parametrize("mutate, msg, line", [
    (lambda L: L.__setitem__(0, "t,lat,lon"), "header", 1),
    (lambda L: L.__setitem__(3, L[3].replace(",", ",x", 1)), "not a number", 4),
    (lambda L: L.__setitem__(5, ",".join(L[5].split(",")[:-1])), "fields", 6),
    (lambda L: L.__setitem__(7, L[7].replace(L[7].split(",")[1], "nan", 1)), "non-finite", 8),
    (lambda L: L.__setitem__(9, L[4]), "time does not increase", 10),
])
def test_trajectory_csv_bad_rows_name_the_line(tmp_path, mutate, msg, line):
    tr, _ = _traj(20, extras=False)
    p = write_trajectory_csv(tr, tmp_path / "t.csv")
    lines = p.read_text().splitlines()
    mutate(lines)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match=msg) as e:
        read_trajectory_csv(p)
    assert e.value.line == line and f"t.csv:{line}:" in str(e.value)


def test_atomic_files_get_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644


def test_trajectory_csv_blank_lines_are_tolerated(tmp_path):
    tr, _ = _traj(10, extras=False)
    p = write_trajectory_csv(tr, tmp_path / "t.csv")
    p.write_text(p.read_text() + "\n\n")
    back = read_trajectory_csv(p)
    np.testing.assert_array_equal(back.vel_n, tr.vel_n)


def _with_aircraft_sensors(log, rng):
    from slamnav.types import AirspeedSamples, BaroSamples, MagSamples
    t0, t1 = log.t_span
    t = np.linspace(t0, t1, 17)
    n = t.size
    onboard, _ = _traj(n)
    return log.replace(
        baro=BaroSamples(t, rng.normal(300.0, 5.0, n), np.full(n, 0.5)),
        mag=MagSamples(t, rng.normal(0.0, 0.3, (n, 3)), np.full((n, 3), 2e-3)),
        airspeed=AirspeedSamples(t, rng.uniform(15, 30, n), np.full(n, 0.3)),
        onboard=onboard.replace(t=t, label="px4-ekf2"))


def test_aircraft_sensors_and_onboard_round_trip_bit_exact(tiny_log, tmp_path, rng):
    log = _with_aircraft_sensors(tiny_log, rng)
    back = native.read_flightlog(native.write_flightlog(log, tmp_path / "f.h5"))
    for name, fields in (("baro", ("t", "height_m", "sigma_m")), ("mag", ("t", "field_b", "sigma")),
                         ("airspeed", ("t", "tas_mps", "sigma_mps"))):
        for k in fields:
            assert _arrays_equal(getattr(getattr(back, name), k), getattr(getattr(log, name), k)), k
    for f in dataclasses.fields(log.onboard):
        va, vb = getattr(back.onboard, f.name), getattr(log.onboard, f.name)
        assert (_arrays_equal(va, vb) if isinstance(vb, np.ndarray) or vb is None else va == vb), f.name


def test_log_without_aircraft_sensors_loads_them_as_none(tiny_log, tmp_path):
    back = native.read_flightlog(native.write_flightlog(tiny_log, tmp_path / "f.h5"))
    assert (back.baro, back.mag, back.airspeed, back.onboard) == (None, None, None, None)
    with h5py.File(tmp_path / "f.h5", "r") as f:
        assert not {"baro", "mag", "airspeed", "onboard"} & set(f)


@pytest.mark.parametrize("threads_at", [None, 500])
def test_trajectory_csv_written_in_chunks_is_the_whole_table_written_at_once(tmp_path, monkeypatch,
                                                                           threads_at):
    """The chunked write (each chunk's columns computed on its own, on one thread or several)
    makes the bytes of pyarrow's CSV writer given the whole table in one call."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from slamnav.io import csv_table
    from slamnav.io.trajectory_csv import trajectory_table
    tr, _ = _traj(n=2503)
    cols, data = trajectory_table(tr, 1.4e9)
    sink = pa.BufferOutputStream()
    pacsv.write_csv(pa.table({c: data[:, j].copy() for j, c in enumerate(cols)}), sink,
                    pacsv.WriteOptions(include_header=False))
    whole = (",".join(cols) + "\n").encode() + sink.getvalue().to_pybytes()
    monkeypatch.setattr(csv_table, "CHUNK_ROWS", 300)
    if threads_at:
        monkeypatch.setattr(csv_table, "_ROWS_PER_THREAD", threads_at)
    p = write_trajectory_csv(tr, tmp_path / "t.csv", time_ref_s=1.4e9)
    assert p.read_bytes() == whole and whole.count(b"\n") == 2504
