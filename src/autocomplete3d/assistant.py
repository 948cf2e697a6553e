"""The assistant: the stages of the thesis's Fig. 3.1 composed into one streaming state machine.

Fed one joystick sample and the vehicle state per tick (time passed in), it

* **MANUAL**: passes the pilot's command through and feeds its world velocity to the
  :class:`~autocomplete3d.recognise.Recogniser`; when the recogniser commits to a shape, the
  partial motion (positions since the orbit began as the recogniser sees it, so not a
  take-off or the flight to the object: :attr:`Assistant.orbit_start_t`) is fitted,
  completed to ``revolutions`` round the axis and checked by :mod:`autocomplete3d.safety`.
  A safe, reliable completion is offered (-> SUGGESTING); otherwise the reason is reported
  and the fit is retried every ``refit_interval_s`` as the pilot flies on (more data, better fit: the
  thesis's unreliable partial motions, §5.2).
* **SUGGESTING**: the pilot still flies; the preview is refreshed every ``refresh_interval_s``.
  *accept* refits on everything flown so far, checks again, and hands over (-> AUTOPILOT);
  *reject* or no answer within ``suggestion_timeout_s`` goes back to MANUAL, re-arms the
  recogniser (a fresh decision; the positions flown still count as this motion's) and does
  not offer the same shape again for ``reject_memory_s`` (no nagging).
* **AUTOPILOT**: the :class:`~autocomplete3d.autopilot.Autopilot` flies the completion; the
  safety monitor watches it. At the end it hovers, re-arms the recogniser and returns to
  MANUAL, so consecutive motions work (a cylinder then a cone round a tree, §5.2). A stick
  beyond ``takeover_threshold`` of full deflection returns control at once, **blended** from
  the autopilot's command to the pilot's over ``takeover_blend_s`` (smoothstep), so the
  velocity asked of the vehicle does not jump (the thesis's takeover was abrupt, §5.2).
* **HOVER** (failsafe): no pilot input for ``input_timeout_s`` from any state -> hover; when
  input returns, MANUAL, blended from the hover command.

Every transition is an :class:`Event` with a reason sentence (and, for a completion not
offered or not flown, a :class:`~autocomplete3d.planning.RefusalCode`), kept in
:attr:`Assistant.events` and logged (``logging`` logger ``autocomplete3d.assistant``).
Planning lives in :mod:`autocomplete3d.planning`, the fits and their background worker in
:mod:`autocomplete3d.fitworker`, the settings in :mod:`autocomplete3d.assistant_config`.

A malformed sample (time not increasing or not finite, a state that is not a VehicleState, a
command that is not a Command) never raises: it is dropped, counted in
:attr:`Assistant.dropped`, and the last command is repeated.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from autocomplete3d.assistant_config import SPEED_MODES, AssistantConfig
from autocomplete3d.autopilot import Autopilot, AutopilotStatus
from autocomplete3d.fitworker import FitTarget, FitWorker, fit_motion
from autocomplete3d.planning import (
    ROUND_SHAPES,
    FitOptions,
    Fitted,
    Plan,
    RefusalCode,
    SceneLike,
    advanced_helix,
    fit_options,
    moving_part,
    plan_completion,
    round_choice,
    round_probability,
    subsample_by_arc,
)
from autocomplete3d.safety import SafetyChecker
from autocomplete3d.types import SHAPES, Shape
from autocomplete3d.vehicle import (
    Command,
    VehicleParams,
    VehicleState,
    body_from_world,
    world_from_body,
)

if TYPE_CHECKING:
    from autocomplete3d.recognise import Recogniser

__all__ = [
    "AssistantState",
    "EventKind",
    "Event",
    "RefusalCode",
    "Suggestion",
    "AssistantOutput",
    "AssistantConfig",
    "Assistant",
    "SceneLike",
    "SPEED_MODES",
    "subsample_by_arc",
    "advanced_helix",
    "ROUND_SHAPES",
    "round_probability",
    "round_choice",
]

logger = logging.getLogger("autocomplete3d.assistant")


class AssistantState(StrEnum):
    """The assistant's states (HOVER is the failsafe on input loss)."""

    MANUAL = "manual"
    SUGGESTING = "suggesting"
    AUTOPILOT = "autopilot"
    HOVER = "hover"


class EventKind(StrEnum):
    """Kinds of :class:`Event`."""

    SUGGESTED = "suggested"
    NOT_OFFERED = "not_offered"
    ACCEPTED = "accepted"
    NOT_FLOWN = "not_flown"
    REJECTED = "rejected"
    EXPIRED = "expired"
    COMPLETED = "completed"
    TAKEOVER = "takeover"
    ABORTED = "aborted"
    SAFETY_STOP = "safety_stop"
    INPUT_LOST = "input_lost"
    INPUT_RESTORED = "input_restored"


@dataclass(frozen=True)
class Event:
    """A transition of the state machine (or a decision within a state) at time ``t`` s.

    ``reason`` is a sentence for the pilot and the log; ``code`` says why a completion was
    not offered or not flown (NOT_OFFERED, NOT_FLOWN; ``None`` for other kinds).
    """

    t: float
    kind: EventKind
    state_from: AssistantState
    state_to: AssistantState
    reason: str
    code: RefusalCode | None = None


@dataclass(frozen=True, eq=False)
class Suggestion:
    """A predicted motion on offer.

    Parameters
    ----------
    shape : the recognised primitive.
    probabilities : calibrated probability per shape name.
    preview : (m, 3) m, the exact (safety-checked) completion that would be flown.
    display_angle_deg : nearest of 0, 45, ..., 315 to the motion's PCA heading (§3.1.4).
    display_axis : (3,) unit PCA major axis of the partial motion.
    reliable : whether the fit is reliable.
    reason : sentence: fit and safety verdicts.
    """

    shape: Shape
    probabilities: dict[str, float]
    preview: np.ndarray
    display_angle_deg: int
    display_axis: np.ndarray
    reliable: bool
    reason: str


@dataclass(frozen=True, eq=False)
class AssistantOutput:
    """What one :meth:`Assistant.step` returns.

    ``command`` goes to the vehicle; ``events`` are those of this step; ``change_points`` the
    vehicle positions (3,) of change points detected this step; ``completion`` (m, 3) the
    path being flown in AUTOPILOT; ``clearance_m`` the airframe gap to the nearest known (or
    estimated) obstacle, ``None`` when none is known.
    """

    command: Command
    state: AssistantState
    events: tuple[Event, ...]
    suggestion: Suggestion | None
    probabilities: dict[str, float] | None
    change_points: tuple[np.ndarray, ...]
    completion: np.ndarray | None
    clearance_m: float | None


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class Assistant:
    """The streaming assistant (see the module docstring).

    Parameters
    ----------
    vehicle_params : the vehicle's limits (stick scaling, autopilot limits, airframe radius).
    scene : known obstacles and ground (anything
        :class:`~autocomplete3d.planning.SceneLike`: the simulator's scene is one), or ``None``.
    config : settings; defaults if ``None``.
    seed : recorded for reproducibility (the pipeline itself draws no random numbers).
    recogniser : a :class:`~autocomplete3d.recognise.Recogniser`; default: one with the
        shipped classifier.
    """

    def __init__(self, vehicle_params: VehicleParams, scene: SceneLike | None = None,
                 config: AssistantConfig | None = None, seed: int = 0,
                 recogniser: Recogniser | None = None) -> None:
        if not isinstance(vehicle_params, VehicleParams):
            raise ValueError(
                f"vehicle_params must be a VehicleParams, got {type(vehicle_params).__name__}")
        self.config = AssistantConfig() if config is None else config
        if not isinstance(self.config, AssistantConfig):
            raise ValueError(f"config must be an AssistantConfig, got {type(config).__name__}")
        if scene is not None and not isinstance(scene, SceneLike):
            raise ValueError("scene must have primitives and ground_z (a Scene), got "
                             f"{type(scene).__name__}")
        if recogniser is None:
            from autocomplete3d.recognise import Recogniser

            recogniser = Recogniser()
        self.params = vehicle_params
        self.scene = scene
        self.seed = seed
        self.recogniser = recogniser
        self.autopilot = Autopilot(vehicle_params, self.config.autopilot)
        self.safety = SafetyChecker(vehicle_params.radius_m, scene, self.config.safety)
        self._has_obstacles = scene is not None and len(scene.primitives) > 0
        self._fit_worker = FitWorker()  # the background fits (asynchronous mode)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to MANUAL with no history (events, counters and recogniser cleared)."""
        self.state = AssistantState.MANUAL
        self.events: list[Event] = []
        self.dropped = 0
        self.recogniser.reset()
        self._t_last: float | None = None
        self._last_input_t: float | None = None
        self._pilot_last = Command.hover()
        self._cmd_last_world = np.zeros(4)  # world vx, vy, vz, yaw rate of the last command
        self._blend: tuple[float, np.ndarray] | None = None
        self._fresh_input = False
        self._rejected: dict[Shape, float] = {}
        self._gen = 0
        self._fit_worker.discard()
        self._rearm(None)

    def _rearm(self, t: float | None, keep_motion: bool = False,
               keep_recogniser: bool = False) -> None:
        """A new motion starts: forget the partial motion and any plan (``keep_motion``: the
        same motion goes on, e.g. after a wrong suggestion was rejected; the recogniser
        decides afresh but the positions flown so far still belong to it;
        ``keep_recogniser``: it goes on undisturbed too, as after a round-orbit offer, which
        it had not decided)."""
        same_motion = keep_motion and t is not None
        if not keep_recogniser:
            if same_motion and self._orbit_held is None:
                # The recogniser starts afresh within the orbit: where it saw the orbit begin
                # still holds for this motion (None: from its first moving sample).
                self._orbit_held = (self.orbit_start_t,)
            self.recogniser.rearm()
        self._gen += 1  # a fit of the previous motion still in flight is discarded
        self._fit_worker.discard()
        self._fit_t = -math.inf
        if not same_motion:
            self._pt: list[float] = []
            self._pp: list[np.ndarray] = []
            self._orbit_held: tuple[float | None] | None = None
        self._plan: Plan | None = None
        self._suggestion: Suggestion | None = None
        self._suggested_at = -math.inf
        self._flying: Plan | None = None
        self._refusal: tuple[object, ...] | None = None  # the last refusal reported
        self._armed_takeover = False

    def _event(self, t: float, kind: EventKind, to: AssistantState, reason: str,
               out: list[Event], code: RefusalCode | None = None) -> None:
        ev = Event(t=t, kind=kind, state_from=self.state, state_to=to, reason=reason,
                   code=code)
        self.events.append(ev)
        out.append(ev)
        logger.info("t=%.2f %s: %s -> %s: %s", t, kind.value, self.state.value, to.value, reason)
        self.state = to

    # ------------------------------------------------------------------ planning
    @property
    def orbit_start_t(self) -> float | None:
        """When the orbit of the current motion begins as the recogniser sees it, s: the start
        of its orbit estimate (``Recogniser.orbit``, :mod:`autocomplete3d.segment`), so a
        take-off, hover or flight to the object before it is no part of the fit. (What the
        recogniser classifies may begin later still, after a straight lead-in; a box's first
        side is part of the orbit all the same.) ``None`` while no orbit is seen after the
        motion's first sample: the partial motion then begins with its first moving sample.
        """
        if self._orbit_held is not None:
            return self._orbit_held[0]
        rec = self.recogniser
        k = getattr(getattr(rec, "orbit", None), "start", None)
        if not k:
            return None
        t = rec.samples[0]
        return float(t[k]) if k < len(t) else None

    def _partial(self) -> tuple[np.ndarray, np.ndarray]:
        """The partial motion (t, positions) from the orbit's start (:attr:`orbit_start_t`),
        without a stationary lead-in."""
        tt, pp = np.asarray(self._pt), np.asarray(self._pp).reshape(-1, 3)
        start = self.orbit_start_t
        if start is not None:
            k = int(np.searchsorted(tt, start))
            tt, pp = tt[k:], pp[k:]
        return moving_part(tt, pp)

    def _fit_data(self) -> tuple[np.ndarray, np.ndarray]:
        """The partial motion to fit: :meth:`_partial`, subsampled by arc length."""
        tt, pp = self._partial()
        return subsample_by_arc(tt, pp, self.config.fit_max_points)

    def _fit_kw(self, pp: np.ndarray) -> FitOptions:
        """Fit options for a motion ``pp`` (n, 3) (:func:`~autocomplete3d.planning.fit_options`):
        the reliability thresholds and, if the scene knows the circled obstacle, its axis as
        the tilt prior's centre (``AssistantConfig.scene_axis_prior_rad``) and its axis line as
        the centre prior's (``AssistantConfig.scene_centre_prior_m``)."""
        cfg = self.config
        sigma = cfg.scene_axis_prior_rad
        target = self.safety.target_index(pp) if sigma is not None and len(pp) else None
        pose = (self.scene.primitives[target].pose
                if target is not None and self.scene is not None else None)
        return fit_options(cfg.reliability, pose, sigma, cfg.scene_centre_prior_m)

    def _tail_start(self) -> float | None:
        """Time of this motion's first change point (a fallback start of its helix)."""
        cps = self.recogniser.change_points
        return float(cps[0].t) if cps else None

    def _fit_now(self, what: FitTarget) -> Fitted:
        """Fit ``what`` (a shape, or the round shapes of a round-orbit offer) in this step."""
        tt, pp = self._fit_data()
        return fit_motion(what, self._gen, tt, pp, self._tail_start(), **self._fit_kw(pp))

    def _due_fit(self, t: float, what: FitTarget, interval_s: float) -> Fitted | None:
        """A fit of ``what`` (a shape, or the round shapes of a round-orbit offer) to plan
        from at this step, or ``None``: a fit is started at most every ``interval_s``;
        synchronously it is done here, otherwise in the background worker and handed back
        by a later step."""
        if self.config.synchronous:
            if t - self._fit_t < interval_s:
                return None
            self._fit_t = t
            return self._fit_now(what)
        done = None
        res = self._fit_worker.take()
        if res is not None and res.gen == self._gen and (res.round_of or res.shape) == what:
            done = res
        if not self._fit_worker.busy and t - self._fit_t >= interval_s:
            self._fit_t = t
            tt, pp = self._fit_data()
            self._fit_worker.submit(what, self._gen, tt.copy(), pp.copy(), self._tail_start(),
                                    self._fit_kw(pp))
        return done

    def _plan_from(self, fitted: Fitted, t: float, state: VehicleState,
                   offer: bool = False) -> Plan:
        """Complete and check a fit from where the vehicle is now (cheap: no fitting)."""
        return plan_completion(fitted, t, state.position, state.velocity, self._partial(),
                               config=self.config, vehicle=self.params, safety=self.safety,
                               offer=offer)

    def close(self) -> None:
        """Stop the background fitting worker (asynchronous mode); a later step restarts it."""
        self._fit_worker.close()

    def _report_refusal(self, t: float, plan: Plan, events: list[Event], what: str) -> None:
        """A NOT_OFFERED event for a refused plan, once per refusal (not at every refit): again
        only when its shape or code changes, an unsafe one's verdict or obstacle, or the
        revolutions left that a TOO_LITTLE_LEFT refusal quotes."""
        detail: object = None
        if plan.code is RefusalCode.UNSAFE and plan.report is not None:
            detail = (plan.report.status, plan.report.obstacle)
        elif plan.code is RefusalCode.TOO_LITTLE_LEFT and plan.to_go_rev is not None:
            detail = f"{plan.to_go_rev:.2f}"  # as the reason quotes it
        key = (plan.shape, plan.code, detail)
        if key != self._refusal:
            self._refusal = key
            self._event(t, EventKind.NOT_OFFERED, self.state, f"{what}: {plan.reason}", events,
                        code=plan.code)

    def _suggest_from(self, plan: Plan) -> Suggestion:
        probs = self._probs() or {s.value: float("nan") for s in SHAPES}
        return Suggestion(shape=plan.shape, probabilities=probs,
                          preview=plan.trajectory.positions,
                          display_angle_deg=plan.display_angle_deg,
                          display_axis=plan.display_axis, reliable=plan.reliable,
                          reason=plan.reason)

    def _probs(self) -> dict[str, float] | None:
        p = self.recogniser.probabilities
        if p is None:
            return None
        return {s.value: float(x) for s, x in zip(SHAPES, np.asarray(p).reshape(-1), strict=True)}

    # ------------------------------------------------------------------ commands
    def _stick_fraction(self, c: Command) -> float:
        vp = self.params
        return max(math.hypot(c.vx, c.vy) / vp.max_horizontal_speed_mps,
                   abs(c.vz) / vp.max_vertical_speed_mps, abs(c.yaw_rate) / vp.max_yaw_rate_radps)

    def _world(self, c: Command, yaw: float) -> np.ndarray:
        v = world_from_body([c.vx, c.vy, c.vz], yaw)
        return np.array([v[0], v[1], v[2], c.yaw_rate])

    def _command(self, world: np.ndarray, yaw: float) -> Command:
        b = body_from_world(world[:3], yaw)
        return Command(vx=float(b[0]), vy=float(b[1]), vz=float(b[2]), yaw_rate=float(world[3]))

    def _start_blend(self, t: float) -> None:
        if self.config.takeover_blend_s > 0.0:
            self._blend = (t, self._cmd_last_world.copy())

    def _blended(self, t: float, pilot: Command, yaw: float) -> Command:
        """The pilot's command, faded in from the command at the start of the blend."""
        if self._blend is None:
            return pilot
        t0, start = self._blend
        w = _smoothstep((t - t0) / self.config.takeover_blend_s)
        if w >= 1.0:
            self._blend = None
            return pilot
        return self._command((1.0 - w) * start + w * self._world(pilot, yaw), yaw)

    # ------------------------------------------------------------------ the step
    def step(self, t: float, pilot: Command | None, state: VehicleState, *,
             accept: bool = False, reject: bool = False) -> AssistantOutput:
        """One tick at time ``t`` s: the pilot's command (``None``: none received this tick),
        the vehicle's state, and the pilot's answer to a suggestion on offer."""
        events: list[Event] = []
        try:
            t = float(t)
            ok = (math.isfinite(t) and (self._t_last is None or t > self._t_last)
                  and isinstance(state, VehicleState)
                  and (pilot is None or isinstance(pilot, Command)))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            self.dropped += 1
            return self._output(self._last_command(state), events, (), None)
        self._t_last = t
        if self._last_input_t is None:
            self._last_input_t = t
        self._fresh_input = pilot is not None
        if pilot is not None:
            self._last_input_t = t
            self._pilot_last = pilot
        lost = t - self._last_input_t > self.config.input_timeout_s
        cps: tuple[np.ndarray, ...] = ()

        if lost and self.state is not AssistantState.HOVER:
            self._event(t, EventKind.INPUT_LOST, AssistantState.HOVER,
                        f"no pilot input for {t - self._last_input_t:.2f} s "
                        f"(timeout {self.config.input_timeout_s:.2f} s): hovering", events)
            self.autopilot.reset()
            self._flying = None
            self._suggestion = None
            self._blend = None
        if self.state is AssistantState.HOVER:
            if lost:
                return self._finish(t, Command.hover(), state, events, cps)
            self._event(t, EventKind.INPUT_RESTORED, AssistantState.MANUAL,
                        "pilot input is back: control returns to the pilot, blended from hover",
                        events)
            self._start_blend(t)
            self._rearm(t)

        if self.state is AssistantState.AUTOPILOT:
            cmd = self._step_autopilot(t, state, events)
            if cmd is not None:
                return self._finish(t, cmd, state, events, cps)

        # MANUAL or SUGGESTING: the pilot flies; the recogniser watches.
        cps = self._watch(t, state)
        if self.state is AssistantState.SUGGESTING:
            self._step_suggesting(t, state, events, accept, reject)
            if self.state is AssistantState.AUTOPILOT:
                cmd = self._step_autopilot(t, state, events)
                if cmd is not None:
                    return self._finish(t, cmd, state, events, cps)
        if self.state is AssistantState.MANUAL:
            self._step_manual(t, state, events)
        return self._finish(t, self._blended(t, self._pilot_last, state.yaw), state, events, cps)

    def _watch(self, t: float, state: VehicleState) -> tuple[np.ndarray, ...]:
        """Feed the recogniser and the partial motion; the change points found this step."""
        self._pt.append(t)
        self._pp.append(np.asarray(state.position, dtype=float))
        n0 = len(self.recogniser.change_points)
        v = self._world(self._pilot_last, state.yaw)[:3]
        self.recogniser.step(t, v)
        new = self.recogniser.change_points[n0:]
        return tuple(np.asarray(state.position, dtype=float).copy() for _ in new)

    def _round_shapes(self, t: float) -> tuple[Shape, ...]:
        """The round shapes to weigh for a round-orbit offer now (``()``: none): the
        recogniser has not committed, but its last decision puts the probabilities of a
        cylinder and a cone together at its threshold; shapes the pilot refused recently are
        left out."""
        if not self.config.offer_round or self.recogniser.label is not None:
            return ()
        if round_probability(self._probs()) < self.recogniser.config.threshold:
            return ()
        return tuple(s for s in ROUND_SHAPES
                     if t - self._rejected.get(s, -math.inf) >= self.config.reject_memory_s)

    def _step_manual(self, t: float, state: VehicleState, events: list[Event]) -> None:
        label = self.recogniser.label
        if label is None:
            what: Shape | tuple[Shape, ...] = self._round_shapes(t)
            if not what:
                return
        else:
            what = Shape(label)
            if t - self._rejected.get(what, -math.inf) < self.config.reject_memory_s:
                return
        fitted = self._due_fit(t, what, self.config.refit_interval_s)
        if fitted is None:
            return
        shape = fitted.shape
        plan = self._plan_from(fitted, t, state, offer=True)
        probs = self._probs() or {}
        if fitted.round_of:
            why = (f"round orbit (p(cylinder)+p(cone)={round_probability(probs):.2f}), "
                   f"fitted best as a {shape.value}")
            what_s = f"a {shape.value} ({why})"
        else:
            p_label = f"p={probs.get(shape.value, float('nan')):.2f}"
            why, what_s = f"{shape.value} recognised ({p_label})", f"a {shape.value} ({p_label})"
        if plan.done:
            self._rearm(t)  # flown by hand to the end: watch for the next motion
            return
        if not plan.ok:
            self._report_refusal(t, plan, events, f"{why} but not offered")
            return
        self._plan = plan
        self._suggestion = self._suggest_from(plan)
        self._suggested_at = t
        self._event(t, EventKind.SUGGESTED, AssistantState.SUGGESTING,
                    f"suggesting {what_s}: {plan.reason}", events)

    def _step_suggesting(self, t: float, state: VehicleState, events: list[Event],
                         accept: bool, reject: bool) -> None:
        shape = self._plan.shape
        if reject or (not accept and t - self._suggested_at > self.config.suggestion_timeout_s):
            kind = EventKind.REJECTED if reject else EventKind.EXPIRED
            why = ("the pilot rejected it" if reject else
                   f"no answer within {self.config.suggestion_timeout_s:.0f} s")
            self._rejected[shape] = t
            self._event(t, kind, AssistantState.MANUAL,
                        f"{shape.value} withdrawn: {why}; not offered again for "
                        f"{self.config.reject_memory_s:.0f} s; the pilot flies on", events)
            # A refused round-orbit offer was the assistant's guess, not the recogniser's
            # decision: the recogniser watches on (it may still commit, to the other shape).
            self._rearm(t, keep_motion=True, keep_recogniser=bool(self._plan.fitted
                                                                  and self._plan.fitted.round_of))
            return
        if accept:
            cfg = self.config
            fitted = (self._fit_now(shape) if cfg.refit_on_accept and cfg.synchronous
                      else self._plan.fitted)
            plan = self._plan_from(fitted, t, state)
            if not plan.ok:
                self._event(t, EventKind.NOT_FLOWN, AssistantState.MANUAL,
                            f"accepted, but the {shape.value} completion is not flown: "
                            f"{plan.reason}", events, code=plan.code)
                self._rejected[shape] = t
                self._rearm(t)
                return
            self._flying = plan
            self._suggestion = None
            self.autopilot.start(plan.trajectory, state)
            self._event(t, EventKind.ACCEPTED, AssistantState.AUTOPILOT,
                        f"accepted: flying the {shape.value} completion, "
                        f"{plan.trajectory.length_m:.1f} m in {plan.trajectory.duration_s:.1f} s",
                        events)
            return
        fitted = self._due_fit(t, shape, self.config.refresh_interval_s)
        if fitted is not None:
            plan = self._plan_from(fitted, t, state)
            if not plan.ok:
                self._report_refusal(t, plan, events, f"the {shape.value} preview on offer "
                                     "could not be refreshed (the last one stays)")
            if plan.ok:
                self._plan = plan
                self._suggestion = self._suggest_from(plan)

    def _step_autopilot(self, t: float, state: VehicleState, events: list[Event]
                        ) -> Command | None:
        """The autopilot's command, or ``None`` after handing control back this step."""
        # Takeover counts only once the stick was seen near centre after the hand-over (the
        # deflection the pilot was flying with when accepting is not a takeover).
        frac = self._stick_fraction(self._pilot_last) if self._fresh_input else 0.0
        if frac <= self.config.takeover_threshold and self._fresh_input:
            self._armed_takeover = True
        if self._armed_takeover and frac > self.config.takeover_threshold:
            self._event(t, EventKind.TAKEOVER, AssistantState.MANUAL,
                        f"the pilot took over ({frac:.0%} stick) at "
                        f"{self.autopilot.progress:.0%} of the completion; blending over "
                        f"{self.config.takeover_blend_s:.1f} s", events)
            self._end_flight(t)
            return None
        gap, why = self.safety.monitor(state.position, state.velocity,
                                       self._flying.estimate if self._flying else None)
        if why is not None:
            self._event(t, EventKind.SAFETY_STOP, AssistantState.MANUAL, why, events)
            self._cmd_last_world = np.zeros(4)  # brake: blend from hover, not from the autopilot
            self._end_flight(t)
            return None
        out = self.autopilot.step(t, state)
        if out.status is AutopilotStatus.FINISHED:
            self._event(t, EventKind.COMPLETED, AssistantState.MANUAL,
                        "completion flown: hovering at its end; watching for the next motion",
                        events)
            self._end_flight(t)
            self._rejected.clear()  # a new motion begins: earlier refusals no longer apply
            return None
        if out.status is AutopilotStatus.LOST:
            self._event(t, EventKind.ABORTED, AssistantState.MANUAL,
                        f"the autopilot fell {out.cross_track_m:.1f} m off the completion: "
                        "hovering, control back to the pilot", events)
            self._cmd_last_world = np.zeros(4)
            self._end_flight(t)
            return None
        return out.command

    def _end_flight(self, t: float) -> None:
        self.autopilot.reset()
        self._start_blend(t)
        self._rearm(t)

    # ------------------------------------------------------------------ output
    def _last_command(self, state: object) -> Command:
        """The last command again, in the body frame of ``state`` (a malformed sample's: its
        yaw if it has one, else 0)."""
        yaw = getattr(state, "yaw", 0.0)
        try:
            return self._command(self._cmd_last_world, float(yaw))
        except (TypeError, ValueError):
            return Command.hover()

    def _finish(self, t: float, cmd: Command, state: VehicleState, events: list[Event],
                cps: tuple[np.ndarray, ...]) -> AssistantOutput:
        self._cmd_last_world = self._world(cmd, state.yaw)
        clearance = None
        estimate = None
        if self.state is AssistantState.AUTOPILOT and self._flying is not None:
            estimate = self._flying.estimate
        elif self.state is AssistantState.SUGGESTING and self._plan is not None:
            estimate = self._plan.estimate
        if self._has_obstacles or estimate is not None:
            clearance = float(self.safety.clearance(state.position, estimate)[0])
        return self._output(cmd, events, cps, clearance)

    def _output(self, cmd: Command, events: list[Event], cps: tuple[np.ndarray, ...],
                clearance: float | None) -> AssistantOutput:
        flying = self._flying if self.state is AssistantState.AUTOPILOT else None
        return AssistantOutput(command=cmd, state=self.state, events=tuple(events),
                               suggestion=(self._suggestion
                                           if self.state is AssistantState.SUGGESTING else None),
                               probabilities=self._probs(), change_points=cps,
                               completion=None if flying is None else flying.trajectory.positions,
                               clearance_m=clearance)
