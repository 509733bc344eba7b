"""The run folder's files through one RunDir, and the one NaN policy of slamnav's JSON files."""

import json
import math

import numpy as np
import pytest

from slamnav.errors import LogFormatError, SlamnavError
from slamnav.io.run_files import RunDir, read_json, write_json


def test_nan_and_infinity_are_null_and_numpy_numbers_plain(tmp_path):
    p = tmp_path / "m.json"
    write_json(p, {"a": math.nan, "b": np.float64(np.inf), "c": np.float32(0.5), "d": np.int64(3),
                   "e": (1.0, np.nan), "f": np.bool_(True), "g": {"h": -math.inf}, "i": 0.1})
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": None, "c": 0.5, "d": 3, "e": [1.0, None],
                                "f": True, "g": {"h": None}, "i": 0.1}


def test_finite_floats_round_trip_exactly(tmp_path):
    x = [0.1, 1 / 3, 6.02214076e23, -2.5e-308, 123456789.123456789]
    write_json(tmp_path / "x.json", {"x": x})
    assert read_json(tmp_path / "x.json")["x"] == x


def test_run_dir_reads_a_finished_folder(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    rd = RunDir(d)
    assert not rd.is_complete()
    with pytest.raises(SlamnavError, match="not a finished run folder"):
        rd.run()
    rd.write_run({"estimator": "ekf", "time_ref_s": 1234.5, "log": "../flight.h5"})
    assert not rd.is_complete()  # no trajectory.csv yet
    (d / "trajectory.csv").write_text("t\n")
    assert rd.is_complete()
    assert rd.time_ref_s() == 1234.5
    assert rd.log_path() == (tmp_path / "flight.h5").resolve()
    assert rd.metrics() is None
    rd.write_metrics({"h_rmse_m": math.nan})
    assert rd.metrics() == {"h_rmse_m": None}


def test_a_broken_run_json_names_the_file(tmp_path):
    (tmp_path / "run.json").write_text("{truncated")
    (tmp_path / "trajectory.csv").write_text("t\n")
    rd = RunDir(tmp_path)
    assert not rd.is_complete()
    with pytest.raises(LogFormatError, match="run.json: not valid JSON"):
        rd.run()
    (tmp_path / "run.json").write_text("[1, 2]")
    with pytest.raises(LogFormatError, match="not a JSON object"):
        rd.run()
