"""Numeric CSV tables through pyarrow's C++ CSV reader and writer.

- :func:`write_csv_chunks`: a header line we write ourselves (pyarrow quotes header names), then
  the rows of each chunk of columns in order; float64 values are written in the shortest text
  that round-trips exactly (``repr``), integers as integers. The chunks come from an iterator, so
  a caller computes its columns chunk by chunk and no whole-table array or text is held at once.
  pyarrow's writer is single-threaded: on one thread each chunk is streamed straight into the
  file; with more (a table from ``2 * _ROWS_PER_THREAD`` rows, :func:`write_threads`) the chunks
  are formatted on a few threads (it releases the GIL), at most one more chunk's text than
  threads held, and written in order. :func:`write_csv_table`: whole columns, in chunks.
- :func:`read_float_table`: the rows of plain numeric CSV text as a float64 array, or ``None``
  when anything is off (a field that is not a number, a ragged row, non-finite values): the
  caller then parses line by line to name the bad line. pyarrow's own messages name rows of a
  block, not lines of the file.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from .atomic import atomic_path

#: rows per formatting thread: below 2x this a table is streamed by one thread straight into the
#: file (measured on a 51 000 x 28 trajectory, 2 busy cores: 4 threads 0.41 s CPU and +36 MB
#: of formatted text held at once, 1 thread 0.30-0.39 s and no text buffered; same bytes)
_ROWS_PER_THREAD = 100_000
_MAX_THREADS = 4


#: rows per chunk of a streamed table: a few MB of columns and text (64k x 31 float64: 16 MB,
#: ~40 MB of text), whatever the table's length
CHUNK_ROWS = 16_384


def write_threads(n_rows: int) -> int:
    """Formatting threads for a table of ``n_rows``: one below ``2 * _ROWS_PER_THREAD``."""
    return max(1, min(_MAX_THREADS, os.cpu_count() or 1, n_rows // _ROWS_PER_THREAD))


def row_slices(n_rows: int, rows: int | None = None) -> Iterator[slice]:
    """Consecutive slices of ``rows`` (default :data:`CHUNK_ROWS`) rows, the last one shorter,
    covering ``n_rows``."""
    rows = rows or CHUNK_ROWS
    return (slice(i, min(i + rows, n_rows)) for i in range(0, n_rows, rows))


def write_csv_table(path: str | Path, header: str, columns: Mapping[str, np.ndarray]) -> Path:
    """Write ``header`` + one line per row of ``columns`` (equal lengths), atomically."""
    n = len(next(iter(columns.values()))) if columns else 0
    chunks = ({k: v[sl] for k, v in columns.items()} for sl in row_slices(n))
    return write_csv_chunks(path, header, chunks, write_threads(n))


def write_csv_chunks(path: str | Path, header: str, chunks: Iterable[Mapping[str, np.ndarray]],
                     threads: int = 1) -> Path:
    """Write ``header`` + the rows of each chunk (columns of equal lengths, the same names in
    every chunk) in order, atomically; ``threads`` > 1 formats the chunks on that many threads."""
    path = Path(path)
    tables = (pa.table({k: np.ascontiguousarray(v) for k, v in c.items()}) for c in chunks)
    with atomic_path(path) as tmp, pa.OSFile(str(tmp), "wb") as fh:
        fh.write((header.rstrip("\n") + "\n").encode("utf-8"))
        if threads <= 1:
            for table in tables:
                pacsv.write_csv(table, fh, pacsv.WriteOptions(include_header=False))
        else:
            for buf in _formatted(tables, threads):
                fh.write(buf)
    return path


def _formatted(tables: Iterator[pa.Table], threads: int) -> Iterator[pa.Buffer]:
    """The CSV text of each table, in order, formatted on ``threads`` threads with at most
    ``threads + 1`` tables in flight (the text of a long table is never held whole)."""
    with ThreadPoolExecutor(threads) as pool:
        pending: deque = deque()
        for table in tables:
            pending.append(pool.submit(csv_bytes, table))
            if len(pending) > threads:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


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
                           read_options=pacsv.ReadOptions(column_names=names),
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
