"""Speed of the vehicle simulation: real-time factor and cost per step, side by side.

One vehicle (TUM_SIMULATOR preset) at ``--rate`` Hz orbits a cylinder of a 3-primitive scene
(cylinder, cone, box) with a constant body command (forward speed + yaw rate), at two
clearances from the cylinder's surface. Rows:

* ``no scene``: ground only, no obstacle queries (the dynamics alone);
* ``scene, query every step``: the swept-sphere check asks the scene every step (baseline);
* ``scene, reused clearance``: the default; a clearance measured earlier proves most steps
  safe without a query, and only the primitives not proven clear are asked (same
  trajectory, checked here);
* ``rotorpy cmd_vel`` (when rotorpy is installed): RotorPy's rigid-body quadrotor under its
  own velocity loop at the same step, no collision checks, for scale.

``evals/step`` counts primitive distance evaluations per step. Each figure is the median over ``--repeats`` runs. The real-time factor is simulated seconds
per wall second; the target is >= 100x with collision checks.

Usage::

    .venv/bin/python benchmarks/bench_sim.py --seconds 60 --repeats 5
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import statistics
import time

import numpy as np

from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command, Quadrotor
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Scene

CYLINDER_RADIUS_M = 2.0
SPEED_MPS = 1.5


def make_scene() -> Scene:
    """The 3-primitive scene: the orbited cylinder at the origin, a cone and a box nearby."""
    up = [0.0, 0.0, 1.0]
    return Scene(
        primitives=(
            Cylinder(CYLINDER_RADIUS_M, 6.0, Pose.from_axis([0.0, 0.0, 0.0], up)),
            Cone(2.5, 5.0, Pose.from_axis([10.0, 3.0, 0.0], up)),
            Box(3.0, 2.0, 4.0, Pose.from_axis([-9.0, -6.0, 0.0], up)),
        ),
        ground_z=0.0,
    )


class CountingScene:
    """Delegates to a real scene and counts distance evaluations, one per primitive queried
    (whole-scene queries count all its primitives)."""

    def __init__(self, scene: Scene):
        self.scene, self.ground_z, self.queries = scene, scene.ground_z, 0
        self.primitives = tuple(_CountingPrimitive(p, self) for p in scene.primitives)

    def signed_distance(self, points):
        self.queries += len(self.primitives)
        return self.scene.signed_distance(points)


class _CountingPrimitive:
    def __init__(self, primitive, counter: CountingScene):
        self.primitive, self.counter = primitive, counter

    def signed_distance(self, points):
        self.counter.queries += 1
        return self.primitive.signed_distance(points)


def run_ours(scene, reuse: bool, clearance_m: float, seconds: float, dt: float):
    """Fly the orbit; return (wall seconds, positions (n, 3), queries, min clearance m)."""
    counted = CountingScene(scene) if scene is not None else None
    quad = Quadrotor(TUM_SIMULATOR, scene=counted, reuse_clearance=reuse)
    orbit_r = CYLINDER_RADIUS_M + clearance_m
    state = quad.initial_state([orbit_r, 0.0, 2.0], yaw=math.pi / 2)
    cmd = Command(vx=SPEED_MPS, vz=0.05, yaw_rate=SPEED_MPS / orbit_r)
    n = round(seconds / dt)
    out = np.empty((n, 3))
    step = quad.step
    t0 = time.perf_counter()
    for i in range(n):
        state = step(state, cmd, dt)
        out[i] = state.position
    wall = time.perf_counter() - t0
    if state.collided:
        raise RuntimeError("the benchmark orbit hit the scene; widen the clearance")
    min_clear = float(make_scene().signed_distance(out).min())
    return wall, out, (counted.queries if counted else 0), min_clear


def run_rotorpy(seconds: float, dt: float) -> float:
    """Wall seconds for RotorPy's Multirotor (cmd_vel) over ``seconds`` at step ``dt``."""
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    hover = math.sqrt(quad_params["mass"] * 9.81 / 4 / quad_params["k_eta"])
    init = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    rp = Multirotor(quad_params, initial_state=init, control_abstraction="cmd_vel")
    s = {k: v.copy() for k, v in init.items()}
    ctrl = {"cmd_v": np.array([SPEED_MPS, 0.0, 0.0])}
    t0 = time.perf_counter()
    for _ in range(round(seconds / dt)):
        s = rp.step(s, ctrl, dt)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rate", type=float, default=50.0, help="step rate, Hz")
    args = ap.parse_args()
    if args.seconds <= 0 or args.repeats < 1 or args.rate <= 0:
        raise SystemExit("--seconds and --rate must be > 0, --repeats >= 1")
    dt = 1.0 / args.rate
    n_steps = round(args.seconds / dt)
    scene = make_scene()

    print(f"one vehicle ({TUM_SIMULATOR.name}), {args.rate:g} Hz, {args.seconds:g} s simulated, "
          f"median of {args.repeats}; orbit of a r={CYLINDER_RADIUS_M:g} m cylinder at "
          f"{SPEED_MPS:g} m/s in a 3-primitive scene\n")
    header = (f"{'case':<28} {'clearance':>9} {'us/step':>9} {'x real time':>12} "
              f"{'evals/step':>13} {'min clear m':>12}")
    print(header)
    print("-" * len(header))
    for clearance in (1.0, 0.5):
        reference = None
        for label, sc, reuse in (("no scene", None, True),
                                 ("scene, query every step", scene, False),
                                 ("scene, reused clearance", scene, True)):
            walls, queries, min_clear = [], 0, float("nan")
            for _ in range(args.repeats):
                wall, pos, queries, min_clear = run_ours(sc, reuse, clearance, args.seconds, dt)
                walls.append(wall)
            if sc is not None:
                if reference is None:
                    reference = pos
                elif not np.array_equal(reference, pos):
                    raise RuntimeError("reused clearance changed the trajectory")
            wall = statistics.median(walls)
            print(f"{label:<28} {clearance:>8.1f}m {wall / n_steps * 1e6:>9.1f} "
                  f"{args.seconds / wall:>11.0f}x {queries / n_steps:>13.3f} {min_clear:>12.2f}")
    if importlib.util.find_spec("rotorpy") is not None:
        seconds = min(args.seconds, 10.0)
        walls = [run_rotorpy(seconds, dt) for _ in range(args.repeats)]
        wall = statistics.median(walls)
        steps = round(seconds / dt)
        print(f"{'rotorpy cmd_vel (no scene)':<28} {'-':>9} {wall / steps * 1e6:>9.1f} "
              f"{seconds / wall:>11.1f}x {'-':>13} {'-':>12}")
    else:
        print("(rotorpy not installed: no RotorPy row)")


if __name__ == "__main__":
    main()
