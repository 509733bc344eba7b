"""The fast CSV float parser against Python's correctly rounded ``float`` and the writer."""

from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest

from slamnav.io.float_parse import parse_csv_floats
from slamnav.io.float_text import format_g17


def _table(strs: list[str], ncol: int) -> bytes:
    return "".join(",".join(strs[i:i + ncol]) + "\n" for i in range(0, len(strs), ncol)).encode()


def _check(strs: list[str], ncol: int) -> None:
    strs = strs[:len(strs) // ncol * ncol]
    got = parse_csv_floats(_table(strs, ncol), ncol)
    want = np.array([float(s) for s in strs]).reshape(-1, ncol)
    assert got is not None
    bad = np.flatnonzero(got.view(np.int64).ravel() != want.view(np.int64).ravel())
    assert bad.size == 0, [(strs[i], got.ravel()[i], want.ravel()[i]) for i in bad[:5]]


def test_round_trip_of_the_writer_on_random_doubles():
    """Every finite double written by format_g17 (17 digits) reads back bit for bit."""
    rng = np.random.default_rng(1)
    bits = rng.integers(0, 2 ** 64 - 1, size=80_000, dtype=np.uint64, endpoint=True)
    x = bits.view(np.float64)
    x = x[np.isfinite(x)][:60_000].reshape(-1, 12)
    y = parse_csv_floats(format_g17(x), 12)
    assert y is not None
    np.testing.assert_array_equal(y.view(np.int64), x.view(np.int64))  # also -0.0


def test_random_decimal_strings():
    rng = np.random.default_rng(2)
    strs = []
    for nd in rng.integers(1, 24, 40_000):
        m = "".join(rng.choice(list("0123456789"), nd))
        p = int(rng.integers(0, nd + 1))
        s = m[:p] + "." + m[p:] if p < nd else m
        if rng.random() < 0.3:
            s += ("e" if rng.random() < 0.5 else "E") + str(int(rng.integers(-40, 40)))
        strs.append(("-" if rng.random() < 0.4 else "") + s)
    _check(strs, 5)


def test_near_rounding_ties():
    """Decimal strings at and next to the exact midpoint between two neighbouring doubles
    (the hard cases of correct rounding), 16..19 and 25 significant digits."""
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(size=1500) * 10.0 ** rng.uniform(-10, 22, 1500),
                        rng.integers(2 ** 53, 2 ** 63, 500).astype(float)])
    strs = []
    for v in x.tolist():
        mid = (Decimal(v) + Decimal(float(np.nextafter(v, np.inf)))) / 2
        for digits in (16, 17, 18, 19, 25):
            strs.append(f"{mid:.{digits}g}")
        strs.append(f"{mid:f}"[:40])
        strs.append(str(int(mid)) if abs(v) >= 1 else f"{mid:.20e}")
    _check(strs, 7)


def test_layout_variants():
    body = b"1,2.5,-3e2\r\n\n+4.,.5,-0\n7,8,9"  # CRLF, a blank line, no final newline
    y = parse_csv_floats(body, 3)
    np.testing.assert_array_equal(y, [[1, 2.5, -300], [4, 0.5, 0.0], [7, 8, 9]])
    assert np.signbit(y[1, 2])


@pytest.mark.parametrize("body", [b"1,2\n3\n", b"1,2,3\n", b"1,,2\n", b"1, 2\n", b"nan,1\n",
                                  b"1,inf\n", b"1e,2\n", b"--1,2\n", b"1,2x\n", b"1,2,\n",
                                  b"1,1e400\n", b"\xff,1\n"])
def test_anything_else_is_left_to_the_general_parser(body):
    assert parse_csv_floats(body, 2) is None
