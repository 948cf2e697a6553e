"""Reading velocity and position logs.

Velocity logs are CSV with header ``t,vx,vy,vz`` (s; m/s; world frame ENU, z up); position
logs are CSV with header ``t,x,y,z`` (s; m). Extra columns are ignored. PX4 ULog, ROS bags
and MCAP files are read too (:mod:`autocomplete3d.logformats`, told apart by their first
bytes). Every way a file can be unusable is reported as a :class:`LogError` whose message is
one line naming the problem.
"""

from __future__ import annotations

import codecs
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

VELOCITY_COLUMNS = ("t", "vx", "vy", "vz")
POSITION_COLUMNS = ("t", "x", "y", "z")

#: Magnitudes beyond these are not a drone flight: a unit or parsing mistake.
MAX_ABS_VALUE = {"t": 1e7, "vx": 100.0, "vy": 100.0, "vz": 100.0, "x": 1e5, "y": 1e5, "z": 1e5}


class LogError(ValueError):
    """A log file that cannot be used; the message is one line naming the problem."""


@dataclass(frozen=True)
class Log:
    """A parsed log: times ``t`` (n,) in s and values (n, 3) in the file's columns."""

    path: str
    columns: tuple[str, ...]
    t: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def read_log(path: str | Path, columns: tuple[str, ...] = VELOCITY_COLUMNS) -> Log:
    """Read a CSV log with (at least) ``columns``; raise :class:`LogError` on any problem.

    Checks, in order: file exists and is readable, not empty, has a header with the columns,
    every cell numeric and finite (the first bad one named by line, column and value),
    magnitudes plausible, at least 2 data rows, and time strictly increasing.
    """
    p = Path(path)
    if not p.exists():
        raise LogError(f"{path}: no such file")
    if p.is_dir():
        raise LogError(f"{path}: is a directory, not a log file")
    try:
        data = p.read_bytes()  # bytes: the data rows go to Arrow as they are, not decoded
    except OSError as exc:
        raise LogError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    data = data.removeprefix(codecs.BOM_UTF8)
    if not data.strip():
        raise LogError(f"{path}: file is empty")
    head, _, body = data.lstrip().partition(b"\n")  # the header is the first non-blank line
    header = [h.strip().lower() for h in next(csv.reader([_text(path, head)]))]
    missing = [c for c in columns if c not in header]
    if missing:
        raise LogError(
            f"{path}: missing column(s) {', '.join(missing)}; expected header "
            f"{','.join(columns)} (found {','.join(header) or 'nothing'})"
        )
    idx = [header.index(c) for c in columns]
    out = _parse_fast(body, len(header), idx, columns)
    if out is None:  # something is wrong: the csv and cell-by-cell passes name it
        rows = [r for r in csv.reader(_text(path, body).splitlines()) if any(c.strip() for c in r)]
        if not rows:
            raise LogError(f"{path}: header only, no data rows")
        out = _parse_cells(path, rows, idx, columns)  # a bad cell is named before the count
        if len(rows) < 2:
            raise LogError(f"{path}: only {len(rows)} data row; need at least 2")
    t = out[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        bad = int(np.argmax(dt <= 0)) + 3
        raise LogError(f"{path}: line {bad}: time not strictly increasing")
    return Log(path=str(path), columns=tuple(columns), t=t.copy(), values=out[:, 1:].copy())


def read_velocity_log(path: str | Path, topic: str | None = None) -> Log:
    """Read a velocity log: CSV ``t,vx,vy,vz``, or a ULog, bag or MCAP file's ``topic``
    (:mod:`autocomplete3d.logformats`; velocities derived from positions where the topic
    holds only those). ``topic`` is ignored for CSV."""
    return _read_any(path, topic, VELOCITY_COLUMNS)


def read_position_log(path: str | Path, topic: str | None = None) -> Log:
    """Read a position log: CSV ``t,x,y,z``, or a ULog, bag or MCAP file's ``topic``
    (positions integrated from velocities, from the origin, where the topic holds only
    those). ``topic`` is ignored for CSV."""
    return _read_any(path, topic, POSITION_COLUMNS)


def _read_any(path: str | Path, topic: str | None, columns: tuple[str, ...]) -> Log:
    from autocomplete3d import logformats

    if logformats.detect_format(path) is logformats.LogFormat.CSV:
        return read_log(path, columns)
    track = logformats.read_track(path, topic)
    of = logformats.velocities_of if columns == VELOCITY_COLUMNS else logformats.positions_of
    t, values = of(track)
    if len(t) < 2:
        raise LogError(f"{path}: {len(t)} usable sample(s) on {track.source}; need at least 2 "
                       "(samples flagged invalid or not finite are left out)")
    for j, col in enumerate(columns[1:]):
        big = np.abs(values[:, j]) > MAX_ABS_VALUE[col]
        if np.any(big):
            i = int(np.argmax(big))
            raise LogError(f"{path}: sample {i} of {track.source}: {col}={values[i, j]:g} is "
                           f"implausibly large (|{col}| > {MAX_ABS_VALUE[col]:g})")
    if t[-1] > MAX_ABS_VALUE["t"]:
        raise LogError(f"{path}: {track.source} lasts {t[-1]:g} s (more than "
                       f"{MAX_ABS_VALUE['t']:g} s)")
    return Log(path=str(path), columns=tuple(columns), t=t, values=values)


def write_log(path: str | Path, t: np.ndarray, values: np.ndarray, columns: tuple[str, ...]) -> None:
    """Write a log with header ``columns`` (the first is time)."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape != (len(t), len(columns) - 1):
        raise ValueError(f"values must have shape ({len(t)}, {len(columns) - 1}), got {values.shape}")
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(columns) + "\n")
        for ti, row in zip(t, values, strict=True):
            f.write(f"{ti:.6f}," + ",".join(f"{v:.6f}" for v in row) + "\n")


def _text(path, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise LogError(f"{path}: cannot be read (UnicodeDecodeError)") from None


def _parse_fast(body: bytes, width: int, idx: list[int], columns: tuple[str, ...]) -> np.ndarray | None:
    """The data lines (``width`` cells each) parsed by Arrow's CSV reader, or ``None`` if
    anything is unusual (fewer than 2 rows, a row of another length, a cell that is not a
    number, a value not finite or implausibly large): the careful pass then names the problem.

    Arrow converts decimals exactly as Python's ``float`` does (to the nearest double); NumPy's
    reader, which calls the same slow correctly-rounding routine as ``float`` once per cell,
    took 2.4 times as long on logs of 17-digit numbers (``benchmarks/bench_predict.py``).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{i}" for i in range(width)]
    wanted = [names[k] for k in idx]
    try:
        table = pacsv.read_csv(
            pa.py_buffer(body),
            read_options=pacsv.ReadOptions(column_names=names, use_threads=False),
            convert_options=pacsv.ConvertOptions(
                include_columns=wanted, column_types={c: pa.float64() for c in wanted},
                null_values=[], strings_can_be_null=False, quoted_strings_can_be_null=False,
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError):
        return None
    if table.num_rows < 2 or table.num_columns != len(wanted):
        return None
    out = np.column_stack([table.column(c).to_numpy() for c in wanted])
    limits = np.array([MAX_ABS_VALUE.get(c, 1e7) for c in columns])
    if not np.all(np.isfinite(out)) or np.any(np.abs(out) > limits):
        return None
    return out


def _parse_cells(path, data: list[list[str]], idx: list[int], columns: tuple[str, ...]) -> np.ndarray:
    """Cell by cell; raises :class:`LogError` naming the line and column of the first bad one."""
    out = np.empty((len(data), len(columns)), dtype=float)
    for i, row in enumerate(data):
        line = i + 2
        for j, (col, k) in enumerate(zip(columns, idx, strict=True)):
            if k >= len(row):
                raise LogError(f"{path}: line {line}: missing value for column {col}")
            cell = row[k].strip()
            try:
                value = float(cell)
            except ValueError:
                raise LogError(
                    f"{path}: line {line}: non-numeric value {cell!r} in column {col}"
                ) from None
            if not math.isfinite(value):
                raise LogError(f"{path}: line {line}: {cell} in column {col} is not finite")
            if abs(value) > MAX_ABS_VALUE.get(col, 1e7):
                raise LogError(
                    f"{path}: line {line}: {col}={value:g} is implausibly large "
                    f"(|{col}| > {MAX_ABS_VALUE.get(col, 1e7):g})"
                )
            out[i, j] = value
    return out
