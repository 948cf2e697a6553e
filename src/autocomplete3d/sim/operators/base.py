"""What every operator of this package shares: how one is built and checked, its clock, its
mission's progress. How it flies is each operator's own (:mod:`.human`, :mod:`.autopilot`,
:mod:`.project`)."""

from __future__ import annotations

import math
from typing import ClassVar

from autocomplete3d.sim.operators.approach import Approach, Mission, Phase
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, VehicleParams, VehicleState

__all__ = ["Operator"]


class Operator:
    """A streaming operator flying ``approach`` and then ``task``; one ``step(t, state)`` per
    command it sends, at :attr:`control_rate_hz`.

    Parameters
    ----------
    params : how it flies (an instance of the subclass's ``params_type``).
    task : the orbit.
    approach : how it gets there first.
    vehicle_params : the vehicle's limits.
    seed : seed of everything random it does.
    """

    #: The parameters' class.
    params_type: ClassVar[type]
    mission: Mission

    def __init__(self, params, task: OrbitTask, approach: Approach,
                 vehicle_params: VehicleParams = TUM_SIMULATOR, seed: int | None = 0) -> None:
        name = self.params_type.__name__
        if not isinstance(params, self.params_type):
            article = "an" if name[0] in "AEIOU" else "a"
            raise ValueError(f"params must be {article} {name}, got {type(params).__name__}")
        if not isinstance(vehicle_params, VehicleParams):
            raise ValueError(
                f"vehicle_params must be a VehicleParams, got {type(vehicle_params).__name__}")
        self.params = params
        self.task = task
        self.approach = approach
        self.vehicle_params = vehicle_params
        self.seed = seed
        self._scale = vehicle_params.command_limits()  # the command of a full stick
        self.reset()

    @property
    def control_rate_hz(self) -> float:
        """How often it sends a command, Hz."""
        raise NotImplementedError

    def reset(self) -> None:
        """Back to before the first command, same seed."""
        raise NotImplementedError

    @property
    def done(self) -> bool:
        """Whether it has finished the task."""
        return self.mission.phase is Phase.DONE

    @property
    def orbit_start_t(self) -> float | None:
        """When the mission reached the orbit, s (``None`` before)."""
        return self.mission.orbit_start_t

    def _tick(self, t: float, state: VehicleState) -> tuple[float, float]:
        """``(t, dt)``: the time of this command as a float and the time since the last one
        (one control period for the first); raises ``ValueError`` on a bad ``state`` or a
        time that is not finite and increasing."""
        if not isinstance(state, VehicleState):
            raise ValueError(f"state must be a VehicleState, got {type(state).__name__}")
        t = float(t)
        if not math.isfinite(t) or (self._t_last is not None and t <= self._t_last):
            raise ValueError(f"t must be finite and increasing, got {t!r}")
        dt = 1.0 / self.control_rate_hz if self._t_last is None else t - self._t_last
        self._t_last = t
        return t, dt
