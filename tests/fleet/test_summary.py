"""summary.csv layout, flight naming and the printed table."""

from pathlib import Path

import pytest

from slamnav.fleet.batch import check_estimator, flight_names
from slamnav.errors import UnknownEstimatorError
from slamnav.fleet.execute import describe_exception
from slamnav.fleet.summary import (BASE_COLUMNS, FlightRow, read_summary_csv, scalar_metrics,
                                   table_text, write_summary_csv)


def test_flight_names_from_paths_are_unique_and_stable():
    paths = [Path("/d/run_3/flight.h5"), Path("/d/a.h5"), Path("/e/a.h5"), Path("/d/walk.toml"),
             Path("/d/folder"), Path("/x/we ird#name.h5")]
    assert flight_names(paths) == ["run_3", "a", "a-2", "walk", "folder", "we_ird_name"]


def test_summary_csv_columns_and_values(tmp_path):
    rows = [FlightRow("f1", "ekf", "ok", wall_s=1.25, input="/i/f1.h5", out_dir="/o/f1",
                      metrics={"nees_mean": 8.5, "pos_h_rmse_m": 0.7, "zz_extra": 3}),
            FlightRow("f2", "ekf", "failed", reason="LogFormatError: bad, with comma"),
            FlightRow("f3", "ekf", "not run", reason="interrupted")]
    p = write_summary_csv(rows, tmp_path / "summary.csv")
    back = read_summary_csv(p)
    header = p.read_text().splitlines()[0].split(",")
    assert tuple(header[:len(BASE_COLUMNS)]) == BASE_COLUMNS
    # headline metrics first (in the order of docs/evaluation.md "metrics.json keys"), then the rest alphabetically
    assert header[len(BASE_COLUMNS):] == ["pos_h_rmse_m", "nees_mean", "zz_extra"]
    assert [r["status"] for r in back] == ["ok", "failed", "not run"]
    assert back[1]["reason"] == "LogFormatError: bad, with comma"
    assert float(back[0]["pos_h_rmse_m"]) == 0.7 and back[1]["pos_h_rmse_m"] == ""
    assert back[0]["skipped"] == "false"
    assert not list(tmp_path.glob(".summary.csv.tmp-*"))


def test_bad_status_is_refused():
    with pytest.raises(ValueError):
        FlightRow("f", "ekf", "done")


def test_scalar_metrics_flattens_and_drops_non_numbers():
    m = scalar_metrics({"a": 1.5, "b": "text", "c": [1, 2], "d": {"e": 2, "f": None},
                        "g": True, "h": None})
    assert m == {"a": 1.5, "d/e": 2, "g": 1}


def test_table_text_tally():
    rows = [FlightRow("f1", "ekf", "ok", wall_s=2.0, skipped=True, metrics={"nees_mean": 9.1}),
            FlightRow("f2", "ekf", "failed", reason="x" * 100)]
    txt = table_text(rows, summary_path=Path("/o/summary.csv"))
    lines = txt.splitlines()
    assert lines[0].split() == ["flight", "estimator", "status", "wall_s", "nees_mean", "reason"]
    assert "ok (skipped)" in lines[2] and "9.1" in lines[2]
    assert lines[3].endswith("...") and len(lines[3]) < 140
    assert lines[-1] == ("2 flights: 1 ok (1 already complete), 1 failed, 0 not run; "
                         "summary: /o/summary.csv")


def test_unknown_estimator_is_refused_in_the_client():
    with pytest.raises(UnknownEstimatorError, match="unknown estimator 'kalman'"):
        check_estimator("kalman")


def test_describe_exception():
    class KilledWorker(Exception):
        pass
    assert describe_exception(ValueError("bad\nmore")) == "ValueError: bad"
    assert describe_exception(KilledWorker("task x")).startswith("worker died while running it")
    assert describe_exception(RuntimeError()) == "RuntimeError"
