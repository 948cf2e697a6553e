"""Simulated human pilots that fly round a primitive with a joystick, like the thesis's.

A :class:`SimulatedPilot` sees only what a human sees: the vehicle's position, velocity and
heading as they were ``reaction_delay_s`` ago (the video latency plus the human's reaction),
and the task (:class:`~autocomplete3d.sim.orbits.OrbitTask`). Each sample it

1. measures how far round it has come (the unwrapped angle about the primitive's axis);
2. picks the point of the intended path at that angle, with its own slowly wandering
   standoff and height errors (Ornstein-Uhlenbeck, ``standoff_error_m``/``height_error_m``),
   and the path direction ``lookahead_s`` ahead (anticipating turns);
3. wants ``cruise speed x tangent + correction_gain x position error`` (a pursuit law); an
   *intermittent* pilot (``intermittent_s > 0``) re-reads its position error only every
   ``intermittent_s`` and holds the correction in between, as people track in discrete
   ballistic moves (intermittent control): with its reaction delay the correction then
   overshoots and the path weaves round the intended orbit;
4. swings the horizontal direction of that wish by at most ``max_turn_rate_radps``;
5. turns it into stick deflections (body frame; yaw either faces the travel direction or the
   object), adds hand tremor (band-limited noise, ``tremor_std`` of full stick), and the
   joystick quantises each axis to ``quantisation_bits`` and applies its dead-zone (rescaled
   so full deflection stays 1, as ROS ``joy`` does).

A hesitant pilot (``pause_rate_hz > 0``) now and then lets go of the sticks for a while (mean
``pause_s``) to find the shape again in the first-person view: time passes, the path does not
grow.

The command is the stick times the vehicle's limits (``cmd_vel``). Everything random is drawn
from ``numpy.random.default_rng(seed)`` with a fixed number of draws per sample, so the same
seed and the same observations give the same commands.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, fields, replace
from enum import StrEnum

import numpy as np

from autocomplete3d.geometry.frames import wrap_angle
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    VehicleParams,
    VehicleState,
)

__all__ = [
    "Skill",
    "SKILLS",
    "YAW_MODES",
    "STANDOFF_BAND_M",
    "PILOT_STYLES",
    "INTERMITTENT",
    "PilotParams",
    "SimulatedPilot",
    "quantise_stick",
    "apply_deadzone",
    "joystick_from_hand",
]

_TWO_PI = 2.0 * math.pi


class Skill(StrEnum):
    """How well a pilot flies; sets the defaults of :class:`PilotParams`."""

    NOVICE = "novice"
    INTERMEDIATE = "intermediate"
    SKILLED = "skilled"
    EXPERT = "expert"


SKILLS: tuple[Skill, ...] = tuple(Skill)
YAW_MODES: tuple[str, ...] = ("face_travel", "face_object")

#: Half-width (m) of the band round the intended standoff a pilot of each skill keeps to:
#: the distance from the surface stays within ``standoff +- band`` once under way.
STANDOFF_BAND_M: dict[Skill, float] = {
    Skill.NOVICE: 1.2,
    Skill.INTERMEDIATE: 0.9,
    Skill.SKILLED: 0.6,
    Skill.EXPERT: 0.45,
}


def _parse_skill(skill) -> Skill:
    if isinstance(skill, Skill):
        return skill
    try:
        return Skill(str(skill).lower())
    except ValueError:
        names = ", ".join(s.value for s in SKILLS)
        raise ValueError(f"unknown skill {skill!r}; expected one of {names}") from None


@dataclass(frozen=True)
class PilotParams:
    """How one simulated pilot flies (SI units).

    Parameters
    ----------
    skill : :class:`Skill`.
    reaction_delay_s : how old the state the pilot acts on is, s.
    correction_gain : speed asked per metre of position error, 1/s.
    lookahead_s : how far ahead along the path (in time at cruise) it aims its direction, s.
    tremor_std : standard deviation of hand tremor, fraction of full stick.
    tremor_bandwidth_hz : corner frequency of the tremor (first-order), Hz.
    deadzone : joystick dead-zone, fraction of full stick.
    quantisation_bits : resolution of each stick axis, bits.
    max_turn_rate_radps : fastest swing of the commanded horizontal direction, rad/s.
    sample_rate_hz : how often the joystick is sampled (10-50 Hz).
    cruise_speed_mps : speed along the path the pilot aims for, m/s.
    speed_wander : standard deviation of the wandering cruise speed, fraction of cruise.
    standoff_error_m : standard deviation of the wandering standoff error, m.
    height_error_m : standard deviation of the wandering height error, m.
    wander_time_s : correlation time of the wandering errors, s.
    yaw_mode : "face_travel" (nose along the velocity) or "face_object" (nose at the axis).
    yaw_gain : yaw rate asked per rad of heading error, 1/s.
    intermittent_s : how often the position error is re-read and the correction re-aimed, s
        (0: continuously).
    pause_rate_hz : how often the pilot lets go of the sticks, 1/s (0: never).
    pause_s : mean length of such a pause, s.
    perception_error_m : standard deviation of the misjudged position error at each re-read
        of an intermittent pilot, m (depth is hard to judge in a first-person view).
    finish_margin_rad : mean angle flown past the end before the pilot is sure the shape is
        covered, rad (0: it stops exactly there). In a first-person view the start point is
        behind the pilot, so a person goes on a little to be sure; each flight draws its
        margin uniformly in 0-2x this mean.
    """

    skill: Skill
    reaction_delay_s: float
    correction_gain: float
    lookahead_s: float
    tremor_std: float
    tremor_bandwidth_hz: float
    deadzone: float
    quantisation_bits: int = 8
    max_turn_rate_radps: float = 1.0
    sample_rate_hz: float = 20.0
    cruise_speed_mps: float = 0.8
    speed_wander: float = 0.1
    standoff_error_m: float = 0.2
    height_error_m: float = 0.15
    wander_time_s: float = 6.0
    yaw_mode: str = "face_travel"
    yaw_gain: float = 1.5
    intermittent_s: float = 0.0
    pause_rate_hz: float = 0.0
    pause_s: float = 0.0
    perception_error_m: float = 0.0
    finish_margin_rad: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "skill", _parse_skill(self.skill))
        nonneg = ("reaction_delay_s", "lookahead_s", "tremor_std", "speed_wander",
                  "standoff_error_m", "height_error_m", "intermittent_s", "pause_rate_hz",
                  "pause_s", "perception_error_m",
                  "finish_margin_rad")
        pos = ("correction_gain", "tremor_bandwidth_hz", "max_turn_rate_radps",
               "cruise_speed_mps", "wander_time_s", "yaw_gain")
        for name in nonneg + pos + ("deadzone", "sample_rate_hz"):
            v = getattr(self, name)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a number, got {v!r}") from None
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
            if name in nonneg and v < 0.0:
                raise ValueError(f"{name} must be >= 0, got {v!r}")
            if name in pos and v <= 0.0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
            object.__setattr__(self, name, v)
        if not 0.0 <= self.deadzone < 0.5:
            raise ValueError(f"deadzone must be in [0, 0.5), got {self.deadzone!r}")
        if not 10.0 <= self.sample_rate_hz <= 50.0:
            raise ValueError(f"sample_rate_hz must be in [10, 50] Hz, got {self.sample_rate_hz!r}")
        if self.reaction_delay_s > 2.0:
            raise ValueError(f"reaction_delay_s must be <= 2 s, got {self.reaction_delay_s!r}")
        if self.intermittent_s > 3.0:
            raise ValueError(f"intermittent_s must be <= 3 s, got {self.intermittent_s!r}")
        if self.perception_error_m > 3.0:
            raise ValueError(
                f"perception_error_m must be <= 3 m, got {self.perception_error_m!r}")
        if self.finish_margin_rad > math.pi:
            raise ValueError(
                f"finish_margin_rad must be <= pi, got {self.finish_margin_rad!r}")
        if self.pause_rate_hz > 1.0:
            raise ValueError(f"pause_rate_hz must be <= 1 /s, got {self.pause_rate_hz!r}")
        if self.pause_rate_hz > 0.0 and self.pause_s <= 0.0:
            raise ValueError("pause_s must be > 0 when pause_rate_hz > 0")
        if self.tremor_std > 0.5:
            raise ValueError(f"tremor_std must be <= 0.5 of full stick, got {self.tremor_std!r}")
        bits = self.quantisation_bits
        if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 2 <= bits <= 16:
            raise ValueError(f"quantisation_bits must be an integer in [2, 16], got {bits!r}")
        object.__setattr__(self, "quantisation_bits", int(bits))
        if self.yaw_mode not in YAW_MODES:
            raise ValueError(f"yaw_mode must be one of {YAW_MODES}, got {self.yaw_mode!r}")

    @property
    def standoff_band_m(self) -> float:
        """Half-width of the standoff band this pilot's skill keeps to, m."""
        return STANDOFF_BAND_M[self.skill]

    @staticmethod
    def preset(skill: Skill | str) -> PilotParams:
        """The typical pilot of ``skill``."""
        return _PRESETS[_parse_skill(skill)]

    @staticmethod
    def random(rng: np.random.Generator | int, skill: Skill | str | None = None,
               style: str = "steady") -> PilotParams:
        """A pilot varied round the preset of ``skill`` (random skill if ``None``): a cohort
        member. Each parameter is scaled by a log-normal factor (about +-20 %); the sample
        rate is uniform in 10-50 Hz and the yaw mode either one.

        ``style`` ``"steady"`` corrects continuously; ``"intermittent"`` flies like the
        :data:`INTERMITTENT` preset of its skill (discrete, overshooting corrections,
        misjudged distances, pauses, a margin past the end), each of those varied too. A
        steady pilot is the same for the same ``rng`` whatever the other style would draw."""
        if style not in PILOT_STYLES:
            raise ValueError(f"style must be one of {PILOT_STYLES}, got {style!r}")
        gen = np.random.default_rng(rng)
        sk = SKILLS[int(gen.integers(len(SKILLS)))] if skill is None else _parse_skill(skill)
        base = _PRESETS[sk]
        f = np.exp(0.2 * gen.standard_normal(12))
        band = STANDOFF_BAND_M[sk]
        params = replace(
            base,
            reaction_delay_s=min(0.6, base.reaction_delay_s * f[0]),
            correction_gain=base.correction_gain * f[1],
            lookahead_s=base.lookahead_s * f[2],
            tremor_std=base.tremor_std * f[3],
            tremor_bandwidth_hz=base.tremor_bandwidth_hz * f[4],
            deadzone=min(0.15, base.deadzone * f[5]),
            max_turn_rate_radps=base.max_turn_rate_radps * f[6],
            cruise_speed_mps=base.cruise_speed_mps * f[7] ** 0.5,
            speed_wander=base.speed_wander * f[8],
            standoff_error_m=min(0.3 * band, base.standoff_error_m * f[9]),
            height_error_m=min(0.3 * band, base.height_error_m * f[10]),
            wander_time_s=base.wander_time_s * f[11],
            sample_rate_hz=float(gen.uniform(10.0, 50.0)),
            yaw_mode=YAW_MODES[int(gen.integers(2))],
        )
        if style == "steady":
            return params
        g = np.exp(0.2 * gen.standard_normal(len(_INTERMITTENT_KEYS)))
        human = INTERMITTENT[sk]
        return replace(params, **{
            k: min(_INTERMITTENT_CAPS.get(k, math.inf), human[k] * float(gi))
            for k, gi in zip(_INTERMITTENT_KEYS, g, strict=True)})

    def to_dict(self) -> dict:
        """JSON-ready dict; :meth:`from_dict` restores it."""
        d = asdict(self)
        d["skill"] = self.skill.value
        return d

    @staticmethod
    def from_dict(d: dict) -> PilotParams:
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        names = {f.name for f in fields(PilotParams)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown pilot parameter(s): {', '.join(sorted(unknown))}")
        return PilotParams(**d)


_PRESETS: dict[Skill, PilotParams] = {
    Skill.NOVICE: PilotParams(
        Skill.NOVICE, reaction_delay_s=0.4, correction_gain=0.45, lookahead_s=1.0,
        tremor_std=0.05, tremor_bandwidth_hz=1.5, deadzone=0.08, max_turn_rate_radps=0.8,
        sample_rate_hz=20.0, cruise_speed_mps=0.85, speed_wander=0.15, standoff_error_m=0.3,
        height_error_m=0.25, wander_time_s=5.0, yaw_gain=1.0,
    ),
    Skill.INTERMEDIATE: PilotParams(
        Skill.INTERMEDIATE, reaction_delay_s=0.3, correction_gain=0.6, lookahead_s=0.9,
        tremor_std=0.035, tremor_bandwidth_hz=1.5, deadzone=0.06, max_turn_rate_radps=1.0,
        sample_rate_hz=20.0, cruise_speed_mps=0.85, speed_wander=0.1, standoff_error_m=0.2,
        height_error_m=0.18, wander_time_s=6.0, yaw_gain=1.3,
    ),
    Skill.SKILLED: PilotParams(
        Skill.SKILLED, reaction_delay_s=0.22, correction_gain=0.8, lookahead_s=0.8,
        tremor_std=0.02, tremor_bandwidth_hz=2.0, deadzone=0.05, max_turn_rate_radps=1.4,
        sample_rate_hz=30.0, cruise_speed_mps=0.9, speed_wander=0.06, standoff_error_m=0.12,
        height_error_m=0.1, wander_time_s=7.0, yaw_gain=1.6,
    ),
    Skill.EXPERT: PilotParams(
        Skill.EXPERT, reaction_delay_s=0.15, correction_gain=1.0, lookahead_s=0.7,
        tremor_std=0.01, tremor_bandwidth_hz=2.0, deadzone=0.04, max_turn_rate_radps=2.0,
        sample_rate_hz=40.0, cruise_speed_mps=1.0, speed_wander=0.04, standoff_error_m=0.06,
        height_error_m=0.05, wander_time_s=8.0, yaw_gain=2.0,
    ),
}


#: Pilot styles of :meth:`PilotParams.random`.
PILOT_STYLES: tuple[str, ...] = ("steady", "intermittent")

#: What an intermittent pilot of each skill changes from its preset. People track a moving
#: target in discrete, delayed, often overshooting moves and judge distance poorly in a
#: first-person view; the values are set so that a cohort flies one revolution round
#: thesis-sized shapes in about the thesis's manual time and distance (``docs/study``).
INTERMITTENT: dict[Skill, dict[str, float]] = {
    Skill.NOVICE: dict(intermittent_s=1.0, correction_gain=1.15, perception_error_m=0.63,
                       pause_rate_hz=0.035, pause_s=2.0, cruise_speed_mps=0.8,
                       finish_margin_rad=0.72),
    Skill.INTERMEDIATE: dict(intermittent_s=0.85, correction_gain=1.15, perception_error_m=0.53,
                             pause_rate_hz=0.028, pause_s=1.6, cruise_speed_mps=0.83,
                             finish_margin_rad=0.6),
    Skill.SKILLED: dict(intermittent_s=0.65, correction_gain=1.05, perception_error_m=0.39,
                        pause_rate_hz=0.018, pause_s=1.2, cruise_speed_mps=0.9,
                        finish_margin_rad=0.42),
    Skill.EXPERT: dict(intermittent_s=0.45, correction_gain=1.05, perception_error_m=0.25,
                       pause_rate_hz=0.007, pause_s=1.0, cruise_speed_mps=0.98,
                       finish_margin_rad=0.24),
}
_INTERMITTENT_KEYS = tuple(INTERMITTENT[Skill.NOVICE])
_INTERMITTENT_CAPS = {"intermittent_s": 3.0, "perception_error_m": 3.0, "pause_rate_hz": 1.0,
                      "finish_margin_rad": math.pi}


# ----------------------------------------------------------------------- the joystick
def quantise_stick(u, bits: int = 8) -> np.ndarray:
    """Quantise stick deflections ``u`` in [-1, 1] to ``2**bits`` levels spanning [-1, 1]
    (an unsigned ADC code, so 0 itself is not a level; the dead-zone restores it)."""
    levels = (1 << int(bits)) - 1
    code = np.rint((np.clip(np.asarray(u, dtype=float), -1.0, 1.0) + 1.0) * 0.5 * levels)
    return code * (2.0 / levels) - 1.0


def apply_deadzone(u, deadzone: float) -> np.ndarray:
    """Zero deflections with ``|u| <= deadzone`` and rescale the rest so +-1 stays +-1."""
    u = np.asarray(u, dtype=float)
    a = np.abs(u)
    return np.where(a <= deadzone, 0.0, np.sign(u) * (a - deadzone) / (1.0 - deadzone))


def joystick_from_hand(u, deadzone: float, bits: int = 8) -> np.ndarray:
    """What the joystick reports for hand deflections ``u``: clip, quantise, dead-zone."""
    return apply_deadzone(quantise_stick(u, bits), deadzone)


def _joystick_scalar(u: float, deadzone: float, levels: int) -> float:
    """:func:`joystick_from_hand` of one deflection with plain floats (same results)."""
    u = min(max(u, -1.0), 1.0)
    q = round((u + 1.0) * 0.5 * levels) * (2.0 / levels) - 1.0
    a = abs(q)
    if a <= deadzone:
        return 0.0
    return math.copysign((a - deadzone) / (1.0 - deadzone), q)


# ----------------------------------------------------------------------- the pilot
class SimulatedPilot:
    """A streaming simulated pilot: one :meth:`step` per joystick sample.

    Parameters
    ----------
    params : how this pilot flies.
    task : the orbit it means to fly.
    vehicle_params : limits that scale the stick to a command (``cmd_vel``).
    seed : seed of the tremor and wander processes.
    """

    def __init__(
        self,
        params: PilotParams,
        task: OrbitTask,
        vehicle_params: VehicleParams = TUM_SIMULATOR,
        seed: int | None = 0,
    ) -> None:
        if not isinstance(params, PilotParams):
            raise ValueError(f"params must be a PilotParams, got {type(params).__name__}")
        if not isinstance(task, OrbitTask):
            raise ValueError(f"task must be an OrbitTask, got {type(task).__name__}")
        if not isinstance(vehicle_params, VehicleParams):
            raise ValueError(
                f"vehicle_params must be a VehicleParams, got {type(vehicle_params).__name__}"
            )
        self.params = params
        self.task = task
        self.vehicle_params = vehicle_params
        self.seed = seed
        self._scale = vehicle_params.command_limits()
        self._dz = params.deadzone
        self._levels = (1 << params.quantisation_bits) - 1
        pose = task.primitive.pose
        self._rot = tuple(tuple(float(x) for x in row) for row in pose.rotation)
        self._origin = tuple(float(x) for x in pose.position)
        self.reset()

    def reset(self) -> None:
        """Forget everything: back to before the first sample, engaged, same seed."""
        self._rng = np.random.default_rng(self.seed)
        self._seen: deque[tuple[float, np.ndarray, np.ndarray, float]] = deque()
        self._t_last: float | None = None
        self._phi: float | None = None
        self._theta_last = 0.0
        self._dir: float | None = None  # heading of the commanded horizontal velocity, rad
        pts = self.task.local_point(np.array([-1e-3, 1e-3]))
        self._rate = float(np.linalg.norm(pts[1] - pts[0])) / 2e-3  # m of path per rad
        self._tremor = np.zeros(4)
        self._wander = np.zeros(3)  # standoff error m, height error m, speed fraction
        self._stick = np.zeros(4)
        self._engaged = True
        self._assisted = False  # whether an autopilot has flown part of this task
        self._done = False
        # Intermittent corrections and pauses draw from their own stream, so that pilots
        # without them fly exactly as before.
        self._rng_human = np.random.default_rng(
            None if self.seed is None else [int(self.seed), 0x1A7E])
        self._correction: tuple[float, float, float] | None = None
        self._t_correction = -math.inf
        self._pause_until = -math.inf
        margin = self.params.finish_margin_rad
        self._finish_rad = self.task.total_angle_rad + (
            float(self._rng_human.uniform(0.0, 2.0 * margin)) if margin > 0.0 else 0.0)

    # ------------------------------------------------------------------ state
    @property
    def stick(self) -> np.ndarray:
        """(4,) last joystick reading in [-1, 1] (forward, left, up, yaw left), after the
        dead-zone and quantisation; zero while handed over."""
        return self._stick.copy()

    @property
    def progress_rad(self) -> float:
        """Angle travelled round the axis so far as the pilot perceives it, rad."""
        return 0.0 if self._phi is None else self._phi

    @property
    def done(self) -> bool:
        """Whether the pilot has seen the task's revolutions covered."""
        return self._done

    @property
    def engaged(self) -> bool:
        """Whether the pilot is flying (False while an autopilot has the vehicle)."""
        return self._engaged

    def hand_over(self) -> None:
        """Give the vehicle to an autopilot: the pilot keeps watching but issues no command."""
        self._engaged = False
        self._assisted = True
        self._stick = np.zeros(4)

    def take_back(self) -> None:
        """Take the vehicle back; flying resumes from wherever it is, in the direction it
        is moving."""
        self._engaged = True
        self._dir = None
        self._correction = None

    # ------------------------------------------------------------------ stepping
    def _perceive(self, t: float, state: VehicleState) -> tuple[np.ndarray, np.ndarray, float]:
        self._seen.append((t, state.position.copy(), state.velocity.copy(), float(state.yaw)))
        cutoff = t - self.params.reaction_delay_s
        while len(self._seen) > 1 and self._seen[1][0] <= cutoff:
            self._seen.popleft()
        _, p, v, yaw = self._seen[0]
        return p, v, yaw

    def _update_progress(self, p: np.ndarray) -> None:
        task = self.task
        (r00, _, _), (r10, _, _), (r20, _, _) = self._rot
        (_, r01, _), (_, r11, _), (_, r21, _) = self._rot
        dx, dy, dz = (float(p[0]) - self._origin[0], float(p[1]) - self._origin[1],
                      float(p[2]) - self._origin[2])
        # Local x and y: rotation^T (p - origin).
        theta = math.atan2(r01 * dx + r11 * dy + r21 * dz, r00 * dx + r10 * dy + r20 * dz)
        if self._phi is None:
            self._phi = wrap_angle(task.direction * (theta - task.start_angle_rad))
        else:
            self._phi += task.direction * wrap_angle(theta - self._theta_last)
        self._theta_last = theta
        # The margin is the pilot's doubt about its own flying: a revolution an autopilot
        # completed and reported is not in doubt.
        finish = task.total_angle_rad if self._assisted else self._finish_rad
        if self._phi >= finish:
            self._done = True

    def _advance_noise(self, dt: float) -> None:
        """Advance tremor and wander by ``dt`` s (always 7 normal draws)."""
        pp = self.params
        z = self._rng.standard_normal(7)
        a = math.exp(-_TWO_PI * pp.tremor_bandwidth_hz * dt)
        std = pp.tremor_std * np.array([1.0, 1.0, 0.6, 0.4])
        self._tremor = a * self._tremor + math.sqrt(1.0 - a * a) * std * z[:4]
        b = math.exp(-dt / pp.wander_time_s)
        wstd = np.array([pp.standoff_error_m, pp.height_error_m, pp.speed_wander])
        self._wander = b * self._wander + math.sqrt(1.0 - b * b) * wstd * z[4:]

    def step(self, t: float, state: VehicleState) -> Command | None:
        """The pilot's command at time ``t`` s given the vehicle's true ``state`` (of which
        it only uses what it saw ``reaction_delay_s`` ago); ``None`` while handed over, the
        hover command once done."""
        if not isinstance(state, VehicleState):
            raise ValueError(f"state must be a VehicleState, got {type(state).__name__}")
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        if self._t_last is not None and t <= self._t_last:
            raise ValueError(f"t must increase between samples: {t!r} after {self._t_last!r}")
        dt = 1.0 / self.params.sample_rate_hz if self._t_last is None else t - self._t_last
        self._t_last = t
        p, v, yaw = self._perceive(t, state)
        self._update_progress(p)
        self._advance_noise(dt)
        if not self._engaged:
            return None
        if self._done:
            self._stick = np.zeros(4)
            return Command.hover()
        pp = self.params
        if pp.pause_rate_hz > 0.0:
            if t < self._pause_until:
                self._stick = np.zeros(4)
                return Command.hover()
            if self._rng_human.uniform() < pp.pause_rate_hz * dt:
                self._pause_until = t + float(self._rng_human.exponential(pp.pause_s))
                self._stick = np.zeros(4)
                return Command.hover()
        hand = self._hand(t, p, v, yaw, dt)
        self._stick = np.array([_joystick_scalar(float(u), self._dz, self._levels)
                                for u in hand])
        c = self._stick * self._scale
        return Command(vx=float(c[0]), vy=float(c[1]), vz=float(c[2]), yaw_rate=float(c[3]))

    def _hand(self, t: float, p: np.ndarray, v: np.ndarray, yaw: float, dt: float
              ) -> np.ndarray:
        """Hand deflections (4,) before the joystick: the guidance law plus tremor."""
        pp, task = self.params, self.task
        phi = float(self._phi)
        standoff = max(0.2, task.standoff_m + float(self._wander[0]))
        dh = float(self._wander[1])
        cruise = pp.cruise_speed_mps * max(0.3, 1.0 + float(self._wander[2]))
        # Path point at the current angle and the direction a little ahead (the metres of
        # path per radian there come from the previous sample: one path evaluation a step).
        ahead = phi + cruise * pp.lookahead_s / max(self._rate, 0.1)
        d = 1e-3
        p0 = task.local_point_scalar(phi, standoff, dh)
        pa = task.local_point_scalar(ahead - d, standoff, dh)
        pb = task.local_point_scalar(ahead + d, standoff, dh)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rot
        ox, oy, oz = self._origin
        tx = r00 * p0[0] + r01 * p0[1] + r02 * p0[2] + ox
        ty = r10 * p0[0] + r11 * p0[1] + r12 * p0[2] + oy
        tz = r20 * p0[0] + r21 * p0[1] + r22 * p0[2] + oz
        cx, cy, cz = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
        chord = math.sqrt(cx * cx + cy * cy + cz * cz)
        self._rate = chord / (2.0 * d)
        k = cruise / max(chord, 1e-12)
        g = pp.correction_gain
        px, py, pz = float(p[0]), float(p[1]), float(p[2])
        ex, ey, ez = tx - px, ty - py, tz - pz
        if pp.intermittent_s > 0.0:
            if self._correction is None or t - self._t_correction >= pp.intermittent_s:
                n = self._rng_human.standard_normal(3) * pp.perception_error_m
                self._correction = (ex + float(n[0]), ey + float(n[1]), ez + 0.5 * float(n[2]))
                self._t_correction = t
            ex, ey, ez = self._correction
        wx = k * (r00 * cx + r01 * cy + r02 * cz) + g * ex
        wy = k * (r10 * cx + r11 * cy + r12 * cz) + g * ey
        wz = k * (r20 * cx + r21 * cy + r22 * cz) + g * ez
        speed = math.sqrt(wx * wx + wy * wy + wz * wz)
        if speed > 1.6 * cruise:
            f = 1.6 * cruise / speed
            wx, wy, wz = wx * f, wy * f, wz * f
        # Swing the horizontal direction no faster than the pilot can.
        h = math.hypot(wx, wy)
        if h > 1e-3:
            heading = math.atan2(wy, wx)
            if self._dir is None:
                vh = math.hypot(float(v[0]), float(v[1]))
                self._dir = math.atan2(float(v[1]), float(v[0])) if vh > 0.2 else heading
            step = pp.max_turn_rate_radps * dt
            self._dir = wrap_angle(self._dir + min(max(wrap_angle(heading - self._dir), -step), step))
            wx, wy = h * math.cos(self._dir), h * math.sin(self._dir)
        # Yaw: keep the nose along the travel or on the object's axis.
        if pp.yaw_mode == "face_travel" and h > 1e-3 and self._dir is not None:
            yaw_goal = self._dir
        else:
            ax, ay, az = r02, r12, r22
            along = (px - ox) * ax + (py - oy) * ay + (pz - oz) * az
            yaw_goal = math.atan2(oy + along * ay - py, ox + along * ax - px)
        yaw_rate = pp.yaw_gain * wrap_angle(yaw_goal - yaw)
        c, sn = math.cos(yaw), math.sin(yaw)
        body = np.array([c * wx + sn * wy, -sn * wx + c * wy, wz, yaw_rate])
        return body / self._scale + self._tremor
