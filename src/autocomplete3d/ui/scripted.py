"""A server-side pilot for a fly session: the demo's simulated pilot instead of the browser.

:class:`ScriptedPilot` is the input source of ``autocomplete3d demo --ui``: the
:class:`~autocomplete3d.sim.pilots.SimulatedPilot` of the headless demo with its
:class:`~autocomplete3d.sim.assisted.PilotBehaviour` (accept the right suggestion, reject a
wrong one and fly on), through :class:`~autocomplete3d.sim.assisted.AssistedPilot`, the very
decisions :func:`~autocomplete3d.sim.assisted.fly_assisted` makes. The session asks it for the
pilot's sample times, input and answers, and for the vehicle (seeded and placed as the headless
flight's); with an unthreaded assistant and ``sim_rate_hz`` that of ``fly_assisted``, the run is
that flight. It logs the run and, ``hover_after_s`` after the task is covered, hands the
:class:`~autocomplete3d.sim.assisted.AssistedFlight` to ``on_finish`` (once a run; a reset
starts the run again); the pilot then holds centred sticks, and the drone hovers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from autocomplete3d.assistant import AssistantState
from autocomplete3d.sim.assisted import (
    AssistedFlight,
    AssistedPilot,
    FlightLog,
    PilotBehaviour,
    substeps,
)
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
from autocomplete3d.sim.runner import ClearanceScene, seeds_for, start_state_for
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    VehicleParams,
    VehicleState,
)
from autocomplete3d.sim.world import Scene

__all__ = ["ScriptedPilot"]


class ScriptedPilot:
    """The simulated pilot of an assisted flight, as a fly session's input source.

    Parameters
    ----------
    task : the orbit it flies.  pilot : its parameters (sample rate, skill).
    scene : the obstacles (the session's scene).  vehicle_params : the drone.
    seed : the flight seed (pilot and vehicle seeds as in ``fly_assisted``).
    behaviour : how it answers suggestions (default :class:`PilotBehaviour`).
    hover_after_s : the run ends this long after the task is covered, s.
    on_finish : called once with the :class:`AssistedFlight` when the run ends.
    """

    def __init__(self, task: OrbitTask, pilot: PilotParams, *, scene: Scene,
                 vehicle_params: VehicleParams = TUM_SIMULATOR, seed: int = 0,
                 behaviour: PilotBehaviour | None = None, hover_after_s: float = 3.0,
                 on_finish: Callable[[AssistedFlight], Any] | None = None) -> None:
        if not isinstance(task, OrbitTask):
            raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
        if not isinstance(pilot, PilotParams):
            raise ValueError(f"pilot must be a PilotParams, got {type(pilot).__name__}")
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
        self.task, self.pilot, self.scene = task, pilot, scene
        self.vehicle_params = vehicle_params
        self.seed = int(seed)
        self.pilot_seed, self.vehicle_seed = seeds_for(self.seed)
        self.behaviour = PilotBehaviour() if behaviour is None else behaviour
        self.hover_after_s = float(hover_after_s)
        self.on_finish = on_finish
        self.flight: AssistedFlight | None = None  # set when the run ends
        self.reset(0.0)

    @property
    def sample_rate_hz(self) -> float:
        """The pilot's joystick rate, Hz."""
        return self.pilot.sample_rate_hz

    def vehicle(self) -> Quadrotor:
        """A new drone seeded as the headless flight's (collisions against ``scene``)."""
        p = self.vehicle_params
        return Quadrotor(p, scene=ClearanceScene(self.scene, p.radius_m + 1.0),
                         seed=self.vehicle_seed)

    def start_state(self, vehicle: Quadrotor, t: float = 0.0) -> VehicleState:
        """Hovering at the task's start (as ``fly_assisted``), at sim time ``t`` (s)."""
        s = start_state_for(self.task, self.pilot, vehicle)
        return vehicle.initial_state(s.position, s.yaw, t=t)

    def reset(self, t0: float) -> None:
        """Start the run again at sim time ``t0`` (s): a new simulated pilot, an empty log."""
        self.t0 = float(t0)
        sim = SimulatedPilot(self.pilot, self.task, self.vehicle_params, seed=self.pilot_seed)
        self._agent = AssistedPilot(sim, self.task, self.behaviour, self.t0)
        self._log = FlightLog()
        self._k = 0
        self._done_index: int | None = None
        self._done_at: float | None = None
        self._last_state: VehicleState | None = None
        self.finished = False

    def next_time(self) -> float:
        """Sim time (s) of the next joystick sample."""
        return self.t0 + self._k / self.sample_rate_hz

    def decide(self, t: float, state: VehicleState,
               assistant: Any) -> tuple[Command | None, bool, bool]:
        """``(pilot_in, accept, reject)`` of the sample at ``t`` (s); after the run, centred
        sticks."""
        if self.finished:
            return Command.hover(), False, False
        return self._agent.decide(t, state, assistant)

    def observe(self, t: float, state: VehicleState, out: Any, pilot_in: Command | None,
                assistant: Any, sim_rate_hz: float) -> tuple[int, float]:
        """Read the assistant's output of the sample at ``t`` (s) for the vehicle ``state``;
        returns the integration steps to the next sample (``substeps``)."""
        k = self._k
        self._k += 1
        t_next = self.next_time()
        if self.finished:
            return substeps(t, t_next, sim_rate_hz)
        new = self._agent.observe(t, out, assistant)
        self._log.add(t, state, out, pilot_in, new)
        self._last_state = state
        if (self._done_at is None and self._agent.done
                and getattr(assistant, "state", None) is AssistantState.MANUAL):
            self._done_at, self._done_index = t, k
        ended = state.collided or (self._done_at is not None
                                   and t - self._done_at >= self.hover_after_s)
        if ended:
            self.finished = True
            self.flight = self._log.flight(
                assistant, state, tasks=(self.task,), scene=self.scene, pilot=self.pilot,
                vehicle_params=self.vehicle_params, seed=self.seed,
                done_index=self._done_index, task_starts=(0,))
            if self.on_finish is not None:
                self.on_finish(self.flight)
        return substeps(t, t_next, sim_rate_hz)
