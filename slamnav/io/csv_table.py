"""Numeric CSV tables through pyarrow's C++ CSV reader and writer.

- :func:`write_csv_table`: a header line we write ourselves (pyarrow quotes header names), then
  the columns; float64 values are written in the shortest text that round-trips exactly
  (``repr``), integers as integers. pyarrow's writer is single-threaded: a table is streamed
  into the file in pyarrow's row batches (:func:`write_csv_chunks`: a caller's chunks of rows
  in turn, so that the whole table is never built); very large ones (from
  ``2 * _ROWS_PER_THREAD`` rows) are formatted in row slices on a few threads (it releases the
  GIL) and written in order.
- :func:`read_float_table`: the rows of plain numeric CSV text as a float64 array, or ``None``
  when anything is off (a field that is not a number, a ragged row, non-finite values): the
  caller then parses line by line to name the bad line. pyarrow's own messages name rows of a
  block, not lines of the file. Parsed by one thread: on a 7 MB, 51 000-row IMU file pyarrow's
  thread pool costs as much CPU and wall time and 6-8 MB more resident memory.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from .atomic import atomic_path

#: rows per formatting thread: below 2x this a table is streamed by one thread straight into the
#: file (measured on a 51 000 x 28 trajectory, 2 busy cores: 4 threads 0.41 s CPU and +36 MB
#: of formatted text held at once, 1 thread 0.30-0.39 s and no text buffered; same bytes)
_ROWS_PER_THREAD = 100_000
_MAX_THREADS = 4


def write_csv_table(path: str | Path, header: str, columns: Mapping[str, np.ndarray]) -> Path:
    """Write ``header`` + one line per row of ``columns`` (equal lengths), atomically."""
    n = len(next(iter(columns.values()))) if columns else 0
    k = max(1, min(_MAX_THREADS, os.cpu_count() or 1, n // _ROWS_PER_THREAD))
    if k == 1:
        return write_csv_chunks(path, header, (columns,))
    table = _table(columns)
    parts = [table.slice(i * n // k, (i + 1) * n // k - i * n // k) for i in range(k)]
    with atomic_path(path) as tmp, pa.OSFile(str(tmp), "wb") as fh:
        fh.write(_header_line(header))
        with ThreadPoolExecutor(k) as pool:
            for buf in pool.map(csv_bytes, parts):
                fh.write(buf)
    return Path(path)


def write_csv_chunks(path: str | Path, header: str,
                     chunks: Iterable[Mapping[str, np.ndarray]]) -> Path:
    """Write ``header`` + the rows of each chunk of columns in turn, atomically, streamed by
    one thread: only one chunk's columns and table exist at a time (a caller that makes its
    rows chunk by chunk never holds the whole table)."""
    with atomic_path(path) as tmp, pa.OSFile(str(tmp), "wb") as fh:
        fh.write(_header_line(header))
        for columns in chunks:
            pacsv.write_csv(_table(columns), fh, pacsv.WriteOptions(include_header=False))
    return Path(path)


def _table(columns: Mapping[str, np.ndarray]) -> pa.Table:
    return pa.table({k: np.ascontiguousarray(v) for k, v in columns.items()})


def _header_line(header: str) -> bytes:
    return (header.rstrip("\n") + "\n").encode("utf-8")


def csv_bytes(table: pa.Table) -> pa.Buffer:
    sink = pa.BufferOutputStream()
    pacsv.write_csv(table, sink, pacsv.WriteOptions(include_header=False))
    return sink.getvalue()


def read_float_table(body: bytes | memoryview, ncol: int, *, first_int64: bool = False) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(first, rest)`` of headerless comma-separated ``body`` with ``ncol`` columns: ``rest``
    (N, ncol - 1) float64 and ``first`` the first column (int64 with ``first_int64``, else
    float64); ``(None, None)`` when the text is not a clean finite numeric table."""
    names = [f"c{j}" for j in range(ncol)]
    types = {n: pa.float64() for n in names}
    if first_int64:
        types[names[0]] = pa.int64()
    try:
        t = pacsv.read_csv(pa.py_buffer(body),
                           read_options=pacsv.ReadOptions(column_names=names, use_threads=False),
                           parse_options=pacsv.ParseOptions(ignore_empty_lines=True),
                           convert_options=pacsv.ConvertOptions(column_types=types,
                                                                strings_can_be_null=False))
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None, None
    if t.num_rows and any(c.null_count for c in t.columns):
        return None, None
    first = t.column(0).to_numpy()
    rest = np.column_stack([t.column(j).to_numpy() for j in range(1, ncol)]) if ncol > 1 \
        else np.empty((t.num_rows, 0))
    if not (np.isfinite(rest).all() and (first_int64 or np.isfinite(first).all())):
        return None, None
    return first, rest
