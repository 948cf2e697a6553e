"""The second family of simulated operators: contract, reproducibility, approaches, logs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from autocomplete3d.sim.operators import (
    ApproachKind,
    AutopilotParams,
    AutopilotStyle,
    HumanParams,
    LogParams,
    StickParams,
    Strategy,
    fly_operator,
    no_approach,
    operator_from_dict,
    operator_to_dict,
    random_approach,
)
from autocomplete3d.sim.operators.stick import (
    deadzone,
    expo,
    inverse_expo,
    log_times,
    stick_from_hand,
)
from autocomplete3d.sim.orbits import random_task
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, VehicleState
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose

PRIMS = {
    "cylinder": Cylinder(2.0, 6.0, Pose.identity()),
    "cone": Cone(3.0, 8.0, Pose.identity()),
    "box": Box(3.0, 4.0, 6.0, Pose.identity()),
}

OPERATORS = {
    "human-continuous": HumanParams.random(1, Strategy.CONTINUOUS),
    "human-intermittent": HumanParams.random(2, Strategy.INTERMITTENT),
    "px4-orbit": AutopilotParams.random(3, AutopilotStyle.PX4_ORBIT),
    "ardupilot-circle": AutopilotParams.random(4, AutopilotStyle.ARDUPILOT_CIRCLE),
    "project": PilotParams.preset(Skill.SKILLED),
}


def _task(shape: str, seed: int):
    return random_task(np.random.default_rng(seed), PRIMS[shape])


def _arrays(f):
    return np.concatenate([f.t, f.command_world.ravel(), f.command_body.ravel(),
                           f.position.ravel(), f.orbit_angle]).tobytes()


def _distance_to_orbit(f) -> np.ndarray:
    return cKDTree(f.task.sample_path(0.05)).query(f.position)[0]


@pytest.mark.parametrize("shape", list(PRIMS))
@pytest.mark.parametrize("name", list(OPERATORS))
def test_every_operator_flies_its_orbit_within_the_sticks(name, shape):
    task = _task(shape, 7)
    log = None if name == "project" else LogParams(rate_hz=40.0, jitter=0.1, drop_prob=0.01)
    f = fly_operator(task, OPERATORS[name], log=log, seed=7)
    assert f.completed and not f.collided
    for arr in (f.t, f.command_world, f.command_body, f.position, f.orbit_angle):
        assert np.all(np.isfinite(arr))
    v = TUM_SIMULATOR
    assert np.all(np.hypot(f.command_body[:, 0], f.command_body[:, 1])
                  <= v.max_horizontal_speed_mps * math.sqrt(2) + 1e-9)
    assert np.all(np.abs(f.command_body[:, 2]) <= v.max_vertical_speed_mps + 1e-9)
    assert np.all(np.abs(f.command_body[:, 3]) <= v.max_yaw_rate_radps + 1e-9)
    orbit = f.orbit_slice()
    turned = f.orbit_angle[orbit][-1] - f.orbit_angle[orbit][0]
    assert turned >= 0.97 * task.total_angle_rad
    standoff = np.asarray(task.primitive.signed_distance(f.position[orbit]))
    assert abs(float(standoff.mean()) - task.standoff_m) < 0.35 * task.standoff_m
    assert float(np.median(_distance_to_orbit(f)[orbit])) < 0.6


@pytest.mark.parametrize("name", ["human-intermittent", "px4-orbit", "project"])
def test_same_seed_same_bytes_and_other_seeds_differ(name):
    task = _task("cone", 3)
    ap = random_approach(5, task, ApproachKind.CURVED)
    log = None if name == "project" else LogParams.random(9)
    a = fly_operator(task, OPERATORS[name], ap, log=log, seed=11)
    b = fly_operator(task, OPERATORS[name], ap, log=log, seed=11)
    c = fly_operator(task, OPERATORS[name], ap, log=log, seed=12)
    assert _arrays(a) == _arrays(b)
    assert a.orbit_start_index == b.orbit_start_index
    assert _arrays(a) != _arrays(c)
    assert random_approach(5, task, "curved").to_dict() == ap.to_dict()
    assert random_approach(6, task, "curved").to_dict() != ap.to_dict()
    assert HumanParams.random(8) == HumanParams.random(8) != HumanParams.random(9)


@pytest.mark.parametrize("kind", [k for k in ApproachKind if k is not ApproachKind.NONE])
@pytest.mark.parametrize("name", ["human-continuous", "ardupilot-circle", "project"])
def test_the_orbit_starts_where_the_vehicle_arrives_on_it(name, kind):
    task = _task("cylinder", 4)
    ap = random_approach(np.random.default_rng(21), task, kind)
    f = fly_operator(task, OPERATORS[name], ap, seed=4)
    assert f.completed and not f.collided
    i0 = f.orbit_start_index
    assert 0 < i0 < f.orbit_end_index == len(f) - 1
    d = _distance_to_orbit(f)
    p0 = task.intended_point(0.0)
    assert np.linalg.norm(f.position[i0] - p0) < 0.9
    assert float(np.median(d[i0:])) < 0.6
    turned = f.orbit_angle[-1] - f.orbit_angle[i0]
    assert turned >= 0.97 * task.total_angle_rad
    assert abs(f.orbit_angle[i0]) < 0.5
    if kind in (ApproachKind.STRAIGHT, ApproachKind.CURVED):
        assert d[0] > 2.5 and float(np.max(d[:i0])) > 2.5
        assert np.linalg.norm(f.position[0] - ap.start) < 1e-9
    if ap.from_ground:
        assert f.position[0, 2] == pytest.approx(0.0) and d[0] > 0.5
    if kind is ApproachKind.HOVER:  # it holds the orbit's start, then goes
        assert float(np.max(np.linalg.norm(f.position[:i0] - p0, axis=1))) < 0.4
        assert f.t[i0] - f.t[0] >= ap.legs[0].hold_s - 0.1


def test_centre_approach_takes_off_at_the_objects_foot_and_flies_out():
    task = _task("cone", 2)
    ap = random_approach(3, task, ApproachKind.CENTRE)
    foot = ap.start
    prim = task.primitive
    assert foot[2] == 0.0
    assert 0.3 < float(prim.signed_distance(foot)) < 3.0
    axis_dist = math.hypot(*(foot - prim.base_center)[:2])
    assert axis_dist < math.hypot(*(task.intended_point(0.0) - prim.base_center)[:2]) + 2.0
    kinds = [leg.kind.value for leg in ap.legs]
    assert kinds[0] == "climb" and kinds[-1] == "transit"


def test_no_approach_starts_on_the_orbit_at_index_zero():
    task = _task("box", 1)
    f = fly_operator(task, OPERATORS["px4-orbit"], no_approach(task), seed=1)
    assert f.orbit_start_index == 0
    assert np.linalg.norm(f.position[0] - task.intended_point(0.0)) < 1e-9


def test_log_rates_jitter_and_drops():
    task = _task("cylinder", 5)
    for rate in (10.0, 37.0, 100.0):
        log = LogParams(rate_hz=rate, jitter=0.1, drop_prob=0.02, drop_run=2.0)
        f = fly_operator(task, OPERATORS["human-continuous"], log=log, seed=5)
        dt = np.diff(f.t)
        assert np.all(dt > 0)
        assert float(np.median(dt)) == pytest.approx(1.0 / rate, rel=0.06)
        expected = f.duration_s * rate
        assert 0.85 * expected < len(f) < 1.01 * expected + 1
        assert f.sample_rate_hz == rate
        assert np.std(dt) > 0.05 / rate  # jittered
    exact = fly_operator(task, OPERATORS["human-continuous"], seed=5)
    assert np.allclose(np.diff(exact.t), 1.0 / OPERATORS["human-continuous"].control_rate_hz)
    # Dropped runs leave gaps of whole periods.
    rng = np.random.default_rng(0)
    t = log_times(rng, 0.0, 100.0, LogParams(rate_hz=20.0, drop_prob=0.05, drop_run=3.0))
    gaps = np.round(np.diff(t) * 20.0)
    assert gaps.min() == 1 and gaps.max() >= 3
    assert t[0] == 0.0 and t[-1] <= 100.0


def test_stick_modes_couple_the_axes_that_share_a_stick():
    fwd = np.array([0.6, 0.0, 0.0, 0.0])
    c = (0.1, 0.1, 0.1, 0.1)
    m2 = stick_from_hand(fwd, StickParams(mode=2, coupling=c, deadzone=0.0))
    m1 = stick_from_hand(fwd, StickParams(mode=1, coupling=c, deadzone=0.0))
    # Mode 2: forward shares the right stick with roll (left); mode 1: with yaw.
    assert m2[1] == pytest.approx(0.06, abs=2e-3) and m2[3] == 0.0 and m2[2] == 0.0
    assert m1[3] == pytest.approx(0.06, abs=2e-3) and m1[1] == 0.0 and m1[2] == 0.0
    up = np.array([0.0, 0.0, 0.5, 0.0])
    assert stick_from_hand(up, StickParams(mode=2, coupling=c, deadzone=0.0))[3] != 0.0
    assert stick_from_hand(up, StickParams(mode=1, coupling=c, deadzone=0.0))[1] != 0.0
    with pytest.raises(ValueError, match="mode"):
        StickParams(mode=3)


def test_mode_one_and_mode_two_flights_differ_where_the_sticks_are_shared():
    task = _task("cylinder", 6)
    base = HumanParams.random(12, Strategy.CONTINUOUS).with_stick(
        coupling=(0.12, 0.12, 0.12, 0.12), arc_coupling=0.0)
    f2 = fly_operator(task, base.with_stick(mode=2), seed=6)
    f1 = fly_operator(task, base.with_stick(mode=1), seed=6)
    assert f1.completed and f2.completed
    n = min(len(f1), len(f2))
    assert not np.allclose(f1.command_body[:n], f2.command_body[:n])


def test_expo_and_dead_zone():
    x = np.linspace(-1, 1, 101)
    for e in (0.0, 0.3, 0.8):
        assert np.allclose(expo(inverse_expo(x, e), e), x, atol=1e-9)
        assert expo(1.0, e) == pytest.approx(1.0)
    assert abs(float(expo(0.2, 0.5))) < 0.2  # softer round the centre
    assert deadzone(0.05, 0.1) == 0.0
    assert deadzone(1.0, 0.1) == pytest.approx(1.0)
    assert deadzone(1.0, 0.1, rescale=False) == pytest.approx(0.9)


@pytest.mark.parametrize("name", list(OPERATORS))
def test_operator_parameters_round_trip(name):
    p = OPERATORS[name]
    assert operator_from_dict(operator_to_dict(p)) == p


def test_bad_parameters_and_samples_are_refused():
    with pytest.raises(ValueError, match="delay_s"):
        HumanParams(delay_s=-0.1)
    with pytest.raises(ValueError, match="yaw_mode"):
        HumanParams(yaw_mode="backwards")
    with pytest.raises(ValueError, match="speed_mps"):
        AutopilotParams(speed_mps=0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        LogParams(rate_hz=0.5)
    with pytest.raises(ValueError, match="unknown"):
        operator_from_dict({"family": "human", "gain": 1.0})
    task = _task("cylinder", 0)
    with pytest.raises(ValueError, match="distance_range_m"):
        random_approach(0, task, "straight", distance_range_m=(5.0, 1.0))
    from autocomplete3d.sim.operators import HumanOperator

    op = HumanOperator(OPERATORS["human-continuous"], task, no_approach(task))
    s = VehicleState(t=0.0, position=task.intended_point(0.0), velocity=np.zeros(3), yaw=0.0)
    op.step(0.0, s)
    with pytest.raises(ValueError, match="increasing"):
        op.step(0.0, s)
