"""Fast ``"%.17g"`` text of float64 tables: the exact bytes ``np.savetxt(fh, data,
fmt="%.17g", delimiter=",")`` writes, ~10x faster.

``np.savetxt`` formats every number through Python's ``%`` operator (~1 µs per value: 2 M
values for a 69 k-row, 31-column trajectory). Here two numba kernels do it:

1. the 17-digit significand ``d = round(|x| · 10^(16-E))`` (``E = floor(log10 |x|)``) is
   computed exactly with error-free double-double products (Dekker's split; ``10^k`` is an
   exact double for ``k <= 22``): for ``-6 <= E <= 16`` the product is exact, so ``d`` is the
   correctly rounded significand; for ``-11 <= E < -6`` a second exact factor leaves an error
   below 1e-14 in ``y``, so rounding is exact unless ``y`` is within 1e-12 of a tie. Ties, and
   numbers outside ``1e-11 .. 1e17``, get their digits from Python's own ``"%.16e"`` (the
   same correctly rounded digits ``"%.17g"`` prints);
2. the digits are laid out as C's ``%g`` does: fixed notation for exponents -4 .. 16,
   exponential (at least two exponent digits) otherwise, trailing zeros dropped; ``nan``,
   ``inf``, ``-inf``, ``0``, ``-0``.

``tests/io/test_float_text.py`` checks the output byte for byte against ``np.savetxt``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_NDIG = 17
_WIDTH = 25  # the longest field: '-' + "0.000" + 17 digits, or '-d.' + 16 digits + "e+308"; + sep
#: status codes of one value
_OK, _PY, _NAN, _PINF, _NINF, _PZERO, _NZERO = range(7)
_TIE_TOL = 1e-12

_P10 = np.array([10.0 ** k for k in range(23)])  # exact doubles
_SPLIT = 134217729.0  # 2^27 + 1


@njit(cache=True, inline="always")
def _two_prod(a, b):
    """(p, e) with p + e == a * b exactly (Dekker, no FMA)."""
    p = a * b
    c = _SPLIT * a
    ah = c - (c - a)
    al = a - ah
    c = _SPLIT * b
    bh = c - (c - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@njit(cache=True)
def _scaled(a, e, p10):
    """|x| · 10^(16-e) as an unevaluated sum (hi, lo), hi integer-valued when >= 2^53;
    ``exact`` False when lo carries a rounding error (second factor)."""
    p = 16 - e
    if p <= 22:
        hi, lo = _two_prod(a, p10[p])
        return hi, lo, True
    h1, l1 = _two_prod(a, p10[22])
    hi, lo = _two_prod(h1, p10[p - 22])
    return hi, lo + l1 * p10[p - 22], False


@njit(cache=True)
def _significands(x, p10, d_out, e_out, status):
    """Per value: the 17-digit significand, its decimal exponent and a status code."""
    for i in range(x.size):
        v = x[i]
        if v != v:
            status[i] = _NAN
            continue
        a = abs(v)
        if a == np.inf:
            status[i] = _NINF if v < 0 else _PINF
            continue
        if a == 0.0:
            status[i] = _NZERO if np.signbit(v) else _PZERO
            continue
        e = int(np.floor(np.log10(a)))
        if e < -11 or e > 16:
            status[i] = _PY
            continue
        ok = False
        hi, lo, exact = 0.0, 0.0, True
        for _ in range(3):  # log10 may be one off next to powers of ten
            if e < -11 or e > 16:
                break
            hi, lo, exact = _scaled(a, e, p10)
            if hi < 1e16 or (hi == 1e16 and lo < 0.0):
                e -= 1
            elif hi > 1e17 or (hi == 1e17 and lo >= 0.0):
                e += 1
            else:
                ok = True
                break
        if not ok:
            status[i] = _PY
            continue
        fl = np.floor(lo)
        frac = lo - fl  # exact for the one-factor product
        if abs(frac - 0.5) <= (0.0 if exact else _TIE_TOL):
            status[i] = _PY  # a tie (or too near one): let Python round it
            continue
        d = np.int64(hi) + np.int64(fl) + (1 if frac > 0.5 else 0)
        if d >= 100000000000000000:  # 99999999999999999.6 -> 1e17: one decade up
            d //= 10
            e += 1
        d_out[i] = d
        e_out[i] = e
        status[i] = _OK


@njit(cache=True)
def _emit(x, d_in, e_in, status, n_cols, out):
    """Write the fields, ``,`` between columns and ``\\n`` after each row; returns the length."""
    digits = np.empty(_NDIG, np.uint8)
    n = 0
    col = 0
    for i in range(x.size):
        s = status[i]
        neg = np.signbit(x[i])
        if s == _NAN:
            out[n] = 110
            out[n + 1] = 97
            out[n + 2] = 110
            n += 3
        elif s == _PINF or s == _NINF:
            if s == _NINF:
                out[n] = 45
                n += 1
            out[n] = 105
            out[n + 1] = 110
            out[n + 2] = 102
            n += 3
        elif s == _PZERO or s == _NZERO:
            if s == _NZERO:
                out[n] = 45
                n += 1
            out[n] = 48
            n += 1
        else:
            e = e_in[i]
            # unsigned 32-bit halves: cheap constant divisions
            lo9 = np.uint32(d_in[i] % 1000000000)
            hi8 = np.uint32(d_in[i] // 1000000000)
            for k in range(_NDIG - 1, _NDIG - 10, -1):
                q = lo9 // np.uint32(10)
                digits[k] = 48 + (lo9 - q * np.uint32(10))
                lo9 = q
            for k in range(_NDIG - 10, -1, -1):
                q = hi8 // np.uint32(10)
                digits[k] = 48 + (hi8 - q * np.uint32(10))
                hi8 = q
            nz = _NDIG - 1
            while nz > 0 and digits[nz] == 48:
                nz -= 1
            if neg:
                out[n] = 45
                n += 1
            if 0 <= e < _NDIG:
                for k in range(e + 1):
                    out[n] = digits[k]
                    n += 1
                if nz > e:
                    out[n] = 46
                    n += 1
                    for k in range(e + 1, nz + 1):
                        out[n] = digits[k]
                        n += 1
            elif -4 <= e < 0:
                out[n] = 48
                out[n + 1] = 46
                n += 2
                for k in range(-e - 1):
                    out[n] = 48
                    n += 1
                for k in range(nz + 1):
                    out[n] = digits[k]
                    n += 1
            else:
                out[n] = digits[0]
                n += 1
                if nz > 0:
                    out[n] = 46
                    n += 1
                    for k in range(1, nz + 1):
                        out[n] = digits[k]
                        n += 1
                out[n] = 101
                out[n + 1] = 45 if e < 0 else 43
                n += 2
                ea = -e if e < 0 else e
                if ea >= 100:
                    out[n] = 48 + ea // 100
                    n += 1
                out[n] = 48 + (ea // 10) % 10
                out[n + 1] = 48 + ea % 10
                n += 2
        col += 1
        if col == n_cols:
            out[n] = 10
            col = 0
        else:
            out[n] = 44
        n += 1
    return n


def _python_significands(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The significands and exponents from Python's correctly rounded ``%.16e``."""
    d = np.empty(a.size, dtype=np.int64)
    e = np.empty(a.size, dtype=np.int64)
    for i, v in enumerate(a.tolist()):
        m, ex = ("%.16e" % v).split("e")
        d[i] = int(m.replace(".", "").lstrip("-"))
        e[i] = int(ex)
    return d, e


def format_g17(data: np.ndarray) -> bytes:
    """ASCII text of a 2-D float64 array: ``"%.17g"`` fields joined by ``,``, one line per
    row ending in ``\\n`` -- exactly what ``np.savetxt(fh, data, fmt="%.17g", delimiter=",")``
    writes."""
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"format_g17 needs a 2-D array, got shape {data.shape}")
    n_rows, n_cols = data.shape
    if data.size == 0:
        return b"\n" * n_rows if n_cols == 0 else b""
    x = np.ascontiguousarray(data).ravel()
    d = np.zeros(x.size, dtype=np.int64)
    e = np.zeros(x.size, dtype=np.int64)
    status = np.empty(x.size, dtype=np.int8)
    _significands(x, _P10, d, e, status)
    slow = np.flatnonzero(status == _PY)
    if slow.size:
        d[slow], e[slow] = _python_significands(x[slow])
    out = np.empty(x.size * _WIDTH, dtype=np.uint8)
    n = _emit(x, d, e, status, n_cols, out)
    return out[:n].tobytes()
