"""The assistant in the loop: cost of one ``Assistant.step`` and the time it saves.

``--table cost`` (default) flies assisted orbits (cylinder, cone, box; a few seeds) with a 50 Hz
simulated pilot and times every ``Assistant.step`` with ``time.perf_counter``, for three
settings side by side:

* ``previous``: the behaviour before the fit was taken off the step's critical path (every
  sample fitted, a fresh fit on *accept*, completion at the pilot's speed);
* ``sync``: the default (``synchronous=True``): the partial motion subsampled to at most
  ``fit_max_points`` samples by arc length, *accept* flies the preview's fit advanced to the
  vehicle, completion at cruise speed; deterministic;
* ``async``: ``synchronous=False``: fits run on a worker thread, a later step picks them up.

Step kinds: the ordinary steps per state; ``fit`` = steps that ran a helix fit themselves;
``plan`` = steps that turned a finished fit into a checked completion without fitting (async
pick-up, accept). At 50 Hz a step has a 20 000 us budget. Wall times on a shared machine: read
the ratios, not the absolute numbers.

``--table gain``: manual vs assisted flight time, distance and total turning (thesis §4.5.2
measures) of the same tasks, same simulated pilot and seed, over seeds and shapes. Data:
simulated pilots (``autocomplete3d.sim.pilots``, intermediate preset), demo tasks.

    .venv/bin/python benchmarks/bench_assistant.py [--table cost|gain] [--seeds 3]
        [--model DIR] [--threshold 0.6]
"""

from __future__ import annotations

import argparse
import threading
import time
from dataclasses import replace

import numpy as np

from autocomplete3d.assistant import Assistant, AssistantConfig, AssistantState
from autocomplete3d.demo import demo_task
from autocomplete3d.metrics import flight_metrics
from autocomplete3d.sim.assisted import fly_assisted
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import TUM_SIMULATOR
from autocomplete3d.sim.world import Scene

SETTINGS = {
    "previous": AssistantConfig(fit_max_points=None, refit_on_accept=True, speed_mode="pilot"),
    "sync": AssistantConfig(),
    "async": AssistantConfig(synchronous=False),
}
KINDS = ("manual", "suggesting", "autopilot", "hover", "fit", "plan")


class TimedAssistant(Assistant):
    """An Assistant that records the wall time of every step and what it did."""

    def reset(self) -> None:
        super().reset()
        self.timings: list[tuple[str, float]] = []

    def _fit(self, *args, **kwargs):
        if threading.current_thread() is threading.main_thread():
            self._did = "fit"
        return Assistant._fit(*args, **kwargs)

    def _plan_from(self, *args, **kwargs):
        if self._did is None:
            self._did = "plan"
        return super()._plan_from(*args, **kwargs)

    def step(self, t, pilot, state, *, accept=False, reject=False):
        self._did = None
        before = self.state
        t0 = time.perf_counter()
        out = super().step(t, pilot, state, accept=accept, reject=reject)
        dt = time.perf_counter() - t0
        kind = self._did or (before.value if isinstance(before, AssistantState) else str(before))
        self.timings.append((kind, dt))
        return out


def _recogniser_factory(args):
    from autocomplete3d.recognise import Recogniser, RecogniserConfig, default_classifier

    if args.model:
        from autocomplete3d.classify.classifier import MotionClassifier

        clf = MotionClassifier.load(args.model)
    else:
        clf = default_classifier()
    return lambda: Recogniser(clf, RecogniserConfig(threshold=args.threshold))


def table_cost(args) -> None:
    make = _recogniser_factory(args)
    pilot = replace(PilotParams.preset(Skill.INTERMEDIATE), sample_rate_hz=50.0)
    rows: dict[str, dict[str, list[float]]] = {k: {} for k in SETTINGS}
    for name, cfg in SETTINGS.items():
        for shape in ("cylinder", "cone", "box"):
            for seed in range(args.seeds):
                task = demo_task(seed, shape)
                scene = Scene((task.primitive,))
                a = TimedAssistant(TUM_SIMULATOR, scene=scene, config=cfg, seed=seed,
                                   recogniser=make())
                fly_assisted(task, pilot, scene=scene, seed=seed, assistant=a)
                a.close()
                for kind, dt in a.timings:
                    rows[name].setdefault(kind, []).append(dt * 1e6)
    print(f"Assistant.step at 50 Hz input, TUM simulator, {3 * args.seeds} flights per setting, "
          f"threshold {args.threshold} (budget 20000 us per step); p50 / p99 / max in us")
    head = f"{'step kind':<12}" + "".join(f"{n:>34}" for n in SETTINGS)
    print(head)
    for kind in KINDS:
        cells = []
        for name in SETTINGS:
            v = np.asarray(rows[name].get(kind, []))
            if v.size == 0:
                cells.append(f"{'-':>34}")
                continue
            cell = (f"{np.percentile(v, 50):.0f} / {np.percentile(v, 99):.0f} / "
                    f"{v.max():.0f} ({v.size})")
            cells.append(f"{cell:>34}")
        print(f"{kind:<12}" + "".join(cells))
    cells = []
    for name in SETTINGS:
        v = np.concatenate([np.asarray(x) for x in rows[name].values()])
        cell = f"{np.percentile(v, 50):.0f} / {np.percentile(v, 99):.0f} / {v.max():.0f}"
        cells.append(f"{cell:>34}")
    print(f"{'all':<12}" + "".join(cells))
    print("(n) = number of steps of that kind")


def table_gain(args) -> None:
    make = _recogniser_factory(args)
    pilot = PilotParams.preset(Skill.INTERMEDIATE)
    print(f"Manual vs assisted, same task, pilot and seed: simulated intermediate pilots, demo "
          f"tasks, seeds 0..{args.seeds - 1}, threshold {args.threshold}")
    print(f"{'shape':<9}{'seed':>5}{'done':>6}{'time s':>16}{'distance m':>16}{'turning rad':>16}")
    ratios: dict[str, list[tuple[float, float, float]]] = {}
    for shape in ("cylinder", "cone", "box"):
        for seed in range(args.seeds):
            task = demo_task(seed, shape)
            scene = Scene((task.primitive,))
            f = fly_assisted(task, pilot, scene=scene, seed=seed, recogniser=make())
            mf = fly(task, pilot, scene=scene, seed=seed)
            m = flight_metrics(mf.t, mf.position, scene, TUM_SIMULATOR.radius_m)
            a = f.metrics()
            done = "completed" in f.event_kinds()
            r = (a.duration_s / m.duration_s, a.distance_m / m.distance_m,
                 a.smoothness_rad / m.smoothness_rad)
            ratios.setdefault("all", []).append(r)
            if done:
                ratios.setdefault("completed", []).append(r)
            print(f"{shape:<9}{seed:>5}{'yes' if done else 'no':>6}"
                  f"{f'{m.duration_s:.1f} -> {a.duration_s:.1f}':>16}"
                  f"{f'{m.distance_m:.1f} -> {a.distance_m:.1f}':>16}"
                  f"{f'{m.smoothness_rad:.1f} -> {a.smoothness_rad:.1f}':>16}")
    for name, rs in ratios.items():
        q = np.asarray(rs)
        print(f"mean change, {name} flights ({len(q)}): time {100 * (q[:, 0].mean() - 1):+.0f} %, "
              f"distance {100 * (q[:, 1].mean() - 1):+.0f} %, turning "
              f"{100 * (q[:, 2].mean() - 1):+.0f} %")
    print("(thesis, human pilots, assisted vs manual: about -35 % time, -30 % distance, "
          "-50 % turning)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", choices=["cost", "gain"], default="cost")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--model", default=None, help="classifier directory (default: shipped)")
    ap.add_argument("--threshold", type=float, default=0.6,
                    help="recogniser commit threshold (the shipped model splits level orbits "
                         "between cylinder and cone at p ~ 0.6-0.8)")
    args = ap.parse_args()
    (table_cost if args.table == "cost" else table_gain)(args)


if __name__ == "__main__":
    main()
