"""Generate a dataset of simulated manual orbits with their full truth.

A cohort of simulated pilots (skills in turn, each varied round its preset) flies random
tasks: a random primitive of the class the balance asks for (random size; upright, or tilted
up to ``max_tilt_rad`` for ``tilted_fraction`` of them; random heading), a random orbit round
it (either way round, climbing, level or descending, random standoff, 1-1.25 revolutions)
at a random joystick rate in 10-50 Hz. Every motion's randomness comes from
``SeedSequence([seed, index, attempt])``, so the output does not depend on ``workers``;
a flight that collides or does not finish is drawn again with the next attempt and counted
in the manifest.
"""

from __future__ import annotations

import math
import shlex
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from autocomplete3d.dataset.io import MotionWriter, init_dataset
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
    "generate_dataset",
]

#: Class counts of the thesis's dataset (section 3.1.2.1): 295 cylinder, 217 cone, 279 box.
THESIS_COUNTS: dict[Shape, int] = {Shape.CYLINDER: 295, Shape.CONE: 217, Shape.BOX: 279}
BALANCES = ("balanced", "thesis")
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
    """

    balance: str = "balanced"
    vehicle: str = TUM_SIMULATOR.name
    max_tilt_rad: float = math.radians(20.0)
    tilted_fraction: float = 0.5
    revolutions: tuple[float, float] = (1.0, 1.25)
    sim_rate_hz: float = 50.0
    max_time_s: float = 180.0
    pilot_styles: tuple[str, ...] = PILOT_STYLES

    def __post_init__(self) -> None:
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


def _pilot_id(seed: int, j: int) -> str:
    return f"sim-s{seed}-p{j:03d}"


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


def simulate_motion(
    index: int, seed: int, shape: Shape, cohort: tuple[PilotParams, ...],
    cfg: GenerationConfig = GenerationConfig(),  # noqa: B008 (frozen, so safe)
) -> tuple[Flight, int, dict[str, int]]:
    """Fly motion ``index`` of a dataset: the flight, its pilot's cohort index, and how many
    attempts were redrawn because they collided, did not finish or could not be placed."""
    redrawn = {"collided": 0, "incomplete": 0, "unplaceable": 0}
    for attempt in range(MAX_ATTEMPTS):
        try:
            task, j, pilot, flight_seed = _draw(index, seed, attempt, shape, cohort, cfg)
        except ValueError:  # the orbit cannot clear the ground round this primitive
            redrawn["unplaceable"] += 1
            continue
        flight = fly(task, pilot, vehicle_params=cfg.vehicle_params, seed=flight_seed,
                     max_time_s=cfg.max_time_s, sim_rate_hz=cfg.sim_rate_hz)
        if flight.collided:
            redrawn["collided"] += 1
        elif not flight.completed:
            redrawn["incomplete"] += 1
        else:
            return flight, j, redrawn
    raise RuntimeError(f"motion {index}: no flight succeeded in {MAX_ATTEMPTS} attempts")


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


def flight_truth(flight: Flight, sim_rate_hz: float, max_time_s: float = 180.0) -> dict:
    """JSON-ready truth of a simulated flight: task, pilot, vehicle, seed and outcome."""
    return {
        **task_truth(flight.task),
        "pilot": flight.pilot.to_dict(),
        "skill": flight.pilot.skill.value,
        "vehicle": flight.vehicle,
        "seed": flight.seed,
        "sim_rate_hz": float(sim_rate_hz),
        "max_time_s": float(max_time_s),
        "collided": flight.collided,
        "completed": flight.completed,
        "duration_s": flight.duration_s,
        "path_length_m": flight.path_length_m,
    }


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
        cohort = make_cohort(n_pilots, seed, cfg.pilot_styles)
    else:
        cohort = tuple(pilots)
        if not cohort or not all(isinstance(p, PilotParams) for p in cohort):
            raise ValueError("pilots must be a positive count or a sequence of PilotParams")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"out {str(out)!r} already exists and is not an empty directory")
    shapes = [s for s in SHAPES for _ in range(counts[s])]
    order = np.random.default_rng([int(seed), 7]).permutation(n)
    shapes = [shapes[k] for k in order]
    jobs = [(i, int(seed), shapes[i], cohort, cfg) for i in range(n)]

    # The command that regenerates this dataset (custom cohorts or configs cannot be).
    command = None
    plain = GenerationConfig(balance=cfg.balance, revolutions=cfg.revolutions)
    if (config is None or config == plain) and pilots is None:  # what the command can set
        command = (f"autocomplete3d dataset generate --n {int(n)} --seed {int(seed)} "
                   f"--out {shlex.quote(str(out))} --balance {cfg.balance}")
        if cfg.revolutions != GenerationConfig().revolutions:
            command += " --revolutions {:g} {:g}".format(*cfg.revolutions)
    init_dataset(out, seed=int(seed), n=int(n), balance=cfg.balance,
                 class_counts={s.value: counts[s] for s in SHAPES}, complete=False,
                 source="sim", created_by_command=command,
                 config={**cfg.__dict__, "revolutions": list(cfg.revolutions),
                         "pilot_styles": list(cfg.pilot_styles)},
                 n_pilots=len(cohort),
                 pilots={_pilot_id(seed, j): p.to_dict() for j, p in enumerate(cohort)})

    from tqdm import tqdm

    redrawn = {"collided": 0, "incomplete": 0, "unplaceable": 0}
    bar = tqdm(total=n, desc="flying", unit="motion", disable=not progress)
    pool = ProcessPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        results = pool.map(_job, jobs, chunksize=4) if pool else map(_job, jobs)
        for i, (flight, j, red) in enumerate(results):
            for k, v in red.items():
                redrawn[k] += v
            with MotionWriter(
                out, f"m{i:06d}", flight.shape, source="sim", pilot_id=_pilot_id(seed, j),
                sample_rate_hz=flight.sample_rate_hz,
                truth=flight_truth(flight, cfg.sim_rate_hz, cfg.max_time_s),
            ) as w:
                w.write_flight(flight.t, flight.command_world, flight.position,
                               flight.orbit_angle)
            bar.update(1)
    finally:
        bar.close()
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    init_dataset(out, complete=True, redrawn=redrawn)
    return out
