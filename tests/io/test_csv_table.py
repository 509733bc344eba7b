"""pyarrow-backed numeric CSV: exact float64 round trips in the shortest text, clean rejection of
anything that is not a finite numeric table (the callers then name the bad line)."""

import re

import numpy as np
import pytest

from slamnav.io.csv_table import read_float_table, write_csv_table


def _random_finite_doubles(rng, n):
    bits = rng.integers(0, 2**63, size=n, dtype=np.int64) * rng.choice([1, -1], size=n)
    x = bits.view(np.float64)
    x = x[np.isfinite(x)]
    special = np.array([0.0, -0.0, 5e-324, 2.2250738585072014e-308, 1e22, 1e23, 0.1, 1 / 3,
                        9007199254740993.0, 1.7976931348623157e308, 123456789012345680.0])
    return np.concatenate([special, x, rng.normal(size=n) * 10.0 ** rng.integers(-12, 12, n)])


def _sig_digits(text: str) -> int:
    mant = re.split("[eE]", text.lstrip("-"))[0].replace(".", "").lstrip("0").rstrip("0")
    return max(len(mant), 1)


def test_round_trip_is_bit_exact_and_shortest(tmp_path):
    rng = np.random.default_rng(7)
    x = _random_finite_doubles(rng, 20000)
    x = x[: (x.size // 4) * 4].reshape(-1, 4)
    p = write_csv_table(tmp_path / "t.csv", "a,b,c,d", {k: x[:, j] for j, k in enumerate("abcd")})
    lines = p.read_bytes().split(b"\n")
    assert lines[0] == b"a,b,c,d"
    first, rest = read_float_table(b"\n".join(lines[1:]), 4)
    back = np.column_stack([first, rest])
    np.testing.assert_array_equal(back.view(np.int64), x.view(np.int64))  # bits, incl. -0.0
    for line, row in zip(lines[1:200], x[:199]):
        for field, v in zip(line.decode().split(","), row):
            assert _sig_digits(field) <= _sig_digits(repr(float(v)))  # as short as repr


def test_int64_first_column_is_exact(tmp_path):
    ns = np.array([1440288000000000000, 1440288000010000001, 2**62], dtype=np.int64)
    p = write_csv_table(tmp_path / "i.csv", "#ts,v", {"ts": ns, "v": np.array([0.5, 1.5, 2.5])})
    body = p.read_bytes().split(b"\n", 1)[1]
    first, rest = read_float_table(body, 2, first_int64=True)
    np.testing.assert_array_equal(first, ns)
    np.testing.assert_array_equal(rest[:, 0], [0.5, 1.5, 2.5])


@pytest.mark.parametrize("body", [
    b"1,2,3\n4,5\n",  # ragged
    b"1,2,3\n4,x,6\n",  # not a number
    b"1,2,3\n4,nan,6\n",  # non-finite
    b"1,2,3\n4,inf,6\n",
    b"1,2,3\n4,,6\n",  # empty field
    b"1,2,3\n# comment\n",
])
def test_anything_unusual_is_refused_for_the_checked_parser(body):
    assert read_float_table(body, 3) == (None, None)


def test_blank_lines_and_crlf_are_fine():
    first, rest = read_float_table(b"1,2,3\r\n\r\n4,5,6\r\n\n", 3)
    np.testing.assert_array_equal(first, [1.0, 4.0])
    np.testing.assert_array_equal(rest, [[2.0, 3.0], [5.0, 6.0]])


def test_large_tables_written_in_slices_keep_row_order(tmp_path):
    n = 90_001  # several slices on a multi-core machine
    rng = np.random.default_rng(3)
    x = rng.normal(size=n)
    p = write_csv_table(tmp_path / "big.csv", "i,x", {"i": np.arange(n), "x": x})
    lines = p.read_bytes().split(b"\n")
    assert lines[0] == b"i,x" and lines[-1] == b"" and len(lines) == n + 2
    first, rest = read_float_table(b"\n".join(lines[1:]), 2)
    np.testing.assert_array_equal(first, np.arange(n))
    np.testing.assert_array_equal(rest[:, 0], x)


def test_threaded_slices_write_the_same_bytes_as_the_stream(tmp_path, monkeypatch):
    """A large table is formatted in row slices on threads: the file is the one a single
    streamed write makes (rows in order, no slice lost or repeated)."""
    from slamnav.io import csv_table
    rng = np.random.default_rng(11)
    cols = {"t": np.arange(9001) * 0.01, "x": rng.normal(size=9001), "n": np.arange(9001)}
    one = write_csv_table(tmp_path / "one.csv", "t,x,n", cols).read_bytes()
    monkeypatch.setattr(csv_table, "_ROWS_PER_THREAD", 1000)
    monkeypatch.setattr(csv_table, "CHUNK_ROWS", 700)  # 13 chunks, more than threads + 1 in flight
    many = write_csv_table(tmp_path / "many.csv", "t,x,n", cols).read_bytes()
    assert many == one and one.count(b"\n") == 9002


def test_trajectory_streamed_in_chunks_is_the_whole_table(tmp_path, monkeypatch):
    """trajectory.csv is written chunk by chunk (never the whole table at once): the file is
    the one a single write of the whole table makes, and it reads back to the same values."""
    from slamnav.frames import euler_to_quat
    from slamnav.io import trajectory_csv as tc
    from slamnav.types import Trajectory
    rng = np.random.default_rng(5)
    n = 1001
    lla = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-3, 3, n), rng.normal(100, 50, n)])
    rpy = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-3, 3, n)])
    sig = np.abs(rng.normal(size=(n, 3)))
    tr = Trajectory(t=np.arange(n) * 0.01, lla=lla, vel_n=rng.normal(size=(n, 3)),
                    q_nb=euler_to_quat(rpy), pos_sigma_n=sig, gyro_bias=1e-5 * rng.normal(size=(n, 3)))
    cols, data = tc.trajectory_table(tr, 1e9)
    whole = write_csv_table(tmp_path / "whole.csv", ",".join(cols),
                            {c: data[:, j] for j, c in enumerate(cols)}).read_bytes()
    from slamnav.io import csv_table
    monkeypatch.setattr(csv_table, "CHUNK_ROWS", 64)  # 16 chunks, the last one short
    chunked = tc.write_trajectory_csv(tr, tmp_path / "chunked.csv", 1e9).read_bytes()
    assert chunked == whole and chunked.count(b"\n") == n + 1
    back = tc.read_trajectory_csv(tmp_path / "chunked.csv", 1e9)
    np.testing.assert_array_equal(back.lla[:, 2], tr.lla[:, 2])
    np.testing.assert_array_equal(back.pos_sigma_n, tr.pos_sigma_n)
