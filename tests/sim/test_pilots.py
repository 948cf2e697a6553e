"""Simulated pilots: every skill flies every shape, senses of travel, joystick, hand-over."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.sim.orbits import OrbitTask, random_task
from autocomplete3d.sim.pilots import (
    SKILLS,
    STANDOFF_BAND_M,
    PilotParams,
    SimulatedPilot,
    Skill,
    apply_deadzone,
    joystick_from_hand,
    quantise_stick,
)
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import (
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    command_from_world_velocity,
)
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose, Scene

TILT = 0.3  # rad, about 17 degrees


def _small(kind: str, tilted: bool):
    """A small primitive (short orbits keep the tests fast), upright or tilted."""
    pose = Pose.identity()
    if tilted:
        pose = Pose.from_axis([0.0, 0.0, 0.0], [math.sin(TILT), 0.3 * math.sin(TILT), 1.0])
    return {
        "cylinder": Cylinder(1.0, 4.0, pose),
        "cone": Cone(1.5, 5.0, pose),
        "box": Box(2.0, 1.4, 4.0, pose),
    }[kind]


# ------------------------------------------------------------------ orbits
@pytest.mark.parametrize("kind", ["cylinder", "cone", "box"])
@pytest.mark.parametrize("tilted", [False, True])
def test_intended_path_keeps_the_standoff_and_its_angles(kind, tilted):
    prim = _small(kind, tilted)
    task = OrbitTask(prim, -1, 1, 1.7, 0.4, 1.0, 1.5, 1.25)
    phi = np.linspace(0.0, task.total_angle_rad, 400)
    path = task.intended_path(phi)
    np.testing.assert_allclose(prim.signed_distance(path), 1.7, atol=1e-9)
    np.testing.assert_allclose(task.orbit_angle(path), phi, atol=1e-9)
    np.testing.assert_allclose(task.local_height(path[[0, -1]]), [1.0, 1.0 + 1.5 * 1.25])
    spaced = task.sample_path(0.1)
    gaps = np.linalg.norm(np.diff(spaced, axis=0), axis=1)
    assert gaps.max() <= 0.1 + 1e-9 and gaps.min() > 0.09
    assert abs(gaps.sum() - task.path_length_m()) < 0.01


@pytest.mark.parametrize("tilted", [False, True])
def test_mean_axis_distance_of_a_cylinder_orbit_is_radius_plus_standoff(tilted):
    prim = _small("cylinder", tilted)
    task = OrbitTask(prim, 1, 1, 1.7, 0.4, 1.0, 1.5, 1.0)
    path = task.intended_path(np.linspace(0.0, task.total_angle_rad, 400))
    assert task.mean_axis_distance_m(path) == pytest.approx(prim.radius + 1.7, abs=1e-9)


def test_orbit_task_rejects_bad_values():
    prim = _small("cylinder", False)
    with pytest.raises(ValueError, match="direction"):
        OrbitTask(prim, 0, 0, 1.5, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="vertical"):
        OrbitTask(prim, 1, 2, 1.5, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="standoff_m"):
        OrbitTask(prim, 1, 0, -1.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="level task"):
        OrbitTask(prim, 1, 0, 1.5, 0.0, 1.0, 0.5)
    with pytest.raises(ValueError, match="end height"):
        OrbitTask(prim, 1, 1, 1.5, 0.0, 3.0, 2.0)
    with pytest.raises(ValueError, match="primitive"):
        OrbitTask("cylinder", 1, 0, 1.5, 0.0, 1.0, 0.0)


def test_random_task_stays_above_ground_and_within_the_shape():
    rng = np.random.default_rng(5)
    for i in range(30):
        prim = _small(["cylinder", "cone", "box"][i % 3], tilted=i % 2 == 1)
        task = random_task(rng, prim)
        path = task.intended_path(np.linspace(0.0, task.total_angle_rad, 200))
        assert path[:, 2].min() >= 0.6 - 1e-9
        assert 0.0 <= task.start_height_m <= prim.height
        assert (task.vertical == 0) == (task.climb_per_rev_m == 0.0)


# ------------------------------------------------------------------ skills x shapes
@pytest.mark.parametrize("skill", SKILLS)
@pytest.mark.parametrize("kind", ["cylinder", "cone", "box"])
@pytest.mark.parametrize("tilted", [False, True])
def test_every_skill_orbits_every_shape_within_its_band(skill, kind, tilted):
    prim = _small(kind, tilted)
    task = random_task(np.random.default_rng(11), prim, standoff_range_m=(1.5, 1.5))
    pilot = PilotParams.preset(skill)
    flight = fly(task, pilot, seed=3, sim_rate_hz=50.0, max_time_s=60.0)
    assert not flight.collided
    assert flight.completed
    assert flight.orbit_angle[-1] >= 2.0 * math.pi
    band = STANDOFF_BAND_M[skill]
    d = flight.standoff()
    assert np.all(np.abs(d - task.standoff_m) <= band), (d.min(), d.max())


def test_skills_are_ordered_by_how_well_they_hold_the_standoff():
    task = OrbitTask(Cylinder(2.5, 6.0), 1, 0, 2.0, 0.0, 2.5, 0.0)
    err = []
    for skill in (Skill.NOVICE, Skill.EXPERT):
        flight = fly(task, PilotParams.preset(skill), seed=4, sim_rate_hz=50.0)
        err.append(float(np.sqrt(np.mean((flight.standoff() - 2.0) ** 2))))
    assert err[0] > 1.5 * err[1]


# ------------------------------------------------------------------ senses of travel
@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("vertical", [1, 0, -1])
def test_direction_and_climb_have_the_right_sign(direction, vertical):
    prim = Cylinder(1.0, 5.0)
    climb = 0.0 if vertical == 0 else 2.0
    start = 2.5 - 0.25 * vertical * climb
    task = OrbitTask(prim, direction, vertical, 1.5, 1.0, start, climb, revolutions=0.5)
    flight = fly(task, PilotParams.preset("skilled"), seed=7, sim_rate_hz=50.0)
    assert flight.completed
    # Raw azimuth about +z turns anticlockwise for +1 and clockwise for -1.
    theta = np.unwrap(np.arctan2(flight.position[:, 1], flight.position[:, 0]))
    assert np.sign(theta[-1] - theta[0]) == direction
    # The truth orbit angle grows either way.
    assert flight.orbit_angle[-1] > math.pi - 0.1
    rate = np.gradient(flight.orbit_angle, flight.t)
    assert np.mean(rate[len(rate) // 4:] > 0) > 0.95
    dz = flight.position[-1, 2] - flight.position[0, 2]
    if vertical == 0:
        assert abs(dz) < 0.3
    else:
        assert np.sign(dz) == vertical and abs(dz) > 0.6


@pytest.mark.parametrize("yaw_mode", ["face_travel", "face_object"])
def test_yaw_modes_fly_the_same_world_motion_with_different_body_commands(yaw_mode):
    task = OrbitTask(Cylinder(1.0, 4.0), 1, 0, 1.5, 0.0, 2.0, 0.0, revolutions=0.5)
    pilot = PilotParams(**{**PilotParams.preset("expert").to_dict(), "yaw_mode": yaw_mode})
    flight = fly(task, pilot, seed=2, sim_rate_hz=50.0)
    assert flight.completed
    body = flight.command_body[len(flight) // 3:]
    forward, left = np.abs(body[:, 0]).mean(), np.abs(body[:, 1]).mean()
    if yaw_mode == "face_travel":
        assert forward > 3 * left
    else:
        assert left > 2 * forward


# ------------------------------------------------------------------ determinism
def test_same_seed_same_flight_and_different_seed_differs():
    task = OrbitTask(_small("box", True), 1, 1, 1.5, 0.0, 1.0, 1.0, revolutions=0.5)
    pilot = PilotParams.preset("novice")
    a = fly(task, pilot, seed=21, sim_rate_hz=50.0)
    b = fly(task, pilot, seed=21, sim_rate_hz=50.0)
    c = fly(task, pilot, seed=22, sim_rate_hz=50.0)
    for name in ("t", "command_world", "command_body", "position", "velocity", "yaw"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    n = min(len(a), len(c))
    assert not np.array_equal(a.command_world[:n], c.command_world[:n])


def test_pilot_params_random_is_seeded_varied_and_round_trips():
    a = PilotParams.random(3)
    assert a == PilotParams.random(3)
    cohort = [PilotParams.random(s) for s in range(40)]
    assert len({p.skill for p in cohort}) == 4
    assert len({p.cruise_speed_mps for p in cohort}) == 40
    assert all(10.0 <= p.sample_rate_hz <= 50.0 for p in cohort)
    assert PilotParams.from_dict(a.to_dict()) == a
    assert PilotParams.random(1, skill="expert").skill is Skill.EXPERT


def test_pilot_params_reject_bad_values():
    base = PilotParams.preset("intermediate").to_dict()
    for key, bad, match in [
        ("sample_rate_hz", 100.0, "sample_rate_hz"),
        ("yaw_mode", "sideways", "yaw_mode"),
        ("skill", "ace", "unknown skill"),
        ("deadzone", 0.7, "deadzone"),
        ("quantisation_bits", 1, "quantisation_bits"),
        ("correction_gain", 0.0, "correction_gain"),
        ("reaction_delay_s", float("nan"), "reaction_delay_s"),
    ]:
        with pytest.raises(ValueError, match=match):
            PilotParams(**{**base, key: bad})
    with pytest.raises(ValueError, match="unknown pilot parameter"):
        PilotParams.from_dict({**base, "hat": 1})


# ------------------------------------------------------------------ joystick
def test_quantisation_has_256_levels_and_the_deadzone_zeroes_small_deflections():
    u = np.linspace(-1.2, 1.2, 20001)
    q = quantise_stick(u, 8)
    assert len(np.unique(q)) == 256
    assert q.min() == -1.0 and q.max() == 1.0
    np.testing.assert_allclose(np.diff(np.unique(q)), 2.0 / 255.0)
    out = joystick_from_hand(u, 0.1)
    assert np.all(out[np.abs(u) < 0.1 - 2.0 / 255.0] == 0.0)
    assert np.all(np.abs(out[np.abs(u) > 0.1 + 2.0 / 255.0]) > 0.0)
    np.testing.assert_allclose(apply_deadzone([1.0, -1.0, 0.55], 0.1), [1.0, -1.0, 0.5])


def test_pilot_stick_is_quantised_and_deadzoned():
    task = OrbitTask(Cylinder(1.0, 4.0), 1, 0, 1.5, 0.0, 2.0, 0.0, revolutions=0.25)
    params = PilotParams.preset("novice")
    pilot = SimulatedPilot(params, task, TUM_SIMULATOR, seed=1)
    quad = Quadrotor(TUM_SIMULATOR, Scene((task.primitive,)), seed=1)
    state = quad.initial_state(task.intended_point(0.0))
    allowed = np.unique(joystick_from_hand(quantise_stick(np.linspace(-1, 1, 5001)),
                                           params.deadzone))
    sticks = []
    dt = 1.0 / params.sample_rate_hz
    for k in range(200):
        cmd = pilot.step(k * dt, state)
        sticks.append(pilot.stick)
        np.testing.assert_allclose(
            cmd.as_array(),
            pilot.stick * [2.0, 2.0, TUM_SIMULATOR.max_vertical_speed_mps,
                           TUM_SIMULATOR.max_yaw_rate_radps],
        )
        state = quad.step(state, cmd, dt)
    sticks = np.array(sticks)
    assert np.all(np.isin(sticks, allowed))
    assert np.any(sticks == 0.0) and np.any(sticks != 0.0)
    assert len(np.unique(sticks)) <= 256


# ------------------------------------------------------------------ hand-over
def test_hand_over_then_take_back_completes():
    task = OrbitTask(Cylinder(1.0, 4.0), -1, 0, 1.5, 0.0, 2.0, 0.0, revolutions=0.75)
    params = PilotParams.preset("intermediate")
    pilot = SimulatedPilot(params, task, TUM_SIMULATOR, seed=9)
    quad = Quadrotor(TUM_SIMULATOR, Scene((task.primitive,)), seed=9)
    state = quad.initial_state(task.intended_point(0.0))
    dt = 1.0 / params.sample_rate_hz
    t = 0.0
    for _ in range(int(4.0 / dt)):  # fly by hand for 4 s
        cmd = pilot.step(t, state)
        assert isinstance(cmd, Command)
        for _ in range(5):
            state = quad.step(state, cmd, dt / 5)
        t += dt
    progress_before = pilot.progress_rad
    assert progress_before > 0.2
    pilot.hand_over()
    assert not pilot.engaged
    # An "autopilot" carries on round the orbit: the true tangent at the current angle.
    for _ in range(int(4.0 / dt)):
        assert pilot.step(t, state) is None
        assert np.all(pilot.stick == 0.0)
        phi = task.orbit_angle(state.position.reshape(1, 3))[0]
        v = 0.8 * task.tangent(np.array([phi]))[0]
        cmd = command_from_world_velocity(v, state.yaw)
        for _ in range(5):
            state = quad.step(state, cmd, dt / 5)
        t += dt
    assert pilot.progress_rad > progress_before + 0.5  # it kept watching
    pilot.take_back()
    for _ in range(int(60.0 / dt)):
        cmd = pilot.step(t, state)
        if pilot.done:
            break
        assert isinstance(cmd, Command)
        for _ in range(5):
            state = quad.step(state, cmd, dt / 5)
        t += dt
    assert pilot.done and not state.collided
    assert pilot.progress_rad >= task.total_angle_rad
    # Where it ended is where the task ends (within the pilot's reaction).
    end = task.intended_point(task.total_angle_rad)
    assert np.linalg.norm(state.position - end) < 1.0


# ------------------------------------------------------------------ intermittent pilots
def _upright_cylinder_task():
    return OrbitTask(Cylinder(1.0, 5.0, Pose.identity()), 1, 1, 1.8, 0.0, 1.0, 1.5, 1.0)


def test_steady_style_is_the_pilot_drawn_before_styles_existed():
    for skill in SKILLS:
        a = PilotParams.random(np.random.default_rng(5), skill)
        b = PilotParams.random(np.random.default_rng(5), skill, style="steady")
        c = PilotParams.random(np.random.default_rng(5), skill, style="intermittent")
        assert a == b
        assert a.intermittent_s == a.pause_rate_hz == a.finish_margin_rad == 0.0
        assert c.intermittent_s > 0.0 and c.perception_error_m > 0.0 and c.pause_rate_hz > 0.0
        # Only the intermittent fields differ.
        assert (c.reaction_delay_s, c.tremor_std, c.yaw_mode) == (
            a.reaction_delay_s, a.tremor_std, a.yaw_mode)
    with pytest.raises(ValueError, match="style"):
        PilotParams.random(1, "novice", style="wobbly")


@pytest.mark.parametrize("field,value", [
    ("intermittent_s", -0.1), ("intermittent_s", 5.0), ("perception_error_m", float("nan")),
    ("pause_rate_hz", 2.0), ("finish_margin_rad", 4.0),
])
def test_intermittent_fields_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        PilotParams(**{**PilotParams.preset("novice").to_dict(), field: value})
    with pytest.raises(ValueError, match="pause_s"):
        PilotParams(**{**PilotParams.preset("novice").to_dict(), "pause_rate_hz": 0.1})


def test_intermittent_pilots_weave_and_fly_further_than_steady_ones():
    task = OrbitTask(Cylinder(0.8, 5.0, Pose.identity()), 1, 1, 2.4, 0.0, 1.0, 1.5, 1.0)
    ratios = {}
    for style in ("steady", "intermittent"):
        r = []
        for seed in range(8):
            if len(r) == 4:
                break
            pilot = PilotParams.random(np.random.default_rng(seed), "intermediate", style=style)
            f = fly(task, pilot, seed=seed)
            if f.collided:  # weaving close to the surface sometimes touches it, as people do
                assert style == "intermittent"
                continue
            assert f.completed
            r.append(f.path_length_m / task.path_length_m())
        assert len(r) >= 3
        ratios[style] = float(np.mean(r))
    assert ratios["steady"] < 1.1
    assert ratios["intermittent"] > ratios["steady"] + 0.1


def test_intermittent_correction_is_held_between_rereads():
    pilot = PilotParams(**{**PilotParams.preset("skilled").to_dict(), "intermittent_s": 1.0,
                           "tremor_std": 0.0, "perception_error_m": 0.3})
    sim = SimulatedPilot(pilot, _upright_cylinder_task(), seed=3)
    quad = Quadrotor(TUM_SIMULATOR)
    state = quad.initial_state(position=_upright_cylinder_task().intended_path(0.0)[0])
    held = []
    for k in range(60):
        t = k / pilot.sample_rate_hz
        sim.step(t, state)
        held.append(sim._correction)
    changes = sum(a != b for a, b in zip(held[:-1], held[1:], strict=True))
    assert changes == 1  # 60 samples at 30 Hz = 2 s: re-read at t=0 and t=1 only


def test_finish_margin_flies_past_the_end_by_hand_not_after_an_autopilot():
    task = _upright_cylinder_task()
    base = PilotParams.preset("skilled")
    margin = PilotParams(**{**base.to_dict(), "finish_margin_rad": 0.5})
    a = fly(task, base, seed=2)
    b = fly(task, margin, seed=2)
    assert a.completed and b.completed
    assert a.orbit_angle[-1] < task.total_angle_rad + 0.15
    assert task.total_angle_rad + 0.05 < b.orbit_angle[-1] <= task.total_angle_rad + 1.0 + 0.15
    # Handed over once: the revolution the autopilot reports is not in doubt.
    sim = SimulatedPilot(margin, task, seed=2)
    sim.hand_over()
    sim.take_back()
    assert sim._finish_rad > task.total_angle_rad and sim._assisted


def test_pauses_let_go_of_the_sticks_and_cost_time_not_distance():
    task = _upright_cylinder_task()
    base = PilotParams.preset("skilled")
    paused = PilotParams(**{**base.to_dict(), "pause_rate_hz": 0.2, "pause_s": 2.0})
    a, b = fly(task, base, seed=4), fly(task, paused, seed=4)
    assert a.completed and b.completed
    assert b.duration_s > a.duration_s + 3.0
    assert abs(b.path_length_m - a.path_length_m) < 0.15 * a.path_length_m
