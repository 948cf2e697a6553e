"""Cost of one Assistant.step (µs) at 50 Hz joystick input, by what the step did.

Flies assisted orbits (cylinder, cone, box; a few seeds) with a 50 Hz simulated pilot and
times every ``Assistant.step`` with ``time.perf_counter``; prints a table of the per-step
cost split into ordinary steps per state and the steps that fit a helix (a suggestion being
planned, refreshed or accepted). At 50 Hz a step has a 20 000 µs budget.

    .venv/bin/python benchmarks/bench_assistant.py [--seeds 3] [--model DIR]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from autocomplete3d.assistant import Assistant, AssistantState
from autocomplete3d.demo import demo_task
from autocomplete3d.sim.assisted import fly_assisted
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.vehicle import TUM_SIMULATOR
from autocomplete3d.sim.world import Scene


class TimedAssistant(Assistant):
    """An Assistant that records the wall time of every step and whether it planned."""

    def reset(self) -> None:
        super().reset()
        self.timings: list[tuple[str, float]] = []

    def _make_plan(self, *args, **kwargs):
        self._planned = True
        return super()._make_plan(*args, **kwargs)

    def step(self, t, pilot, state, *, accept=False, reject=False):
        self._planned = False
        before = self.state
        t0 = time.perf_counter()
        out = super().step(t, pilot, state, accept=accept, reject=reject)
        dt = time.perf_counter() - t0
        kind = "fit + plan" if self._planned else str(before.value if isinstance(
            before, AssistantState) else before)
        self.timings.append((kind, dt))
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--model", default=None, help="classifier directory (default: shipped)")
    args = ap.parse_args()
    from autocomplete3d.recognise import Recogniser

    clf = None
    if args.model:
        from autocomplete3d.classify.classifier import MotionClassifier

        clf = MotionClassifier.load(args.model)
    pilot = replace(PilotParams.preset(Skill.INTERMEDIATE), sample_rate_hz=50.0)
    rows: dict[str, list[float]] = {}
    for shape in ("cylinder", "cone", "box"):
        for seed in range(args.seeds):
            task = demo_task(seed, shape)
            scene = Scene((task.primitive,))
            a = TimedAssistant(TUM_SIMULATOR, scene=scene, seed=seed,
                               recogniser=Recogniser(clf))
            fly_assisted(task, pilot, scene=scene, seed=seed, assistant=a)
            for kind, dt in a.timings:
                rows.setdefault(kind, []).append(dt * 1e6)
    every = np.concatenate([np.asarray(v) for v in rows.values()])
    print(f"Assistant.step at 50 Hz input, TUM simulator, {3 * args.seeds} flights "
          f"(budget 20000 us per step)")
    print(f"{'step kind':<14}{'steps':>8}{'mean us':>10}{'p50 us':>10}{'p99 us':>10}{'max us':>11}")
    for kind in ("manual", "suggesting", "autopilot", "hover", "fit + plan"):
        if kind not in rows:
            continue
        v = np.asarray(rows[kind])
        print(f"{kind:<14}{len(v):>8}{v.mean():>10.0f}{np.percentile(v, 50):>10.0f}"
              f"{np.percentile(v, 99):>10.0f}{v.max():>11.0f}")
    print(f"{'all':<14}{len(every):>8}{every.mean():>10.0f}{np.percentile(every, 50):>10.0f}"
          f"{np.percentile(every, 99):>10.0f}{every.max():>11.0f}")


if __name__ == "__main__":
    main()
