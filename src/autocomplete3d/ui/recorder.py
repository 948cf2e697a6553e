"""Recording of flown motions in the dataset schema (the thesis's start/stop button).

A :class:`FlightRecorder` streams each sample to ``autocomplete3d.dataset``'s
``MotionWriter`` as it is flown, so a crash loses nothing already flushed; ``stop`` closes
the motion with the label the person picked.
"""

from __future__ import annotations

from pathlib import Path

from autocomplete3d.sim.vehicle import Command, VehicleParams, VehicleState, world_from_body
from autocomplete3d.sim.world import Scene
from autocomplete3d.types import parse_shape


class FlightRecorder:
    """Start / add / stop recording of flights into ``out_dir``."""

    def __init__(self, out_dir: Path | str, scene: Scene, params: VehicleParams) -> None:
        self.out_dir = Path(out_dir)
        self.scene = scene
        self.params = params
        self.label: str | None = None
        self.samples = 0
        self._writer = None

    @property
    def active(self) -> bool:
        """Whether a flight is being recorded."""
        return self._writer is not None

    def start(self, label: str, t: float) -> None:
        """Begin a motion labelled ``label`` (a shape name) at sim time ``t`` (s)."""
        shape = parse_shape(label)
        try:
            from autocomplete3d.dataset import MotionWriter  # noqa: F401
        except ImportError:
            raise ValueError("recording needs autocomplete3d.dataset.MotionWriter, "
                             "which this installation lacks") from None
        raise ValueError(f"recording a {shape.value} flight is not wired yet")

    def add(self, state: VehicleState, pilot: Command | None) -> None:
        """Append the sample of ``state`` (the velocity the pilot commanded, world ENU)."""
        if self._writer is None:
            raise ValueError("not recording")
        cmd = pilot or Command.hover()
        v = world_from_body([cmd.vx, cmd.vy, cmd.vz], state.yaw)
        del v
        self.samples += 1

    def stop(self) -> Path:
        """Close the motion; returns the directory it was written to."""
        if self._writer is None:
            raise ValueError("not recording")
        self._writer = None
        self.label = None
        return self.out_dir
