"""Fly a simulated pilot round a task on the simulated vehicle and log the flight.

The vehicle is integrated at ``sim_rate_hz``; the pilot is sampled at its own joystick rate
and its command is held between samples (zero-order hold); the flight is logged at the
pilot's rate, one row per joystick sample, which is what a velocity log holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from autocomplete3d.geometry.arc import path_length
from autocomplete3d.loop import ControlLoop, Tick
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    SimulatedVehicle,
    VehicleParams,
    VehicleState,
)
from autocomplete3d.sim.world import Box, Scene
from autocomplete3d.types import check_times, read_only

if TYPE_CHECKING:
    from autocomplete3d.sim.operators.approach import Approach

__all__ = ["Flight", "fly", "start_state_for", "approach_start_state", "orbit_start_index",
           "seeds_for", "ClearanceScene"]


class FlightRecord:
    """What every logged flight record derives from its samples (``t``, ``position``) and its
    ``task``: the project's pilots' :class:`Flight` and the operator families' flights."""

    def __len__(self) -> int:
        return len(self.t)

    @property
    def shape(self):
        """The class of the motion (the primitive's kind)."""
        return self.task.shape

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def path_length_m(self) -> float:
        """Distance flown, m."""
        return path_length(self.position)


@dataclass(frozen=True, eq=False)
class Flight(FlightRecord):
    """One logged flight with its truth; arrays are time-major and read-only.

    Parameters
    ----------
    t : (n,) sample times, s, strictly increasing.
    command_world : (n, 3) the joystick velocity command rotated to the world frame, m/s
        (what the system sees; what velocity logs hold).
    command_body : (n, 4) the command as sent: body vx, vy, vz (m/s) and yaw rate (rad/s).
    position : (n, 3) vehicle position at each sample, m.
    velocity : (n, 3) vehicle velocity at each sample, m/s.
    yaw : (n,) vehicle heading, rad.
    orbit_angle : (n,) true angle travelled round the primitive's axis, rad.
    collided, completed : whether the vehicle hit something; whether it covered the task.
    task, pilot : the truth: what was meant and who flew.
    vehicle : vehicle preset name.
    seed : the seed the flight was flown with.
    sample_rate_hz : the joystick sample rate, Hz.
    orbit_start_index : the sample at which the pilot began the orbit (0 without an
        approach; the last sample if the approach was never finished).
    """

    t: np.ndarray
    command_world: np.ndarray
    command_body: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    yaw: np.ndarray
    orbit_angle: np.ndarray
    collided: bool
    completed: bool
    task: OrbitTask
    pilot: PilotParams
    vehicle: str
    seed: int
    sample_rate_hz: float
    orbit_start_index: int = 0

    def __post_init__(self) -> None:
        n = len(np.asarray(self.t))
        shapes = {"t": (n,), "command_world": (n, 3), "command_body": (n, 4),
                  "position": (n, 3), "velocity": (n, 3), "yaw": (n,), "orbit_angle": (n,)}
        for name, shape in shapes.items():
            arr = read_only(getattr(self, name))
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if n < 2:
            raise ValueError(f"a flight needs at least 2 samples, got {n}")
        check_times(self.t, n)


    def standoff(self) -> np.ndarray:
        """(n,) distance of the vehicle from the primitive's surface at each sample, m."""
        return np.asarray(self.task.primitive.signed_distance(self.position), dtype=float)

    def intended_path(self, spacing_m: float = 0.1) -> np.ndarray:
        """The intended orbit (m, 3) m, points at most ``spacing_m`` m apart."""
        return self.task.sample_path(spacing_m)


class ClearanceScene:
    """A :class:`Scene` whose :meth:`signed_distance` is exact below ``exact_below_m`` and a
    cheap lower bound above it.

    The bound is the distance to the slab-and-cylinder that contains each primitive. The
    vehicle only compares clearances with its radius, so with ``exact_below_m`` above that
    radius every collision decision is the same as with the exact scene, at a fraction of the
    cost (most samples of an orbit are metres from the surface).
    """

    def __init__(self, scene: Scene, exact_below_m: float) -> None:
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
        self.scene = scene
        self.ground_z = scene.ground_z
        self.primitives = scene.primitives
        self.exact_below_m = float(exact_below_m)
        self._frames = []
        for prim in scene.primitives:
            if isinstance(prim, Box):
                reach = math.hypot(0.5 * prim.size_x, 0.5 * prim.size_y)
            else:
                reach = float(getattr(prim, "radius", getattr(prim, "base_radius", 0.0)))
            self._frames.append((prim.pose.position, prim.pose.rotation[:, 2], reach,
                                 float(prim.height)))

    def lower_bound(self, points: np.ndarray) -> np.ndarray:
        """(n,) lower bound of the distance (m) of points (n, 3) to the primitives."""
        lb = np.full(points.shape[0], np.inf)
        for base, axis, reach, height in self._frames:
            rel = points - base
            z = rel @ axis
            rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", rel, rel) - z * z, 0.0))
            lb = np.minimum(lb, np.maximum(np.maximum(rho - reach, -z), z - height))
        return lb

    def signed_distance(self, points):
        """Signed distance (n,) m for points (n, 3), exact where below ``exact_below_m``."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p = p.reshape(-1, 3)
        d = self.lower_bound(p)
        near = d < self.exact_below_m
        if near.any():
            d[near] = np.asarray(self.scene.signed_distance(p[near]), dtype=float).reshape(-1)
        return float(d[0]) if single else d


class _ManualPilot:
    """The simulated pilot flying by hand (the loop's pilot without an assistant)."""

    def __init__(self, sim: SimulatedPilot) -> None:
        self.sim = sim

    def decide(self, t: float, state: VehicleState, assistant: Any) -> tuple[Command, bool, bool]:
        cmd = self.sim.step(t, state)
        if cmd is None:  # the pilot is never handed over here; hold position
            cmd = Command.hover()
        return cmd, False, False

    def observe(self, t: float, output: Any, assistant: Any) -> None:
        return None


class _ManualLog:
    """The rows of a hand-flown :class:`Flight`, one per tick."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.command_body: list[np.ndarray] = []
        self.command_world: list[tuple[float, float, float]] = []
        self.position: list[np.ndarray] = []
        self.velocity: list[np.ndarray] = []
        self.yaw: list[float] = []

    def add(self, tick: Tick) -> None:
        state, cb = tick.state, tick.command.as_array()
        c, sn = math.cos(state.yaw), math.sin(state.yaw)
        self.t.append(tick.t)
        self.command_body.append(cb)
        self.command_world.append((c * cb[0] - sn * cb[1], sn * cb[0] + c * cb[1], cb[2]))
        self.position.append(state.position)
        self.velocity.append(state.velocity)
        self.yaw.append(state.yaw)


def seeds_for(seed: int) -> tuple[int, int]:
    """The pilot's and the vehicle's seeds derived from a flight ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    a, b = np.random.SeedSequence(int(seed)).generate_state(2)
    return int(a), int(b)


def start_state_for(task: OrbitTask, pilot: PilotParams, vehicle: Quadrotor) -> VehicleState:
    """Hovering on the intended path at the task's start, nose as the pilot keeps it."""
    p0 = task.intended_point(0.0)
    if pilot.yaw_mode == "face_travel":
        tan = task.tangent(np.array([0.0]))[0]
        yaw = math.atan2(tan[1], tan[0])
    else:
        axis, base = task.primitive.axis, task.primitive.base_center
        foot = base + float(np.dot(p0 - base, axis)) * axis
        yaw = math.atan2(foot[1] - p0[1], foot[0] - p0[0])
    return vehicle.initial_state(p0, yaw=yaw)


def approach_start_state(task: OrbitTask, approach: Approach, vehicle: Quadrotor
                         ) -> VehicleState:
    """Hovering (or standing on the ground) at the start of ``approach``, facing the end of
    its first leg, or the object's axis when that is straight above or below."""
    p0 = approach.start
    target = approach.legs[0].end if approach.legs else task.primitive.base_center
    d = target - p0
    if math.hypot(d[0], d[1]) < 0.5:
        prim = task.primitive
        foot = prim.base_center + float(np.dot(p0 - prim.base_center, prim.axis)) * prim.axis
        d = foot - p0
    return vehicle.initial_state(p0, yaw=math.atan2(d[1], d[0]))


def orbit_start_index(t: np.ndarray, orbit_start_t: float | None) -> int:
    """The first sample of times ``t`` (n,) s at or after ``orbit_start_t`` s (the last
    sample if the orbit was never begun, 0 if it was from the start)."""
    if orbit_start_t is None:
        return max(len(t) - 1, 0)
    return int(min(np.searchsorted(t, orbit_start_t - 1e-9), max(len(t) - 1, 0)))


def fly(
    task: OrbitTask,
    pilot: PilotParams,
    *,
    vehicle_params: VehicleParams = TUM_SIMULATOR,
    scene: Scene | None = None,
    seed: int = 0,
    max_time_s: float = 180.0,
    sim_rate_hz: float = 100.0,
    start_state: VehicleState | None = None,
    approach: Approach | None = None,
) -> Flight:
    """Fly the whole ``task`` by hand (the study's manual condition).

    Parameters
    ----------
    task : the orbit the pilot means to fly.
    pilot : who flies.
    vehicle_params : the vehicle.
    scene : obstacles; ``None`` means the task's primitive alone above the ground z = 0.
    seed : seeds the pilot's tremor/wander and the vehicle (via :func:`seeds_for`).
    max_time_s : give up after this long, s.
    sim_rate_hz : vehicle integration rate, Hz (>= the pilot's sample rate).
    start_state : where the vehicle starts; default hovering at the start of the path, or
        at the start of ``approach``.
    approach : how the pilot gets to the orbit first
        (:class:`~autocomplete3d.sim.operators.approach.Approach`; flown by
        :class:`~autocomplete3d.sim.operators.project.ProjectOperator` with the pilot's own
        delay, gain and speed); ``None``: the flight starts on the orbit.

    Returns
    -------
    The :class:`Flight`, ending at the sample where the pilot sees the task done, the vehicle
    collides, or time runs out.
    """
    if not isinstance(task, OrbitTask):
        raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
    if not isinstance(pilot, PilotParams):
        raise ValueError(f"pilot must be a PilotParams, got {type(pilot).__name__}")
    max_time_s, sim_rate_hz = float(max_time_s), float(sim_rate_hz)
    if not (math.isfinite(max_time_s) and max_time_s > 0.0):
        raise ValueError(f"max_time_s must be > 0, got {max_time_s!r}")
    if not (math.isfinite(sim_rate_hz) and sim_rate_hz >= pilot.sample_rate_hz):
        raise ValueError(
            f"sim_rate_hz must be >= the pilot's sample rate {pilot.sample_rate_hz} Hz, "
            f"got {sim_rate_hz!r}"
        )
    pilot_seed, vehicle_seed = seeds_for(seed)
    if scene is None:
        scene = Scene((task.primitive,))
    fast = ClearanceScene(scene, exact_below_m=vehicle_params.radius_m + 1.0)
    quad = Quadrotor(vehicle_params, scene=fast, seed=vehicle_seed)
    if approach is None:
        state = start_state_for(task, pilot, quad) if start_state is None else start_state
        sim: Any = SimulatedPilot(pilot, task, vehicle_params, seed=pilot_seed)
    else:
        from autocomplete3d.sim.operators.project import ProjectOperator

        state = approach_start_state(task, approach, quad) if start_state is None \
            else start_state
        sim = ProjectOperator(pilot, task, approach, vehicle_params, seed=pilot_seed)
    backend = SimulatedVehicle(quad, state, sim_rate_hz)
    fs = pilot.sample_rate_hz
    log = _ManualLog()
    loop = ControlLoop(backend, _ManualPilot(sim), record=log.add)
    loop.run(backend.state().t, fs, int(math.floor(max_time_s * fs)) + 1,
             stop=lambda tick: sim.done or tick.state.collided)
    state = backend.state()  # a collided vehicle just stays where it stopped
    position = np.array(log.position)
    return Flight(
        t=np.array(log.t),
        command_world=np.array(log.command_world),
        command_body=np.array(log.command_body),
        position=position,
        velocity=np.array(log.velocity),
        yaw=np.array(log.yaw),
        orbit_angle=task.orbit_angle(position),
        collided=bool(state.collided),
        completed=bool(sim.done and not state.collided),
        task=task,
        pilot=pilot,
        vehicle=vehicle_params.name,
        seed=int(seed),
        sample_rate_hz=fs,
        orbit_start_index=0 if approach is None else orbit_start_index(
            np.array(log.t), sim.orbit_start_t),
    )
