"""The columnar layout of schema version 2: motions' samples in Parquet files.

A sample file holds one row per joystick sample, the rows of each motion contiguous::

    motion_id  string   the motion's id (motions.jsonl's ``id``)
    t          double   time, s, increasing within a motion
    vx vy vz   double   the joystick velocity command in the world frame, m/s
    x y z      double   the vehicle position, m (world ENU, z up)
    orbit_angle double  the true angle travelled round the shape, rad (null when unknown)

Every value is stored as the float64 it was written as, so loading gives back the very
doubles. Pandas, polars, DuckDB or Hugging Face ``datasets`` read the file as it is. Files
are written whole under a temporary name and renamed into place, so a reader never sees a
half-written one.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.dataset.csv_layout import CSV_COLUMNS

__all__ = ["SAMPLE_COLUMNS", "ROW_GROUP_ROWS", "SampleFile", "SampleFileError", "sample_schema", "sample_table",
           "write_sample_file", "read_sample_file", "holds_motion"]

#: The columns of a sample file.
SAMPLE_COLUMNS = ("motion_id", *CSV_COLUMNS)
#: Rows per Parquet row group (about 200 motions).
ROW_GROUP_ROWS = 1 << 18
_UNITS = {"t": "s", "vx": "m/s", "vy": "m/s", "vz": "m/s", "x": "m", "y": "m", "z": "m",
          "orbit_angle": "rad"}


class SampleFileError(ValueError):
    """A sample file that cannot be used; the message names the file."""


def sample_schema():
    """The Arrow schema of a sample file (units in each float column's metadata)."""
    import pyarrow as pa

    fields = [pa.field("motion_id", pa.string(), nullable=False)]
    fields += [pa.field(c, pa.float64(), nullable=c == "orbit_angle",
                        metadata={"unit": _UNITS[c]}) for c in CSV_COLUMNS]
    return pa.schema(fields, metadata={"autocomplete3d.layout": "samples"})


def _parquet_writer(path: Path):
    """A Parquet writer of the sample schema: zstd, byte-stream-split floats (their bytes
    regrouped, which compresses doubles better), a dictionary for ``motion_id``."""
    import pyarrow.parquet as pq

    return pq.ParquetWriter(path, sample_schema(), compression="zstd",
                            use_dictionary=["motion_id"],
                            use_byte_stream_split=list(CSV_COLUMNS))


def sample_table(motion_id: str, rows: np.ndarray):
    """The rows (n, 8) of one motion as a table of the sample schema (NaN angle -> null)."""
    import pyarrow as pa

    cols = [pa.array(np.full(rows.shape[0], motion_id, dtype=object), pa.string())]
    cols += [pa.array(rows[:, k], pa.float64(), from_pandas=k == 7) for k in range(8)]
    return pa.Table.from_arrays(cols, schema=sample_schema())


def write_sample_file(path: Path, tables: Iterable) -> None:
    """Write ``tables`` (of the sample schema, in order) as one Parquet file of row groups of
    :data:`ROW_GROUP_ROWS` rows, renamed into place once whole."""
    import pyarrow as pa

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    pending: list = []
    n = 0
    written = False
    with _parquet_writer(tmp) as w:
        for tb in tables:
            pending.append(tb)
            n += tb.num_rows
            if n >= ROW_GROUP_ROWS:
                whole = pa.concat_tables(pending)
                full = n - n % ROW_GROUP_ROWS
                w.write_table(whole.slice(0, full), row_group_size=ROW_GROUP_ROWS)
                pending, n, written = [whole.slice(full)], n - full, True
        rest = pa.concat_tables(pending) if pending else sample_schema().empty_table()
        if rest.num_rows or not written:  # an empty motion still makes a valid file
            w.write_table(rest, row_group_size=ROW_GROUP_ROWS)
    tmp.replace(path)


@dataclass(frozen=True)
class SampleFile:
    """A Parquet file of the sample schema: its table, rows (n, 8) and each motion's span."""

    table: Any
    rows: np.ndarray
    spans: dict[str, tuple[int, int]]


def read_sample_file(path: Path, where: str) -> SampleFile:
    """Read and check the sample file ``path`` (``where`` names what refers to it).

    Raises :class:`SampleFileError` for a missing or unreadable file, a missing column, a
    column that is not floating point, a null id, a motion whose rows are split, a value not
    finite (``orbit_angle`` apart) or time that does not increase within a motion.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.is_file():
        raise SampleFileError(f"{path} ({where}): no such file")
    try:
        pf = pq.ParquetFile(path, read_dictionary=["motion_id"])
        missing = [c for c in SAMPLE_COLUMNS if c not in pf.schema_arrow.names]
        if missing:
            raise SampleFileError(f"{path}: missing column(s) {', '.join(missing)}")
        # Threads pay off across row groups; for a part file they cost more than the read.
        table = pf.read(columns=list(SAMPLE_COLUMNS), use_threads=pf.num_row_groups > 1)
    except (OSError, pa.ArrowException) as exc:
        raise SampleFileError(f"{path}: cannot be read as Parquet ({exc})") from None
    for c in CSV_COLUMNS:
        if not pa.types.is_floating(table.schema.field(c).type):
            raise SampleFileError(f"{path}: column {c} must hold floats, got "
                                  f"{table.schema.field(c).type}")
    ids = table.column("motion_id").combine_chunks()
    if ids.null_count:
        raise SampleFileError(f"{path}: motion_id is null in {ids.null_count} row(s)")
    if not isinstance(ids, pa.DictionaryArray):
        ids = ids.dictionary_encode()
    codes = ids.indices.to_numpy()
    names_ = ids.dictionary.to_pylist()
    starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]]) if codes.size else codes
    stops = np.r_[starts[1:], codes.size].astype(int)
    spans: dict[str, tuple[int, int]] = {}
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        mid = names_[codes[a]]
        if mid in spans:
            raise SampleFileError(f"{path}: the rows of motion {mid!r} are not contiguous")
        spans[mid] = (a, b)
    rows = np.column_stack([table.column(c).to_numpy().astype(float, copy=False)
                            for c in CSV_COLUMNS]) if table.num_rows else np.empty((0, 8))
    bad = ~np.isfinite(rows[:, :-1]).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise SampleFileError(f"{path} row {k}: values must be finite (motion "
                           f"{names_[codes[k]]!r})")
    dt = np.diff(rows[:, 0])
    within = codes[1:] == codes[:-1]
    if np.any(within & ~(dt > 0.0)):
        k = int(np.argmax(within & ~(dt > 0.0))) + 1
        raise SampleFileError(f"{path} row {k}: time does not increase (motion "
                           f"{names_[codes[k]]!r})")
    return SampleFile(table=table, rows=rows, spans=spans)


def holds_motion(path: Path, motion_id: str) -> bool:
    """Whether the sample file ``path`` has rows of ``motion_id`` (reads that column only)."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    ids = pq.ParquetFile(path).read(columns=["motion_id"]).column("motion_id")
    return bool(pc.any(pc.equal(ids, motion_id)).as_py())
