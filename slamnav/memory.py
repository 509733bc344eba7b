"""Give the memory a finished phase freed back to the operating system.

gtsam's factor graphs, linear systems and Bayes trees are millions of small C++ allocations; when
a phase frees them, glibc keeps the pages in the process's heap, while the next phase's large
numpy arrays are mapped afresh (glibc serves blocks above its mmap threshold with ``mmap``), so
the resident memory of a run is the sum of its phases instead of their maximum. ``malloc_trim``
returns the free pages of every heap arena (measured on ``long_flight`` 600 s: resident
0.73 -> 0.26 GB after a batch run). Elsewhere than glibc (macOS, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools


@functools.cache
def _malloc_trim():
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        return getattr(ctypes.CDLL(name), "malloc_trim", None)
    except OSError:
        return None


def release_freed_memory() -> bool:
    """Return the heap's free pages to the operating system (glibc ``malloc_trim(0)``); True
    when glibc released something, False when nothing was released or the C library has no
    such call."""
    trim = _malloc_trim()
    if trim is None:
        return False
    return bool(trim(0))
