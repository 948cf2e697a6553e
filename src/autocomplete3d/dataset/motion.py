"""The values of a dataset: a :class:`Motion` (one recorded or simulated flight, its arrays
frozen) and a loaded :class:`Dataset`; :mod:`autocomplete3d.dataset.io` reads and writes them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autocomplete3d.types import SHAPES, Shape, parse_shape, read_only

__all__ = ["SOURCES", "Motion", "Dataset"]

#: Where a motion comes from: the simulator (``dataset generate``) or the UI's recorder.
SOURCES = ("sim", "ui")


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
        object.__setattr__(self, "t", read_only(self.t))
        n = self.t.shape[0]
        if self.t.ndim != 1:
            raise ValueError(f"motion {self.id}: t must have shape (n,), got {self.t.shape}")
        for name in ("velocity", "position"):
            arr = read_only(getattr(self, name))
            if arr.shape != (n, 3):
                raise ValueError(f"motion {self.id}: {name} must have shape ({n}, 3), "
                                 f"got {arr.shape}")
            object.__setattr__(self, name, arr)
        if self.orbit_angle is not None:
            oa = read_only(self.orbit_angle)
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
