"""The fixed-rate simulation behind ``autocomplete3d fly``: vehicle + scene + assistant.

:class:`FlySession` owns the simulated drone, its scene, the assistant and the recorder. It
knows nothing of the web: the server feeds it decoded client messages (:meth:`handle`) and
calls :meth:`step` once per fixed tick; every call returns the messages to broadcast. It
never reads a clock: sim time advances by exactly ``1 / sim_rate_hz`` per step, and input
loss is judged in sim time: the pipeline gets the pilot's command on ticks where an input
arrived and ``None`` otherwise, and after ``timeout_s`` without input its failsafe hovers.
"""

from __future__ import annotations

import json
import math
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.loop import ControlLoop, Tick
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    SimState,
    SimulatedVehicle,
    VehicleParams,
)
from autocomplete3d.sim.world import Scene
from autocomplete3d.types import SHAPE_NAMES
from autocomplete3d.ui import messages as m
from autocomplete3d.ui.pipeline import ManualPipeline, Pipeline, ThreadedPipeline, default_pipeline
from autocomplete3d.ui.status import StatusTracker

#: HUD / overlay colour of each class (CSS hex), also sent in ``hello``.
CLASS_COLORS: dict[str, str] = {"cylinder": "#3b82f6", "cone": "#f97316", "box": "#22c55e"}

#: Most points sent for a preview or completion path (longer paths are decimated).
MAX_PATH_POINTS = 300

#: Shortest sim time between two updates of the same live suggestion (s).
SUGGESTION_MIN_INTERVAL_S = 0.25


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be finite and > 0; got {value!r}")
    return v


def _dead_zone(x: float, dz: float) -> float:
    """Remove the dead zone ``dz`` and rescale so that full travel stays 1."""
    a = abs(x)
    if a <= dz:
        return 0.0
    return math.copysign((a - dz) / (1.0 - dz), x)


@dataclass(frozen=True)
class InputConfig:
    """How normalised stick axes become a body-frame :class:`Command`.

    Parameters
    ----------
    dead_zone : fraction of stick travel ignored round the centre, in [0, 0.5).
    max_speed_mps : horizontal speed at full stick (m/s); None = the vehicle's limit.
    max_climb_mps : climb rate at full stick (m/s); None = the vehicle's limit.
    max_yaw_rate_radps : yaw rate at full stick (rad/s); None = the vehicle's limit.
    timeout_s : input older than this (sim time, s) counts as lost.
    """

    dead_zone: float = 0.08
    max_speed_mps: float | None = None
    max_climb_mps: float | None = None
    max_yaw_rate_radps: float | None = None
    timeout_s: float = 0.5

    def __post_init__(self) -> None:
        dz = float(self.dead_zone)
        if not 0.0 <= dz < 0.5:
            raise ValueError(f"dead_zone must be in [0, 0.5); got {self.dead_zone!r}")
        object.__setattr__(self, "dead_zone", dz)
        for name in ("max_speed_mps", "max_climb_mps", "max_yaw_rate_radps"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _positive(name, v))
        object.__setattr__(self, "timeout_s", _positive("timeout_s", self.timeout_s))

    def command(self, inp: m.Input, params: VehicleParams) -> Command:
        """The body-frame command (m/s, rad/s) asked for by the stick axes of ``inp``."""
        speed = self.max_speed_mps or params.max_horizontal_speed_mps
        climb = self.max_climb_mps or params.max_vertical_speed_mps
        yaw = self.max_yaw_rate_radps or params.max_yaw_rate_radps
        dz = self.dead_zone
        return Command(
            vx=speed * _dead_zone(inp.forward, dz),
            vy=speed * _dead_zone(inp.left, dz),
            vz=climb * _dead_zone(inp.up, dz),
            yaw_rate=yaw * _dead_zone(inp.yaw, dz),
        )

    def axes(self, command: Command, params: VehicleParams) -> m.Input:
        """Inverse of :meth:`command` (clipped to [-1, 1]); used to script a pilot."""
        speed = self.max_speed_mps or params.max_horizontal_speed_mps
        climb = self.max_climb_mps or params.max_vertical_speed_mps
        yaw = self.max_yaw_rate_radps or params.max_yaw_rate_radps
        dz = self.dead_zone

        def inv(v: float, full: float) -> float:
            u = max(-1.0, min(1.0, v / full))
            return 0.0 if u == 0.0 else math.copysign(dz + abs(u) * (1.0 - dz), u)

        return m.Input(seq=0, forward=inv(command.vx, speed), left=inv(command.vy, speed),
                       up=inv(command.vz, climb), yaw=inv(command.yaw_rate, yaw))


@dataclass(frozen=True)
class SessionConfig:
    """Settings of a flying session.

    Parameters
    ----------
    seed : seed of the scene and of the vehicle's gusts.
    n_primitives : primitives in the random scene.
    sim_rate_hz : fixed simulation rate (>= 50 Hz).
    state_rate_hz : rate of ``state`` messages (<= 30 Hz and <= ``sim_rate_hz``).
    input : stick mapping and input-loss timeout.
    record_dir : where recorded flights are written (dataset schema).
    vehicle : the simulated drone.
    pilot_id : who flies, written with each recording.
    model : classifier directory for the assistant; None = the shipped model.
    threaded_assistant : step the assistant in a worker thread (:class:`ThreadedPipeline`),
        as the server does; off, every step is synchronous and runs are reproducible.
    scene : the scene to fly in (e.g. the demo's primitive); None = a random scene of
        ``n_primitives`` from ``seed``.
    start_position, start_yaw : where a flight starts (m, world) facing ``start_yaw`` (rad),
        e.g. a study trial's start; None = :func:`start_pose` south of the scene.
    """

    seed: int = 0
    n_primitives: int = 3
    sim_rate_hz: float = 60.0
    state_rate_hz: float = 30.0
    input: InputConfig = field(default_factory=InputConfig)
    record_dir: str = "recordings"
    vehicle: VehicleParams = TUM_SIMULATOR
    pilot_id: str = "ui-pilot"
    model: str | None = None
    threaded_assistant: bool = False
    scene: Scene | None = None
    start_position: tuple[float, float, float] | None = None
    start_yaw: float = math.pi / 2

    def __post_init__(self) -> None:
        if self.start_position is not None:
            p = tuple(float(v) for v in self.start_position)
            if len(p) != 3 or not all(math.isfinite(v) for v in p):
                raise ValueError(f"start_position must be 3 finite numbers; got "
                                 f"{self.start_position!r}")
            object.__setattr__(self, "start_position", p)
        if not math.isfinite(float(self.start_yaw)):
            raise ValueError(f"start_yaw must be finite; got {self.start_yaw!r}")
        object.__setattr__(self, "start_yaw", float(self.start_yaw))
        if self.scene is not None and not isinstance(self.scene, Scene):
            raise ValueError(f"scene must be a Scene or None; got {type(self.scene).__name__}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an int; got {self.seed!r}")
        if isinstance(self.n_primitives, bool) or not isinstance(self.n_primitives, int) \
                or not 0 <= self.n_primitives <= 8:
            raise ValueError(f"n_primitives must be an int in [0, 8]; got {self.n_primitives!r}")
        sim = _positive("sim_rate_hz", self.sim_rate_hz)
        if not 50.0 <= sim <= 1000.0:
            raise ValueError(f"sim_rate_hz must be in [50, 1000]; got {self.sim_rate_hz!r}")
        st = _positive("state_rate_hz", self.state_rate_hz)
        if st > 30.0 or st > sim:
            raise ValueError(f"state_rate_hz must be <= 30 and <= sim_rate_hz; got {st!r}")
        object.__setattr__(self, "sim_rate_hz", sim)
        object.__setattr__(self, "state_rate_hz", st)
        if not isinstance(self.input, InputConfig):
            raise ValueError("input must be an InputConfig")
        if not isinstance(self.vehicle, VehicleParams):
            raise ValueError("vehicle must be a VehicleParams")
        if not isinstance(self.pilot_id, str) or not self.pilot_id:
            raise ValueError(f"pilot_id must be a non-empty string; got {self.pilot_id!r}")


# --------------------------------------------------------------------------- helpers
def _r(x: float, nd: int = 3) -> float:
    return round(float(x), nd)


def _vec(a: Any, nd: int = 3) -> tuple[float, float, float]:
    a = np.asarray(a, dtype=float).reshape(3)
    return (_r(a[0], nd), _r(a[1], nd), _r(a[2], nd))


def _path(points: Any) -> tuple[tuple[float, float, float], ...]:
    """``(n, 3)`` points as rounded tuples, decimated to :data:`MAX_PATH_POINTS`."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) > MAX_PATH_POINTS:
        idx = np.unique(np.linspace(0, len(p) - 1, MAX_PATH_POINTS).round().astype(int))
        p = p[idx]
    return tuple(_vec(q, 2) for q in p)


def _name(v: Any) -> str:
    return str(getattr(v, "value", v))


def _probs(p: Any) -> dict[str, float] | None:
    if p is None:
        return None
    if isinstance(p, dict):
        return {_name(k): _r(v, 3) for k, v in p.items()}
    arr = np.asarray(p, dtype=float).reshape(-1)
    return {k: _r(v, 3) for k, v in zip(SHAPE_NAMES, arr, strict=True)}


def start_pose(scene: Scene, radius_m: float, altitude_m: float = 2.0,
               half_view_rad: float = math.radians(28.0)) -> tuple[np.ndarray, float]:
    """A start (m) south of the scene facing north, with every primitive in view.

    The drone hovers ``altitude_m`` up, at least 3 m clear of every primitive, and far
    enough back that every base centre is within ``half_view_rad`` of its heading.
    """
    if not scene.primitives:
        return np.array([0.0, 0.0, altitude_m]), math.pi / 2
    bases = np.array([p.base_center for p in scene.primitives])
    cx = float(bases[:, 0].mean())
    for d in np.arange(6.0, 200.0, 1.0):
        pos = np.array([cx, float(bases[:, 1].min()) - d, altitude_m])
        rel = bases[:, :2] - pos[:2]
        in_view = np.all(np.abs(np.arctan2(rel[:, 0], rel[:, 1])) <= half_view_rad)
        if in_view and float(scene.signed_distance(pos)) > 3.0 + radius_m:
            return pos, math.pi / 2
    raise ValueError("no clear start position south of the scene")


# --------------------------------------------------------------------------- session
class _SessionInput:
    """The loop's pilot in a fly session: the browser's input that arrived since the last tick
    (its command only on ticks an input arrived, ``None`` otherwise, as the assistant
    expects: the pipeline holds it and runs the input-loss failsafe), or the scripted pilot's
    with a non-centred browser stick overriding it."""

    def __init__(self, session: FlySession) -> None:
        self.session = session
        self._state: Any = None
        self._pilot: Command | None = None

    def decide(self, t: float, state: Any, assistant: Any) -> tuple[Command | None, bool, bool]:
        s = self.session
        pilot, s._pilot = s._pilot, None
        accept, reject = s._accept, s._reject
        s._accept = s._reject = False
        if s.scripted is not None:
            own, a, r = s.scripted.decide(t, state, assistant)
            if pilot is None or not np.any(pilot.as_array()):  # centred browser sticks
                pilot = own
            accept, reject = accept or a, reject or r
            if pilot is not None:
                s._last_input_t = t
        self._state, self._pilot = state, pilot
        return pilot, accept, reject

    def observe(self, t: float, output: Any, assistant: Any) -> tuple[int, float] | None:
        """The scripted pilot's integration steps to its next sample, else ``None``."""
        s = self.session
        if s.scripted is None:
            return None
        return s.scripted.observe(t, self._state, output, self._pilot, assistant,
                                  s.config.sim_rate_hz)


class FlySession:
    """One simulated flight: feed it messages, step it at the fixed rate, read its state.

    Parameters
    ----------
    config : the session settings.
    pipeline : the assistant (anything with ``reset`` / ``step``); default
        :func:`default_pipeline`.
    recorder_factory : ``(record_dir, scene, params, **names) -> recorder``; default
        :class:`autocomplete3d.ui.recorder.FlightRecorder`.
    scripted : a server-side pilot (:class:`~autocomplete3d.ui.scripted.ScriptedPilot`)
        flying instead of the browser: the assistant is stepped at its sample times (the
        vehicle integrated in between, as ``fly_assisted`` does) with its stick and answers;
        a browser's non-centred stick overrides its stick (the assistant's takeover), a
        browser's accept / reject is passed on, and a reset starts its run again.
    """

    def __init__(self, config: SessionConfig | None = None, pipeline: Pipeline | None = None,
                 recorder_factory: Callable[..., Any] | None = None,
                 scripted: Any = None) -> None:
        self.config = config or SessionConfig()
        cfg = self.config
        self.session_id = uuid.uuid4().hex[:12]
        self.params = cfg.vehicle
        self.scene = cfg.scene if cfg.scene is not None else Scene.random(cfg.seed,
                                                                          n=cfg.n_primitives)
        self.scripted = scripted
        if scripted is not None:
            if scripted.vehicle_params != self.params:
                raise ValueError("the scripted pilot's vehicle must be the session's")
            if cfg.threaded_assistant:  # its answers must see the assistant's state
                raise ValueError("a scripted pilot needs threaded_assistant=False")
            self.vehicle = scripted.vehicle()
        else:
            self.vehicle = Quadrotor(self.params, scene=self.scene, seed=cfg.seed)
        if pipeline is None:
            pipeline, self.assistant_info = default_pipeline(
                self.params, self.scene, cfg.seed, cfg.model, cfg.input.timeout_s)
        else:
            self.assistant_info = type(pipeline).__name__
        if cfg.threaded_assistant and not isinstance(pipeline, ManualPipeline):
            pipeline = ThreadedPipeline(pipeline, budget_s=0.5 / cfg.sim_rate_hz,
                                        input_timeout_s=cfg.input.timeout_s)
        self.pipeline = pipeline
        if recorder_factory is None:
            from autocomplete3d.ui.recorder import FlightRecorder

            recorder_factory = FlightRecorder
        self.recorder = recorder_factory(Path(cfg.record_dir), self.scene, self.params,
                                         session_id=self.session_id, pilot_id=cfg.pilot_id,
                                         sample_rate_hz=cfg.sim_rate_hz)
        self.dt = 1.0 / cfg.sim_rate_hz
        if scripted is not None:
            s = scripted.start_state(self.vehicle)
            self._start, self._start_yaw = np.asarray(s.position, dtype=float), float(s.yaw)
        elif cfg.start_position is not None:
            self._start = np.array(cfg.start_position)
            self._start_yaw = cfg.start_yaw
            self.vehicle.initial_state(self._start, self._start_yaw)  # ValueError if not clear
        else:
            self._start, self._start_yaw = start_pose(self.scene, self.params.radius_m)
        self.counters: dict[str, float] = {
            "ticks": 0, "inputs": 0, "accepts": 0, "rejects": 0, "resets": 0, "suggestions": 0, "events": 0,
            "states": 0, "saved": 0,
        }
        self._reset_requested: bool | tuple[np.ndarray, float] = False
        self._outbox: list[Any] = []
        self._status = StatusTracker.for_pipeline(pipeline)  # the HUD's lines
        self._reset_flight(t=0.0)

    # ----------------------------------------------------------------------- flight
    def _reset_flight(self, t: float, pose: tuple[np.ndarray, float] | None = None) -> None:
        position, yaw = pose if pose is not None else (self._start, self._start_yaw)
        if self.scripted is not None:  # the scripted run again, from its start, new gusts
            self.vehicle = self.scripted.vehicle()
            state = self.scripted.start_state(self.vehicle, t=t)
            self.scripted.reset(t)
        else:
            state = self.vehicle.initial_state(position, yaw, t=t)
        self.backend = SimulatedVehicle(self.vehicle, state, self.config.sim_rate_hz)
        self.loop = ControlLoop(self.backend, _SessionInput(self), self.pipeline,
                                record=self._record_tick)
        self._sub, self._sub_dt = 0, self.dt
        self.pipeline.reset()
        self._flight_t0 = t
        self._status.reset(t)
        self._pilot: Command | None = None
        self._last_input_t = -math.inf
        self._ack_seq = 0
        self._accept = self._reject = False
        self._assistant_state = "manual"
        self._probabilities: dict[str, float] | None = None
        self._change_points: list[tuple[float, float, float]] = []
        self._suggestion_id = self._completion_id = 0
        self._suggestion_key: Any = None
        self._suggestion_t = -math.inf
        self._completion_key: Any = None
        self._last_shape: str | None = None
        self._suggestion_msg: m.Suggestion | None = None
        self._completion_msg: m.Completion | None = None

    @property
    def state(self) -> SimState:
        """The simulated drone's state now."""
        return self.backend.state()

    @property
    def t(self) -> float:
        """Sim time (s)."""
        return self.backend.state().t

    @property
    def assistant_state(self) -> str:
        """The assistant's state after the last step (``manual``, ``autopilot``, ...)."""
        return self._assistant_state

    def hello(self) -> m.Hello:
        """The ``hello`` message opening every connection."""
        p = self.params
        vehicle = {
            "name": p.name, "radius_m": p.radius_m,
            "max_horizontal_speed_mps": p.max_horizontal_speed_mps,
            "max_vertical_speed_mps": p.max_vertical_speed_mps,
            "max_yaw_rate_radps": p.max_yaw_rate_radps,
            "camera_hfov_deg": p.camera_hfov_deg, "camera_vfov_deg": p.camera_vfov_deg,
            "start_position": list(_vec(self._start)), "start_yaw": self._start_yaw,
            # what full stick asks for (the page's keyboard settings are fractions of these)
            "stick_max_speed_mps": self.config.input.max_speed_mps or p.max_horizontal_speed_mps,
            "stick_max_climb_mps": self.config.input.max_climb_mps or p.max_vertical_speed_mps,
            "stick_max_yaw_rate_radps": (self.config.input.max_yaw_rate_radps
                                         or p.max_yaw_rate_radps),
            "stick_dead_zone": self.config.input.dead_zone,
        }
        return m.Hello(
            version=m.PROTOCOL_VERSION, session_id=self.session_id, seed=self.config.seed,
            scene=json.loads(self.scene.to_json()), vehicle=vehicle,
            sim_rate_hz=self.config.sim_rate_hz, state_rate_hz=self.config.state_rate_hz,
            input_timeout_s=self.config.input.timeout_s, labels=SHAPE_NAMES,
            assistant=self.assistant_info,
            colors=CLASS_COLORS,
        )

    def current_overlays(self) -> list[m.Suggestion | m.Completion]:
        """The live suggestion / completion, for a client that connects mid-flight."""
        return [x for x in (self._suggestion_msg, self._completion_msg) if x is not None]

    def handle(self, msg: Any) -> list[Any]:
        """Apply one decoded client message; returns direct replies (to that client)."""
        out: list[Any] = []
        if isinstance(msg, m.Input):
            self._pilot = self.config.input.command(msg, self.params)  # fresh this tick
            self._last_input_t = self.t
            self._ack_seq = max(self._ack_seq, msg.seq)
            self.counters["inputs"] += 1
        elif isinstance(msg, m.Accept):
            self._accept = True
            self.counters["accepts"] += 1
        elif isinstance(msg, m.Reject):
            self._reject = True
            self.counters["rejects"] += 1
        elif isinstance(msg, m.Reset):
            pose = None
            if msg.position is not None:
                yaw = self._start_yaw if msg.yaw is None else msg.yaw
                self.vehicle.initial_state(msg.position, yaw)  # ValueError if not clear
                pose = (np.array(msg.position), yaw)
            self._reset_requested = pose or True
            self.counters["resets"] += 1
        elif isinstance(msg, m.Record):
            self._outbox.extend(self._record(msg))  # broadcast with the next step
        elif isinstance(msg, m.Ping):
            out.append(m.Pong(nonce=msg.nonce, t=_r(self.t, 4)))
        else:
            raise ValueError(f"not a client message: {type(msg).__name__}")
        return out

    def _event(self, kind: str, reason: str, state_from: str | None = None,
               state_to: str | None = None) -> m.EventMsg:
        self.counters["events"] += 1
        return m.EventMsg(t=_r(self.t, 3), kind=kind, state_from=state_from or
                          self._assistant_state, state_to=state_to or self._assistant_state,
                          reason=reason)

    def _record(self, msg: m.Record) -> list[Any]:
        if msg.action == "start":
            if msg.label not in SHAPE_NAMES:
                raise ValueError(f"record label must be one of {list(SHAPE_NAMES)}; "
                                 f"got {msg.label!r}")
            if self.recorder.active:
                self._stop_recording()
            motion_id = self.recorder.start(msg.label, self.t, {"seed": self.config.seed})
            return [self._event("record_start", f"recording {motion_id} as a {msg.label}")]
        if not self.recorder.active:
            return []
        path = self._stop_recording()
        return [self._event("record_stop", f"saved {path}")]

    def _stop_recording(self) -> str:
        path = self.recorder.stop()
        self.counters["saved"] += 1
        return str(path)

    def step(self) -> list[Any]:
        """Advance the flight by one fixed tick; returns messages to broadcast."""
        out, self._outbox = self._outbox, []
        if self._reset_requested:
            pose = self._reset_requested if isinstance(self._reset_requested, tuple) else None
            self._reset_requested = False
            if self.recorder.active:
                out.append(self._event("record_stop", f"saved {self._stop_recording()}"))
            self._reset_flight(t=self.t, pose=pose)
            out.append(self._event("reset", "drone back at the start", "manual", "manual"))
            self._status.note(self.t, "reset")
            out.append(m.Suggestion(id=0, active=False, shape=None, probabilities=None,
                                    preview=(), display_angle_deg=None, display_axis=None,
                                    anchor=None, reliable=False, reason="reset"))
            out.append(m.Completion(id=0, active=False, shape=None, path=()))
        if self.scripted is not None and self._sub > 0:
            # between two samples of the scripted pilot: the vehicle flies on, as in fly_assisted
            self._sub -= 1
            self.backend.advance(self._sub_dt)
            self.counters["ticks"] += 1
            return out
        # the scripted pilot is stepped at its own sample times, the browser's every tick
        tick = self.loop.step(self.scripted.next_time() if self.scripted is not None else self.t)
        res, dt = tick.output, self.dt
        if self.scripted is not None:
            n_sub, dt = tick.note
            self._sub, self._sub_dt = n_sub - 1, dt
        self.backend.advance(dt)
        self.counters["ticks"] += 1
        self._assistant_state = _name(res.state)
        self._status.step(self.t, res, self.state.position,
                          float(np.linalg.norm(self.state.velocity)))
        for ev in res.events:
            self.counters["events"] += 1
            out.append(m.EventMsg(t=_r(ev.t), kind=str(ev.kind), state_from=_name(ev.state_from),
                                  state_to=_name(ev.state_to), reason=str(ev.reason)))
        self._probabilities = _probs(res.probabilities)
        for cp in res.change_points:
            self._change_points.append(_vec(cp, 2))
        out.extend(self._overlays(res))
        return out

    def _record_tick(self, tick: Tick) -> None:
        if self.recorder.active:
            self.recorder.add(tick.state, tick.command, _name(tick.output.state))

    def _overlays(self, res: Any) -> list[Any]:
        out: list[Any] = []
        sug = res.suggestion
        if sug is None:
            if self._suggestion_msg is not None:
                self._suggestion_msg = None
                self._suggestion_key = None
                out.append(m.Suggestion(id=self._suggestion_id, active=False, shape=None,
                                        probabilities=None, preview=(), display_angle_deg=None,
                                        display_axis=None, anchor=None, reliable=False,
                                        reason="withdrawn"))
        else:
            preview = np.asarray(sug.preview, dtype=float).reshape(-1, 3)
            key = (_name(sug.shape), int(sug.display_angle_deg), len(preview),
                   tuple(np.round(preview[[0, -1]], 1).ravel()) if len(preview) else ())
            due = self.t - self._suggestion_t >= SUGGESTION_MIN_INTERVAL_S
            if self._suggestion_msg is None or (key != self._suggestion_key and due):
                new = self._suggestion_msg is None or key[0] != self._suggestion_key[0]
                if new:
                    self._suggestion_id += 1
                    self.counters["suggestions"] += 1
                self._suggestion_key = key
                self._last_shape = key[0]
                self._suggestion_t = self.t
                self._suggestion_msg = m.Suggestion(
                    id=self._suggestion_id, active=True, shape=_name(sug.shape),
                    probabilities=_probs(sug.probabilities), preview=_path(preview),
                    display_angle_deg=int(sug.display_angle_deg),
                    display_axis=_vec(sug.display_axis), anchor=_vec(self.state.position),
                    reliable=bool(sug.reliable), reason=str(sug.reason))
                out.append(self._suggestion_msg)
        comp = res.completion
        if comp is None:
            if self._completion_msg is not None:
                self._completion_msg = None
                self._completion_key = None
                out.append(m.Completion(id=self._completion_id, active=False, shape=None,
                                        path=()))
        else:
            path = np.asarray(comp, dtype=float).reshape(-1, 3)
            key = (len(path), tuple(np.round(path[[0, -1]], 1).ravel()) if len(path) else ())
            if key != self._completion_key:
                self._completion_key = key
                self._completion_id += 1
                shape = self._last_shape
                self._completion_msg = m.Completion(id=self._completion_id, active=True,
                                                    shape=shape, path=_path(path))
                out.append(self._completion_msg)
        return out

    def clearance_m(self) -> float | None:
        """Gap (m) between the airframe and the nearest primitive; None in empty scenes."""
        if not self.scene.primitives:
            return None
        return float(self.scene.signed_distance(self.state.position)) - self.params.radius_m

    def state_message(self, extra_counters: dict[str, float] | None = None) -> m.State:
        """The ``state`` message now; hands over the change points found since the last."""
        s = self.state
        self.counters["states"] += 1
        counters = dict(self.counters)
        for name in ("late", "errors", "backlog"):
            if hasattr(self.pipeline, name):
                counters[f"assistant_{name}"] = getattr(self.pipeline, name)
        if extra_counters:
            counters.update(extra_counters)
        cps, self._change_points = tuple(self._change_points), []
        clearance = self.clearance_m()
        return m.State(
            seq=int(self.counters["states"]), t=_r(s.t, 4),
            flight_time_s=_r(s.t - self._flight_t0, 3), position=_vec(s.position),
            velocity=_vec(s.velocity), yaw=_r(s.yaw, 4), yaw_rate=_r(s.yaw_rate, 4), collided=s.collided,
            assistant=self._assistant_state, probabilities=self._probabilities,
            clearance_m=None if clearance is None else _r(clearance, 2),
            suggestion_id=self._suggestion_id if self._suggestion_msg else 0,
            completion_id=self._completion_id if self._completion_msg else 0,
            change_points=cps, recording=bool(self.recorder.active),
            record_label=self.recorder.label, recorded_samples=int(self.recorder.samples),
            ack_seq=self._ack_seq,
            pilot_active=(self.t - self._last_input_t) <= self.config.input.timeout_s,
            counters={k: float(v) for k, v in counters.items()},
            status=self._status.status(s.t),
        )

    def notice(self, kind: str, reason: str = "") -> None:
        """Show a session event's notice on the HUD (e.g. the study's ``study_collision``)."""
        self._status.note(self.t, kind, reason)

    def close(self) -> None:
        """Save a recording in progress."""
        if self.recorder.active:
            self._stop_recording()
