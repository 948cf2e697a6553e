"""The on-disk dataset schema (version 2): writer, loader, compaction and export.

The schema is documented in ``SCHEMA.md`` next to this module. In short, a dataset is a
directory::

    DIR/manifest.json        what the dataset is (schema_version, generator, seed, counts, ...)
    DIR/motions.jsonl        one JSON object per motion: id, shape, file, source, pilot_id,
                             sample_rate_hz, n_samples, truth
    DIR/samples.parquet      one row per joystick sample of every motion: motion_id, time (s),
                             world-frame velocity command (m/s), vehicle position (m, world
                             ENU), true angle travelled round the shape (rad; null when
                             unknown, e.g. a real flight); all float64
    DIR/parts/<id>.parquet   a closed motion not compacted into samples.parquet yet
    DIR/motions/<id>.csv     the row journal of a motion being recorded (deleted at close);
                             in a version-1 dataset, the motion itself

Simulated datasets (``source == "sim"``) and flights recorded in the UI (``"ui"``) share it:
both write through :class:`MotionWriter`. Rows streamed with ``write_sample`` are flushed to
the motion's journal one by one, so a crash loses nothing already written; ``close`` writes
the motion's part file (whole, by an atomic rename) and then registers it in
``motions.jsonl``, so a registered motion is always complete. :func:`compact_dataset` moves
the parts into ``samples.parquet`` in an order that leaves a loadable dataset at every step.
Version-1 datasets (one CSV per motion) load as they are; :func:`export_dataset` writes
either layout. The values (:class:`Motion`, :class:`Dataset`) and the pilot-disjoint
:func:`split_by_pilot` live in :mod:`.motion` and :mod:`.splits` and are exported from here.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d import __version__
from autocomplete3d.dataset.csv_layout import (
    CSV_COLUMNS,
    CsvError,
    csv_header,
    csv_row,
    read_motion_csv,
    write_motion_csv,
)
from autocomplete3d.dataset.motion import SOURCES, Dataset, Motion
from autocomplete3d.dataset.parquet_layout import (
    SAMPLE_COLUMNS,
    SampleFile,
    SampleFileError,
    holds_motion,
    read_sample_file,
    sample_schema,
    sample_table,
    write_sample_file,
)
from autocomplete3d.dataset.splits import split_by_pilot
from autocomplete3d.types import Shape, parse_shape

__all__ = [
    "SCHEMA_VERSION",
    "READABLE_SCHEMA_VERSIONS",
    "DATASET_FORMAT",
    "CSV_COLUMNS",
    "SAMPLE_COLUMNS",
    "SOURCES",
    "DatasetError",
    "Motion",
    "Dataset",
    "MotionWriter",
    "init_dataset",
    "load_dataset",
    "compact_dataset",
    "export_dataset",
    "split_by_pilot",
]

SCHEMA_VERSION = 2
#: Versions :func:`load_dataset` reads: 1 is the one-CSV-per-motion layout.
READABLE_SCHEMA_VERSIONS = (1, 2)
DATASET_FORMAT = "autocomplete3d.dataset"
MANIFEST = "manifest.json"
INDEX = "motions.jsonl"
SAMPLES = "samples.parquet"
PARTS = "parts"
JOURNALS = "motions"
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")


class DatasetError(ValueError):
    """A dataset directory that cannot be used; the message names the file (and line)."""


def _generator() -> str:
    return f"autocomplete3d {__version__}"


# ----------------------------------------------------------------------------- writing
def init_dataset(root: str | Path, **manifest: Any) -> Path:
    """Create dataset directory ``root`` and write its manifest.

    ``manifest`` adds or overrides fields; ``schema_version``, ``format`` and ``generator``
    are filled in. An existing manifest is updated, not replaced, so a UI can keep adding
    recordings to one dataset (a version-1 one becomes version 2: its CSV motions still load,
    new motions are written as Parquet).
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    path = root / MANIFEST
    current: dict = {}
    if path.exists():
        current = _read_manifest(root)
    current.update({"schema_version": SCHEMA_VERSION, "format": DATASET_FORMAT})
    current.setdefault("generator", _generator())
    current.update(manifest)
    _write_text_atomic(path, json.dumps(current, indent=2, sort_keys=True) + "\n")
    return root


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def _motion_exists(root: Path, motion_id: str) -> bool:
    """Whether ``root`` holds (or is recording) a motion called ``motion_id``."""
    if (root / JOURNALS / f"{motion_id}.csv").exists() or (
            root / PARTS / f"{motion_id}.parquet").exists():
        return True
    return (root / SAMPLES).exists() and holds_motion(root / SAMPLES, motion_id)


def _sample_file(path: Path, where: str) -> SampleFile:
    try:
        return read_sample_file(path, where)
    except SampleFileError as exc:
        raise DatasetError(str(exc)) from None


class MotionWriter:
    """Write one motion into a dataset directory, a row or a whole flight at a time.

    Rows given to :meth:`write_sample` are also appended to the motion's journal
    ``motions/<id>.csv`` and flushed one by one, so what a recorder has written survives a
    crash (the loader lists a journal that was never closed as a warning). :meth:`close`
    writes the motion to ``parts/<id>.parquet`` (whole, by an atomic rename), appends its
    line to ``motions.jsonl`` and deletes the journal; :func:`compact_dataset` later moves
    it into ``samples.parquet``. Use it as a context manager; if the block raises, the motion
    is left unregistered (a journal stays for inspection).

    Parameters
    ----------
    root : dataset directory; created with a minimal manifest if it has none.
    motion_id : unique name (letters, digits, ``_ . -``), also its files' names.
    shape : the motion's class.
    source : "sim" or "ui".
    pilot_id : who flies.
    sample_rate_hz : nominal joystick rate, Hz.
    truth : JSON-serialisable facts about the motion (see SCHEMA.md).
    """

    def __init__(
        self,
        root: str | Path,
        motion_id: str,
        shape: Shape | str,
        *,
        source: str = "ui",
        pilot_id: str = "unknown",
        sample_rate_hz: float = float("nan"),
        truth: dict | None = None,
    ) -> None:
        if not isinstance(motion_id, str) or not _ID_RE.match(motion_id):
            raise ValueError(f"motion_id must be 1-128 letters, digits, '_', '.', '-', "
                             f"got {motion_id!r}")
        if source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {source!r}")
        if not isinstance(pilot_id, str) or not pilot_id:
            raise ValueError(f"pilot_id must be a non-empty string, got {pilot_id!r}")
        self.root = Path(root)
        self.motion_id = motion_id
        self.shape = parse_shape(shape)
        self.source = source
        self.pilot_id = pilot_id
        self.sample_rate_hz = float(sample_rate_hz)
        self.truth = dict(truth or {})
        json.dumps(self.truth)  # fail now, not at close, if it is not serialisable
        if not (self.root / MANIFEST).exists():
            init_dataset(self.root, source=source)
        elif _read_manifest(self.root).get("schema_version") != SCHEMA_VERSION:
            init_dataset(self.root)  # a version-1 dataset gains a Parquet motion
        if _motion_exists(self.root, motion_id):
            raise ValueError(f"{self.root}: a motion called {motion_id!r} already exists")
        self.relpath = f"{PARTS}/{motion_id}.parquet"
        self.journal_path = self.root / JOURNALS / f"{motion_id}.csv"
        self._chunks: list[np.ndarray] = []  # (k, 8) blocks, orbit_angle NaN when unknown
        self._rows: list[list[float]] = []  # rows streamed since the last block
        self._journal = None
        self._n = 0
        self._t_last = -math.inf
        self._closed = False

    @property
    def n_samples(self) -> int:
        """Rows written so far."""
        return self._n

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"motion {self.motion_id} is already closed")

    def write_sample(self, t: float, v, p, orbit_angle: float | None = None) -> None:
        """Append one row: time ``t`` s, world velocity command ``v`` (3,) m/s, position
        ``p`` (3,) m and optionally the true ``orbit_angle`` rad; flushed to the journal."""
        self._check_open()
        t = float(t)
        if not math.isfinite(t) or t <= self._t_last:
            raise ValueError(f"t must be finite and increasing, got {t!r} after {self._t_last!r}")
        v = np.asarray(v, dtype=float).reshape(-1)
        p = np.asarray(p, dtype=float).reshape(-1)
        if v.shape != (3,) or p.shape != (3,):
            raise ValueError(f"v and p must have 3 components, got {v.shape} and {p.shape}")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(p))):
            raise ValueError(f"v and p must be finite at t={t!r}")
        oa = None if orbit_angle is None else float(orbit_angle)
        if self._journal is None:
            self._open_journal()
        self._journal.write(csv_row(t, v, p, oa))
        self._journal.flush()
        self._rows.append([t, *v.tolist(), *p.tolist(), math.nan if oa is None else oa])
        self._t_last = t
        self._n += 1

    def _open_journal(self) -> None:
        self.journal_path.parent.mkdir(parents=True, exist_ok=True)
        self._journal = open(self.journal_path, "x", encoding="utf-8", newline="")  # noqa: SIM115
        self._journal.write(csv_header())
        for block in self._chunks:  # rows given by write_flight before streaming began
            for r in block.tolist():
                self._journal.write(csv_row(r[0], r[1:4], r[4:7],
                                            None if math.isnan(r[7]) else r[7]))
        self._journal.flush()

    def write_flight(self, t, velocity, position, orbit_angle=None) -> None:
        """Write many rows: ``t`` (n,), ``velocity`` (n, 3), ``position`` (n, 3),
        ``orbit_angle`` (n,) or ``None``; checked as :meth:`write_sample` checks one."""
        self._check_open()
        if self._journal is not None:
            oa = [None] * len(t) if orbit_angle is None else orbit_angle
            for row in zip(t, velocity, position, oa, strict=True):
                self.write_sample(*row)
            return
        t = np.asarray(t, dtype=float).reshape(-1)
        n = t.shape[0]
        v = np.asarray(velocity, dtype=float)
        p = np.asarray(position, dtype=float)
        if v.shape != (n, 3) or p.shape != (n, 3):
            raise ValueError(f"velocity and position must have shape ({n}, 3), "
                             f"got {v.shape} and {p.shape}")
        oa = np.full(n, math.nan) if orbit_angle is None else np.array(
            [math.nan if a is None else a for a in orbit_angle], dtype=float)
        if oa.shape != (n,):
            raise ValueError(f"orbit_angle must have shape ({n},), got {oa.shape}")
        if n == 0:
            return
        steps = np.diff(np.concatenate([[self._t_last], t]))
        bad = ~np.isfinite(t) | ~(steps > 0.0)
        if bad.any():
            k = int(np.argmax(bad))
            before = self._t_last if k == 0 else float(t[k - 1])
            raise ValueError(f"t must be finite and increasing, got {float(t[k])!r} "
                             f"after {before!r}")
        bad = ~(np.isfinite(v).all(axis=1) & np.isfinite(p).all(axis=1))
        if bad.any():
            raise ValueError(f"v and p must be finite at t={float(t[int(np.argmax(bad))])!r}")
        self._flush_rows()
        self._chunks.append(np.column_stack([t, v, p, oa]))
        self._t_last = float(t[-1])
        self._n += n

    def _flush_rows(self) -> None:
        if self._rows:
            self._chunks.append(np.array(self._rows, dtype=float).reshape(-1, 8))
            self._rows = []

    def close(self) -> None:
        """Write the motion's part file and register it in ``motions.jsonl`` (once)."""
        if self._closed:
            return
        self._closed = True
        if self._journal is not None:
            self._journal.close()
        self._flush_rows()
        rows = np.concatenate(self._chunks) if self._chunks else np.empty((0, 8))
        self._chunks = []
        write_sample_file(self.root / self.relpath, [sample_table(self.motion_id, rows)])
        line = {
            "id": self.motion_id,
            "shape": self.shape.value,
            "file": self.relpath,
            "source": self.source,
            "pilot_id": self.pilot_id,
            "sample_rate_hz": self.sample_rate_hz if math.isfinite(self.sample_rate_hz)
            else None,
            "n_samples": self._n,
            "truth": self.truth,
        }
        with open(self.root / INDEX, "a", encoding="utf-8") as f:
            f.write(json.dumps(line, sort_keys=True) + "\n")
            f.flush()
        if self._journal is not None:
            self.journal_path.unlink(missing_ok=True)

    def abort(self) -> None:
        """Stop without registering the motion (a journal stays)."""
        if not self._closed:
            self._closed = True
            self._chunks, self._rows = [], []
            if self._journal is not None:
                self._journal.close()

    def __enter__(self) -> MotionWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# ----------------------------------------------------------------------------- loading
def _read_manifest(root: Path) -> dict:
    path = root / MANIFEST
    if not path.is_file():
        raise DatasetError(f"{path}: no manifest; is {root} a dataset directory?")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(manifest, dict):
        raise DatasetError(f"{path}: must hold a JSON object")
    version = manifest.get("schema_version")
    if version not in READABLE_SCHEMA_VERSIONS:
        raise DatasetError(
            f"{path}: schema_version {version!r} is not supported (this reads versions "
            f"{', '.join(map(str, READABLE_SCHEMA_VERSIONS))})"
        )
    return manifest


_REQUIRED = ("id", "shape", "file", "source", "pilot_id")


def _read_index(root: Path) -> list[tuple[int, dict]]:
    """The (line number, record) of every motion in ``motions.jsonl``, checked."""
    index = root / INDEX
    lines = index.read_text(encoding="utf-8").split("\n") if index.exists() else []
    out: list[tuple[int, dict]] = []
    seen: set[str] = set()
    for i, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            rec = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{index} line {i}: not valid JSON ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise DatasetError(f"{index} line {i}: must be a JSON object")
        missing = [k for k in _REQUIRED if k not in rec]
        if missing:
            raise DatasetError(f"{index} line {i}: missing {', '.join(missing)}")
        if rec["id"] in seen:
            raise DatasetError(f"{index} line {i}: duplicate motion id {rec['id']!r}")
        seen.add(rec["id"])
        try:
            rec["shape"] = parse_shape(rec["shape"])
        except ValueError as exc:
            raise DatasetError(f"{index} line {i}: {exc}") from None
        if rec["source"] not in SOURCES:
            raise DatasetError(f"{index} line {i}: source must be one of {SOURCES}, "
                               f"got {rec['source']!r}")
        if not str(rec["file"]).endswith((".csv", ".parquet")):
            raise DatasetError(f"{index} line {i}: file must be a .csv or .parquet path, "
                               f"got {rec['file']!r}")
        out.append((i, rec))
    return out


def load_dataset(root: str | Path) -> Dataset:
    """Load the dataset in directory ``root`` (schema version 1 or 2).

    Raises :class:`DatasetError` (a ``ValueError``) naming the file and line for a missing or
    garbled manifest, index line, CSV or Parquet file. A torn last row of a version-1 CSV (a
    recording that crashed) is dropped and reported in :attr:`Dataset.warnings`, as are
    journals and part files no line refers to (recordings that never closed).
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: no such dataset directory")
    manifest = _read_manifest(root)
    motions: list[Motion] = []
    warnings: list[str] = []
    files: dict[str, SampleFile] = {}
    for i, rec in _read_index(root):
        where = f"{INDEX} line {i}"
        file = str(rec["file"])
        torn = False
        if file.endswith(".csv"):
            try:
                arr, torn = read_motion_csv(root / file, where)
            except CsvError as exc:
                raise DatasetError(str(exc)) from None
            if torn:
                warnings.append(f"{file}: dropped a torn last row")
        else:
            if file not in files:
                files[file] = _sample_file(root / file, where)
            sf = files[file]
            a, b = sf.spans.get(rec["id"], (0, 0))
            arr = sf.rows[a:b]
            n = rec.get("n_samples")
            if isinstance(n, int) and n != arr.shape[0]:
                raise DatasetError(f"{root / file} ({where}): motion {rec['id']!r} has "
                                   f"{arr.shape[0]} rows, the index says {n}")
        if arr.shape[0] < 1:
            warnings.append(f"{file}: no samples")
        oa = arr[:, 7]
        rate = rec.get("sample_rate_hz")
        motions.append(Motion(
            id=str(rec["id"]), shape=rec["shape"], t=arr[:, 0], velocity=arr[:, 1:4],
            position=arr[:, 4:7], orbit_angle=None if np.all(np.isnan(oa)) else oa,
            pilot_id=str(rec["pilot_id"]), source=rec["source"],
            sample_rate_hz=float("nan") if rate is None else float(rate),
            truth=dict(rec.get("truth") or {}), truncated=torn,
        ))
    listed = {m.id for m in motions}  # a journal left by a crash after close is no orphan
    for folder, suffix in ((JOURNALS, ".csv"), (PARTS, ".parquet")):
        for p in sorted((root / folder).glob(f"*{suffix}")):
            if p.stem not in listed:
                warnings.append(f"{folder}/{p.name}: not listed in {INDEX} "
                                "(an unfinished recording?)")
    return Dataset(root=root, manifest=manifest, motions=tuple(motions),
                   warnings=tuple(warnings))


# ----------------------------------------------------------------------------- compaction
def compact_dataset(root: str | Path) -> Path:
    """Move every motion kept in a part file into ``samples.parquet``; returns its path.

    The new ``samples.parquet`` (every motion it held, then the parts, in index order) is
    written whole and renamed into place, then ``motions.jsonl`` is rewritten (atomically) to
    point at it, then the parts are deleted: a crash at any step leaves a dataset that loads
    the same motions. Motions in version-1 CSVs stay where they are. One writer at a time.
    """
    root = Path(root)
    _read_manifest(root)
    records = _read_index(root)
    if not any(str(r["file"]).startswith(f"{PARTS}/") for _, r in records):
        return root / SAMPLES
    files: dict[str, SampleFile] = {}
    moved: list[dict] = []

    def slices():
        for i, rec in records:
            file = str(rec["file"])
            if not file.endswith(".parquet"):
                continue
            if file not in files:
                files[file] = _sample_file(root / file, f"{INDEX} line {i}")
            sf = files[file]
            a, b = sf.spans.get(rec["id"], (0, 0))
            moved.append(rec)
            yield sf.table.slice(a, b - a).cast(sample_schema())

    write_sample_file(root / SAMPLES, slices())
    lines = []
    for _, rec in records:
        rec = {**rec, "shape": rec["shape"].value}
        if str(rec["file"]).endswith(".parquet"):
            rec["file"] = SAMPLES
        lines.append(json.dumps(rec, sort_keys=True) + "\n")
    _write_text_atomic(root / INDEX, "".join(lines))
    for rec in moved:
        if str(rec["file"]).startswith(f"{PARTS}/"):
            (root / str(rec["file"])).unlink(missing_ok=True)
    for folder in (PARTS, JOURNALS):
        try:
            (root / folder).rmdir()  # only if empty
        except OSError:
            pass
    return root / SAMPLES


# ----------------------------------------------------------------------------- export
def _index_line(m: Motion, file: str) -> str:
    rec = {"id": m.id, "shape": m.shape.value, "file": file, "source": m.source,
           "pilot_id": m.pilot_id,
           "sample_rate_hz": m.sample_rate_hz if math.isfinite(m.sample_rate_hz) else None,
           "n_samples": len(m), "truth": m.truth}
    return json.dumps(rec, sort_keys=True) + "\n"


def _rows_of(m: Motion) -> np.ndarray:
    oa = np.full(len(m), math.nan) if m.orbit_angle is None else m.orbit_angle
    return np.column_stack([m.t, m.velocity, m.position, oa]).reshape(-1, 8)


def export_dataset(src: str | Path | Dataset, out: str | Path, layout: str = "csv") -> Path:
    """Write the dataset ``src`` (a directory or a loaded :class:`Dataset`) to the new
    directory ``out`` in ``layout`` ``"csv"`` (schema version 1: one CSV per motion, for
    tools that want text) or ``"parquet"`` (version 2, one ``samples.parquet``).

    Every motion, its index fields and the manifest are kept; loading ``out`` gives the same
    arrays. ``out`` must not exist or be an empty directory.
    """
    if layout not in ("csv", "parquet"):
        raise ValueError(f"layout must be 'csv' or 'parquet', got {layout!r}")
    ds = src if isinstance(src, Dataset) else load_dataset(src)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"out {str(out)!r} already exists and is not an empty directory")
    out.mkdir(parents=True, exist_ok=True)
    manifest = {**ds.manifest, "schema_version": 1 if layout == "csv" else SCHEMA_VERSION}
    lines = []
    if layout == "csv":
        (out / JOURNALS).mkdir()
        for m in ds.motions:
            file = f"{JOURNALS}/{m.id}.csv"
            write_motion_csv(out / file, m.t, m.velocity, m.position, m.orbit_angle)
            lines.append(_index_line(m, file))
    else:
        write_sample_file(out / SAMPLES, (sample_table(m.id, _rows_of(m))
                                              for m in ds.motions))
        lines = [_index_line(m, SAMPLES) for m in ds.motions]
    (out / INDEX).write_text("".join(lines), encoding="utf-8")
    _write_text_atomic(out / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return out
