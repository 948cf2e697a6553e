"""fly(): the logged flight, its truth, collisions and the manual-condition calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams
from autocomplete3d.sim.runner import ClearanceScene, Flight, fly
from autocomplete3d.sim.vehicle import ARDRONE2, world_from_body
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Scene


def _task(revs=0.5):
    return OrbitTask(Cylinder(1.0, 4.0), 1, 1, 1.5, 0.3, 1.0, 1.0, revolutions=revs)


def test_flight_arrays_are_consistent():
    pilot = PilotParams(**{**PilotParams.preset("skilled").to_dict(), "sample_rate_hz": 30.0})
    f = fly(_task(), pilot, seed=1, sim_rate_hz=100.0)
    assert isinstance(f, Flight)
    n = len(f)
    assert f.command_world.shape == (n, 3) and f.command_body.shape == (n, 4)
    np.testing.assert_allclose(np.diff(f.t), 1.0 / 30.0, atol=1e-12)
    np.testing.assert_allclose(f.command_world, world_from_body(f.command_body[:, :3], f.yaw),
                               atol=1e-12)
    np.testing.assert_allclose(f.orbit_angle, f.task.orbit_angle(f.position))
    np.testing.assert_allclose(f.position[0], f.task.intended_point(0.0))
    assert f.sample_rate_hz == 30.0 and f.seed == 1 and f.vehicle == "tum_simulator"
    assert f.completed and not f.collided
    assert f.shape.value == "cylinder"
    # The position log follows the velocity the vehicle had (trapezoid of the samples).
    step = np.diff(f.position, axis=0)
    mid_v = 0.5 * (f.velocity[1:] + f.velocity[:-1]) / 30.0
    assert np.abs(step - mid_v).max() < 0.02
    with pytest.raises(ValueError):
        f.position[0, 0] = 1.0
    path = f.intended_path(0.2)
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.2 + 1e-9


def test_other_vehicle_and_its_limits():
    f = fly(_task(0.25), PilotParams.preset("expert"), vehicle_params=ARDRONE2, seed=2,
            sim_rate_hz=50.0)
    assert f.vehicle == "ardrone2" and f.completed
    assert np.all(np.abs(f.command_body[:, 2]) <= ARDRONE2.max_vertical_speed_mps + 1e-12)


def test_an_obstacle_on_the_orbit_is_hit_and_reported():
    task = OrbitTask(Cylinder(1.0, 4.0), 1, 0, 1.5, 0.0, 2.0, 0.0)
    blocker = Box(1.0, 1.0, 5.0, Pose.from_axis([0.0, 2.5, 0.0], [0.0, 0.0, 1.0]))
    scene = Scene((task.primitive, blocker))
    f = fly(task, PilotParams.preset("expert"), scene=scene, seed=0, sim_rate_hz=50.0)
    assert f.collided and not f.completed
    assert f.orbit_angle[-1] < math.pi / 2 + 0.3
    assert blocker.signed_distance(f.position[-1]) < 0.35


def test_time_limit_ends_an_unfinished_flight():
    f = fly(_task(1.0), PilotParams.preset("novice"), seed=0, max_time_s=5.0, sim_rate_hz=50.0)
    assert not f.completed and not f.collided
    assert f.t[-1] <= 5.0 + 1e-9


def test_fly_rejects_bad_arguments():
    with pytest.raises(ValueError, match="sim_rate_hz"):
        fly(_task(), PilotParams.preset("expert"), sim_rate_hz=5.0)
    with pytest.raises(ValueError, match="seed"):
        fly(_task(), PilotParams.preset("expert"), seed=-1)
    with pytest.raises(ValueError, match="task"):
        fly("orbit", PilotParams.preset("expert"))
    with pytest.raises(ValueError, match="max_time_s"):
        fly(_task(), PilotParams.preset("expert"), max_time_s=0.0)


def test_clearance_scene_is_exact_near_and_a_lower_bound_far():
    rng = np.random.default_rng(0)
    prims = (Cylinder(1.0, 3.0, Pose.random(rng, [0, 0, 0], 0.4)),
             Cone(2.0, 4.0, Pose.random(rng, [6, 0, 0], 0.4)),
             Box(2.0, 3.0, 2.0, Pose.random(rng, [0, 7, 0], 0.4)))
    scene = Scene(prims)
    fast = ClearanceScene(scene, exact_below_m=1.0)
    pts = rng.uniform([-4, -4, -1], [10, 11, 6], size=(4000, 3))
    exact = scene.signed_distance(pts)
    approx = fast.signed_distance(pts)
    assert np.all(approx <= exact + 1e-12)
    near = exact < 1.0
    np.testing.assert_allclose(approx[near], exact[near])
    assert np.all(approx[~near] >= 1.0)  # so "closer than the radius" is decided alike
    assert fast.signed_distance(pts[0]) == pytest.approx(float(approx[0]))


@pytest.mark.parametrize("skill", ["novice", "intermediate"])
def test_manual_orbit_of_a_thesis_sized_shape_matches_table_4_2(skill):
    """Thesis Table 4.2 manual: 36.6-39.1 s and 27.5-30.6 m per trial."""
    task = OrbitTask(Cylinder(2.5, 6.0), 1, 1, 2.0, 0.0, 1.5, 2.0)
    f = fly(task, PilotParams.preset(skill), seed=5)
    assert f.completed
    assert 32.0 <= f.duration_s <= 44.0
    assert 26.0 <= f.path_length_m <= 34.0
