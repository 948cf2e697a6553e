"""The study mode of ``autocomplete3d fly --study DIR``: people fly the human study.

:class:`StudySession` stands where the :class:`~autocomplete3d.ui.session.FlySession` stands
in the server (same ``step`` / ``handle`` / ``hello`` / ``state_message`` interface) and runs
a participant through the plan of :mod:`autocomplete3d.study.human`:

1. **participant**: the operator enters an id (``study_join``); the plan is created (the next
   participant index, so the counterbalancing alternates) or reloaded, and the session goes
   to the participant's next unfinished step, which is how a reload, a reconnect or a server
   restart resumes;
2. **briefing**: the trial's scene (its one primitive: shape, size and pose from the plan)
   with the drone hovering at the task's start, and what to fly; ``study_start`` starts it;
3. **flying**: the fly session in the FPV view, the assistant off (manual) or on (assisted),
   every tick written by a :class:`~autocomplete3d.study.human.HumanTrialRecorder`. A
   collision keeps the flight so far as an attempt file and restarts the flight at the start.
   The flight ends when the shape is covered: the angle travelled round the primitive's axis,
   :meth:`~autocomplete3d.sim.orbits.OrbitTask.orbit_angle` (signed by the task's direction)
   reaches the task's revolutions, the rule the simulated pilots of the study end by; when
   assisted, the autopilot must also have finished (the assistant no longer in autopilot);
4. **tlx**: the NASA-TLX form, saved by :func:`~autocomplete3d.study.human.save_tlx`;
5. then the next step, and **complete** after the last.

Everything the page sends is validated here; a refused request is answered with the study
message carrying ``error``, shown in the page.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.world import Scene
from autocomplete3d.study import human
from autocomplete3d.study.plan import TrialSpec
from autocomplete3d.study.tlx import PAIRS, SUBSCALES
from autocomplete3d.ui import messages as m
from autocomplete3d.ui.pipeline import ManualPipeline, default_pipeline
from autocomplete3d.ui.session import FlySession, SessionConfig

__all__ = ["StudyConfig", "Coverage", "StudySession", "trial_start", "instructions",
           "start_clearance_m"]

#: Sim time between two progress updates of the study message while flying, s.
PROGRESS_INTERVAL_S = 0.25


@dataclass(frozen=True)
class StudyConfig:
    """Settings of a study session.

    Parameters
    ----------
    study_dir : the study directory (:mod:`autocomplete3d.study.human` layout).
    seed, n_trials : of a new study (None: 0 and 5, or those of the existing ``study.json``;
        a value that differs from an existing study is refused).
    revolutions : revolutions to cover before a flight ends, as a fraction of the task's
        (1 = the study's rule; smaller for a rehearsal or a test).
    session : rates, stick mapping, vehicle, model and threading of every flight (its scene,
        start and recording settings are replaced by the trial's).
    """

    study_dir: str
    seed: int | None = None
    n_trials: int | None = None
    revolutions: float = 1.0
    session: SessionConfig = field(default_factory=SessionConfig)

    def __post_init__(self) -> None:
        r = float(self.revolutions)
        if not (math.isfinite(r) and 0.0 < r <= 1.0):
            raise ValueError(f"revolutions must be in (0, 1]; got {self.revolutions!r}")
        object.__setattr__(self, "revolutions", r)
        object.__setattr__(self, "study_dir", str(self.study_dir))
        if not isinstance(self.session, SessionConfig):
            raise ValueError("session must be a SessionConfig")


class Coverage:
    """How much of a task's revolution a flight has covered, sample by sample.

    The angle is accumulated from :meth:`OrbitTask.orbit_angle` of consecutive positions
    (the same unwrapping as over a whole path, without keeping the path).
    """

    def __init__(self, task: OrbitTask, fraction: float = 1.0) -> None:
        self.task = task
        self.goal_rad = task.total_angle_rad * float(fraction)
        self.angle_rad = 0.0
        self._last: np.ndarray | None = None

    def update(self, position: Any) -> float:
        """Add a position (3,) m; returns the angle travelled so far, rad."""
        p = np.asarray(position, dtype=float).reshape(1, 3)
        if self._last is None:
            self.angle_rad = float(self.task.orbit_angle(p)[0])
        else:
            a = self.task.orbit_angle(np.vstack([self._last, p]))
            self.angle_rad += float(a[1] - a[0])
        self._last = p[0]
        return self.angle_rad

    @property
    def progress(self) -> float:
        """Fraction of the goal covered, clipped to [0, 1]."""
        return min(1.0, max(0.0, self.angle_rad / self.goal_rad))

    @property
    def covered(self) -> bool:
        """Whether the goal angle has been travelled."""
        return self.angle_rad >= self.goal_rad


def trial_start(task: OrbitTask) -> tuple[tuple[float, float, float], float]:
    """Start of a trial's flight: on the intended path at the task's start (m), nose at the
    primitive's axis (rad), as the simulated study's pilots who keep the object in view."""
    p0 = task.intended_point(0.0)
    axis, base = task.primitive.axis, task.primitive.base_center
    foot = base + float(np.dot(p0 - base, axis)) * axis
    yaw = math.atan2(foot[1] - p0[1], foot[0] - p0[0])
    return (float(p0[0]), float(p0[1]), float(p0[2])), yaw


def start_clearance_m(task: OrbitTask, vehicle_radius_m: float) -> float:
    """The HUD's clearance (m) at a trial's start: the gap between the airframe and the
    primitive's surface at :func:`trial_start`, as the fly session computes it."""
    start, _yaw = trial_start(task)
    return float(Scene((task.primitive,)).signed_distance(np.array(start))) - vehicle_radius_m


def instructions(spec: TrialSpec, condition: str, revolutions: float = 1.0,
                 clearance_m: float | None = None) -> str:
    """What the participant is asked to fly, in one paragraph; ``clearance_m`` is the HUD's
    clearance at the start (:func:`start_clearance_m`), which the pilot is asked to keep."""
    task = spec.task
    turns = task.revolutions * revolutions
    amount = "one full revolution" if turns == 1.0 else f"{turns:.2g} of a revolution"
    way = "anticlockwise" if task.direction > 0 else "clockwise"
    climb = f"{task.climb_per_rev_m:.1f} m per revolution"
    vertical = {1: f", climbing {climb} as you go", 0: " at a constant height",
                -1: f", descending {climb} as you go"}[task.vertical]
    gap = (f"keeping the clearance on the HUD at about {clearance_m:.1f} m (where it starts)"
           if clearance_m is not None else f"about {task.standoff_m:.1f} m from its surface")
    text = (f"Fly {amount} round the {spec.shape.value}, {way} seen from above{vertical}, "
            f"{gap}. The flight ends by itself when the shape is covered; a collision "
            "restarts it. ")
    if condition == "assisted":
        text += ("The assistant is on: when it suggests the motion, Enter accepts (the "
                 "autopilot completes it) and Backspace rejects.")
    else:
        text += "The assistant is off: fly the whole motion by hand."
    return text


class StudySession:
    """The study, behind the fly server (see the module docstring).

    Parameters
    ----------
    config : the study settings.
    pipeline_factory : ``(condition, params, scene, seed) -> (pipeline, info)`` for each
        flight; default: :class:`ManualPipeline` for manual, :func:`default_pipeline` (the
        shipped model, or ``config.session.model``) for assisted.
    """

    def __init__(self, config: StudyConfig, pipeline_factory: Any = None) -> None:
        self.study = config
        self.config = config.session  # what the server's loop reads (rates)
        self.meta = human.open_study(config.study_dir, config.seed, config.n_trials)
        self.dir = Path(config.study_dir)
        self._pipeline_factory = pipeline_factory or self._default_pipeline
        self.phase = "participant"
        self.pid: str | None = None
        self.step_info: human.NextStep | None = None
        self.recorder: human.HumanTrialRecorder | None = None
        self.coverage: Coverage | None = None
        self._outbox: list[Any] = []
        self._restarting = False
        self._progress_t = -math.inf
        self.flight = self._idle_flight()
        self.assistant_info = (f"study in {self.dir} (seed {self.meta['seed']}, "
                               f"{self.meta['n_trials']} trials)")

    # ------------------------------------------------------------- what the hub uses
    @property
    def counters(self) -> dict[str, float]:
        """The current flight's counters."""
        return self.flight.counters

    @property
    def session_id(self) -> str:
        return self.flight.session_id

    def hello(self) -> m.Hello:
        """The current flight's ``hello``."""
        return self.flight.hello()

    def current_overlays(self) -> list[Any]:
        """For a page that connects: the flight's overlays and where the study is."""
        return [*self.flight.current_overlays(), self.message()]

    def state_message(self, extra_counters: dict[str, float] | None = None) -> m.State:
        """The current flight's ``state``."""
        return self.flight.state_message(extra_counters)

    def close(self) -> None:
        """Leave a flight in progress unfinished (it is flown again on the next join)."""
        self._drop_flight()

    # ------------------------------------------------------------------- messages
    def message(self, error: str | None = None) -> m.StudyMsg:
        """The study message of the current phase (with ``error``, for a refused request)."""
        ns = self.step_info
        done, total = (0, 0) if self.pid is None else human.steps_done(self.dir, self.pid)
        text = ""
        if ns is not None and self.phase in ("briefing", "flying"):
            text = instructions(ns.spec, ns.condition, self.study.revolutions,
                                start_clearance_m(ns.spec.task, self.config.vehicle.radius_m))
        elif self.phase == "tlx" and ns is not None:
            text = (f"Rate the {ns.condition} flight of trial {ns.spec.trial}: how demanding "
                    "was it? (0 = very low, 100 = very high; performance: 0 = perfect, "
                    "100 = failure)")
        elif self.phase == "complete":
            text = f"Study complete for participant {self.pid}: thank you."
        elif self.phase == "participant":
            text = "Enter the participant id to start or resume their trials."
        return m.StudyMsg(
            phase=self.phase, participant_id=self.pid,
            trial=0 if ns is None else ns.spec.trial, n_trials=int(self.meta["n_trials"]),
            condition=None if ns is None else ns.condition,
            position=0 if ns is None else ns.position,
            shape=None if ns is None else ns.spec.shape.value, instructions=text,
            step=done, n_steps=total,
            attempts=0 if self.recorder is None else self.recorder.collisions,
            progress=0.0 if self.coverage is None else round(self.coverage.progress, 3),
            subscales=SUBSCALES, pairs=tuple(f"{a}|{b}" for a, b in PAIRS), error=error)

    def handle(self, msg: Any) -> list[Any]:
        """Apply one client message; returns the replies to that client."""
        if isinstance(msg, (m.StudyJoin, m.StudyStart, m.StudyTLX, m.StudyLeave)):
            try:
                self._study_request(msg)
            except ValueError as exc:
                return [self.message(error=" ".join(str(exc).split()))]
            return []
        if isinstance(msg, m.Ping):
            return self.flight.handle(msg)
        if isinstance(msg, (m.Record, m.Reset)):
            raise ValueError(f"{msg.type} is not available in a study (a collision restarts "
                             "the flight)")
        if self.phase == "flying":
            return self.flight.handle(msg)
        return []  # sticks and accept / reject are read only while flying

    def _study_request(self, msg: Any) -> None:
        if isinstance(msg, m.StudyJoin):
            pid = human.check_participant_id(msg.participant_id)
            if self.phase not in ("participant", "complete"):
                raise ValueError(f"participant {self.pid} is at {self.phase}: leave first")
            human.join_participant(self.dir, pid)
            self.pid = pid
            self._advance()
        elif isinstance(msg, m.StudyLeave):
            self._drop_flight()
            self.pid, self.step_info, self.phase = None, None, "participant"
            self._set_flight(self._idle_flight())
            self._outbox.append(self.message())
        elif isinstance(msg, m.StudyStart):
            if self.phase != "briefing":
                raise ValueError(f"there is no flight to start (the study is at {self.phase})")
            self._start_flight()
        elif isinstance(msg, m.StudyTLX):
            ns = self.step_info
            if self.phase != "tlx" or ns is None:
                raise ValueError(f"no NASA-TLX form is due (the study is at {self.phase})")
            if (msg.trial, msg.condition) != (ns.spec.trial, ns.condition):
                raise ValueError(f"the form due is trial {ns.spec.trial} {ns.condition}, not "
                                 f"trial {msg.trial} {msg.condition}")
            choices = None if msg.choices is None else list(msg.choices)
            human.save_tlx(self.dir, self.pid, ns.spec.trial, ns.condition, msg.ratings,
                           choices)
            self._advance()

    # -------------------------------------------------------------------- flights
    def _default_pipeline(self, condition: str, params: Any, scene: Scene,
                          seed: int) -> tuple[Any, str]:
        cfg = self.config
        if condition == "manual":
            return ManualPipeline(cfg.input.timeout_s), "manual: the assistant is off"
        pipe, info = default_pipeline(params, scene, seed, cfg.model, cfg.input.timeout_s)
        if isinstance(pipe, ManualPipeline):
            raise ValueError(f"the assisted condition needs the assistant: {info}")
        return pipe, info

    def _idle_flight(self) -> FlySession:
        cfg = replace(self.config, scene=Scene(()), start_position=None,
                      threaded_assistant=False, pilot_id="study")
        return FlySession(cfg, pipeline=ManualPipeline(cfg.input.timeout_s))

    def _trial_flight(self, ns: human.NextStep) -> FlySession:
        spec = ns.spec
        scene = Scene((spec.task.primitive,))
        start, yaw = trial_start(spec.task)
        seed = int(spec.seeds.get(ns.condition, 0)) % (2**31)
        cfg = replace(self.config, scene=scene, seed=seed, start_position=start, start_yaw=yaw,
                      pilot_id=self.pid or "study")
        pipe, info = self._pipeline_factory(ns.condition, cfg.vehicle, scene, seed)
        if ns.condition == "manual":
            cfg = replace(cfg, threaded_assistant=False)
        flight = FlySession(cfg, pipeline=pipe)
        flight.assistant_info = info
        return flight

    def _set_flight(self, flight: FlySession) -> None:
        old, self.flight = self.flight, flight
        close = getattr(old.pipeline, "close", None)
        if close is not None:
            close()
        self._outbox.append(flight.hello())

    def _advance(self) -> None:
        """Go to the participant's next unfinished step."""
        self._drop_flight()
        ns = human.next_step(self.dir, self.pid)
        self.step_info = ns
        if ns is None:
            self.phase = "complete"
            self._set_flight(self._idle_flight())
        elif ns.action == "tlx":
            self.phase = "tlx"
        else:
            self.phase = "briefing"
            self._set_flight(self._trial_flight(ns))
        self._outbox.append(self.message())

    def _start_flight(self) -> None:
        ns = self.step_info
        self.recorder = human.HumanTrialRecorder(self.dir, self.pid, ns.spec, ns.condition,
                                                 vehicle_radius_m=self.flight.params.radius_m)
        self.coverage = Coverage(ns.spec.task, self.study.revolutions)
        self._sample()
        self.phase = "flying"
        self._restarting = False
        self._progress_t = self.flight.t
        self._outbox.append(self.message())

    def _drop_flight(self) -> None:
        if self.recorder is not None:
            self.recorder.abort()
        self.recorder, self.coverage = None, None

    def _sample(self) -> None:
        s = self.flight.state
        self.recorder.sample(s.t, s.position, self.flight.assistant_state == "autopilot")
        self.coverage.update(s.position)

    def step(self) -> list[Any]:
        """One fixed tick: the flight steps only while flying; returns what to broadcast."""
        out, self._outbox = self._outbox, []
        if self.phase != "flying":
            return out
        msgs = self.flight.step()
        out.extend(msgs)
        s = self.flight.state
        for msg in msgs:
            if isinstance(msg, m.Suggestion) and msg.active and msg.shape:
                self.recorder.suggested(s.t, msg.shape)
            elif isinstance(msg, m.EventMsg) and msg.kind == "accepted":
                self.recorder.accepted(msg.t)
        if self._restarting:  # the reset of the last tick: a fresh attempt from the start
            if s.collided:
                return out
            self._restarting = False
            self.coverage = Coverage(self.step_info.spec.task, self.study.revolutions)
            self.flight.notice("study_collision", f"attempt {self.recorder.collisions + 1} "
                               "starts at the beginning")
        if s.t <= self.recorder.last_t:
            return out  # no time passed (the reset tick): nothing new to record
        self._sample()
        if s.collided:
            self.recorder.collision()
            self.flight.handle(m.Reset())
            self._restarting = True
            out.append(m.EventMsg(t=round(s.t, 3), kind="study_collision",
                                  state_from=self.flight.assistant_state, state_to="manual",
                                  reason=f"collision: attempt {self.recorder.collisions + 1} "
                                         "starts at the beginning"))
            out.append(self.message())
        elif self.coverage.covered and self.flight.assistant_state != "autopilot":
            self.recorder.finish(completed=True)
            self.recorder = None
            self.phase = "tlx"
            out.append(self.message())
        elif s.t - self._progress_t >= PROGRESS_INTERVAL_S:
            self._progress_t = s.t
            out.append(self.message())
        return out
