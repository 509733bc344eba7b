"""Fast parse of plain numeric CSV text (what :func:`slamnav.io.float_text.format_g17` and
``np.savetxt`` write) into float64, with the correctly rounded values Python's ``float`` gives.

A numba kernel scans the bytes once: every field must be ``[-+]digits[.digits][(e|E)[-+]digits]``
fields separated by ``,``, rows by ``\\n`` (``\\r\\n`` and
blank lines allowed), every row with the same number of fields. Anything else makes
:func:`parse_csv_floats` return ``None`` (the caller then uses a general parser that can name the
offending line). The value ``D · 10^k`` of a field (``D`` the digits as an integer) is

- exact IEEE arithmetic when ``D < 2^53`` and ``|k| <= 22`` (Clinger's fast path: one correctly
  rounded product or quotient of exact operands);
- otherwise, for ``|k| <= 22``, a product (``k >= 0``) computed exactly as a sum of error-free
  double-double terms, or a quotient (``k < 0``) whose residual ``D - r · 10^-k`` is computed
  exactly; the result is kept only when it is certainly the nearest double (not within
  1e-9 of a rounding tie), else
- Python's ``float`` of the field's text (also for ``|k| > 22`` and more than 19 significant
  digits): a few per cent of the fields.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .float_text import _two_prod

_P10 = np.array([10.0 ** k for k in range(23)])  # exact doubles
_TWO53 = 9007199254740992.0
_MARGIN = 1e-9

#: kernel status
_FAIL, _DONE = 0, 1


@njit(cache=True, inline="always")
def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True, inline="always")
def _half_gaps(r):
    """Half the distance from positive ``r`` to its lower and upper neighbours."""
    return 0.5 * (r - np.nextafter(r, 0.0)), 0.5 * (np.nextafter(r, np.inf) - r)


@njit(cache=True)
def _value(d, k, p10):
    """(value, certain) of the positive decimal ``d · 10^k``; not ``certain`` when Python
    must decide."""
    if d == 0:
        return 0.0, True
    if k < -22 or k > 22:
        return 0.0, False
    dh = np.float64(d)
    if dh < _TWO53:
        if k >= 0:
            return dh * p10[k], True
        return dh / p10[-k], True
    dl = np.float64(np.int64(d - np.uint64(dh)))  # d == dh + dl exactly, |dl| <= 2048
    if k >= 0:
        p, e1 = _two_prod(dh, p10[k])
        q, e2 = _two_prod(dl, p10[k])
        r, err = _two_sum(p, (e1 + q) + e2)
        lo, hi = _half_gaps(r)
        h = lo if err < 0 else hi
        if abs(err) < h * (1.0 - _MARGIN):
            return r, True
        return 0.0, False
    pk = p10[-k]
    r = dh / pk + dl / pk
    for _ in range(3):
        a, b = _two_prod(r, pk)
        res = (dh - a) + (dl - b)  # d - r * pk (exact to far below the half gap)
        lo, hi = _half_gaps(r)
        h = (lo if res < 0 else hi) * pk
        if abs(res) < h * (1.0 - _MARGIN):
            return r, True
        if abs(res) <= h * (1.0 + _MARGIN):
            return 0.0, False  # too near a tie
        r = np.nextafter(r, np.inf if res > 0 else 0.0)
    return 0.0, False


@njit(cache=True)
def _scan(buf, ncol, p10, out, slow_start, slow_end, slow_at):
    """Parse ``buf``; returns (status, n_values, n_slow)."""
    n = buf.size
    i = 0
    nv = 0
    ns = 0
    col = 0
    cap = out.size
    while i < n:
        c = buf[i]
        if col == 0 and (c == 10 or c == 13):  # blank line (or the \r of \r\n)
            i += 1
            continue
        start = i
        neg = False
        if c == 45 or c == 43:
            neg = c == 45
            i += 1
        d = np.uint64(0)
        nd = 0  # significant digits kept
        k = 0
        seen = False
        long = False  # more than 19 significant digits: Python parses the field
        frac = False  # after the decimal point: every digit kept (or leading zero) is 10^-1
        while i < n:
            c = buf[i]
            if 48 <= c <= 57:
                seen = True
                if nd == 19:
                    long = True
                else:
                    if nd > 0 or c != 48:
                        d = d * np.uint64(10) + np.uint64(c - 48)
                        nd += 1
                    if frac:
                        k -= 1
            elif c == 46 and not frac:
                frac = True
            else:
                break
            i += 1
        if not seen:
            return _FAIL, nv, ns
        if i < n and (buf[i] == 101 or buf[i] == 69):
            i += 1
            eneg = False
            if i < n and (buf[i] == 45 or buf[i] == 43):
                eneg = buf[i] == 45
                i += 1
            e = 0
            edig = 0
            while i < n and 48 <= buf[i] <= 57:
                if e < 100000:
                    e = e * 10 + (buf[i] - 48)
                edig += 1
                i += 1
            if edig == 0:
                return _FAIL, nv, ns
            k += -e if eneg else e
        end = i
        if i < n and buf[i] == 13:
            i += 1
            if i >= n or buf[i] != 10:
                return _FAIL, nv, ns
        if nv >= cap:
            return _FAIL, nv, ns
        v, ok = _value(d, k, p10)
        ok = ok and not long
        if ok:
            out[nv] = -v if neg else v
        else:
            slow_start[ns] = start
            slow_end[ns] = end
            slow_at[ns] = nv
            out[nv] = 0.0
            ns += 1
        nv += 1
        if i >= n or buf[i] == 10:
            if col != ncol - 1:
                return _FAIL, nv, ns
            col = 0
            i += 1
        elif buf[i] == 44:
            col += 1
            if col >= ncol:
                return _FAIL, nv, ns
            i += 1
            if i >= n:
                return _FAIL, nv, ns
        else:
            return _FAIL, nv, ns
    if col != 0:
        return _FAIL, nv, ns
    return _DONE, nv, ns


def parse_csv_floats(body: bytes, ncol: int) -> np.ndarray | None:
    """The ``(rows, ncol)`` float64 table of ``body`` (the text after the header), or
    ``None`` when it is not plain numeric CSV of ``ncol`` columns (see the module docstring)
    or holds a non-finite value."""
    if ncol < 1:
        return None
    buf = np.frombuffer(body, dtype=np.uint8)
    cap = buf.size // 2 + 1  # every field takes at least 2 bytes (a digit and a separator)
    out = np.empty(cap, dtype=np.float64)
    s0 = np.empty(cap, dtype=np.int64)
    s1 = np.empty(cap, dtype=np.int64)
    at = np.empty(cap, dtype=np.int64)
    status, nv, ns = _scan(buf, ncol, _P10, out, s0, s1, at)
    if status != _DONE:
        return None
    if ns:  # the fields Python must round
        out[at[:ns]] = [float(body[a:b]) for a, b in zip(s0[:ns].tolist(), s1[:ns].tolist())]
    data = out[:nv].reshape(-1, ncol)
    if not np.isfinite(data).all():
        return None
    return data
