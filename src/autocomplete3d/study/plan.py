"""The trial plan of a study: who flies what, in which order, with which seeds.

Like the thesis (§4.4): each participant flies ``n_trials`` trials; each trial is a new random
shape (kind, size, pose) flown twice, once by hand and once with 3D Autocomplete, the order of
the two conditions chosen at random. Here the order is *counterbalanced* rather than purely
random: within a participant the first condition alternates from trial to trial, and half of
the participants (a seeded random half) start with the manual condition, so each condition is
flown first equally often across the cohort (exactly when ``n_pilots * n_trials`` is even).

Shapes are drawn per participant from shuffled rounds of (cylinder, cone, box), so every
participant with three or more trials meets every kind. Sizes are thesis-comparable
(:data:`SHAPE_SIZES`, by pilot style: the manual flights come out near the thesis's 27-31 m);
shapes stand upright at the origin with a random yaw, as the Gazebo shapes did.

All randomness comes from ``numpy.random.SeedSequence([seed, ...])`` keyed by participant and
trial, so a trial's shape, task and flight seeds do not depend on how many participants or
trials the study has, nor on the order the trials are run in.

With an ``approach_share`` above 0, that share of the trials (each trial by its own seeded
draw) start away from the orbit, as real flights do: a :class:`TrialApproach` (take-off, hover,
straight or curved transit, or out from the object's foot;
:func:`~autocomplete3d.sim.operators.approach.random_approach`), the same for both conditions
of the trial. Which approach a trial gets does not depend on the share: a larger share only
gives more trials theirs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from autocomplete3d.geometry.fit import KNOWN_CENTRE_PRIOR_M
from autocomplete3d.sim.operators.approach import (
    APPROACH_KINDS,
    Approach,
    ApproachKind,
    random_approach,
)
from autocomplete3d.sim.orbits import OrbitTask, random_task
from autocomplete3d.sim.pilots import SKILLS, PilotParams, Skill
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Primitive, primitive_from_dict
from autocomplete3d.types import SHAPES, Shape

__all__ = [
    "CONDITIONS",
    "SHAPE_SIZES",
    "StudyConfig",
    "TrialApproach",
    "TrialSpec",
    "StudyPlan",
    "make_plan",
    "participant_trials",
    "task_to_dict",
    "task_from_dict",
    "attempt_seed",
]

#: The two conditions of every trial.
CONDITIONS: tuple[str, str] = ("manual", "assisted")

# Entropy tags keeping the seed streams apart.
_TAG_COHORT, _TAG_ORDER, _TAG_SHAPES, _TAG_TRIAL, _TAG_ATTEMPT = 11, 12, 13, 14, 15


#: Shape sizes (m) per pilot style: steady pilots fly about their orbit's length, so their
#: shapes are larger (one revolution 20-40 m); intermittent pilots weave 1.7x their orbit's
#: length, so theirs are tree-sized (14-24 m); either way the manual flights come out near
#: the thesis's 27-31 m.
SHAPE_SIZES: dict[str, dict[str, tuple[float, float]]] = {
    "steady": dict(radius_range_m=(2.0, 3.5), cone_radius_range_m=(3.0, 5.0),
                   half_size_range_m=(1.25, 2.75), standoff_range_m=(1.5, 2.5)),
    "intermittent": dict(radius_range_m=(0.4, 0.9), cone_radius_range_m=(1.3, 2.3),
                         half_size_range_m=(0.4, 0.9), standoff_range_m=(1.8, 2.5)),
}


def _range(value, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
        raise ValueError(f"{name} must satisfy 0 < low <= high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class StudyConfig:
    """Settings of a simulated study (SI units).

    Parameters
    ----------
    n_pilots, n_trials : cohort size and trials per pilot (each trial is flown both ways).
    seed : seeds everything.
    skill_mix : fraction of the cohort of each skill (novice, intermediate, skilled, expert);
        the thesis's participants were "familiar with driving flying robots, but with limited
        levels of experience".
    radius_range_m : cylinder radius, m. This and the other size ranges left ``None`` take
        the :data:`SHAPE_SIZES` of the pilot style: shapes sized so that the cohort's manual
        flights are thesis-comparable (a weaving pilot flies a longer path round a smaller
        shape).
    cone_radius_range_m : cone base radius, m (wider than a cylinder: the orbit is flown
        round the narrower middle).
    half_size_range_m : half side of a box, m.
    height_range_m : primitive height, m.
    standoff_range_m : intended distance from the surface, m.
    max_attempts : a collision restarts the trial's condition, at most this many flights.
    max_time_s : a flight is given up after this long, s.
    answer_delay_s : the simulated pilot answers a suggestion this long after it appears, s.
    completion_speed_mps : a fixed completion speed for the autopilot, m/s; ``None``: the
        assistant's default (``AssistantConfig.speed_mode``).
    vehicle : vehicle preset name (``autocomplete3d.sim.vehicle.PRESETS``).
    threshold : confidence at which the assistant's recogniser commits to a label and the
        suggestion is offered (``RecogniserConfig.threshold``). Lower than the recogniser's
        own 0.9 because the pilot judges every suggestion: a wrong one is rejected at the
        cost of a glance, and a lower threshold offers in more flights, and earlier.
    pilot_style : ``"steady"`` (default: continuous corrections, near-ideal paths, the pilots
        the recogniser handles) or ``"intermittent"`` (discrete, overshooting corrections and
        misjudged distances: paths 1.7x their orbit, as long as the thesis's savings imply,
        and much harder to recognise); see
        :meth:`~autocomplete3d.sim.pilots.PilotParams.random`.
    common_noise : both conditions of a trial fly with the same flight seed (common random
        numbers): the pilot's tremor, misjudgements and wind are the same in both, so until
        the assistant steps in the two flights are identical and any difference is the
        assistant's. ``False`` gives each condition its own seed (then collisions, say,
        differ by chance even where the assistant never stepped in).
    round_offers : the assistant's round-orbit offers (``AssistantConfig.offer_round``):
        while the recogniser cannot tell a cylinder from a cone, the better fit of the two is
        offered.
    offer_unreliable : the assistant also offers completions whose fit is flagged unreliable
        (``AssistantConfig.offer_unreliable``; an ablation, off by default).
    scene_axis : the assistant fits about the circled object's axis, which the simulated
        scene knows (``AssistantConfig.scene_axis_prior_rad``); ``False`` for a free axis.
    scene_centre_m : sigma (m) of a prior on the fitted axis line's offset from the circled
        object's axis line, which the simulated scene knows
        (``AssistantConfig.scene_centre_prior_m``; default 0.1 m); ``None``: the centre comes
        from the partial motion alone. Only with ``scene_axis``: without it the assistant
        knows nothing of the scene's geometry.
    approach_share : share (0..1) of the trials whose flights take off, hover or fly to the
        object first (:class:`TrialApproach`; both conditions the same); 0: every flight
        starts hovering on the orbit, as the thesis's did.
    """

    n_pilots: int = 14
    n_trials: int = 5
    seed: int = 0
    skill_mix: tuple[float, float, float, float] = (0.45, 0.4, 0.15, 0.0)
    radius_range_m: tuple[float, float] | None = None
    cone_radius_range_m: tuple[float, float] | None = None
    half_size_range_m: tuple[float, float] | None = None
    height_range_m: tuple[float, float] = (4.0, 8.0)
    standoff_range_m: tuple[float, float] | None = None
    max_attempts: int = 5
    max_time_s: float = 150.0
    answer_delay_s: float = 1.0
    completion_speed_mps: float | None = None
    vehicle: str = "tum_simulator"
    pilot_style: str = "steady"
    threshold: float = 0.8
    common_noise: bool = True
    round_offers: bool = True
    offer_unreliable: bool = False
    scene_axis: bool = True
    scene_centre_m: float | None = KNOWN_CENTRE_PRIOR_M
    approach_share: float = 0.0

    def __post_init__(self) -> None:
        for name in ("n_pilots", "n_trials", "max_attempts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        mix = tuple(float(v) for v in self.skill_mix)
        if len(mix) != len(SKILLS) or any(not (math.isfinite(v) and v >= 0.0) for v in mix) \
                or sum(mix) <= 0.0:
            raise ValueError(f"skill_mix must be {len(SKILLS)} non-negative fractions with a "
                             f"positive sum, got {self.skill_mix!r}")
        object.__setattr__(self, "skill_mix", tuple(v / sum(mix) for v in mix))
        from autocomplete3d.sim.pilots import PILOT_STYLES

        if self.pilot_style not in PILOT_STYLES:
            raise ValueError(f"pilot_style must be one of {PILOT_STYLES}, got "
                             f"{self.pilot_style!r}")
        for name, default in SHAPE_SIZES[self.pilot_style].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)
        for name in ("radius_range_m", "cone_radius_range_m", "half_size_range_m",
                     "height_range_m", "standoff_range_m"):
            object.__setattr__(self, name, _range(getattr(self, name), name))
        for name in ("max_time_s", "answer_delay_s"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0) or (name == "max_time_s" and v == 0.0):
                raise ValueError(f"{name} must be a finite positive time, got {v!r}")
            object.__setattr__(self, name, v)
        if self.completion_speed_mps is not None:
            v = float(self.completion_speed_mps)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"completion_speed_mps must be > 0 or None, got {v!r}")
            object.__setattr__(self, "completion_speed_mps", v)
        v = float(self.threshold)
        if not (math.isfinite(v) and 1.0 / 3.0 < v <= 1.0):
            raise ValueError(f"threshold must be in (1/3, 1], got {self.threshold!r}")
        object.__setattr__(self, "threshold", v)
        for name in ("common_noise", "round_offers", "offer_unreliable", "scene_axis"):
            value = getattr(self, name)
            if not isinstance(value, bool | np.bool_):
                raise ValueError(f"{name} must be True or False, got {value!r}")
            object.__setattr__(self, name, bool(value))
        if self.scene_centre_m is not None:
            v = self.scene_centre_m
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                    or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"scene_centre_m must be a positive length in m or None, "
                                 f"got {v!r}")
            object.__setattr__(self, "scene_centre_m", float(v))
        v = self.approach_share
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                or not (math.isfinite(v) and 0.0 <= v <= 1.0):
            raise ValueError(f"approach_share must be a share in [0, 1], got {v!r}")
        object.__setattr__(self, "approach_share", float(v))
        from autocomplete3d.sim.vehicle import PRESETS

        if self.vehicle not in PRESETS:
            raise ValueError(f"vehicle must be one of {sorted(PRESETS)}, got {self.vehicle!r}")

    def to_dict(self) -> dict:
        """JSON-ready dict of the settings (``approach_share`` only when above 0)."""
        out = {
            "n_pilots": self.n_pilots, "n_trials": self.n_trials, "seed": self.seed,
            "skill_mix": dict(zip([s.value for s in SKILLS], self.skill_mix, strict=True)),
            "radius_range_m": list(self.radius_range_m),
            "cone_radius_range_m": list(self.cone_radius_range_m),
            "half_size_range_m": list(self.half_size_range_m),
            "height_range_m": list(self.height_range_m),
            "standoff_range_m": list(self.standoff_range_m),
            "max_attempts": self.max_attempts, "max_time_s": self.max_time_s,
            "answer_delay_s": self.answer_delay_s,
            "completion_speed_mps": self.completion_speed_mps, "vehicle": self.vehicle,
            "pilot_style": self.pilot_style, "threshold": self.threshold,
            "common_noise": self.common_noise, "round_offers": self.round_offers,
            "offer_unreliable": self.offer_unreliable, "scene_axis": self.scene_axis,
            "scene_centre_m": self.scene_centre_m,
        }
        if self.approach_share > 0.0:
            out["approach_share"] = self.approach_share
        return out


@dataclass(frozen=True)
class TrialApproach:
    """How both flights of a trial get to the orbit: the approach of ``kind``
    :func:`~autocomplete3d.sim.operators.approach.random_approach` draws with ``seed``."""

    kind: ApproachKind
    seed: int

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", ApproachKind(self.kind))
        except ValueError:
            raise ValueError(f"approach kind must be one of "
                             f"{[k.value for k in ApproachKind]}, got {self.kind!r}") from None
        if self.kind is ApproachKind.NONE:
            raise ValueError("a trial without an approach has approach None, not kind none")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) \
                or self.seed < 0:
            raise ValueError(f"approach seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))

    def approach(self, task: OrbitTask, vehicle_radius_m: float) -> Approach:
        """The approach to ``task`` for a vehicle of radius ``vehicle_radius_m`` m."""
        return random_approach(self.seed, task, self.kind, vehicle_radius_m=vehicle_radius_m)

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "seed": self.seed}

    @staticmethod
    def from_dict(d: dict) -> TrialApproach:
        try:
            return TrialApproach(ApproachKind(d["kind"]), int(d["seed"]))
        except KeyError as exc:
            raise ValueError(f"approach dict lacks {exc.args[0]!r}") from None


@dataclass(frozen=True)
class TrialSpec:
    """One trial: a shape flown by one participant in both conditions.

    Parameters
    ----------
    pilot_index : 0-based participant number.  pilot_id : e.g. ``"S01"`` (simulated).
    trial : 1-based trial number within the participant.
    task : the orbit to fly (its primitive is the trial's shape, kind, size and pose).
    order : the two conditions in the order they are flown.
    seeds : flight seed of each condition (attempt 0; restarts use :func:`attempt_seed`).
    approach : how both flights get to the orbit, or ``None``: they start on it.
    """

    pilot_index: int
    pilot_id: str
    trial: int
    task: OrbitTask
    order: tuple[str, str]
    seeds: dict[str, int] = field(default_factory=dict)
    approach: TrialApproach | None = None

    def __post_init__(self) -> None:
        if tuple(sorted(self.order)) != tuple(sorted(CONDITIONS)):
            raise ValueError(f"order must be a permutation of {CONDITIONS}, got {self.order!r}")
        object.__setattr__(self, "order", tuple(self.order))
        if self.trial < 1 or self.pilot_index < 0:
            raise ValueError(f"trial must be >= 1 and pilot_index >= 0, got {self.trial}, "
                             f"{self.pilot_index}")
        if self.seeds and set(self.seeds) != set(CONDITIONS):
            raise ValueError(f"seeds must have one entry per condition {CONDITIONS}")
        if self.approach is not None and not isinstance(self.approach, TrialApproach):
            raise ValueError(f"approach must be a TrialApproach or None, got "
                             f"{type(self.approach).__name__}")

    @property
    def key(self) -> str:
        """``"<pilot_id>-t<trial>"``, unique within a study."""
        return f"{self.pilot_id}-t{self.trial}"

    @property
    def shape(self) -> Shape:
        """The kind of the trial's primitive."""
        return self.task.shape

    def to_dict(self) -> dict:
        """JSON-ready dict (``approach`` only when there is one); :meth:`from_dict` restores
        it."""
        out = {"pilot_index": self.pilot_index, "pilot_id": self.pilot_id,
               "trial": self.trial, "shape": self.shape.value, "order": list(self.order),
               "seeds": dict(self.seeds), "task": task_to_dict(self.task)}
        if self.approach is not None:
            out["approach"] = self.approach.to_dict()
        return out

    @staticmethod
    def from_dict(d: dict) -> TrialSpec:
        """Inverse of :meth:`to_dict`."""
        try:
            ap = d.get("approach")
            return TrialSpec(int(d["pilot_index"]), str(d["pilot_id"]), int(d["trial"]),
                             task_from_dict(d["task"]), tuple(d["order"]),
                             {str(k): int(v) for k, v in d.get("seeds", {}).items()},
                             None if ap is None else TrialApproach.from_dict(ap))
        except KeyError as exc:
            raise ValueError(f"trial dict lacks {exc.args[0]!r}") from None


@dataclass(frozen=True)
class StudyPlan:
    """The whole simulated study: its settings, the cohort and every trial."""

    config: StudyConfig
    pilots: tuple[PilotParams, ...]
    trials: tuple[TrialSpec, ...]

    def __post_init__(self) -> None:
        if len(self.pilots) != self.config.n_pilots:
            raise ValueError(f"{len(self.pilots)} pilots for n_pilots={self.config.n_pilots}")
        if len(self.trials) != self.config.n_pilots * self.config.n_trials:
            raise ValueError("the plan must hold n_pilots * n_trials trials")

    def pilot(self, spec: TrialSpec) -> PilotParams:
        """The simulated pilot of ``spec``."""
        return self.pilots[spec.pilot_index]

    def to_dict(self) -> dict:
        """JSON-ready dict of the plan (settings, pilots, trials)."""
        return {"config": self.config.to_dict(),
                "pilots": [dict(id=_pilot_id(i), **p.to_dict())
                           for i, p in enumerate(self.pilots)],
                "trials": [t.to_dict() for t in self.trials]}


def _pilot_id(index: int) -> str:
    return f"S{index + 1:02d}"


def attempt_seed(seed: int, attempt: int) -> int:
    """Flight seed of restart ``attempt`` (0 = the first flight, which uses ``seed`` itself)."""
    if attempt == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), _TAG_ATTEMPT, int(attempt)])
               .generate_state(1)[0])


def _skills(config: StudyConfig) -> list[Skill]:
    """Skills of the cohort: quotas of ``skill_mix`` by largest remainder, seeded shuffle."""
    n = config.n_pilots
    share = np.asarray(config.skill_mix) * n
    counts = np.floor(share).astype(int)
    for i in np.argsort(-(share - counts), kind="stable")[: n - counts.sum()]:
        counts[i] += 1
    skills = [s for s, c in zip(SKILLS, counts, strict=True) for _ in range(c)]
    np.random.default_rng([config.seed, _TAG_COHORT]).shuffle(skills)
    return skills


def _primitive(rng: np.random.Generator, shape: Shape, config: StudyConfig) -> Primitive:
    """An upright primitive of ``shape`` at the origin, random size and yaw."""
    height = float(rng.uniform(*config.height_range_m))
    pose = Pose.random(rng, [0.0, 0.0, 0.0], 0.0)
    if shape is Shape.BOX:
        a, b = (2.0 * float(v) for v in rng.uniform(*config.half_size_range_m, size=2))
        return Box(a, b, height, pose)
    if shape is Shape.CYLINDER:
        return Cylinder(float(rng.uniform(*config.radius_range_m)), height, pose)
    return Cone(float(rng.uniform(*config.cone_radius_range_m)), height, pose)


def participant_trials(
    config: StudyConfig, pilot_index: int, pilot_id: str | None = None,
    manual_first: bool | None = None,
) -> tuple[TrialSpec, ...]:
    """The trials of participant ``pilot_index`` (0-based) of a study with ``config``.

    ``manual_first`` overrides whether the first trial starts with the manual condition
    (default: the cohort's counterbalancing, :func:`make_plan`). The same (seed, index)
    always gives the same trials, so a human study and its simulated twin share the plan.
    """
    if pilot_index < 0:
        raise ValueError(f"pilot_index must be >= 0, got {pilot_index!r}")
    pid = _pilot_id(pilot_index) if pilot_id is None else str(pilot_id)
    if manual_first is None:
        manual_first = _manual_first(config.seed, pilot_index)
    srng = np.random.default_rng([config.seed, _TAG_SHAPES, pilot_index])
    rounds = -(-config.n_trials // len(SHAPES))
    shapes = [s for _ in range(rounds) for s in srng.permutation(len(SHAPES))]
    specs = []
    for k in range(config.n_trials):
        ss = np.random.SeedSequence([config.seed, _TAG_TRIAL, pilot_index, k])
        shape_ss, manual_ss, assisted_ss, approach_ss = ss.spawn(4)  # the first 3 as spawn(3)
        rng = np.random.default_rng(shape_ss)
        prim = _primitive(rng, SHAPES[int(shapes[k])], config)
        task = random_task(rng, prim, revolutions=1.0, standoff_range_m=config.standoff_range_m)
        first_manual = manual_first == (k % 2 == 0)
        order = CONDITIONS if first_manual else CONDITIONS[::-1]
        seeds = {"manual": int(manual_ss.generate_state(1)[0]),
                 "assisted": int(assisted_ss.generate_state(1)[0])}
        if config.common_noise:
            seeds["assisted"] = seeds["manual"]
        approach = _trial_approach(np.random.default_rng(approach_ss), task, config)
        specs.append(TrialSpec(pilot_index, pid, k + 1, task, order, seeds, approach))
    return tuple(specs)


def _trial_approach(rng: np.random.Generator, task: OrbitTask, config: StudyConfig
                    ) -> TrialApproach | None:
    """A trial's approach, or ``None`` (the share's draw). The kind is the first of a seeded
    order of :data:`~autocomplete3d.sim.operators.approach.APPROACH_KINDS` that has a clear
    path to this task (a take-off below the start of an orbit over a cone's base has none);
    every draw is made whatever the share, so the share only decides which trials fly theirs."""
    on = float(rng.uniform()) < config.approach_share
    order = [APPROACH_KINDS[int(i)] for i in rng.permutation(len(APPROACH_KINDS))]
    seed = int(rng.integers(2**31))
    if not on:
        return None
    from autocomplete3d.sim.vehicle import PRESETS

    radius = PRESETS[config.vehicle].radius_m
    for kind in order:
        choice = TrialApproach(kind, seed)
        try:
            choice.approach(task, radius)
        except ValueError:
            continue
        return choice
    raise ValueError(f"no approach of any kind keeps clear of the trial's "
                     f"{task.shape.value}")


def _manual_first(seed: int, pilot_index: int) -> bool:
    """Counterbalancing: pilots are paired (0-1, 2-3, ...); a seeded coin decides which of
    each pair starts manual, so half the cohort (rounded) starts with each condition."""
    pair, member = divmod(int(pilot_index), 2)
    coin = int(np.random.default_rng([seed, _TAG_ORDER, pair]).integers(2))
    return member == coin


def make_plan(config: StudyConfig) -> StudyPlan:
    """The cohort (skills from ``skill_mix``, each pilot varied round its skill's preset)
    and every participant's trials (see the module docstring)."""
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {type(config).__name__}")
    pilots = []
    for i, skill in enumerate(_skills(config)):
        pilots.append(PilotParams.random(
            np.random.default_rng([config.seed, _TAG_COHORT, i]), skill,
            style=config.pilot_style))
    trials = [spec for i in range(config.n_pilots) for spec in participant_trials(config, i)]
    return StudyPlan(config, tuple(pilots), tuple(trials))


def task_to_dict(task: OrbitTask) -> dict:
    """JSON-ready dict of an orbit task (the dataset's truth keys)."""
    return {"primitive": task.primitive.to_dict(), "direction": task.direction,
            "vertical": task.vertical, "standoff_m": task.standoff_m,
            "start_angle_rad": task.start_angle_rad, "start_height_m": task.start_height_m,
            "climb_per_rev_m": task.climb_per_rev_m, "revolutions": task.revolutions}


def task_from_dict(d: dict) -> OrbitTask:
    """Inverse of :func:`task_to_dict`."""
    try:
        return OrbitTask(primitive_from_dict(d["primitive"]), int(d["direction"]),
                         int(d["vertical"]), float(d["standoff_m"]),
                         float(d["start_angle_rad"]), float(d["start_height_m"]),
                         float(d["climb_per_rev_m"]), float(d.get("revolutions", 1.0)))
    except KeyError as exc:
        raise ValueError(f"task dict lacks {exc.args[0]!r}") from None

