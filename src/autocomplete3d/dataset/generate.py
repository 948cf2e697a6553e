"""Generate a dataset of simulated manual orbits with their full truth.

A cohort of simulated pilots (skills in turn, each varied round its preset) flies random
tasks: a random primitive of the class the balance asks for (random size; upright, or tilted
up to ``max_tilt_rad`` for ``tilted_fraction`` of them; random heading), a random orbit round
it (either way round, climbing, level or descending, random standoff, 1-1.25 revolutions)
at a random joystick rate in 10-50 Hz. Every motion's randomness comes from
``SeedSequence([seed, index, attempt])``, so the output does not depend on ``workers``;
a flight that collides or does not finish is drawn again with the next attempt and counted
in the manifest.

``family`` picks who flies (:data:`FAMILIES`): the project's own pilots (the default), the
human-like or autopilot-like operators of :mod:`autocomplete3d.sim.operators`, or a mix of
all three in turn; ``approach_share`` is the share of flights that fly an approach first
(take-off, hover, transit, out from the object's foot), whose truth holds the sample where
the orbit begins. The project's pilots without approaches are flown exactly as before.
"""

from __future__ import annotations

import math
import shlex
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from autocomplete3d.dataset.io import MotionWriter, compact_dataset, init_dataset
from autocomplete3d.sim.operators import (
    APPROACH_KINDS,
    AutopilotParams,
    AutopilotStyle,
    HumanParams,
    LogParams,
    OperatorFlight,
    Strategy,
    fly_operator,
    no_approach,
    operator_to_dict,
    random_approach,
)
from autocomplete3d.sim.orbits import OrbitTask, random_task
from autocomplete3d.sim.pilots import PILOT_STYLES, SKILLS, PilotParams
from autocomplete3d.sim.runner import Flight, fly
from autocomplete3d.sim.vehicle import PRESETS, TUM_SIMULATOR, VehicleParams
from autocomplete3d.sim.world import random_primitive
from autocomplete3d.types import SHAPES, Shape

__all__ = [
    "THESIS_COUNTS",
    "GenerationConfig",
    "class_counts",
    "make_cohort",
    "simulate_motion",
    "flight_truth",
    "operator_flight_truth",
    "orbit_span",
    "motion_family",
    "generate_dataset",
]

#: Class counts of the thesis's dataset (section 3.1.2.1): 295 cylinder, 217 cone, 279 box.
THESIS_COUNTS: dict[Shape, int] = {Shape.CYLINDER: 295, Shape.CONE: 217, Shape.BOX: 279}
BALANCES = ("balanced", "thesis")
#: Who flies a generated dataset: one family of :class:`~autocomplete3d.sim.operators.Family`,
#: or ``"mix"``, the three in turn.
FAMILIES = ("project", "human", "autopilot", "mix")
#: Time allowed for an approach on top of ``max_time_s``, s.
APPROACH_TIME_S = 90.0
MAX_ATTEMPTS = 25


def class_counts(n: int, balance: str = "balanced") -> dict[Shape, int]:
    """How many motions of each class ``n`` motions hold: equal (``"balanced"``, remainder
    to the first classes) or in the thesis's proportions (``"thesis"``, largest remainder)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if balance not in BALANCES:
        raise ValueError(f"balance must be one of {BALANCES}, got {balance!r}")
    weights = np.array([1.0, 1.0, 1.0]) if balance == "balanced" else np.array(
        [THESIS_COUNTS[s] for s in SHAPES], dtype=float
    )
    exact = n * weights / weights.sum()
    counts = np.floor(exact).astype(int)
    short = n - int(counts.sum())
    order = np.argsort(-(exact - counts), kind="stable")
    counts[order[:short]] += 1
    return {s: int(c) for s, c in zip(SHAPES, counts, strict=True)}


def _check_styles(styles, name: str) -> tuple[str, ...]:
    """``styles`` as a tuple, if it is a non-empty selection of ``PILOT_STYLES``."""
    out = tuple(styles)
    if not out or any(st not in PILOT_STYLES for st in out):
        raise ValueError(f"{name} must be a non-empty selection of {PILOT_STYLES}, got {styles!r}")
    return out


@dataclass(frozen=True)
class GenerationConfig:
    """Everything that fixes a generated dataset besides ``n`` and ``seed``.

    Parameters
    ----------
    balance : "balanced" or "thesis".
    vehicle : vehicle preset name.
    max_tilt_rad : largest tilt of a tilted primitive, rad.
    tilted_fraction : fraction of primitives that are tilted.
    revolutions : (low, high) range of revolutions a motion covers.
    sim_rate_hz : vehicle integration rate, Hz.
    max_time_s : longest flight, s.
    pilot_styles : styles of the cohort's pilots (``autocomplete3d.sim.pilots.PILOT_STYLES``),
        given in turn to each block of one pilot per skill.
    family : who flies, one of :data:`FAMILIES`.
    approach_share : share of flights with an approach before the orbit, 0-1.
    """

    balance: str = "balanced"
    vehicle: str = TUM_SIMULATOR.name
    max_tilt_rad: float = math.radians(20.0)
    tilted_fraction: float = 0.5
    revolutions: tuple[float, float] = (1.0, 1.25)
    sim_rate_hz: float = 50.0
    max_time_s: float = 180.0
    pilot_styles: tuple[str, ...] = PILOT_STYLES
    family: str = "project"
    approach_share: float = 0.0

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"family must be one of {FAMILIES}, got {self.family!r}")
        share = float(self.approach_share)
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"approach_share must be in [0, 1], got {self.approach_share!r}")
        object.__setattr__(self, "approach_share", share)
        object.__setattr__(self, "pilot_styles", _check_styles(self.pilot_styles, "pilot_styles"))
        if self.balance not in BALANCES:
            raise ValueError(f"balance must be one of {BALANCES}, got {self.balance!r}")
        if self.vehicle not in PRESETS:
            raise ValueError(f"vehicle must be one of {sorted(PRESETS)}, got {self.vehicle!r}")
        if not 0.0 <= self.max_tilt_rad <= math.radians(45.0):
            raise ValueError(f"max_tilt_rad must be in [0, pi/4], got {self.max_tilt_rad!r}")
        if not 0.0 <= self.tilted_fraction <= 1.0:
            raise ValueError(f"tilted_fraction must be in [0, 1], got {self.tilted_fraction!r}")
        lo, hi = self.revolutions
        if not 0.0 < lo <= hi <= 5.0:
            raise ValueError(f"revolutions must satisfy 0 < low <= high <= 5, "
                             f"got {self.revolutions!r}")
        if not self.sim_rate_hz >= 50.0:
            raise ValueError(f"sim_rate_hz must be >= 50 Hz, got {self.sim_rate_hz!r}")

    @property
    def vehicle_params(self) -> VehicleParams:
        return PRESETS[self.vehicle]

    @property
    def as_before(self) -> bool:
        """Whether the project's pilots fly without approaches (the original recipe)."""
        return self.family == "project" and self.approach_share == 0.0

    def manifest_dict(self) -> dict:
        """The config as the manifest records it (the original recipe's fields only, unless
        another family or approaches are asked for)."""
        d = {**self.__dict__, "revolutions": list(self.revolutions),
             "pilot_styles": list(self.pilot_styles)}
        if self.as_before:
            del d["family"], d["approach_share"]
        return d


def make_cohort(n_pilots: int, seed: int, styles: tuple[str, ...] = PILOT_STYLES
                ) -> tuple[PilotParams, ...]:
    """``n_pilots`` pilots, skills in turn (novice, intermediate, skilled, expert, ...), each
    varied round its preset by :meth:`PilotParams.random`; each block of one pilot per skill
    takes the next of ``styles`` in turn."""
    if isinstance(n_pilots, bool) or not isinstance(n_pilots, (int, np.integer)) or n_pilots < 1:
        raise ValueError(f"n_pilots must be a positive integer, got {n_pilots!r}")
    styles = _check_styles(styles, "styles")
    seqs = np.random.SeedSequence([int(seed), 1_000_003]).spawn(int(n_pilots))
    return tuple(
        PilotParams.random(np.random.default_rng(s), SKILLS[j % len(SKILLS)],
                           style=styles[(j // len(SKILLS)) % len(styles)])
        for j, s in enumerate(seqs)
    )


def make_operator_cohort(family: str, n_pilots: int, seed: int,
                         styles: tuple[str, ...] = PILOT_STYLES) -> tuple:
    """``n_pilots`` operators of ``family`` (one of :data:`FAMILIES`): the project's cohort
    (:func:`make_cohort`), human operators (continuous and intermittent in turn), autopilots
    (PX4-like and ArduPilot-like in turn), or for ``"mix"`` the three families in turn."""
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {FAMILIES}, got {family!r}")
    if family == "project":
        return make_cohort(n_pilots, seed, styles)
    if isinstance(n_pilots, bool) or not isinstance(n_pilots, (int, np.integer)) or n_pilots < 1:
        raise ValueError(f"n_pilots must be a positive integer, got {n_pilots!r}")
    fams = ("project", "human", "autopilot") if family == "mix" else (family,)
    project = iter(make_cohort(max(1, -(-int(n_pilots) // len(fams))), seed, styles))
    seqs = np.random.SeedSequence([int(seed), 2_000_003]).spawn(int(n_pilots))
    out = []
    for j, sq in enumerate(seqs):
        fam = fams[j % len(fams)]
        turn = (j // len(fams)) % 2
        gen = np.random.default_rng(sq)
        if fam == "project":
            out.append(next(project))
        elif fam == "human":
            out.append(HumanParams.random(gen, (Strategy.CONTINUOUS, Strategy.INTERMITTENT)[turn]))
        else:
            out.append(AutopilotParams.random(
                gen, (AutopilotStyle.PX4_ORBIT, AutopilotStyle.ARDUPILOT_CIRCLE)[turn]))
    return tuple(out)


_ID_PREFIX = {PilotParams: "sim", HumanParams: "human", AutopilotParams: "ap"}


def _pilot_id(seed: int, j: int, member=None) -> str:
    prefix = "sim" if member is None else _ID_PREFIX[type(member)]
    return f"{prefix}-s{seed}-p{j:03d}"


def _draw(index: int, seed: int, attempt: int, shape: Shape, cohort, cfg: GenerationConfig):
    """The random ingredients of motion ``index`` at ``attempt``."""
    rng = np.random.default_rng([int(seed), int(index), int(attempt)])
    tilt = cfg.max_tilt_rad if rng.uniform() < cfg.tilted_fraction else 0.0
    prim = random_primitive(rng, shape, np.zeros(3), max_tilt_rad=tilt)
    revs = float(rng.uniform(*cfg.revolutions))
    task = random_task(rng, prim, revolutions=revs)
    j = int(rng.integers(len(cohort)))
    pilot = replace(cohort[j], sample_rate_hz=float(rng.uniform(10.0, 50.0)))
    flight_seed = int(rng.integers(2**31))
    return task, j, pilot, flight_seed


def _draw_operator(index: int, seed: int, attempt: int, shape: Shape, cohort,
                   cfg: GenerationConfig):
    """The ingredients of motion ``index`` at ``attempt`` flown by any family with perhaps an
    approach: the task and operator as :func:`_draw` (a project pilot at a random joystick
    rate), then from a stream of their own the approach and the logger."""
    rng = np.random.default_rng([int(seed), int(index), int(attempt)])
    tilt = cfg.max_tilt_rad if rng.uniform() < cfg.tilted_fraction else 0.0
    prim = random_primitive(rng, shape, np.zeros(3), max_tilt_rad=tilt)
    revs = float(rng.uniform(*cfg.revolutions))
    task = random_task(rng, prim, revolutions=revs)
    j = int(rng.integers(len(cohort)))
    params = cohort[j]
    rate = float(rng.uniform(10.0, 50.0))
    if isinstance(params, PilotParams):
        params = replace(params, sample_rate_hz=rate)
    flight_seed = int(rng.integers(2**31))
    arng = np.random.default_rng([int(seed), int(index), int(attempt), 0xA9])
    if arng.uniform() < cfg.approach_share:
        kind = APPROACH_KINDS[int(arng.integers(len(APPROACH_KINDS)))]
        approach = random_approach(arng, task, kind,
                                   vehicle_radius_m=cfg.vehicle_params.radius_m)
    else:
        approach = no_approach(task)
    log = None if isinstance(params, PilotParams) else LogParams.random(arng)
    return task, j, params, flight_seed, approach, log


def _sim_rate(cfg: GenerationConfig, params) -> float:
    """The vehicle's integration rate for ``params``: the config's, or the operator's control
    rate if that is faster."""
    rate = params.sample_rate_hz if isinstance(params, PilotParams) else params.control_rate_hz
    return max(cfg.sim_rate_hz, float(rate))


def _first_success(index: int, draw, fly_drawn):
    """``(flight, cohort index, redrawn counts)`` of the first attempt that neither collided
    nor stopped short: ``draw(attempt)`` the ingredients (``ValueError`` when they cannot be
    placed), ``fly_drawn(drawn)`` the flight and its pilot's cohort index."""
    redrawn = {"collided": 0, "incomplete": 0, "unplaceable": 0}
    for attempt in range(MAX_ATTEMPTS):
        try:
            drawn = draw(attempt)
        except ValueError:  # no orbit or approach clears the ground and the object
            redrawn["unplaceable"] += 1
            continue
        flight, j = fly_drawn(drawn)
        if flight.collided:
            redrawn["collided"] += 1
        elif not flight.completed:
            redrawn["incomplete"] += 1
        else:
            return flight, j, redrawn
    raise RuntimeError(f"motion {index}: no flight succeeded in {MAX_ATTEMPTS} attempts")


def _simulate_operator_motion(index: int, seed: int, shape: Shape, cohort,
                              cfg: GenerationConfig):
    def fly_drawn(drawn):
        task, j, params, flight_seed, approach, log = drawn
        return fly_operator(
            task, params, approach, log=log, vehicle_params=cfg.vehicle_params,
            seed=flight_seed, max_time_s=cfg.max_time_s + (APPROACH_TIME_S if approach.legs
                                                           else 0.0),
            sim_rate_hz=_sim_rate(cfg, params)), j

    return _first_success(
        index, lambda attempt: _draw_operator(index, seed, attempt, shape, cohort, cfg),
        fly_drawn)


def simulate_motion(
    index: int, seed: int, shape: Shape, cohort: tuple,
    cfg: GenerationConfig = GenerationConfig(),  # noqa: B008 (frozen, so safe)
) -> tuple[Flight | OperatorFlight, int, dict[str, int]]:
    """Fly motion ``index`` of a dataset: the flight, its pilot's cohort index, and how many
    attempts were redrawn because they collided, did not finish or could not be placed."""
    if not cfg.as_before:
        return _simulate_operator_motion(index, seed, shape, cohort, cfg)

    def fly_drawn(drawn):
        task, j, pilot, flight_seed = drawn
        return fly(task, pilot, vehicle_params=cfg.vehicle_params, seed=flight_seed,
                   max_time_s=cfg.max_time_s, sim_rate_hz=cfg.sim_rate_hz), j

    return _first_success(
        index, lambda attempt: _draw(index, seed, attempt, shape, cohort, cfg), fly_drawn)


def task_truth(task: OrbitTask) -> dict:
    """JSON-ready truth of an orbit task (see SCHEMA.md)."""
    prim = task.primitive.to_dict()
    return {
        "primitive": prim,
        "pose": prim["pose"],
        "dimensions": {k: v for k, v in prim.items() if k not in ("kind", "pose")},
        "direction": task.direction,
        "vertical": task.vertical,
        "climb_per_rev_m": task.climb_per_rev_m,
        "standoff_m": task.standoff_m,
        "start_angle_rad": task.start_angle_rad,
        "start_height_m": task.start_height_m,
        "revolutions": task.revolutions,
    }


def _flown_truth(flight: Flight | OperatorFlight, sim_rate_hz: float, max_time_s: float
                 ) -> dict:
    """The part of a flight's truth every family has: vehicle, seed, rates and outcome."""
    return {
        "vehicle": flight.vehicle,
        "seed": flight.seed,
        "sim_rate_hz": float(sim_rate_hz),
        "max_time_s": float(max_time_s),
        "collided": flight.collided,
        "completed": flight.completed,
        "duration_s": flight.duration_s,
        "path_length_m": flight.path_length_m,
    }


def flight_truth(flight: Flight, sim_rate_hz: float, max_time_s: float = 180.0) -> dict:
    """JSON-ready truth of a simulated flight: task, pilot, vehicle, seed and outcome."""
    return {
        **task_truth(flight.task),
        "pilot": flight.pilot.to_dict(),
        "skill": flight.pilot.skill.value,
        **_flown_truth(flight, sim_rate_hz, max_time_s),
    }


def operator_flight_truth(flight: OperatorFlight, sim_rate_hz: float, max_time_s: float
                          ) -> dict:
    """JSON-ready truth of a flight of any family (see SCHEMA.md): the task, the family and
    operator, the approach, the samples where the orbit begins and ends, the logger."""
    params = flight.operator
    truth = {**task_truth(flight.task), "family": flight.family.value,
             "operator": operator_to_dict(params)}
    if isinstance(params, PilotParams):
        truth.update(pilot=params.to_dict(), skill=params.skill.value)
    truth.update({
        **_flown_truth(flight, sim_rate_hz, max_time_s),
        "approach": flight.approach.to_dict(),
        "orbit_start_index": int(flight.orbit_start_index),
        "orbit_end_index": int(flight.orbit_end_index),
        "log": None if flight.log is None else flight.log.to_dict(),
    })
    return truth


def orbit_span(motion) -> tuple[int, int]:
    """``(start, end)``: the samples of a dataset motion where its orbit begins and ends (the
    whole motion when its truth does not say, as for motions without an approach)."""
    truth = motion.truth if isinstance(motion.truth, dict) else {}
    n = len(motion)
    return int(truth.get("orbit_start_index", 0)), int(truth.get("orbit_end_index", n - 1))


def motion_family(motion) -> str:
    """The family that flew a dataset motion (``"project"`` when its truth does not say)."""
    truth = motion.truth if isinstance(motion.truth, dict) else {}
    return str(truth.get("family", "project"))


def _job(args):
    return simulate_motion(*args)


def generate_dataset(
    n: int,
    seed: int = 0,
    out: str | Path = "dataset",
    balance: str = "balanced",
    workers: int = 1,
    pilots: int | tuple[PilotParams, ...] | None = None,
    *,
    config: GenerationConfig | None = None,
    progress: bool = True,
) -> Path:
    """Generate ``n`` simulated motions into the new directory ``out``; return its path.

    Parameters
    ----------
    n : number of motions.
    seed : seeds everything; the same seed gives the same dataset for any ``workers``.
    out : output directory; must not exist or be empty.
    balance : "balanced" (equal classes) or "thesis" (295 : 217 : 279).
    workers : processes flying in parallel.
    pilots : cohort size (default about one pilot per 10 motions, at least 6), or the
        pilots themselves.
    config : the rest of the recipe (overrides ``balance`` if given).
    progress : show a tqdm progress bar.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    cfg = config if config is not None else GenerationConfig(balance=balance)
    counts = class_counts(n, cfg.balance)
    if pilots is None or isinstance(pilots, (int, np.integer)):
        n_pilots = max(6, round(n / 10)) if pilots is None else int(pilots)
        cohort = make_operator_cohort(cfg.family, n_pilots, seed, cfg.pilot_styles)
    else:
        cohort = tuple(pilots)
        kinds = (PilotParams,) if cfg.as_before else (PilotParams, HumanParams, AutopilotParams)
        if not cohort or not all(isinstance(p, kinds) for p in cohort):
            raise ValueError("pilots must be a positive count or a sequence of operator "
                             "parameters (PilotParams for the project's recipe)")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"out {str(out)!r} already exists and is not an empty directory")
    shapes = [s for s in SHAPES for _ in range(counts[s])]
    order = np.random.default_rng([int(seed), 7]).permutation(n)
    shapes = [shapes[k] for k in order]
    jobs = [(i, int(seed), shapes[i], cohort, cfg) for i in range(n)]

    # The command that regenerates this dataset (custom cohorts or configs cannot be).
    command = None
    plain = GenerationConfig(balance=cfg.balance, revolutions=cfg.revolutions,
                             family=cfg.family, approach_share=cfg.approach_share)
    if (config is None or config == plain) and pilots is None:  # what the command can set
        command = (f"autocomplete3d dataset generate --n {int(n)} --seed {int(seed)} "
                   f"--out {shlex.quote(str(out))} --balance {cfg.balance}")
        if cfg.revolutions != GenerationConfig().revolutions:
            command += " --revolutions {:g} {:g}".format(*cfg.revolutions)
        if cfg.family != "project":
            command += f" --family {cfg.family}"
        if cfg.approach_share != 0.0:
            command += f" --approach-share {cfg.approach_share:g}"
    init_dataset(out, seed=int(seed), n=int(n), balance=cfg.balance,
                 class_counts={s.value: counts[s] for s in SHAPES}, complete=False,
                 source="sim", created_by_command=command,
                 config=cfg.manifest_dict(),
                 n_pilots=len(cohort),
                 pilots={_pilot_id(seed, j, None if cfg.as_before else p):
                         p.to_dict() if cfg.as_before else operator_to_dict(p)
                         for j, p in enumerate(cohort)})

    from tqdm import tqdm

    redrawn = {"collided": 0, "incomplete": 0, "unplaceable": 0}
    bar = tqdm(total=n, desc="flying", unit="motion", disable=not progress)
    pool = ProcessPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        results = pool.map(_job, jobs, chunksize=4) if pool else map(_job, jobs)
        for i, (flight, j, red) in enumerate(results):
            for k, v in red.items():
                redrawn[k] += v
            if isinstance(flight, OperatorFlight):
                pid = _pilot_id(seed, j, cohort[j])
                max_time = cfg.max_time_s + (APPROACH_TIME_S if flight.approach.legs else 0.0)
                truth = operator_flight_truth(flight, _sim_rate(cfg, flight.operator), max_time)
            else:
                pid = _pilot_id(seed, j)
                truth = flight_truth(flight, cfg.sim_rate_hz, cfg.max_time_s)
            with MotionWriter(
                out, f"m{i:06d}", flight.shape, source="sim", pilot_id=pid,
                sample_rate_hz=flight.sample_rate_hz, truth=truth,
            ) as w:
                w.write_flight(flight.t, flight.command_world, flight.position,
                               flight.orbit_angle)
            bar.update(1)
    finally:
        bar.close()
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    compact_dataset(out)  # the motions' part files become one samples.parquet
    init_dataset(out, complete=True, redrawn=redrawn)
    return out
