"""Assisted flight: a simulated pilot, the assistant and the vehicle in one loop.

Every joystick sample (the pilot's rate) the :class:`~autocomplete3d.sim.pilots.SimulatedPilot`
gives its stick (a centred stick while it has handed over), the
:class:`~autocomplete3d.assistant.Assistant` turns it into the command sent, and the vehicle
is integrated at ``sim_rate_hz`` under that command until the next sample. The simulated
pilot answers a suggestion ``answer_delay_s`` after it appears: it accepts one whose shape
is its task's, rejects any other and flies on; once it accepts it hands over (hands off the
sticks) and takes the vehicle back when the assistant returns control. A
:class:`PilotBehaviour` can also make it take over mid-completion (with its own stick) or
lose the link for a while (input dropout: no samples reach the assistant).

The flight ends ``hover_after_s`` after the pilot's task is covered and the assistant is back
in MANUAL (or on a collision, or at ``max_time_s``).

With an ``approach`` (:class:`~autocomplete3d.sim.operators.approach.Approach`) the flight
starts where it does (on the ground, or metres away) and the pilot flies to the orbit first
(:class:`ApproachingPilot`); the assistant is on from the first sample, as a person's would be.

:func:`fly_assisted_sequence` flies several tasks one after the other in one scene (a cylinder
then a cone round a "tree", the thesis's consecutive motions, §5.2): when a task is covered
and the assistant is back in MANUAL, the same pilot starts the next one from wherever the
vehicle is, and the assistant, re-armed after each motion, recognises the next.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from autocomplete3d.assistant import (
    Assistant,
    AssistantConfig,
    AssistantState,
    Event,
    EventKind,
    Suggestion,
)
from autocomplete3d.loop import ControlLoop, Tick
from autocomplete3d.metrics import FlightMetrics, flight_metrics
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
from autocomplete3d.sim.runner import (
    ClearanceScene,
    approach_start_state,
    orbit_start_index,
    seeds_for,
    start_state_for,
)
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    SimulatedVehicle,
    VehicleParams,
    integration_steps,
)
from autocomplete3d.sim.world import Scene

if TYPE_CHECKING:
    from autocomplete3d.sim.operators.approach import Approach

__all__ = ["PilotBehaviour", "AssistedFlight", "AssistedPilot", "ApproachingPilot", "FlightLog",
           "fly_assisted", "fly_assisted_sequence", "substeps", "STATE_CODES"]

#: Integer code of each assistant state in :attr:`AssistedFlight.state`.
STATE_CODES: dict[AssistantState, int] = {s: i for i, s in enumerate(AssistantState)}


@dataclass(frozen=True)
class PilotBehaviour:
    """How the simulated pilot deals with the assistant.

    Parameters
    ----------
    answer_delay_s : time from a suggestion appearing to the pilot's answer, s.
    answer : ``"judge"`` (accept the right shape, reject others), ``"accept"``, ``"reject"``
        or ``"ignore"`` (never answers: the suggestion times out).
    takeover_at_progress : take the vehicle back when the completion is this far flown
        (fraction in (0, 1)), or ``None``.
    takeover_command : the stick held after taking over, or ``None`` to fly the task on.
    takeover_duration_s : how long ``takeover_command`` is held before flying the task on, s.
    dropout_at_s : time the link drops (from the start of the flight), s, or ``None``.
    dropout_s : how long no input reaches the assistant, s.
    """

    answer_delay_s: float = 1.0
    answer: str = "judge"
    takeover_at_progress: float | None = None
    takeover_command: Command | None = None
    takeover_duration_s: float = 2.0
    dropout_at_s: float | None = None
    dropout_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("answer_delay_s", "takeover_duration_s", "dropout_s"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.answer not in ("judge", "accept", "reject", "ignore"):
            raise ValueError(f"answer must be judge, accept, reject or ignore, got {self.answer!r}")
        if self.takeover_at_progress is not None and not 0.0 < self.takeover_at_progress < 1.0:
            raise ValueError(
                f"takeover_at_progress must be in (0, 1) or None, got {self.takeover_at_progress!r}")
        if self.dropout_at_s is not None and not (math.isfinite(self.dropout_at_s)
                                                  and self.dropout_at_s >= 0.0):
            raise ValueError(f"dropout_at_s must be >= 0 or None, got {self.dropout_at_s!r}")


@dataclass(frozen=True, eq=False)
class AssistedFlight:
    """One assisted flight, sampled at the pilot's rate; arrays are read-only.

    Parameters
    ----------
    t : (n,) s.  position, velocity : (n, 3) m, m/s.  yaw : (n,) rad.
    command : (n, 4) the body command sent (vx, vy, vz m/s, yaw rate rad/s).
    pilot_command : (n, 4) the pilot's stick as a command; NaN where no input reached the
        assistant.
    state : (n,) int, :data:`STATE_CODES` of the assistant's state after each step.
    events : every assistant event.
    suggestions : ``(t, Suggestion)`` each time a new suggestion appeared.
    change_points : ``(t, position (3,))`` of each change point.
    completions : ``(t, path (m, 3))`` of each completion flown (from its acceptance).
    collided : whether the vehicle hit something.  task, scene : the truth (``task`` is the
    first of ``tasks``).  pilot : who flew.  vehicle : the vehicle preset name.
    seed : the flight's seed.  done_index : sample at which the last task was covered (and the
    assistant back in MANUAL), or ``None``.
    tasks : every task flown, in order.  task_starts : (len(tasks),) sample index at which each
    task began.
    orbit_start_index : the sample at which the pilot began the first task's orbit after an
        approach (0 without one; the last sample if the approach was never finished by hand).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    yaw: np.ndarray
    command: np.ndarray
    pilot_command: np.ndarray
    state: np.ndarray
    events: tuple[Event, ...]
    suggestions: tuple[tuple[float, Suggestion], ...]
    change_points: tuple[tuple[float, np.ndarray], ...]
    completions: tuple[tuple[float, np.ndarray], ...]
    collided: bool
    task: OrbitTask
    scene: Scene
    pilot: PilotParams
    vehicle: str
    seed: int
    vehicle_radius_m: float = 0.3
    dropped: int = 0
    done_index: int | None = None
    tasks: tuple[OrbitTask, ...] = ()
    task_starts: tuple[int, ...] = ()
    orbit_start_index: int = 0

    def __post_init__(self) -> None:
        if not self.tasks:
            object.__setattr__(self, "tasks", (self.task,))
            object.__setattr__(self, "task_starts", (0,))
        for name in ("t", "position", "velocity", "yaw", "command", "pilot_command", "state"):
            arr = np.array(getattr(self, name))
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.t)

    def in_state(self, state: AssistantState) -> np.ndarray:
        """(n,) bool: samples after which the assistant was in ``state``."""
        return self.state == STATE_CODES[AssistantState(state)]

    def event_kinds(self) -> list[str]:
        """The kinds of the events, in order."""
        return [str(e.kind) for e in self.events]

    def first_event(self, kind: str) -> Event | None:
        """The first event of ``kind``, or ``None``."""
        return next((e for e in self.events if e.kind == kind), None)

    def task_slice(self, i: int) -> slice:
        """Samples of task ``i`` (from its start to the next task's start or the end)."""
        starts = (*self.task_starts, len(self))
        return slice(starts[i], starts[i + 1])

    def metrics(self) -> FlightMetrics:
        """Time, distance, smoothness and minimum clearance from the start until the task
        was covered and the assistant back in MANUAL (the whole flight if it never was),
        like the thesis's measures (§4.5.2)."""
        end = len(self) if self.done_index is None else self.done_index + 1
        return flight_metrics(self.t[:end], self.position[:end], self.scene,
                              self.vehicle_radius_m)


def substeps(t: float, t_next: float, sim_rate_hz: float) -> tuple[int, float]:
    """Integration steps from one pilot sample at ``t`` to the next at ``t_next`` (s): their
    number (at least 1, at most ``sim_rate_hz`` apart) and their equal length, s
    (:func:`~autocomplete3d.sim.vehicle.integration_steps`)."""
    return integration_steps(t_next - t, sim_rate_hz)


class ApproachingPilot:
    """A simulated pilot who flies an approach before its orbit, with the interface of a
    :class:`SimulatedPilot` that :class:`AssistedPilot` drives.

    The approach legs are flown by a
    :class:`~autocomplete3d.sim.operators.project.ProjectOperator` (the pilot's own delay,
    gain and speed), which hands the sticks to the pilot's :class:`SimulatedPilot` at the
    orbit's start. Handing over and taking back act on that pilot; while handed over, the
    sticks are centred (``None``) whichever part is being flown, and the operator still
    watches the vehicle (its progress along the approach, the pilot's round the orbit).
    """

    def __init__(self, params: PilotParams, task: OrbitTask, approach: Approach,
                 vehicle_params: VehicleParams, seed: int | None = 0) -> None:
        from autocomplete3d.sim.operators.project import ProjectOperator

        self.operator = ProjectOperator(params, task, approach, vehicle_params, seed=seed)

    @property
    def pilot(self) -> SimulatedPilot:
        """The pilot who flies the orbit."""
        return self.operator.pilot

    @property
    def orbit_start_t(self) -> float | None:
        """When the pilot began the orbit, s (``-inf`` without legs, ``None`` not yet)."""
        return self.operator.orbit_start_t

    @property
    def done(self) -> bool:
        return self.operator.done

    @property
    def engaged(self) -> bool:
        return self.pilot.engaged

    def hand_over(self) -> None:
        self.pilot.hand_over()

    def take_back(self) -> None:
        self.pilot.take_back()

    def step(self, t: float, state: Any) -> Command | None:
        """The stick at ``t`` s (``None`` while handed over)."""
        cmd = self.operator.step(t, state)
        return cmd if self.pilot.engaged else None


class AssistedPilot:
    """The simulated pilot's side of an assisted flight, one joystick sample at a time.

    Wraps a :class:`SimulatedPilot` flying ``task`` with a :class:`PilotBehaviour`:
    :meth:`decide` gives what reaches the assistant this sample (the stick, or ``None`` while
    the link is down) and the answer to a suggestion on offer; :meth:`observe` reads the
    assistant's output (hands over on acceptance, takes back when the assistant returns
    control or at ``takeover_at_progress``). :func:`fly_assisted_sequence` and the UI's
    server-side scripted pilot both fly with it, so they answer alike.

    Parameters
    ----------
    sim : the simulated pilot.  task : its task (the shape it judges suggestions by).
    behaviour : how it answers.  t0 : start of the flight, s (dropouts are timed from it).
    """

    def __init__(self, sim: SimulatedPilot, task: OrbitTask, behaviour: PilotBehaviour,
                 t0: float) -> None:
        self.behaviour = behaviour
        self.t0 = float(t0)
        self.start_task(task, sim)

    def start_task(self, task: OrbitTask, sim: SimulatedPilot) -> None:
        """Fly ``task`` next with ``sim`` (forgets the suggestion seen and any takeover)."""
        self.task, self.sim = task, sim
        self._seen_at: float | None = None  # when the suggestion on offer appeared
        self._seen_shape: Any = None
        self._takeover_t: float | None = None
        self._took_over = False

    @property
    def done(self) -> bool:
        """Whether the pilot has seen its task covered."""
        return self.sim.done

    def decide(self, t: float, state: Any, assistant: Any) -> tuple[Command | None, bool, bool]:
        """``(pilot_in, accept, reject)`` at sample time ``t`` (s) for the vehicle ``state``;
        ``assistant`` is read for its state before this step (``None`` pilot_in: dropout)."""
        beh = self.behaviour
        stick = self.sim.step(t, state)
        if stick is None:
            stick = Command.hover()  # handed over: the sticks are centred
        if (beh.takeover_command is not None and self._takeover_t is not None
                and t - self._takeover_t < beh.takeover_duration_s):
            stick = beh.takeover_command
        dropout = (beh.dropout_at_s is not None
                   and beh.dropout_at_s <= t - self.t0 < beh.dropout_at_s + beh.dropout_s)
        pilot_in = None if dropout else stick
        accept = reject = False
        if (getattr(assistant, "state", None) is AssistantState.SUGGESTING
                and self._seen_at is not None):
            if t - self._seen_at >= beh.answer_delay_s and beh.answer != "ignore":
                right = self._seen_shape == self.task.shape
                accept = beh.answer == "accept" or (beh.answer == "judge" and right)
                reject = not accept
        return pilot_in, accept, reject

    def observe(self, t: float, out: Any, assistant: Any) -> bool:
        """Read the assistant's output of this sample; returns whether a new suggestion
        (or one of another shape) appeared."""
        for ev in out.events:
            if ev.kind == EventKind.ACCEPTED:
                self.sim.hand_over()
            elif ev.state_from is AssistantState.AUTOPILOT or ev.kind == EventKind.INPUT_RESTORED:
                if not self.sim.engaged:
                    self.sim.take_back()
        new = False
        if out.suggestion is not None:
            if self._seen_at is None or out.suggestion.shape != self._seen_shape:
                self._seen_at, self._seen_shape = t, out.suggestion.shape
                new = True
        else:
            self._seen_at = self._seen_shape = None
        beh = self.behaviour
        if (beh.takeover_at_progress is not None and not self._took_over
                and getattr(assistant, "state", None) is AssistantState.AUTOPILOT
                and assistant.autopilot.progress >= beh.takeover_at_progress):
            self._took_over = True
            self._takeover_t = t
            self.sim.take_back()
        return new


class FlightLog:
    """The samples, suggestions, change points and completions of an assisted flight as it
    is flown; :meth:`flight` makes the :class:`AssistedFlight`."""

    def __init__(self) -> None:
        self._rows: dict[str, list] = {k: [] for k in ("t", "p", "v", "yaw", "cmd", "pilot",
                                                       "state")}
        self.suggestions: list[tuple[float, Suggestion]] = []
        self.change_points: list[tuple[float, np.ndarray]] = []
        self.completions: list[tuple[float, np.ndarray]] = []

    def __len__(self) -> int:
        return len(self._rows["t"])

    def add(self, t: float, state: Any, out: Any, pilot_in: Command | None,
            new_suggestion: bool) -> None:
        """One sample: the vehicle ``state`` at ``t`` (s), the assistant's output ``out``,
        the pilot's command (``None``: none reached the assistant)."""
        for ev in out.events:
            if ev.kind == EventKind.ACCEPTED:
                self.completions.append((t, np.asarray(out.completion)))
        if new_suggestion:
            self.suggestions.append((t, out.suggestion))
        for cp in out.change_points:
            self.change_points.append((t, np.asarray(cp)))
        rows = self._rows
        rows["t"].append(t)
        rows["p"].append(state.position)
        rows["v"].append(state.velocity)
        rows["yaw"].append(state.yaw)
        rows["cmd"].append(out.command.as_array())
        rows["pilot"].append(np.full(4, np.nan) if pilot_in is None else pilot_in.as_array())
        rows["state"].append(STATE_CODES[AssistantState(out.state)])

    def record(self, tick: Tick) -> None:
        """One tick of the :class:`~autocomplete3d.loop.ControlLoop` (its ``note``: whether
        a new suggestion appeared, from :meth:`AssistedPilot.observe`)."""
        self.add(tick.t, tick.state, tick.output, tick.pilot, bool(tick.note))

    def flight(self, assistant: Any, state: Any, *, tasks: Sequence[OrbitTask], scene: Scene,
               pilot: PilotParams, vehicle_params: VehicleParams, seed: int,
               done_index: int | None, task_starts: tuple[int, ...],
               orbit_start_t: float | None = -math.inf) -> AssistedFlight:
        """The flight so far; ``state`` is the vehicle's last (for ``collided``);
        ``orbit_start_t`` when the pilot began the orbit, s (``None``: not yet)."""
        rows = self._rows
        return AssistedFlight(
            t=np.array(rows["t"]), position=np.array(rows["p"]), velocity=np.array(rows["v"]),
            yaw=np.array(rows["yaw"]), command=np.array(rows["cmd"]),
            pilot_command=np.array(rows["pilot"]), state=np.array(rows["state"]),
            events=tuple(assistant.events), suggestions=tuple(self.suggestions),
            change_points=tuple(self.change_points), completions=tuple(self.completions),
            collided=bool(state.collided), task=tuple(tasks)[0], scene=scene, pilot=pilot,
            vehicle=vehicle_params.name, seed=int(seed),
            vehicle_radius_m=vehicle_params.radius_m, dropped=assistant.dropped,
            done_index=done_index, tasks=tuple(tasks), task_starts=tuple(task_starts),
            orbit_start_index=orbit_start_index(np.array(rows["t"]), orbit_start_t),
        )


class _Progress:
    """When an assisted flight of several tasks moves to the next task and when it ends: the
    loop's ``stop`` (after each tick, before time passes)."""

    def __init__(self, agent: AssistedPilot, assistant: Assistant, tasks: tuple[OrbitTask, ...],
                 pilot: PilotParams, vehicle_params: VehicleParams, pilot_seed: int,
                 hover_after_s: float) -> None:
        self.agent, self.assistant, self.tasks = agent, assistant, tasks
        self.pilot, self.vehicle_params, self.pilot_seed = pilot, vehicle_params, pilot_seed
        self.hover_after_s = hover_after_s
        self.j_task = 0
        self.starts = [0]
        self.done_at: float | None = None
        self.done_index: int | None = None

    def stop(self, tick: Tick) -> bool:
        """Whether the flight ends after ``tick``; starts the next task when one is covered."""
        if tick.state.collided:
            return True
        if (self.done_at is None and self.agent.done
                and self.assistant.state is AssistantState.MANUAL):
            if self.j_task + 1 < len(self.tasks):  # the next motion starts from here
                self.j_task += 1
                task = self.tasks[self.j_task]
                sub_seed = int(np.random.default_rng([self.pilot_seed, self.j_task])
                               .integers(2**31))
                self.agent.start_task(task, SimulatedPilot(self.pilot, task, self.vehicle_params,
                                                           seed=sub_seed))
                self.starts.append(tick.index + 1)
            else:
                self.done_at, self.done_index = tick.t, tick.index
        return self.done_at is not None and tick.t - self.done_at >= self.hover_after_s


def fly_assisted(
    task: OrbitTask,
    pilot: PilotParams,
    *,
    scene: Scene | None = None,
    vehicle_params: VehicleParams = TUM_SIMULATOR,
    seed: int = 0,
    config: AssistantConfig | None = None,
    recogniser: Any = None,
    behaviour: PilotBehaviour | None = None,
    max_time_s: float = 150.0,
    sim_rate_hz: float = 100.0,
    hover_after_s: float = 3.0,
    assistant: Assistant | None = None,
    approach: Approach | None = None,
) -> AssistedFlight:
    """Fly ``task`` with the assistant in the loop (see the module docstring).

    Parameters
    ----------
    task : the orbit the pilot means to fly.  pilot : who flies.
    scene : obstacles; ``None`` means the task's primitive alone.
    vehicle_params : the vehicle.  seed : seeds the pilot and the vehicle (``seeds_for``).
    config, recogniser : the assistant's settings and recogniser (default: shipped model).
    behaviour : how the pilot answers, takes over, loses the link.
    max_time_s : give up after this long, s.  sim_rate_hz : vehicle integration rate, Hz.
    hover_after_s : keep simulating this long after the task is covered, s.
    assistant : an existing assistant to use (reset first); overrides config/recogniser.
    approach : how the pilot gets to the orbit first (:class:`ApproachingPilot`); ``None``:
        the flight starts hovering on the orbit.
    """
    return fly_assisted_sequence(
        (task,), pilot, scene=scene, vehicle_params=vehicle_params, seed=seed, config=config,
        recogniser=recogniser, behaviour=behaviour, max_time_s=max_time_s,
        sim_rate_hz=sim_rate_hz, hover_after_s=hover_after_s, assistant=assistant,
        approach=approach)


def fly_assisted_sequence(
    tasks: Sequence[OrbitTask],
    pilot: PilotParams,
    *,
    scene: Scene | None = None,
    vehicle_params: VehicleParams = TUM_SIMULATOR,
    seed: int = 0,
    config: AssistantConfig | None = None,
    recogniser: Any = None,
    behaviour: PilotBehaviour | None = None,
    max_time_s: float = 300.0,
    sim_rate_hz: float = 100.0,
    hover_after_s: float = 3.0,
    assistant: Assistant | None = None,
    approach: Approach | None = None,
) -> AssistedFlight:
    """Fly ``tasks`` one after the other with the assistant in the loop.

    The first task starts as in :func:`fly_assisted` (which is this with one task); each next
    one starts when the previous is covered and the assistant is back in MANUAL, with a new
    simulated pilot of the same ``pilot`` parameters (task ``j`` > 0 seeded from the flight's
    seed and ``j``). ``scene`` defaults to the tasks' primitives; the other parameters are
    those of :func:`fly_assisted` (an ``approach`` leads to the first task).
    """
    tasks = tuple(tasks)
    if not tasks:
        raise ValueError("tasks must hold at least one OrbitTask")
    for task in tasks:
        if not isinstance(task, OrbitTask):
            raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
    task = tasks[0]
    if not isinstance(pilot, PilotParams):
        raise ValueError(f"pilot must be a PilotParams, got {type(pilot).__name__}")
    beh = PilotBehaviour() if behaviour is None else behaviour
    max_time_s, sim_rate_hz = float(max_time_s), float(sim_rate_hz)
    if not (math.isfinite(max_time_s) and max_time_s > 0.0):
        raise ValueError(f"max_time_s must be > 0, got {max_time_s!r}")
    if not (math.isfinite(sim_rate_hz) and sim_rate_hz >= pilot.sample_rate_hz):
        raise ValueError(f"sim_rate_hz must be >= the pilot's rate {pilot.sample_rate_hz} Hz, "
                         f"got {sim_rate_hz!r}")
    if scene is None:
        prims: list = []
        for tk in tasks:
            if not any(tk.primitive is q for q in prims):
                prims.append(tk.primitive)
        scene = Scene(tuple(prims))
    pilot_seed, vehicle_seed = seeds_for(seed)
    quad = Quadrotor(vehicle_params, scene=ClearanceScene(scene, vehicle_params.radius_m + 1.0),
                     seed=vehicle_seed)
    if approach is None:
        start = start_state_for(task, pilot, quad)
        sim: Any = SimulatedPilot(pilot, task, vehicle_params, seed=pilot_seed)
    else:
        start = approach_start_state(task, approach, quad)
        sim = ApproachingPilot(pilot, task, approach, vehicle_params, seed=pilot_seed)
    backend = SimulatedVehicle(quad, start, sim_rate_hz)
    if assistant is None:
        assistant = Assistant(vehicle_params, scene=scene, config=config, seed=seed,
                              recogniser=recogniser)
    assistant.reset()

    fs = pilot.sample_rate_hz
    t0 = backend.state().t
    agent = AssistedPilot(sim, task, beh, t0)
    log = FlightLog()
    progress = _Progress(agent, assistant, tasks, pilot, vehicle_params, pilot_seed,
                         hover_after_s)
    loop = ControlLoop(backend, agent, assistant, record=log.record)
    loop.run(t0, fs, int(math.floor(max_time_s * fs)) + 1, stop=progress.stop)
    return log.flight(assistant, backend.state(), tasks=tasks, scene=scene, pilot=pilot,
                      vehicle_params=vehicle_params, seed=seed, done_index=progress.done_index,
                      task_starts=tuple(progress.starts),
                      orbit_start_t=-math.inf if approach is None else sim.orbit_start_t)
