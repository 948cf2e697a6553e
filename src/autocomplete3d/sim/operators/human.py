"""Human operators from the manual-control literature, flying a mission with a transmitter.

The structure follows the classical models of a person in a tracking loop:

* **Crossover model** (McRuer and Jex, 1967): near the crossover frequency the operator
  adapts so that operator times vehicle behaves as ``omega_c e^{-tau s} / s``. The vehicle
  turns a velocity command into position through a lag, so the operator supplies a gain
  ``omega_c`` (1-4 rad/s) on the position error with lead ``T_L`` (the velocity error) and
  acts on what it saw ``tau`` ago (effective delay 0.2-0.4 s); the pursuit (feed-forward)
  part is the path's speed and direction a preview time ahead.
* **Remnant** (Levison, Baron and Kleinman, 1969): the part of the stick not explained by
  the describing function, modelled as coloured noise injected at the hand whose power is
  proportional to that of the signal (a noise-to-signal ratio) plus a small floor.
* **Intermittent, event-driven control** (Craik 1947; Navas and Stark 1968; Gawthrop, Loram
  et al. 2011): the operator corrects only when the perceived error leaves a threshold, with
  an open-loop ballistic move (a minimum-jerk velocity pulse, meant to remove the error it
  saw, with a per-move gain error), and no new move starts within a refractory period of
  0.3-0.6 s of the last one.
* **Perception**: distance to the object is misjudged in proportion to it (Weber's law), the
  height by a slowly wandering offset; both are Ornstein-Uhlenbeck processes.
* **Transmitter**: :mod:`~autocomplete3d.sim.operators.stick` (mode 1 / mode 2 coupling,
  expo, dead zone, quantisation); the radio sends a frame every ``1 / control_rate_hz``.

Yaw is kept nose-in (camera on the object), nose-forward (along the travel) or fixed.
Everything random comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, fields, replace
from enum import StrEnum

import numpy as np

from autocomplete3d.sim.operators.approach import LegKind, Mission, Phase, wrap_mod
from autocomplete3d.sim.operators.base import Operator
from autocomplete3d.sim.operators.stick import StickParams, inverse_expo, stick_from_hand
from autocomplete3d.sim.vehicle import Command, VehicleState

__all__ = ["Strategy", "HUMAN_YAW_MODES", "HumanParams", "HumanOperator"]


class Strategy(StrEnum):
    """How a human operator corrects errors."""

    CONTINUOUS = "continuous"
    INTERMITTENT = "intermittent"


HUMAN_YAW_MODES = ("nose_in", "nose_forward", "fixed")


@dataclass(frozen=True)
class HumanParams:
    """One human operator (SI units).

    Parameters
    ----------
    strategy : continuous (crossover) or intermittent (event-driven) corrections.
    delay_s : effective time delay ``tau``, s.
    crossover_radps : crossover frequency ``omega_c`` (gain on position error), rad/s.
    lead_s : lead time constant ``T_L`` (gain on velocity error, times ``omega_c``), s.
    preview_s : how far ahead along the path the pursuit direction is taken, s.
    cruise_speed_mps : speed along the orbit aimed for, m/s.
    transit_speed_mps : speed of an approach's transit, m/s.
    climb_fraction : share of the vehicle's vertical limit used to take off.
    remnant_ratio : remnant standard deviation over the RMS of the hand signal.
    remnant_floor : remnant standard deviation at rest, fraction of full stick.
    remnant_corner_hz : corner frequency of the remnant's first-order colouring, Hz.
    weber_fraction : standard deviation of the misjudged distance to the object's axis,
        fraction of that distance.
    height_error_m : standard deviation of the misjudged height, m.
    perception_time_s : correlation time of the perception errors, s.
    threshold_m : error that triggers an intermittent correction, m.
    refractory_s : least time between the starts of two corrections, s.
    ballistic_s : duration of one correction, s.
    ballistic_gain : mean share of the seen error a correction removes (1: all).
    ballistic_spread : log-normal spread of that share from move to move.
    yaw_mode : nose_in, nose_forward or fixed.
    yaw_gain : yaw rate per rad of heading error, 1/s.
    arrive_m : how near the end of an approach leg counts as arrived, m.
    finish_margin_rad : mean angle flown past the end to be sure, rad (each flight draws
        uniformly in 0-2x).
    control_rate_hz : radio frame rate, Hz.
    stick : the transmitter.
    """

    strategy: Strategy = Strategy.CONTINUOUS
    delay_s: float = 0.3
    crossover_radps: float = 2.0
    lead_s: float = 0.25
    preview_s: float = 0.8
    cruise_speed_mps: float = 0.9
    transit_speed_mps: float = 1.3
    climb_fraction: float = 0.8
    remnant_ratio: float = 0.2
    remnant_floor: float = 0.01
    remnant_corner_hz: float = 1.5
    weber_fraction: float = 0.05
    height_error_m: float = 0.15
    perception_time_s: float = 4.0
    threshold_m: float = 0.35
    refractory_s: float = 0.45
    ballistic_s: float = 0.7
    ballistic_gain: float = 1.0
    ballistic_spread: float = 0.2
    yaw_mode: str = "nose_in"
    yaw_gain: float = 1.5
    arrive_m: float = 0.5
    finish_margin_rad: float = 0.2
    control_rate_hz: float = 50.0
    stick: StickParams = StickParams()

    def __post_init__(self) -> None:
        object.__setattr__(self, "strategy", Strategy(self.strategy))
        if self.yaw_mode not in HUMAN_YAW_MODES:
            raise ValueError(f"yaw_mode must be one of {HUMAN_YAW_MODES}, got {self.yaw_mode!r}")
        if not isinstance(self.stick, StickParams):
            raise ValueError(f"stick must be a StickParams, got {type(self.stick).__name__}")
        for f in fields(self):
            if f.name in ("strategy", "yaw_mode", "stick"):
                continue
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{f.name} must be a finite number >= 0, got {v!r}")
        for name in ("crossover_radps", "cruise_speed_mps", "transit_speed_mps",
                     "climb_fraction", "perception_time_s", "ballistic_s", "arrive_m",
                     "control_rate_hz", "remnant_corner_hz"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.climb_fraction > 1.0:
            raise ValueError(f"climb_fraction must be <= 1, got {self.climb_fraction!r}")

    @staticmethod
    def random(rng: np.random.Generator | int, strategy: Strategy | str | None = None
               ) -> HumanParams:
        """An operator drawn over the ranges the literature reports (see the module doc):
        the crossover frequency is drawn below ``0.7 / delay`` to keep the loop's phase
        margin above about 50 degrees before the vehicle's own lag."""
        gen = np.random.default_rng(rng)
        st = (Strategy.CONTINUOUS if gen.uniform() < 0.5 else Strategy.INTERMITTENT) \
            if strategy is None else Strategy(strategy)
        delay = float(gen.uniform(0.2, 0.4))
        wc = float(gen.uniform(1.0, min(4.0, 0.7 / delay)))
        return HumanParams(
            strategy=st,
            delay_s=delay,
            crossover_radps=wc,
            lead_s=float(gen.uniform(0.15, 0.35)),
            preview_s=float(gen.uniform(0.4, 1.5)),
            cruise_speed_mps=float(gen.uniform(0.6, 1.3)),
            transit_speed_mps=float(gen.uniform(0.8, 1.9)),
            climb_fraction=float(gen.uniform(0.6, 1.0)),
            remnant_ratio=float(gen.uniform(0.1, 0.35)),
            remnant_floor=float(gen.uniform(0.003, 0.02)),
            remnant_corner_hz=float(gen.uniform(0.5, 3.0)),
            weber_fraction=float(gen.uniform(0.02, 0.1)),
            height_error_m=float(gen.uniform(0.05, 0.3)),
            perception_time_s=float(gen.uniform(2.0, 8.0)),
            threshold_m=float(gen.uniform(0.15, 0.6)),
            refractory_s=float(gen.uniform(0.3, 0.6)),
            ballistic_s=float(gen.uniform(0.4, 1.0)),
            ballistic_gain=float(gen.uniform(0.8, 1.25)),
            ballistic_spread=float(gen.uniform(0.1, 0.3)),
            yaw_mode=str(gen.choice(HUMAN_YAW_MODES, p=[0.5, 0.35, 0.15])),
            yaw_gain=float(gen.uniform(0.8, 2.5)),
            arrive_m=float(gen.uniform(0.3, 0.7)),
            finish_margin_rad=float(gen.uniform(0.0, 0.4)),
            control_rate_hz=float(gen.choice([25.0, 50.0, 50.0, 100.0])),
            stick=StickParams.random(gen),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["strategy"] = self.strategy.value
        d["stick"] = self.stick.to_dict()
        return d

    @staticmethod
    def from_dict(d: dict) -> HumanParams:
        names = {f.name for f in fields(HumanParams)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown human operator parameter(s): {', '.join(sorted(unknown))}")
        d = dict(d)
        if "stick" in d:
            d["stick"] = StickParams.from_dict(d["stick"])
        return HumanParams(**d)

    def with_stick(self, **changes) -> HumanParams:
        """The same operator with the transmitter changed (e.g. ``mode=1``)."""
        return replace(self, stick=replace(self.stick, **changes))


class HumanOperator(Operator):
    """A streaming human operator: one :meth:`step` per radio frame (see :class:`.Operator`
    for the parameters; ``params`` a :class:`HumanParams`, ``vehicle_params`` the limits that
    scale the sticks to a command, ``seed`` that of its perception, remnant and corrections).
    """

    params_type = HumanParams
    params: HumanParams

    @property
    def control_rate_hz(self) -> float:
        return self.params.control_rate_hz

    def reset(self) -> None:
        """Back to before the first frame, same seed."""
        pp = self.params
        self._rng = np.random.default_rng(self.seed)
        margin = float(self._rng.uniform(0.0, 2.0 * pp.finish_margin_rad))
        self.mission = Mission(self.task, self.approach, pp.arrive_m, margin)
        self._seen: deque = deque()
        self._t_last: float | None = None
        self._perc = np.zeros(2)  # distance fraction, height m
        self._rem = np.zeros(4)
        self._ms = np.zeros(4)
        self._pulses: list[tuple[float, float, np.ndarray]] = []
        self._t_onset = -math.inf
        self.stick = np.zeros(4)

    def _perceive(self, t: float, state: VehicleState):
        self._seen.append((t, state.position.copy(), state.velocity.copy(), float(state.yaw)))
        cutoff = t - self.params.delay_s
        while len(self._seen) > 1 and self._seen[1][0] <= cutoff:
            self._seen.popleft()
        _, p, v, yaw = self._seen[0]
        m = self.mission
        q = m.local(p)
        rho = math.hypot(q[0], q[1])
        th = math.atan2(q[1], q[0])
        rho_p = rho * (1.0 + self._perc[0])
        q_p = np.array([rho_p * math.cos(th), rho_p * math.sin(th), q[2] + self._perc[1]])
        return m._rot @ q_p + m._origin, v, yaw, rho_p

    def _noise(self, dt: float) -> np.ndarray:
        pp = self.params
        z = self._rng.standard_normal(6)
        b = math.exp(-dt / pp.perception_time_s)
        std = np.array([pp.weber_fraction, pp.height_error_m])
        self._perc = b * self._perc + math.sqrt(1.0 - b * b) * std * z[:2]
        a = math.exp(-2.0 * math.pi * pp.remnant_corner_hz * dt)
        self._rem = a * self._rem + math.sqrt(1.0 - a * a) * z[2:]
        return self._rem

    def _wish(self, t: float, ref, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """World velocity (3,) m/s the operator wants: pursuit plus its corrections."""
        pp, m, vp = self.params, self.mission, self.vehicle_params
        if ref.phase is not Phase.APPROACH:
            phi = max(m.phi or 0.0, 0.0)
            ahead = phi + pp.preview_s * pp.cruise_speed_mps / max(m.metres_per_rad, 0.1)
            ff = pp.cruise_speed_mps * m.orbit_tangent(ahead)
        elif ref.leg is LegKind.HOVER:
            ff = np.zeros(3)
        else:
            legs = self.approach.legs
            last = m.leg_index == len(legs) - 1
            nxt_hover = not last and legs[m.leg_index + 1].kind is LegKind.HOVER
            if ref.leg is LegKind.CLIMB:
                top = pp.climb_fraction * vp.max_vertical_speed_mps
                speed = min(top, 0.8 * ref.remaining_m + 0.05)
            else:
                end = 0.05 if (nxt_hover or not last) else pp.cruise_speed_mps
                speed = min(pp.transit_speed_mps, end + 0.7 * ref.remaining_m)
            ff = speed * ref.direction
        e = ref.target - p
        if pp.strategy is Strategy.CONTINUOUS:
            corr = pp.crossover_radps * (e + pp.lead_s * (ff - v))
        else:
            if np.linalg.norm(e) > pp.threshold_m and t - self._t_onset >= pp.refractory_s:
                gain = pp.ballistic_gain * math.exp(pp.ballistic_spread
                                                    * float(self._rng.standard_normal()))
                self._pulses.append((t, pp.ballistic_s, gain * e))
                self._t_onset = t
            corr = np.zeros(3)
            alive = []
            for t0, dur, disp in self._pulses:
                s = (t - t0) / dur
                if s < 1.0:
                    corr = corr + disp / dur * 30.0 * s * s * (1.0 - s) ** 2
                    alive.append((t0, dur, disp))
            self._pulses = alive
        n = float(np.linalg.norm(corr))
        if n > 1.2:
            corr = corr * (1.2 / n)
        return ff + corr

    def _yaw_rate(self, ref, p: np.ndarray, wish: np.ndarray, yaw: float, rho: float) -> float:
        pp = self.params
        if pp.yaw_mode == "fixed":
            return 0.0
        h = math.hypot(wish[0], wish[1])
        travel = math.atan2(wish[1], wish[0]) if h > 0.3 else None
        face_object = pp.yaw_mode == "nose_in" and (
            ref.phase is not Phase.APPROACH or ref.leg is not LegKind.TRANSIT)
        ff = 0.0
        if face_object:
            prim = self.task.primitive
            along = float(np.dot(p - prim.base_center, prim.axis))
            foot = prim.base_center + along * prim.axis
            goal = math.atan2(foot[1] - p[1], foot[0] - p[0])
            if ref.phase is not Phase.APPROACH:
                ff = (self.task.direction * pp.cruise_speed_mps / max(rho, 0.5)
                      * math.copysign(1.0, prim.axis[2]))
        elif travel is not None:
            goal = travel
        else:
            return 0.0
        return ff + pp.yaw_gain * wrap_mod(goal - yaw)

    def step(self, t: float, state: VehicleState) -> Command:
        """The command sent in the radio frame at ``t`` s, given the vehicle's true
        ``state`` (of which the operator uses what it saw ``delay_s`` ago)."""
        t, dt = self._tick(t, state)
        rem = self._noise(dt)
        p, v, yaw, rho = self._perceive(t, state)
        ref = self.mission.update(t, p)
        if ref.phase is Phase.DONE:
            self.stick = np.zeros(4)
            return Command.hover()
        pp = self.params
        wish = self._wish(t, ref, p, v)
        r = self._yaw_rate(ref, p, wish, yaw, rho)
        c, s = math.cos(yaw), math.sin(yaw)
        body = np.array([c * wish[0] + s * wish[1], -s * wish[0] + c * wish[1], wish[2], r])
        desired = np.clip(body / self._scale, -1.0, 1.0)
        hand = inverse_expo(desired, pp.stick.expo)
        b = math.exp(-dt / 2.0)
        self._ms = b * self._ms + (1.0 - b) * hand * hand
        hand = hand + (pp.remnant_ratio * np.sqrt(self._ms) + pp.remnant_floor) * rem
        self.stick = stick_from_hand(hand, pp.stick)
        cmd = self.stick * self._scale
        return Command(vx=float(cmd[0]), vy=float(cmd[1]), vz=float(cmd[2]),
                       yaw_rate=float(cmd[3]))
