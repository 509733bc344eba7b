"""The fast ``%.17g`` table writer against the formatting it replaces (``np.savetxt``)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from slamnav.io.float_text import format_g17
from slamnav.io.trajectory_csv import read_trajectory_csv, trajectory_table, write_trajectory_csv
from slamnav.types import Trajectory


def savetxt_bytes(data: np.ndarray) -> bytes:
    """The old writer's formatting, verbatim."""
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", fmt="%.17g")
    return buf.getvalue().encode("ascii")


def _check(data: np.ndarray) -> None:
    got, want = format_g17(data), savetxt_bytes(data)
    if got != want:  # name the first differing field, not a 10 MB diff
        for g, w in zip(got.split(b"\n"), want.split(b"\n")):
            for gf, wf in zip(g.split(b","), w.split(b",")):
                assert gf == wf
        assert got == want


def test_random_bit_patterns_incl_nan_inf_subnormal():
    """Every double is a possible input: uniform random bit patterns cover NaN payloads,
    infinities, subnormals and all exponents (most go through the Python fallback)."""
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2 ** 64 - 1, size=60_000, dtype=np.uint64, endpoint=True)
    _check(bits.view(np.float64).reshape(-1, 12))


def test_trajectory_like_magnitudes():
    """The vector path: 1e-12 .. 1e18 in both signs, a few NaN and zeros per column."""
    rng = np.random.default_rng(8)
    x = rng.normal(size=(20_000, 9)) * 10.0 ** rng.uniform(-12, 18, size=(20_000, 9))
    x[rng.random(x.shape) < 0.01] = np.nan
    x[rng.random(x.shape) < 0.01] = 0.0
    x[rng.random(x.shape) < 0.01] = -0.0
    _check(x)


def test_decimal_boundaries_and_ties():
    """Powers of ten and their neighbours (exponent and %g style switches), the carry of
    99999999999999999.5, integers, and dyadic fractions (exact decimal ties at 17 digits)."""
    p10 = 10.0 ** np.arange(-30, 40)
    near = np.concatenate([p10, np.nextafter(p10, 0), np.nextafter(p10, np.inf)])
    special = np.array([1e-4, 9.99999999999999999e-5, 1e-5, 1e16, 1e17, 99999999999999999.0,
                        99999999999999998.0, 0.5, 0.1, 1 / 3, 360.0, 5e-324, 2.2250738585072014e-308,
                        1.7976931348623157e308, np.inf, -np.inf, np.nan, -0.0, 0.0])
    rng = np.random.default_rng(9)
    ints = rng.integers(-10 ** 17, 10 ** 17, size=6000).astype(float)
    dyadic = rng.integers(-2 ** 40, 2 ** 40, size=6000) / 2.0 ** rng.integers(0, 80, size=6000)
    vals = np.concatenate([near, -near, special, -special, ints, dyadic])
    vals = np.concatenate([vals, np.zeros((-vals.size) % 6)])
    _check(vals.reshape(-1, 6))


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=2, max_side=7),
                  elements=st.floats(allow_nan=True, allow_infinity=True, width=64)))
def test_hypothesis_tables(data):
    _check(data)


def test_shapes():
    assert format_g17(np.zeros((0, 5))) == b""
    assert format_g17(np.array([[1.5]])) == b"1.5\n"
    with pytest.raises(ValueError):
        format_g17(np.zeros(3))


def test_trajectory_csv_bytes_equal_the_savetxt_writer(tmp_path):
    """The whole file: header + the old np.savetxt body, for a trajectory with sigmas and
    biases (Trajectory refuses NaN; NaN cells are covered by the tests above)."""
    rng = np.random.default_rng(10)
    n = 3000
    t = np.arange(n) * 0.005
    lla = np.column_stack([np.radians(55.75 + 1e-3 * rng.normal(size=n)),
                           np.radians(37.62 + 1e-3 * rng.normal(size=n)),
                           600 + rng.normal(size=n)])
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    sig = np.abs(rng.normal(size=(n, 3)))
    tr = Trajectory(t=t, lla=lla, vel_n=rng.normal(size=(n, 3)) * 30, q_nb=q,
                    pos_sigma_n=sig, vel_sigma_n=sig * 0.1, att_sigma=sig * 1e-3,
                    gyro_bias=rng.normal(size=(n, 3)) * 1e-6, accel_bias=rng.normal(size=(n, 3)) * 1e-3)
    p = write_trajectory_csv(tr, tmp_path / "trajectory.csv", time_ref_s=1.4e9)
    cols, data = trajectory_table(tr, 1.4e9)
    assert p.read_bytes() == (",".join(cols) + "\n").encode() + savetxt_bytes(data)
    back = read_trajectory_csv(p, time_ref_s=1.4e9)  # 17 digits: exact where unscaled
    np.testing.assert_array_equal(back.t, (tr.t + 1.4e9) - 1.4e9)
    np.testing.assert_array_equal(back.vel_n, tr.vel_n)
    np.testing.assert_array_equal(back.lla[:, 2], tr.lla[:, 2])
    np.testing.assert_allclose(back.lla[:, :2], tr.lla[:, :2], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(back.pos_sigma_n, tr.pos_sigma_n)
