"""Recording of flown motions in the dataset schema (the thesis's start/stop button).

A :class:`FlightRecorder` streams each sample to :class:`autocomplete3d.dataset.io.MotionWriter`
as it is flown, whose journal ``motions/<id>.csv`` is flushed row by row, so a crash loses
nothing already written (the journal of a recording that never closed stays on disk and the
loader lists it as a warning); ``stop`` registers the motion in ``motions.jsonl`` with the
label the person picked and compacts it into the dataset's ``samples.parquet``. The
directory is an ordinary dataset (``source`` "ui"): ``load_dataset`` and training read it
like a generated one.

Each row is one simulation tick: time (s), the velocity command sent to the vehicle rotated
into the world frame (m/s; the pilot's stick in manual flight, the autopilot's when it flies)
and the vehicle position (m) at that time.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from autocomplete3d.dataset.io import MotionWriter, compact_dataset, init_dataset
from autocomplete3d.sim.vehicle import Command, VehicleParams, VehicleState, world_from_body
from autocomplete3d.sim.world import Scene
from autocomplete3d.types import parse_shape


class FlightRecorder:
    """Start / add / stop recordings of flights into the dataset directory ``out_dir``.

    Parameters
    ----------
    out_dir : dataset directory (created with a manifest on the first recording).
    scene : the scene flown (stored in each motion's ``truth``).
    params : the vehicle flown.
    session_id : names the motions ``ui-<session_id>-<n>``.
    pilot_id : who flies (dataset splits keep one pilot in one split).
    sample_rate_hz : the simulation rate, one row per tick.
    """

    def __init__(self, out_dir: Path | str, scene: Scene, params: VehicleParams, *,
                 session_id: str = "session", pilot_id: str = "ui-pilot",
                 sample_rate_hz: float = float("nan")) -> None:
        self.out_dir = Path(out_dir)
        self.scene = scene
        self.params = params
        self.session_id = session_id
        self.pilot_id = pilot_id
        self.sample_rate_hz = float(sample_rate_hz)
        self.label: str | None = None
        self.count = 0
        self._writer: MotionWriter | None = None
        self._t0 = math.nan
        self._states: set[str] = set()
        self._collided = False

    @property
    def active(self) -> bool:
        """Whether a flight is being recorded."""
        return self._writer is not None

    @property
    def samples(self) -> int:
        """Rows written to the current recording (0 when idle)."""
        return 0 if self._writer is None else self._writer.n_samples

    def start(self, label: str, t: float, info: dict[str, Any] | None = None) -> str:
        """Begin a motion labelled ``label`` (a shape name) at sim time ``t`` (s); returns its id."""
        shape = parse_shape(label)
        if self._writer is not None:
            raise ValueError("already recording; stop first")
        self.count += 1
        motion_id = f"ui-{self.session_id}-{self.count:03d}"
        if not (self.out_dir / "manifest.json").exists():
            init_dataset(self.out_dir, source="ui")
        truth = {
            "scene": json.loads(self.scene.to_json()),
            "vehicle": self.params.name,
            "label_from": "pilot",
            "start_time_s": float(t),
            **(info or {}),
        }
        self._writer = MotionWriter(self.out_dir, motion_id, shape, source="ui",
                                    pilot_id=self.pilot_id, sample_rate_hz=self.sample_rate_hz,
                                    truth=truth)
        self.label = shape.value
        self._t0 = float(t)
        self._states = set()
        self._collided = False
        return motion_id

    def add(self, state: VehicleState, command: Command, assistant_state: str = "manual") -> None:
        """Append the row of ``state`` and the ``command`` (body frame) flown from it."""
        if self._writer is None:
            raise ValueError("not recording")
        v = world_from_body([command.vx, command.vy, command.vz], state.yaw)
        self._writer.write_sample(state.t, v, state.position)
        self._states.add(assistant_state)
        self._collided = self._collided or state.collided

    def stop(self) -> Path:
        """Close the motion, register it and compact it into the dataset; returns the path
        of the file that holds it (``samples.parquet``)."""
        if self._writer is None:
            raise ValueError("not recording")
        w = self._writer
        w.truth.update({"assistant_states": sorted(self._states), "collided": self._collided,
                        "n_samples": w.n_samples})
        w.close()
        self._writer = None
        self.label = None
        return compact_dataset(self.out_dir)

    def abort(self) -> None:
        """Stop without registering (the rows written stay on disk)."""
        if self._writer is not None:
            self._writer.abort()
            self._writer = None
            self.label = None
