"""Algorithm 1 (the thesis's dot-product rule) against the turn-angle detector on simulated flights.

For ``--flights`` seeded flights per shape (random primitive, task and pilot from the
simulated cohort), every detector runs over the joystick commands the system sees
(``Flight.command_world``) and is scored against the flight's truth (``Flight.orbit_angle``
and the vehicle's velocity):

* decision angle: orbit angle travelled at the 2nd change point, when the thesis predicts
  (§4.1); median and 90th percentile over the flights that reach it;
* in 1 rev: fraction of flights that reach a 2nd change point within one revolution;
* spurious change points per flight: a change point is spurious when it comes less than
  ``MIN_SEPARATION_RAD`` (45 deg) of orbit after the previous one, or while the vehicle is
  going straight: in the preceding ``STRAIGHT_WINDOW_S`` its velocity heading (perpendicular
  to the primitive's axis) turned less than ``STRAIGHT_RATIO`` times the orbit angle it
  travelled (on a circle the two are equal; on a box side the heading does not turn);
* cps/rev: change points per revolution flown.

Downstream accuracy needs a classifier; :func:`downstream_accuracy` takes any
``classify((200, 3) array) -> shape name`` and scores the motions cut at each detector's
decision and resampled by Algorithm 2.

``--stick-noise`` and ``--burst-rate`` add seeded jitter and short reversed bursts to the
commands (the thesis's named weakness: noisy sticks); the truth is unchanged.

Usage::

    .venv/bin/python benchmarks/bench_changepoints.py --flights 20 --seed 0
    .venv/bin/python benchmarks/bench_changepoints.py --stick-noise 0.15 --burst-rate 0.05
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from autocomplete3d.changepoints import DotProductDetector, TurnAngleDetector, detect
from autocomplete3d.resample import resample
from autocomplete3d.sim.orbits import random_task
from autocomplete3d.sim.pilots import PilotParams
from autocomplete3d.sim.runner import Flight, fly
from autocomplete3d.sim.world import random_primitive
from autocomplete3d.types import SHAPE_NAMES, parse_shape

#: Change points closer than this in orbit angle to the previous one are spurious, rad.
MIN_SEPARATION_RAD = math.radians(45.0)
#: A change point is "fired while going straight" if the true heading turned less than this
#: fraction of the orbit angle travelled...
STRAIGHT_RATIO = 0.3
#: ...in this window before it, s.
STRAIGHT_WINDOW_S = 2.0
#: Change point that triggers the prediction (§4.1: after the 2nd).
DECISION_CHANGE = 2

#: Detectors compared, by name: a factory each (fresh settings per flight).
DETECTOR_FACTORIES: dict[str, Callable[[], object]] = {
    "thesis": DotProductDetector,
    "thesis-literal": lambda: DotProductDetector(reset_on_positive=False),
    "turn": TurnAngleDetector,
}


@dataclass(frozen=True)
class FlightScore:
    """How one detector did on one flight."""

    shape: str
    detector: str
    seed: int
    n_change_points: int
    decision_index: int | None  # sample index of the DECISION_CHANGE-th change point
    decision_angle_rad: float  # orbit angle travelled at the decision; nan if none
    spurious: int
    revolutions: float  # revolutions flown in the flight

    @property
    def decided_within_one_rev(self) -> bool:
        return self.decision_index is not None and self.decision_angle_rad <= 2.0 * math.pi


def flight_seeds(n_per_shape: int, seed: int = 0) -> list[tuple[str, int]]:
    """``(shape, flight seed)``: flight ``i`` of shape ``s`` has seed ``seed 1e5 + 1000 s + i``."""
    return [
        (kind, seed * 100_000 + 1000 * s + i)
        for s, kind in enumerate(SHAPE_NAMES)
        for i in range(n_per_shape)
    ]


def simulated_flight(
    kind: str, flight_seed: int, revolutions: float = 1.25, max_tilt_rad: float = 0.0
) -> Flight:
    """One seeded flight: a random primitive of ``kind``, task and pilot from the cohort."""
    rng = np.random.default_rng(flight_seed)
    prim = random_primitive(rng, kind, [0.0, 0.0, 0.0], max_tilt_rad)
    task = random_task(rng, prim, revolutions=revolutions)
    pilot = PilotParams.random(rng)
    return fly(task, pilot, seed=flight_seed, max_time_s=240.0)


def simulated_flights(
    n_per_shape: int, seed: int = 0, revolutions: float = 1.25, max_tilt_rad: float = 0.0
) -> Iterable[Flight]:
    """Seeded flights: for each shape, ``n_per_shape`` random primitives, tasks and pilots."""
    for kind, flight_seed in flight_seeds(n_per_shape, seed):
        yield simulated_flight(kind, flight_seed, revolutions, max_tilt_rad)


def noisy_stick(
    flight: Flight, noise_mps: float, burst_rate_hz: float, burst_s: float = 0.35, seed: int = 0
) -> Flight:
    """The flight with a noisier stick: the commands the system sees get white jitter of
    ``noise_mps`` per axis and, at ``burst_rate_hz`` (Poisson), bursts of ``burst_s`` where
    the command is reversed (a slipping thumb). The truth (vehicle motion) is unchanged."""
    if noise_mps == 0.0 and burst_rate_hz == 0.0:
        return flight
    rng = np.random.default_rng([seed, 7])
    cmd = np.array(flight.command_world, dtype=float)
    cmd += rng.normal(0.0, noise_mps, cmd.shape)
    t = np.asarray(flight.t)
    n_bursts = rng.poisson(burst_rate_hz * (t[-1] - t[0]))
    for start in rng.uniform(t[0], t[-1], n_bursts):
        sel = (t >= start) & (t < start + burst_s)
        cmd[sel] = -cmd[sel]
    return replace(flight, command_world=cmd)


def _score_all(job: tuple[str, int, float, float, float, float]) -> list[FlightScore]:
    kind, flight_seed, revolutions, max_tilt_rad, noise_mps, burst_rate_hz = job
    flight = simulated_flight(kind, flight_seed, revolutions, max_tilt_rad)
    flight = noisy_stick(flight, noise_mps, burst_rate_hz, seed=flight_seed)
    return [score_flight(flight, name, f()) for name, f in DETECTOR_FACTORIES.items()]


def _heading_turn(flight: Flight) -> np.ndarray:
    """(n,) unwrapped heading of the vehicle's velocity about the primitive's axis, rad."""
    axis = np.asarray(flight.task.primitive.axis, dtype=float)
    v = np.asarray(flight.velocity, dtype=float)
    perp = v - (v @ axis)[:, None] * axis
    ref = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ axis) * axis
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return np.unwrap(np.arctan2(perp @ e2, perp @ e1))


def score_flight(flight: Flight, name: str, detector) -> FlightScore:
    """Run ``detector`` over ``flight``'s commands and score it against the truth."""
    cps = detect(detector, flight.t, flight.command_world)
    angle = np.asarray(flight.orbit_angle, dtype=float)
    heading = _heading_turn(flight)
    t = np.asarray(flight.t, dtype=float)
    spurious = 0
    prev_angle = -math.inf
    for cp in cps:
        close = angle[cp.index] - prev_angle < MIN_SEPARATION_RAD
        j0 = int(np.searchsorted(t, t[cp.index] - STRAIGHT_WINDOW_S))
        turned = abs(heading[cp.index] - heading[j0])
        straight = turned < STRAIGHT_RATIO * abs(angle[cp.index] - angle[j0])
        spurious += int(close or straight)
        prev_angle = angle[cp.index]
    decision = cps[DECISION_CHANGE - 1].index if len(cps) >= DECISION_CHANGE else None
    return FlightScore(
        shape=flight.task.primitive.kind.value,
        detector=name,
        seed=int(flight.seed),
        n_change_points=len(cps),
        decision_index=decision,
        decision_angle_rad=math.nan if decision is None else float(angle[decision]),
        spurious=spurious,
        revolutions=float(max(angle[-1] - angle[0], 1e-9) / (2.0 * math.pi)),
    )


def decision_motion(flight: Flight, detector, n: int = 200) -> np.ndarray | None:
    """Commands up to ``detector``'s decision, resampled by Algorithm 2 to ``(n, 3)``."""
    cps = detect(detector, flight.t, flight.command_world)
    if len(cps) < DECISION_CHANGE:
        return None
    return resample(flight.command_world[: cps[DECISION_CHANGE - 1].index + 1], n)


def downstream_accuracy(
    classify: Callable[[np.ndarray], str], flights: Iterable[Flight], detector_name: str
) -> tuple[float, int, int]:
    """Accuracy of ``classify`` on the motions cut at the decision of ``detector_name``.

    Parameters
    ----------
    classify : callable
        ``(200, 3)`` resampled commands -> shape name (or :class:`~autocomplete3d.types.Shape`).
    flights : iterable of Flight
    detector_name : str
        Key of :data:`DETECTOR_FACTORIES`.

    Returns
    -------
    (accuracy over flights with a decision, n correct, n flights without a decision)
    """
    correct = total = undecided = 0
    for flight in flights:
        x = decision_motion(flight, DETECTOR_FACTORIES[detector_name]())
        if x is None:
            undecided += 1
            continue
        total += 1
        correct += int(parse_shape(classify(x)) is flight.task.primitive.kind)
    return (correct / total if total else math.nan), correct, undecided


def summarise(scores: list[FlightScore]) -> list[tuple[str, str, dict[str, float]]]:
    """Rows ``(shape, detector, stats)`` of the comparison table (shape "all" included)."""
    rows = []
    for shape in (*SHAPE_NAMES, "all"):
        for name in DETECTOR_FACTORIES:
            sel = [s for s in scores if s.detector == name and shape in (s.shape, "all")]
            if not sel:
                continue
            ang = np.degrees([s.decision_angle_rad for s in sel if s.decision_index is not None])
            rows.append(
                (
                    shape,
                    name,
                    {
                        "flights": len(sel),
                        "median_deg": float(np.median(ang)) if ang.size else math.nan,
                        "p90_deg": float(np.percentile(ang, 90)) if ang.size else math.nan,
                        "in_1_rev": float(np.mean([s.decided_within_one_rev for s in sel])),
                        "spurious": float(np.mean([s.spurious for s in sel])),
                        "cps_per_rev": float(
                            np.mean([s.n_change_points / s.revolutions for s in sel])
                        ),
                    },
                )
            )
    return rows


def format_table(rows) -> str:
    head = (
        f"{'shape':9} {'detector':15} {'flights':>7} {'2nd cp: median deg':>19} "
        f"{'p90 deg':>8} {'in 1 rev':>8} {'spurious/flight':>15} {'cps/rev':>8}"
    )
    lines = [head, "-" * len(head)]
    for shape, name, st in rows:
        lines.append(
            f"{shape:9} {name:15} {st['flights']:>7d} {st['median_deg']:>19.0f} "
            f"{st['p90_deg']:>8.0f} {st['in_1_rev']:>8.0%} {st['spurious']:>15.2f} "
            f"{st['cps_per_rev']:>8.2f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flights", type=int, default=20, help="flights per shape")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--revolutions", type=float, default=1.25, help="task length, rev")
    parser.add_argument("--max-tilt-deg", type=float, default=0.0, help="primitive tilt")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--stick-noise", type=float, default=0.0, help="extra jitter, m/s")
    parser.add_argument("--burst-rate", type=float, default=0.0, help="reversal bursts, 1/s")
    args = parser.parse_args(argv)
    tilt = math.radians(args.max_tilt_deg)
    jobs = [
        (k, s, args.revolutions, tilt, args.stick_noise, args.burst_rate)
        for k, s in flight_seeds(args.flights, args.seed)
    ]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            per_flight = list(pool.map(_score_all, jobs))
    else:
        per_flight = [_score_all(j) for j in jobs]
    scores = [s for flight_scores in per_flight for s in flight_scores]
    print(
        f"{args.flights} flights per shape, seed {args.seed}, tasks of {args.revolutions} rev, "
        f"tilt <= {args.max_tilt_deg} deg, extra stick noise {args.stick_noise} m/s, "
        f"reversal bursts {args.burst_rate}/s; decision = change point {DECISION_CHANGE}; "
        f"spurious = < {math.degrees(MIN_SEPARATION_RAD):.0f} deg of orbit after the previous "
        f"or heading turned < {STRAIGHT_RATIO} x orbit angle in the {STRAIGHT_WINDOW_S} s before"
    )
    print(format_table(summarise(scores)))


if __name__ == "__main__":
    main()
