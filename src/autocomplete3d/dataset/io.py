"""The on-disk dataset schema (version 1): writer, loader and pilot-disjoint splits.

The schema is documented in ``SCHEMA.md`` next to this module. In short, a dataset is a
directory::

    DIR/manifest.json      what the dataset is (schema_version, generator, seed, counts, ...)
    DIR/motions.jsonl      one JSON object per motion: id, shape, file, source, pilot_id,
                           sample_rate_hz, n_samples, truth
    DIR/motions/<id>.csv   header ``t,vx,vy,vz,x,y,z,orbit_angle``; one row per joystick
                           sample: time (s), world-frame velocity command (m/s), vehicle
                           position (m, world ENU), true angle travelled round the shape
                           (rad; empty when unknown, e.g. a real flight)

Simulated datasets (``source == "sim"``) and flights recorded in the UI (``"ui"``) share it:
both write through :class:`MotionWriter`, which flushes every row so a crash loses nothing
already written, and registers the motion in ``motions.jsonl`` when it is closed.
"""

from __future__ import annotations

import json
import math
import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d import __version__
from autocomplete3d.types import SHAPES, Shape, parse_shape

__all__ = [
    "SCHEMA_VERSION",
    "DATASET_FORMAT",
    "CSV_COLUMNS",
    "SOURCES",
    "DatasetError",
    "Motion",
    "Dataset",
    "MotionWriter",
    "init_dataset",
    "load_dataset",
    "split_by_pilot",
]

SCHEMA_VERSION = 1
DATASET_FORMAT = "autocomplete3d.dataset"
CSV_COLUMNS = ("t", "vx", "vy", "vz", "x", "y", "z", "orbit_angle")
SOURCES = ("sim", "ui")
MANIFEST = "manifest.json"
INDEX = "motions.jsonl"
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")


class DatasetError(ValueError):
    """A dataset directory that cannot be used; the message names the file (and line)."""


def _generator() -> str:
    return f"autocomplete3d {__version__}"


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.flags.writeable = False
    return arr


# ----------------------------------------------------------------------------- values
@dataclass(frozen=True, eq=False)
class Motion:
    """One recorded or simulated motion.

    Parameters
    ----------
    id : unique name within the dataset.
    shape : its class.
    t : (n,) sample times, s.
    velocity : (n, 3) world-frame velocity command, m/s.
    position : (n, 3) vehicle position, m.
    orbit_angle : (n,) true angle travelled round the shape, rad, or ``None`` if unknown.
    pilot_id : who flew it (splits never share a pilot).
    source : "sim" or "ui".
    sample_rate_hz : nominal joystick rate, Hz.
    truth : everything else known about it (see SCHEMA.md).
    truncated : whether a torn last CSV row was dropped on loading.
    """

    id: str
    shape: Shape
    t: np.ndarray
    velocity: np.ndarray
    position: np.ndarray
    orbit_angle: np.ndarray | None
    pilot_id: str
    source: str
    sample_rate_hz: float
    truth: dict = field(default_factory=dict)
    truncated: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", parse_shape(self.shape))
        object.__setattr__(self, "t", _frozen(self.t))
        n = self.t.shape[0]
        if self.t.ndim != 1:
            raise ValueError(f"motion {self.id}: t must have shape (n,), got {self.t.shape}")
        for name in ("velocity", "position"):
            arr = _frozen(getattr(self, name))
            if arr.shape != (n, 3):
                raise ValueError(f"motion {self.id}: {name} must have shape ({n}, 3), "
                                 f"got {arr.shape}")
            object.__setattr__(self, name, arr)
        if self.orbit_angle is not None:
            oa = _frozen(self.orbit_angle)
            if oa.shape != (n,):
                raise ValueError(f"motion {self.id}: orbit_angle must have shape ({n},)")
            object.__setattr__(self, "orbit_angle", oa)
        if self.source not in SOURCES:
            raise ValueError(f"motion {self.id}: source must be one of {SOURCES}, "
                             f"got {self.source!r}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def task(self):
        """The :class:`~autocomplete3d.sim.orbits.OrbitTask` of a simulated motion (its
        intended orbit), or ``None`` if the truth does not hold one."""
        tr = self.truth
        if "primitive" not in tr or "direction" not in tr:
            return None
        from autocomplete3d.sim.orbits import OrbitTask
        from autocomplete3d.sim.world import primitive_from_dict

        return OrbitTask(
            primitive_from_dict(tr["primitive"]), int(tr["direction"]), int(tr["vertical"]),
            float(tr["standoff_m"]), float(tr["start_angle_rad"]),
            float(tr["start_height_m"]), float(tr["climb_per_rev_m"]),
            float(tr["revolutions"]),
        )


@dataclass(frozen=True, eq=False)
class Dataset:
    """A loaded dataset: its manifest, motions (in file order) and loading warnings."""

    root: Path
    manifest: dict
    motions: tuple[Motion, ...]
    warnings: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.motions)

    def __iter__(self) -> Iterator[Motion]:
        return iter(self.motions)

    def __getitem__(self, i: int) -> Motion:
        return self.motions[i]

    @property
    def class_counts(self) -> dict[str, int]:
        """Motions per class, in :data:`~autocomplete3d.types.SHAPES` order."""
        c = Counter(m.shape for m in self.motions)
        return {s.value: c.get(s, 0) for s in SHAPES}

    @property
    def pilot_ids(self) -> tuple[str, ...]:
        """The distinct pilots, sorted."""
        return tuple(sorted({m.pilot_id for m in self.motions}))

    def by_id(self, motion_id: str) -> Motion:
        """The motion called ``motion_id``; ``KeyError`` if none."""
        for m in self.motions:
            if m.id == motion_id:
                return m
        raise KeyError(motion_id)


# ----------------------------------------------------------------------------- writing
def init_dataset(root: str | Path, **manifest: Any) -> Path:
    """Create dataset directory ``root`` (with ``motions/``) and write its manifest.

    ``manifest`` adds or overrides fields; ``schema_version``, ``format`` and ``generator``
    are filled in. An existing manifest is updated, not replaced, so a UI can keep adding
    recordings to one dataset.
    """
    root = Path(root)
    (root / "motions").mkdir(parents=True, exist_ok=True)
    path = root / MANIFEST
    current: dict = {}
    if path.exists():
        current = _read_manifest(root)
    current.update({"schema_version": SCHEMA_VERSION, "format": DATASET_FORMAT})
    current.setdefault("generator", _generator())
    current.update(manifest)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(current, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(path)
    return root


def _num(x: float) -> str:
    """Shortest text that reads back as exactly the same float."""
    return repr(float(x))


class MotionWriter:
    """Write one motion, a row at a time, into a dataset directory.

    Every row is flushed as it is written, so what a recorder has written survives a crash
    (the loader drops a torn last row). :meth:`close` appends the motion's line to
    ``motions.jsonl``. Use it as a context manager; if the block raises, the motion is left
    unregistered (its CSV stays for inspection).

    Parameters
    ----------
    root : dataset directory; created with a minimal manifest if it has none.
    motion_id : unique name (letters, digits, ``_ . -``), also the CSV's name.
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
        self.relpath = f"motions/{motion_id}.csv"
        path = self.root / self.relpath
        if path.exists():
            raise ValueError(f"{path}: a motion called {motion_id!r} already exists")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(path, "x", encoding="utf-8", newline="")  # noqa: SIM115
        self._file.write(",".join(CSV_COLUMNS) + "\n")
        self._file.flush()
        self._n = 0
        self._t_last = -math.inf
        self._closed = False

    @property
    def n_samples(self) -> int:
        """Rows written so far."""
        return self._n

    def write_sample(self, t: float, v, p, orbit_angle: float | None = None) -> None:
        """Append one row: time ``t`` s, world velocity command ``v`` (3,) m/s, position
        ``p`` (3,) m and optionally the true ``orbit_angle`` rad."""
        if self._closed:
            raise ValueError(f"motion {self.motion_id} is already closed")
        t = float(t)
        if not math.isfinite(t) or t <= self._t_last:
            raise ValueError(f"t must be finite and increasing, got {t!r} after {self._t_last!r}")
        v = np.asarray(v, dtype=float).reshape(-1)
        p = np.asarray(p, dtype=float).reshape(-1)
        if v.shape != (3,) or p.shape != (3,):
            raise ValueError(f"v and p must have 3 components, got {v.shape} and {p.shape}")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(p))):
            raise ValueError(f"v and p must be finite at t={t!r}")
        oa = "" if orbit_angle is None else _num(orbit_angle)
        cells = [_num(t), *(_num(x) for x in v), *(_num(x) for x in p), oa]
        self._file.write(",".join(cells) + "\n")
        self._file.flush()
        self._t_last = t
        self._n += 1

    def write_flight(self, t, velocity, position, orbit_angle=None) -> None:
        """Write many rows: ``t`` (n,), ``velocity`` (n, 3), ``position`` (n, 3),
        ``orbit_angle`` (n,) or ``None``."""
        oa = [None] * len(t) if orbit_angle is None else orbit_angle
        for row in zip(t, velocity, position, oa, strict=True):
            self.write_sample(*row)

    def close(self) -> None:
        """Finish the CSV and register the motion in ``motions.jsonl`` (once)."""
        if self._closed:
            return
        self._closed = True
        self._file.close()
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

    def abort(self) -> None:
        """Stop without registering the motion."""
        if not self._closed:
            self._closed = True
            self._file.close()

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
    if version != SCHEMA_VERSION:
        raise DatasetError(
            f"{path}: schema_version {version!r} is not supported (this is version "
            f"{SCHEMA_VERSION})"
        )
    return manifest


def _read_csv(path: Path, where: str) -> tuple[np.ndarray, bool]:
    """Rows (n, 8) of a motion CSV (NaN where orbit_angle is empty) and whether a torn last
    row was dropped."""
    if not path.is_file():
        raise DatasetError(f"{path} ({where}): no such file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    lines = text.split("\n")
    header = [h.strip() for h in lines[0].split(",")]
    if tuple(header) != CSV_COLUMNS:
        raise DatasetError(f"{path} line 1: header must be {','.join(CSV_COLUMNS)}, "
                           f"got {lines[0]!r}")
    body = lines[1:]
    # Every complete row ends with a newline, so the text after the last one is torn.
    torn = body[-1] != ""
    body = body[:-1]
    rows = []
    for i, line in enumerate(body, start=2):
        cells = line.split(",")
        if len(cells) != len(CSV_COLUMNS):
            raise DatasetError(f"{path} line {i}: expected {len(CSV_COLUMNS)} cells, "
                               f"got {len(cells)}")
        try:
            row = [float(c) for c in cells[:-1]]
            row.append(float(cells[-1]) if cells[-1].strip() else math.nan)
        except ValueError:
            raise DatasetError(f"{path} line {i}: not a number in {line!r}") from None
        if not all(math.isfinite(x) for x in row[:-1]):
            raise DatasetError(f"{path} line {i}: values must be finite")
        rows.append(row)
    arr = np.array(rows, dtype=float).reshape(-1, len(CSV_COLUMNS))
    if arr.shape[0] > 1 and not np.all(np.diff(arr[:, 0]) > 0.0):
        k = int(np.flatnonzero(np.diff(arr[:, 0]) <= 0.0)[0]) + 3
        raise DatasetError(f"{path} line {k}: time does not increase")
    return arr, torn


_REQUIRED = ("id", "shape", "file", "source", "pilot_id")


def load_dataset(root: str | Path) -> Dataset:
    """Load the dataset in directory ``root``.

    Raises :class:`DatasetError` (a ``ValueError``) naming the file and line for a missing or
    garbled manifest, index line or CSV. A torn last CSV row (a recording that crashed) is
    dropped and reported in :attr:`Dataset.warnings`, as are CSVs no line refers to.
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: no such dataset directory")
    manifest = _read_manifest(root)
    index = root / INDEX
    motions: list[Motion] = []
    warnings: list[str] = []
    seen: set[str] = set()
    listed: set[str] = set()
    lines = index.read_text(encoding="utf-8").split("\n") if index.exists() else []
    for i, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        where = f"{INDEX} line {i}"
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
            shape = parse_shape(rec["shape"])
        except ValueError as exc:
            raise DatasetError(f"{index} line {i}: {exc}") from None
        if rec["source"] not in SOURCES:
            raise DatasetError(f"{index} line {i}: source must be one of {SOURCES}, "
                               f"got {rec['source']!r}")
        listed.add(str(rec["file"]))
        arr, torn = _read_csv(root / str(rec["file"]), where)
        if torn:
            warnings.append(f"{rec['file']}: dropped a torn last row")
        if arr.shape[0] < 1:
            warnings.append(f"{rec['file']}: no samples")
        oa = arr[:, 7]
        rate = rec.get("sample_rate_hz")
        motions.append(Motion(
            id=str(rec["id"]), shape=shape, t=arr[:, 0], velocity=arr[:, 1:4],
            position=arr[:, 4:7], orbit_angle=None if np.all(np.isnan(oa)) else oa,
            pilot_id=str(rec["pilot_id"]), source=rec["source"],
            sample_rate_hz=float("nan") if rate is None else float(rate),
            truth=dict(rec.get("truth") or {}), truncated=torn,
        ))
    files = {f"motions/{p.name}" for p in (root / "motions").glob("*.csv")}
    for orphan in sorted(files - listed):
        warnings.append(f"{orphan}: not listed in {INDEX} (an unfinished recording?)")
    return Dataset(root=root, manifest=manifest, motions=tuple(motions),
                   warnings=tuple(warnings))


# ----------------------------------------------------------------------------- splits
def split_by_pilot(
    data: Dataset | Iterable[Motion],
    fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
    seed: int = 0,
) -> tuple[tuple[Motion, ...], tuple[Motion, ...], tuple[Motion, ...]]:
    """Split motions into (train, val, test) with no pilot in two splits.

    Pilots are assigned greedily (largest first, ties in a seeded random order) to the split
    whose per-class counts fall furthest short of ``fractions``, so the classes are
    stratified as far as whole pilots allow. Motions keep their input order in each split.
    """
    motions = tuple(data.motions if isinstance(data, Dataset) else data)
    fr = np.asarray(fractions, dtype=float)
    if fr.shape != (3,) or np.any(~np.isfinite(fr)) or np.any(fr < 0.0) or abs(
        fr.sum() - 1.0
    ) > 1e-6:
        raise ValueError(f"fractions must be 3 non-negative numbers summing to 1, "
                         f"got {fractions!r}")
    by_pilot: dict[str, list[int]] = defaultdict(list)
    for i, m in enumerate(motions):
        by_pilot[m.pilot_id].append(i)
    wanted = int(np.count_nonzero(fr))
    if len(by_pilot) < wanted:
        raise ValueError(f"need at least {wanted} pilots for {wanted} non-empty splits, "
                         f"got {len(by_pilot)}")
    classes = {s: k for k, s in enumerate(SHAPES)}
    counts = {p: np.bincount([classes[motions[i].shape] for i in idx], minlength=3)
              for p, idx in by_pilot.items()}
    total = sum(counts.values())
    target = fr[:, None] * total[None, :]
    rng = np.random.default_rng(seed)
    pilots = sorted(by_pilot)
    order = rng.permutation(len(pilots))
    pilots = [pilots[k] for k in order]
    pilots.sort(key=lambda p: -int(counts[p].sum()))  # stable: ties keep the seeded order
    have = np.zeros((3, 3))
    assign: dict[str, int] = {}
    empty = [s for s in range(3) if fr[s] > 0]
    for p in pilots:
        c = counts[p]
        # Give every non-empty split a pilot while pilots remain for the others.
        remaining = len(pilots) - len(assign)
        need = [s for s in empty if have[s].sum() == 0]
        if need and remaining <= len(need):
            s_best = need[0]
        else:
            cost = []
            for s in range(3):
                if fr[s] == 0:
                    cost.append(math.inf)
                    continue
                trial = have.copy()
                trial[s] += c
                cost.append(float((((trial - target) / np.maximum(target, 1.0)) ** 2).sum()))
            s_best = int(np.argmin(cost))
        assign[p] = s_best
        have[s_best] += c
    out: tuple[list[Motion], list[Motion], list[Motion]] = ([], [], [])
    for m in motions:
        out[assign[m.pilot_id]].append(m)
    return tuple(out[0]), tuple(out[1]), tuple(out[2])
