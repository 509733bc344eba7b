"""Input guards: only regular files, a size limit, and the incomplete last line of a text log."""

import logging
import os

import pytest

from slamnav.errors import ConfigError, LogFormatError
from slamnav.file_guards import check_regular_file, log_format_error, read_regular_bytes
from slamnav.io.manifest import load_manifest
from slamnav.io.readers.euroc import read_euroc_imu
from slamnav.io.readers.rtklib import read_rtklib_pos
from slamnav.configtools import read_text

T0_NS = 1440437440960999936
ROW = "{ns},0.01,-0.02,0.03,0.1,0.2,-9.8"


def _imu_text(n: int) -> str:
    return "#timestamp\n" + "".join(ROW.format(ns=T0_NS + k * 10_000_000) + "\n" for k in range(n))


@pytest.mark.parametrize("reader", [read_euroc_imu, read_rtklib_pos])
def test_device_refused_without_reading(reader):
    with pytest.raises(LogFormatError, match="not a regular file") as ei:
        reader("/dev/zero")
    assert ei.value.path == "/dev/zero"


def test_fifo_refused(tmp_path):
    fifo = tmp_path / "imu.csv"
    os.mkfifo(fifo)
    with pytest.raises(LogFormatError, match="not a regular file"):
        read_euroc_imu(fifo)  # would block forever if it were opened


def test_manifest_pointing_at_a_device(tmp_path):
    (tmp_path / "flight.toml").write_text('[imu]\npath = "/dev/zero"\nformat = "euroc"\n'
                                          'axes = "frd"\nnoise = { preset = "consumer-mems" }\n')
    with pytest.raises(LogFormatError, match="/dev/zero: not a regular file"):
        load_manifest(tmp_path / "flight.toml")
    with pytest.raises(ConfigError, match="not a regular file"):
        read_text("/dev/zero")


def test_size_guard(tmp_path):
    p = tmp_path / "big.csv"
    p.write_bytes(b"x" * 1001)
    assert check_regular_file(p, 1001, log_format_error) == 1001
    with pytest.raises(LogFormatError, match="1001 bytes is larger than the 1000"):
        read_regular_bytes(p, 1000, log_format_error)


@pytest.mark.parametrize("cut", [3, 25, 40])
def test_incomplete_last_line_dropped_with_warning(tmp_path, caplog, cut):
    text = _imu_text(6)
    last = ROW.format(ns=T0_NS + 6 * 10_000_000)
    p = tmp_path / "imu.csv"
    p.write_text(text + last[:cut])  # the logger was killed mid-line
    with caplog.at_level(logging.WARNING):
        s = read_euroc_imu(p)
    assert len(s) == 6
    assert f"{p}:8: last line is incomplete" in caplog.text


def test_complete_last_line_without_newline_kept(tmp_path, caplog):
    p = tmp_path / "imu.csv"
    p.write_text(_imu_text(6) + ROW.format(ns=T0_NS + 6 * 10_000_000))
    with caplog.at_level(logging.WARNING):
        assert len(read_euroc_imu(p)) == 7
    assert "incomplete" not in caplog.text


def test_bad_line_elsewhere_still_refused(tmp_path):
    p = tmp_path / "imu.csv"
    lines = _imu_text(6).splitlines()
    lines[3] = lines[3][:20]
    p.write_text("\n".join(lines))  # unterminated last line is fine; line 4 is not
    with pytest.raises(LogFormatError, match="expected 7 fields") as ei:
        read_euroc_imu(p)
    assert ei.value.line == 4


def test_terminated_bad_last_line_refused(tmp_path):
    p = tmp_path / "imu.csv"
    p.write_text(_imu_text(6) + ROW.format(ns=T0_NS + 6 * 10_000_000)[:25] + "\n")
    with pytest.raises(LogFormatError, match="expected 7 fields") as ei:
        read_euroc_imu(p)
    assert ei.value.line == 8


def test_rtklib_truncated_last_line(tmp_path, caplog):
    hdr = ("%  GPST                  latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   "
           "sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio\n")
    row = "2015/08/29 07:0{s}:00.000   35.000000000  139.000000000    40.0000   1  10   0.0100   " \
          "0.0100   0.0200   0.0000   0.0000   0.0000   0.00    0.0"
    p = tmp_path / "g.pos"
    p.write_text(hdr + "".join(row.format(s=k) + "\n" for k in range(4)) + row.format(s=4)[:60])
    with caplog.at_level(logging.WARNING):
        g = read_rtklib_pos(p)
    assert len(g) == 4 and "incomplete" in caplog.text


@pytest.mark.parametrize("limit,ok", [(200, True), (50, False)])
def test_a_file_that_grew_after_its_size_was_taken(tmp_path, monkeypatch, limit, ok):
    """The file is read up to the size seen, then on up to the limit: a file that grew between
    the check and the read is read whole, or refused past the limit."""
    import slamnav.file_guards as inputs
    p = tmp_path / "grown.txt"
    p.write_bytes(b"x" * 100)
    monkeypatch.setattr(inputs, "check_regular_file", lambda path, max_bytes, error: 10)
    if ok:
        assert read_regular_bytes(p, limit, log_format_error) == b"x" * 100
    else:
        with pytest.raises(LogFormatError, match="grew past the 50 bytes"):
            read_regular_bytes(p, limit, log_format_error)
