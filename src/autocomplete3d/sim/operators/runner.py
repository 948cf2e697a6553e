"""Fly any operator (human-like, autopilot-like, the project's pilots) with an approach, and
log the flight as a logger would.

The operator is stepped at its own control rate and its command held in between; the vehicle
is integrated in equal sub-steps of each control period. The log samples the held command and
the vehicle's position at its own clock (:class:`~autocomplete3d.sim.operators.stick.LogParams`:
rate, jitter, dropped samples; positions and heading interpolated between sub-steps), or, with
no log given, at every control step, as :func:`autocomplete3d.sim.runner.fly` logs.

An :class:`OperatorFlight` carries its truth: the task, the family and operator, the approach
and the logged samples at which the orbit begins and ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from autocomplete3d.geometry.frames import wrap_angle
from autocomplete3d.sim.operators.approach import Approach, no_approach
from autocomplete3d.sim.operators.autopilot import AutopilotOperator, AutopilotParams
from autocomplete3d.sim.operators.human import HumanOperator, HumanParams
from autocomplete3d.sim.operators.project import ProjectOperator
from autocomplete3d.sim.operators.stick import LogParams, log_times
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams
from autocomplete3d.sim.runner import ClearanceScene, FlightRecord, seeds_for
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command, Quadrotor, VehicleParams
from autocomplete3d.sim.world import Scene
from autocomplete3d.types import check_times, read_only

__all__ = [
    "Family",
    "OperatorParams",
    "OperatorFlight",
    "family_of",
    "make_operator",
    "random_operator",
    "operator_to_dict",
    "operator_from_dict",
    "orbit_angle_from",
    "fly_operator",
]

OperatorParams = PilotParams | HumanParams | AutopilotParams


class Family(StrEnum):
    """Families of simulated operators."""

    PROJECT = "project"
    HUMAN = "human"
    AUTOPILOT = "autopilot"

    @property
    def description(self) -> str:
        return {
            Family.PROJECT: "the project's own simulated pilots (sim/pilots.py)",
            Family.HUMAN: "human operators from the manual-control literature (crossover "
                          "model, remnant, intermittent corrections, transmitter)",
            Family.AUTOPILOT: "orbit setpoints as PX4 Orbit or ArduPilot Circle fly them",
        }[self]


def family_of(params: OperatorParams) -> Family:
    """The family an operator's parameters belong to."""
    if isinstance(params, PilotParams):
        return Family.PROJECT
    if isinstance(params, HumanParams):
        return Family.HUMAN
    if isinstance(params, AutopilotParams):
        return Family.AUTOPILOT
    raise ValueError(f"not operator parameters: {type(params).__name__}")


def random_operator(rng: np.random.Generator | int, family: Family | str) -> OperatorParams:
    """An operator of ``family`` drawn from its ranges (a project pilot of random skill)."""
    fam = Family(family)
    if fam is Family.PROJECT:
        return PilotParams.random(rng)
    if fam is Family.HUMAN:
        return HumanParams.random(rng)
    return AutopilotParams.random(rng)


def operator_to_dict(params: OperatorParams) -> dict:
    """JSON-ready parameters with their ``family``; :func:`operator_from_dict` restores them."""
    return {"family": family_of(params).value, **params.to_dict()}


def operator_from_dict(d: dict) -> OperatorParams:
    d = dict(d)
    fam = Family(d.pop("family", "project"))
    cls = {Family.PROJECT: PilotParams, Family.HUMAN: HumanParams,
           Family.AUTOPILOT: AutopilotParams}[fam]
    return cls.from_dict(d)


def make_operator(params: OperatorParams, task: OrbitTask, approach: Approach,
                  vehicle_params: VehicleParams = TUM_SIMULATOR, seed: int | None = 0):
    """The streaming operator of ``params`` flying ``approach`` then ``task``."""
    fam = family_of(params)
    cls = {Family.PROJECT: ProjectOperator, Family.HUMAN: HumanOperator,
           Family.AUTOPILOT: AutopilotOperator}[fam]
    return cls(params, task, approach, vehicle_params, seed=seed)


def orbit_angle_from(task: OrbitTask, position, start_index: int = 0) -> np.ndarray:
    """Angle (n,) rad about the task's axis, signed by its direction and unwrapped along the
    flight, measured from the task's start angle so that at ``start_index`` (where the orbit
    begins) it lies within +-pi."""
    pts = np.asarray(position, dtype=float)
    local = task.primitive.pose.local_from_world(pts)
    rel = np.unwrap(task.direction * (np.arctan2(local[:, 1], local[:, 0])
                                      - task.start_angle_rad))
    if rel.size == 0:
        return rel
    k = int(np.clip(start_index, 0, len(rel) - 1))
    return rel - (rel[k] - wrap_angle(rel[k:k + 1])[0])


@dataclass(frozen=True, eq=False)
class OperatorFlight(FlightRecord):
    """One logged flight with its truth; arrays time-major and read-only.

    Parameters
    ----------
    t : (n,) logged times, s, strictly increasing.
    command_world : (n, 3) the held command rotated to the world frame, m/s.
    command_body : (n, 4) the held command: body vx, vy, vz (m/s), yaw rate (rad/s).
    position : (n, 3) vehicle position, m.
    yaw : (n,) vehicle heading, rad.
    orbit_angle : (n,) angle about the task's axis (:func:`orbit_angle_from`), rad.
    orbit_start_index, orbit_end_index : the samples where the orbit begins and ends.
    collided, completed : outcome.
    task, operator, approach, log : the truth.
    vehicle : preset name.  seed : the flight's seed.  sample_rate_hz : nominal log rate.
    """

    t: np.ndarray
    command_world: np.ndarray
    command_body: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    orbit_angle: np.ndarray
    orbit_start_index: int
    orbit_end_index: int
    collided: bool
    completed: bool
    task: OrbitTask
    operator: OperatorParams
    approach: Approach
    log: LogParams | None
    vehicle: str
    seed: int
    sample_rate_hz: float

    def __post_init__(self) -> None:
        n = len(np.asarray(self.t))
        shapes = {"t": (n,), "command_world": (n, 3), "command_body": (n, 4),
                  "position": (n, 3), "yaw": (n,), "orbit_angle": (n,)}
        for name, shape in shapes.items():
            arr = read_only(getattr(self, name))
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if n < 2:
            raise ValueError(f"a flight needs at least 2 samples, got {n}")
        check_times(self.t, n)
        if not 0 <= self.orbit_start_index <= self.orbit_end_index < n:
            raise ValueError(f"orbit indices {self.orbit_start_index}, {self.orbit_end_index} "
                             f"are not within 0 <= start <= end < {n}")

    @property
    def family(self) -> Family:
        return family_of(self.operator)

    def orbit_slice(self) -> slice:
        """The samples of the orbit."""
        return slice(self.orbit_start_index, self.orbit_end_index + 1)


def fly_operator(
    task: OrbitTask,
    params: OperatorParams,
    approach: Approach | None = None,
    *,
    log: LogParams | None = None,
    vehicle_params: VehicleParams = TUM_SIMULATOR,
    scene: Scene | None = None,
    seed: int = 0,
    max_time_s: float = 300.0,
    sim_rate_hz: float = 100.0,
) -> OperatorFlight:
    """Fly ``approach`` (default none: start hovering on the orbit) and then ``task``.

    Parameters
    ----------
    task : the orbit.
    params : the operator (:data:`OperatorParams` of any family).
    approach : how the flight gets to the orbit.
    log : the logger's clock; ``None`` logs every control step exactly.
    vehicle_params, scene : the vehicle; obstacles (default: the task's primitive alone).
    seed : seeds the operator, the vehicle and the logger.
    max_time_s : give up after this long, s.
    sim_rate_hz : vehicle integration rate, Hz (at least the control rate).
    """
    if not isinstance(task, OrbitTask):
        raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
    approach = no_approach(task) if approach is None else approach
    if not isinstance(approach, Approach):
        raise ValueError(f"approach must be an Approach, got {type(approach).__name__}")
    if log is not None and not isinstance(log, LogParams):
        raise ValueError(f"log must be a LogParams or None, got {type(log).__name__}")
    op_seed, vehicle_seed = seeds_for(seed)
    op = make_operator(params, task, approach, vehicle_params, seed=op_seed)
    fs = float(op.control_rate_hz)
    if not (math.isfinite(sim_rate_hz) and sim_rate_hz >= fs):
        raise ValueError(f"sim_rate_hz must be >= the control rate {fs} Hz, got {sim_rate_hz!r}")
    if not (math.isfinite(max_time_s) and max_time_s > 0.0):
        raise ValueError(f"max_time_s must be > 0, got {max_time_s!r}")
    if scene is None:
        scene = Scene((task.primitive,))
    quad = Quadrotor(vehicle_params, scene=ClearanceScene(scene, vehicle_params.radius_m + 1.0),
                     seed=vehicle_seed)
    p0 = approach.start
    # Start facing the way the first leg goes, or the object.
    target = approach.legs[0].end if approach.legs else task.primitive.base_center
    d = target - p0
    prim = task.primitive
    if math.hypot(d[0], d[1]) < 0.5:
        foot = prim.base_center + float(np.dot(p0 - prim.base_center, prim.axis)) * prim.axis
        d = foot - p0
    state = quad.initial_state(p0, yaw=math.atan2(d[1], d[0]))
    t0 = state.t
    n_sub = max(1, math.ceil(sim_rate_hz / fs - 1e-9))
    dt = 1.0 / fs / n_sub
    ctrl_t, ctrl_cmd = [], []
    sub_t, sub_p, sub_yaw = [t0], [state.position], [state.yaw]
    n_max = int(math.floor(max_time_s * fs)) + 1
    for k in range(n_max):
        t = t0 + k / fs
        cmd = op.step(t, state)
        if cmd is None:
            cmd = Command.hover()
        ctrl_t.append(t)
        ctrl_cmd.append(cmd.as_array())
        if op.done or state.collided:
            break
        for _ in range(n_sub):
            state = quad.step(state, cmd, dt)
            sub_t.append(state.t)
            sub_p.append(state.position)
            sub_yaw.append(state.yaw)
    t_end = ctrl_t[-1]
    ctrl_t_arr, ctrl_cmd_arr = np.array(ctrl_t), np.array(ctrl_cmd)
    sub_t_arr, sub_p_arr = np.array(sub_t), np.array(sub_p)
    sub_yaw_arr = np.unwrap(np.array(sub_yaw))
    if log is None:
        tl = ctrl_t_arr
        rate = fs
    else:
        rng = np.random.default_rng([int(seed), 0x106])
        tl = log_times(rng, t0, t_end, log)
        rate = log.rate_hz
    # The held command at each logged time, the position and heading interpolated.
    k = np.clip(np.searchsorted(ctrl_t_arr, tl + 1e-9, side="right") - 1, 0, len(ctrl_t_arr) - 1)
    cb = ctrl_cmd_arr[k]
    pos = np.column_stack([np.interp(tl, sub_t_arr, sub_p_arr[:, j]) for j in range(3)])
    yaw_u = np.interp(tl, sub_t_arr, sub_yaw_arr)
    c, s = np.cos(yaw_u), np.sin(yaw_u)
    cw = np.column_stack([c * cb[:, 0] - s * cb[:, 1], s * cb[:, 0] + c * cb[:, 1], cb[:, 2]])
    start_t = op.orbit_start_t
    completed = bool(op.done and not state.collided)
    if start_t is None:  # never reached the orbit
        i0 = len(tl) - 1
    else:
        i0 = int(min(np.searchsorted(tl, start_t - 1e-9), len(tl) - 1))
    return OperatorFlight(
        t=tl, command_world=cw, command_body=cb, position=pos,
        yaw=wrap_angle(yaw_u),
        orbit_angle=orbit_angle_from(task, pos, i0),
        orbit_start_index=i0, orbit_end_index=len(tl) - 1,
        collided=bool(state.collided), completed=completed, task=task, operator=params,
        approach=approach, log=log, vehicle=vehicle_params.name, seed=int(seed),
        sample_rate_hz=float(rate),
    )
