"""The one-CSV-per-motion text layout: schema version 1, the row journal, the CSV export.

A motion in this layout is ``motions/<id>.csv`` with header ``t,vx,vy,vz,x,y,z,orbit_angle``
and one row per sample, numbers in Python's shortest round-trip form (so reading gives the
very doubles written) and ``orbit_angle`` empty when unknown. Three things use it: datasets
of schema version 1 (read as they are), the journal a recording streams its rows to until it
is closed (flushed row by row, so a crash keeps them), and ``autocomplete3d dataset export
--csv``. Rows are split and converted by Arrow's CSV reader; only a file Arrow refuses is
read again cell by cell, to name the line at fault.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["CSV_COLUMNS", "CsvError", "csv_header", "csv_row", "read_motion_csv",
           "write_motion_csv"]

CSV_COLUMNS = ("t", "vx", "vy", "vz", "x", "y", "z", "orbit_angle")


class CsvError(ValueError):
    """A motion CSV that cannot be used; the message names the file and line."""


def csv_header() -> str:
    """The header line, with its ``\\n``."""
    return ",".join(CSV_COLUMNS) + "\n"


def _num(x: float) -> str:
    """Shortest text that reads back as exactly the same float."""
    return repr(float(x))


def csv_row(t: float, v, p, orbit_angle: float | None) -> str:
    """One row, with its ``\\n``: time, velocity (3,), position (3,), orbit angle or empty."""
    oa = "" if orbit_angle is None else _num(orbit_angle)
    return ",".join([_num(t), *(_num(x) for x in v), *(_num(x) for x in p), oa]) + "\n"


def write_motion_csv(path: Path, t, velocity, position, orbit_angle) -> None:
    """Write a whole motion (``orbit_angle`` (n,) with NaN where unknown, or ``None``)."""
    oa = [None] * len(t) if orbit_angle is None else [
        None if math.isnan(a) else a for a in np.asarray(orbit_angle, dtype=float).tolist()]
    with open(path, "x", encoding="utf-8", newline="") as f:
        f.write(csv_header())
        for ti, v, p, a in zip(np.asarray(t, dtype=float).tolist(),
                               np.asarray(velocity, dtype=float).tolist(),
                               np.asarray(position, dtype=float).tolist(), oa, strict=True):
            f.write(csv_row(ti, v, p, a))


def read_motion_csv(path: Path, where: str) -> tuple[np.ndarray, bool]:
    """Rows (n, 8) of a motion CSV (NaN where ``orbit_angle`` is empty) and whether a torn
    last row (text after the last ``\\n``: a crash mid-row) was dropped.

    Raises :class:`CsvError` naming ``path`` (and ``where`` it was referred from) and the
    line for a missing file, a wrong header, a row of another length, a cell that is not a
    number, a value not finite (``orbit_angle`` apart) or time that does not increase.
    """
    if not path.is_file():
        raise CsvError(f"{path} ({where}): no such file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CsvError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    head, _, rest = data.partition(b"\n")
    try:
        header_text = head.decode("utf-8")
    except UnicodeDecodeError:
        raise CsvError(f"{path}: cannot be read (UnicodeDecodeError)") from None
    if tuple(h.strip() for h in header_text.split(",")) != CSV_COLUMNS:
        raise CsvError(f"{path} line 1: header must be {','.join(CSV_COLUMNS)}, "
                       f"got {header_text!r}")
    end = rest.rfind(b"\n") + 1  # every complete row ends with a newline
    body, torn = rest[:end], rest[end:] != b""
    if not body:
        return np.empty((0, len(CSV_COLUMNS))), torn
    arr = _parse_fast(body)
    if arr is None:
        arr = _parse_careful(path, body)
    bad = ~np.isfinite(arr[:, :-1]).all(axis=1)
    if bad.any():
        raise CsvError(f"{path} line {int(np.argmax(bad)) + 2}: values must be finite")
    dt = np.diff(arr[:, 0])
    if np.any(dt <= 0.0):
        raise CsvError(f"{path} line {int(np.argmax(dt <= 0.0)) + 3}: time does not increase")
    return arr, torn


def _read_arrow(body: bytes, types, bad_rows: list):
    import pyarrow as pa
    import pyarrow.csv as pacsv

    def invalid(row) -> str:
        bad_rows.append(row)
        return "skip"

    return pacsv.read_csv(
        pa.py_buffer(body),
        read_options=pacsv.ReadOptions(column_names=list(CSV_COLUMNS), use_threads=False),
        parse_options=pacsv.ParseOptions(invalid_row_handler=invalid, ignore_empty_lines=False),
        convert_options=pacsv.ConvertOptions(
            column_types=dict.fromkeys(CSV_COLUMNS, types), null_values=[""],
            strings_can_be_null=False, quoted_strings_can_be_null=False),
    )


def _parse_fast(body: bytes) -> np.ndarray | None:
    """Arrow's parse of the rows (to the nearest double, as ``float`` does), or ``None`` if
    a row is malformed or a cell other than ``orbit_angle`` is empty or not a number."""
    import pyarrow as pa

    bad_rows: list = []
    try:
        table = _read_arrow(body, pa.float64(), bad_rows)
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError):
        return None
    if bad_rows or any(table.column(c).null_count for c in CSV_COLUMNS[:-1]):
        return None
    return np.column_stack([table.column(c).to_numpy() for c in CSV_COLUMNS])


def _parse_careful(path: Path, body: bytes) -> np.ndarray:
    """The rows cell by cell; raises :class:`CsvError` naming the first bad line."""
    import pyarrow as pa

    bad_rows: list = []
    try:
        table = _read_arrow(body, pa.string(), bad_rows)
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise CsvError(f"{path}: cannot be read ({exc})") from None
    if bad_rows:
        row = bad_rows[0]
        raise CsvError(f"{path} line {row.number + 1}: expected {len(CSV_COLUMNS)} cells, "
                       f"got {row.actual_columns}")
    cols = [table.column(c).to_pylist() for c in CSV_COLUMNS]
    out = np.empty((table.num_rows, len(CSV_COLUMNS)))
    for i, cells in enumerate(zip(*cols, strict=True)):
        try:
            out[i, :-1] = [float(c) for c in cells[:-1]]
            out[i, -1] = float(cells[-1]) if cells[-1].strip() else math.nan
        except ValueError:
            raise CsvError(f"{path} line {i + 2}: not a number in "
                           f"{','.join(cells)!r}") from None
    return out
