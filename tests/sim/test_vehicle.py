"""Tests of the velocity-controlled quadrotor: limits, step response, drag and wind,
collisions without tunnelling, ground contact, determinism, and a RotorPy cross-check."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest

from autocomplete3d.sim.vehicle import (
    ARDRONE2,
    GRAVITY_MPS2,
    PRESETS,
    TUM_SIMULATOR,
    Command,
    Quadrotor,
    VehicleParams,
    VehicleState,
    Wind,
    body_from_world,
    command_from_world_velocity,
    world_from_body,
)
from autocomplete3d.sim.world import Box, Cylinder, Pose, Scene

DT = 0.02


def fly(quad: Quadrotor, state: VehicleState, command: Command, duration: float, dt: float = DT):
    """Hold ``command`` for ``duration`` s; return the list of states after each step."""
    states = []
    for _ in range(round(duration / dt)):
        state = quad.step(state, command, dt)
        states.append(state)
    return states


def first_time_at_or_above(times: np.ndarray, values: np.ndarray, level: float) -> float:
    idx = np.flatnonzero(values >= level)
    assert idx.size, f"never reached {level}"
    return float(times[idx[0]])


# ------------------------------------------------------------------------ presets, values
def test_presets_carry_the_issue_limits():
    assert set(PRESETS) == {"tum_simulator", "ardrone2"}
    assert PRESETS["tum_simulator"] is TUM_SIMULATOR and PRESETS["ardrone2"] is ARDRONE2
    assert TUM_SIMULATOR.max_horizontal_speed_mps == 2.0
    assert TUM_SIMULATOR.max_vertical_speed_mps == 0.5
    assert TUM_SIMULATOR.max_yaw_rate_radps == 1.5
    assert TUM_SIMULATOR.max_tilt_rad == 0.5
    assert ARDRONE2.max_tilt_rad == pytest.approx(math.radians(12.0))
    assert ARDRONE2.max_vertical_speed_mps == 0.7
    assert ARDRONE2.max_yaw_rate_radps == pytest.approx(math.radians(100.0))
    for p in PRESETS.values():
        assert (p.camera_hfov_deg, p.camera_vfov_deg) == (73.5, 58.5)
        assert 0.2 <= p.radius_m <= 0.4
    # The simulator responds faster than the real drone.
    assert TUM_SIMULATOR.horizontal_time_constant_s < ARDRONE2.horizontal_time_constant_s


@pytest.mark.parametrize(
    "field, value",
    [
        ("max_horizontal_speed_mps", -1.0),
        ("max_vertical_speed_mps", 0.0),
        ("max_tilt_rad", 2.0),
        ("horizontal_time_constant_s", float("nan")),
        ("drag_per_s", -0.1),
        ("radius_m", 0.0),
        ("camera_hfov_deg", 200.0),
        ("max_landing_speed_mps", float("inf")),
    ],
)
def test_params_reject_bad_values_naming_them(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(TUM_SIMULATOR, **{field: value})


def test_params_defaults_and_name():
    p = VehicleParams("custom", 1.0, 0.5, 1.0, 0.3, 0.5, 0.3, 0.2, 0.1, 0.25)
    assert (p.camera_hfov_deg, p.camera_vfov_deg, p.tilt_time_constant_s) == (73.5, 58.5, 0.1)
    assert p.max_horizontal_accel_mps2 == pytest.approx(GRAVITY_MPS2 * math.tan(0.3))
    with pytest.raises(ValueError, match="name"):
        VehicleParams("", 1.0, 0.5, 1.0, 0.3, 0.5, 0.3, 0.2, 0.1, 0.25)


def test_command_and_state_validation():
    with pytest.raises(ValueError, match="vx"):
        Command(vx=float("nan"))
    with pytest.raises(ValueError, match="yaw_rate"):
        Command(yaw_rate=float("inf"))
    np.testing.assert_array_equal(Command(1, 2, 3, 4).as_array(), [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(Command.hover().as_array(), np.zeros(4))
    with pytest.raises(ValueError, match="position"):
        VehicleState(t=0.0, position=[0.0, 0.0], velocity=np.zeros(3), yaw=0.0)
    with pytest.raises(ValueError, match="velocity"):
        VehicleState(t=0.0, position=np.zeros(3), velocity=[0.0, np.nan, 0.0], yaw=0.0)
    s = VehicleState(t=0.0, position=[1.0, 2.0, 3.0], velocity=np.zeros(3), yaw=3 * math.pi)
    assert -math.pi <= s.yaw < math.pi and math.isclose(abs(s.yaw), math.pi)
    with pytest.raises(ValueError):
        s.position[0] = 5.0  # read-only: a frozen state cannot be edited in place
    with pytest.raises(ValueError, match="gust_std_mps"):
        Wind(gust_std_mps=-1.0)


def test_step_rejects_bad_input():
    quad = Quadrotor(TUM_SIMULATOR)
    s = quad.initial_state([0.0, 0.0, 1.0])
    for dt in (0.0, -0.02, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="dt"):
            quad.step(s, Command(), dt)
    with pytest.raises(ValueError, match="command"):
        quad.step(s, np.array([1.0, 0.0, 0.0, 0.0]), DT)
    # A command whose fields were forced to NaN past validation is still refused.
    bad = Command()
    object.__setattr__(bad, "vx", float("nan"))
    with pytest.raises(ValueError, match="finite"):
        quad.step(s, bad, DT)
    with pytest.raises(ValueError, match="params"):
        Quadrotor({"name": "x"})


# ------------------------------------------------------------------------------- frames
def test_frame_conversions_round_trip_and_batch():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    yaw = rng.uniform(-np.pi, np.pi, size=50)
    w = world_from_body(v, yaw)
    np.testing.assert_allclose(body_from_world(w, yaw), v, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), np.linalg.norm(v, axis=1))
    np.testing.assert_allclose(w[:, 2], v[:, 2])
    # Batch equals single.
    for i in (0, 17, 49):
        np.testing.assert_allclose(world_from_body(v[i], yaw[i]), w[i], atol=1e-12)
    # Body x forward at yaw 90 deg points world north (+y); body y left points west (-x).
    np.testing.assert_allclose(world_from_body([1.0, 0, 0], np.pi / 2), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(world_from_body([0, 1.0, 0], np.pi / 2), [-1, 0, 0], atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        world_from_body(np.zeros((4, 2)), 0.0)
    with pytest.raises(ValueError, match="broadcast"):
        world_from_body(np.zeros((4, 3)), np.zeros(3))


def test_command_from_world_velocity_flies_that_velocity():
    quad = Quadrotor(TUM_SIMULATOR)
    s = quad.initial_state([0.0, 0.0, 2.0], yaw=0.7)
    target = np.array([-0.6, 0.9, 0.3])
    cmd = command_from_world_velocity(target, s.yaw)
    assert math.hypot(cmd.vx, cmd.vy) == pytest.approx(math.hypot(-0.6, 0.9))
    s = fly(quad, s, cmd, 3.0)[-1]
    np.testing.assert_allclose(s.velocity, target, atol=1e-3)


# ------------------------------------------------------------------------------ limits
@pytest.mark.parametrize("params", [TUM_SIMULATOR, ARDRONE2], ids=lambda p: p.name)
def test_commands_are_clipped_to_the_limits(params):
    quad = Quadrotor(params)
    s = quad.initial_state([0.0, 0.0, 50.0])
    # A diagonal horizontal command far above the limit is clipped by its norm.
    states = fly(quad, s, Command(vx=10.0, vy=10.0, vz=5.0), 6.0)
    v = states[-1].velocity
    assert math.hypot(v[0], v[1]) == pytest.approx(params.max_horizontal_speed_mps, rel=1e-3)
    assert v[0] == pytest.approx(v[1], rel=1e-6)  # direction kept
    assert v[2] == pytest.approx(params.max_vertical_speed_mps, rel=1e-3)
    speeds = np.array([math.hypot(st.velocity[0], st.velocity[1]) for st in states])
    assert speeds.max() <= params.max_horizontal_speed_mps * (1 + 1e-9)
    climb = np.array([st.velocity[2] for st in states])
    assert climb.max() <= params.max_vertical_speed_mps * (1 + 1e-9)
    # Yaw rate.
    states = fly(quad, states[-1], Command(yaw_rate=-20.0), 2.0)
    rates = np.array([st.yaw_rate for st in states])
    assert rates[-1] == pytest.approx(-params.max_yaw_rate_radps, rel=1e-3)
    assert np.abs(rates).max() <= params.max_yaw_rate_radps * (1 + 1e-9)


@pytest.mark.parametrize("params", [TUM_SIMULATOR, ARDRONE2], ids=lambda p: p.name)
def test_horizontal_acceleration_is_tilt_limited(params):
    quad = Quadrotor(params)
    states = [quad.initial_state([0.0, 0.0, 5.0], yaw=0.3)]
    states += fly(quad, states[0], Command(vx=-params.max_horizontal_speed_mps), 3.0, dt=0.005)
    thrust = np.array([s.horizontal_thrust_mps2 for s in states])
    a_max = GRAVITY_MPS2 * math.tan(params.max_tilt_rad)
    assert np.linalg.norm(thrust, axis=1).max() <= a_max * (1 + 1e-12)
    # A full-speed step asks for more than the tilt allows, so the tilt saturates ...
    assert params.max_horizontal_speed_mps / params.horizontal_time_constant_s > a_max
    assert np.linalg.norm(thrust, axis=1).max() == pytest.approx(a_max, rel=0.03)
    tilt = np.hypot([s.roll_rad for s in states], [s.pitch_rad for s in states])
    assert tilt.max() <= params.max_tilt_rad * (1 + 1e-9)
    assert min(s.pitch_rad for s in states) < -0.95 * params.max_tilt_rad  # nose up: backwards
    # ... and the velocity obeys dv/dt = thrust - k v (still air).
    v = np.array([s.velocity[:2] for s in states])
    accel = np.diff(v, axis=0) / 0.005
    mid = 0.5 * (thrust[1:] + thrust[:-1]) - params.drag_per_s * 0.5 * (v[1:] + v[:-1])
    np.testing.assert_allclose(accel, mid, atol=0.02 * a_max)


def test_drag_sets_the_terminal_speed_at_full_tilt():
    params = dataclasses.replace(ARDRONE2, max_horizontal_speed_mps=50.0, drag_per_s=0.5)
    quad = Quadrotor(params)
    s = fly(quad, quad.initial_state([0.0, 0.0, 5.0]), Command(vx=50.0), 20.0)[-1]
    terminal = params.max_horizontal_accel_mps2 / params.drag_per_s
    assert s.velocity[0] == pytest.approx(terminal, rel=1e-3)
    # Without drag the same drone is still accelerating at full tilt.
    quad = Quadrotor(dataclasses.replace(params, drag_per_s=0.0))
    s = fly(quad, quad.initial_state([0.0, 0.0, 5.0]), Command(vx=50.0), 20.0)[-1]
    expected = params.max_horizontal_accel_mps2 * (20.0 - params.tilt_time_constant_s)
    assert s.velocity[0] == pytest.approx(expected, rel=1e-6)


# ------------------------------------------------------------------------ step response
def test_ardrone2_step_reaches_95_percent_in_about_1_7_s():
    quad = Quadrotor(ARDRONE2)
    states = fly(quad, quad.initial_state([0.0, 0.0, 1.0]), Command(vx=1.0), 4.0)
    t = np.array([s.t for s in states])
    vx = np.array([s.velocity[0] for s in states])
    assert first_time_at_or_above(t, vx, 0.95) == pytest.approx(1.7, abs=0.03)
    assert vx.max() <= 1.005  # at most a trace of overshoot
    assert np.abs([s.velocity[1] for s in states]).max() < 1e-12


@pytest.mark.parametrize("params", [TUM_SIMULATOR, ARDRONE2], ids=lambda p: p.name)
def test_small_step_matches_the_closed_form_second_order_response(params):
    """Away from the tilt limit: tau_tilt s^2 + (1 + k tau_tilt) s + 1/tau_h, unit gain."""
    quad = Quadrotor(params)
    states = fly(quad, quad.initial_state([0.0, 0.0, 1.0]), Command(vy=0.2), 3.0)
    t = np.array([s.t for s in states])
    k, tau, tau_a = (params.drag_per_s, params.horizontal_time_constant_s,
                     params.tilt_time_constant_s)
    p1, p2 = np.roots([1.0, 1.0 / tau_a + k, 1.0 / (tau * tau_a)]).astype(complex)
    expected = 0.2 * (1 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)).real
    np.testing.assert_allclose([s.velocity[1] for s in states], expected, atol=1e-9)
    # The tilt starts level and leans left to push left (negative roll), with no pitch.
    assert states[0].roll_rad < 0.0 and abs(states[0].pitch_rad) < 1e-12
    assert abs(states[0].horizontal_thrust_mps2[1]) < 0.2 / tau  # lagged, not instant


def test_tum_simulator_responds_faster_than_the_real_drone():
    times = {}
    for params in (TUM_SIMULATOR, ARDRONE2):
        quad = Quadrotor(params)
        states = fly(quad, quad.initial_state([0.0, 0.0, 1.0]), Command(vx=1.0), 4.0)
        t = np.array([s.t for s in states])
        times[params.name] = first_time_at_or_above(t, np.array([s.velocity[0] for s in states]),
                                                    0.95)
    assert times["tum_simulator"] < 0.5 * times["ardrone2"]


@pytest.mark.parametrize("params", [TUM_SIMULATOR, ARDRONE2], ids=lambda p: p.name)
def test_response_is_consistent_across_step_sizes(params):
    """Exact discretisation: dt = 0.1 s is stable and agrees with dt = 0.005 s."""
    cmd = Command(vx=2.0, vy=-1.0, vz=0.4, yaw_rate=0.8)
    ends = []
    for dt in (0.005, 0.1):
        quad = Quadrotor(params)
        s = quad.initial_state([0.0, 0.0, 10.0])
        traj = fly(quad, s, cmd, 3.0, dt=dt)
        ends.append(traj[-1])
        assert np.all(np.isfinite([st.position for st in traj]))
    fine, coarse = ends
    np.testing.assert_allclose(coarse.velocity, fine.velocity, atol=0.05)
    np.testing.assert_allclose(coarse.position, fine.position, atol=0.12)
    assert coarse.yaw == pytest.approx(fine.yaw, abs=1e-9)
    assert coarse.t == pytest.approx(3.0)


def test_body_command_turns_with_the_drone():
    """Forward flight while yawing at a constant rate traces a circle of radius v / r."""
    params = dataclasses.replace(TUM_SIMULATOR, yaw_time_constant_s=0.01, max_tilt_rad=1.2,
                                 horizontal_time_constant_s=0.05, tilt_time_constant_s=0.01)
    quad = Quadrotor(params)
    s = quad.initial_state([0.0, 0.0, 3.0])
    states = fly(quad, s, Command(vx=1.0, yaw_rate=1.0), 2 * math.pi, dt=0.01)
    p = np.array([st.position for st in states[100:]])  # after the short transient
    centre = np.array([0.0, 1.0])
    r = np.linalg.norm(p[:, :2] - centre, axis=1)
    np.testing.assert_allclose(r, 1.0, atol=0.06)


# --------------------------------------------------------------------------------- wind
def test_steady_wind_makes_the_drone_drift():
    w = np.array([1.5, -0.5, 0.0])
    quad = Quadrotor(ARDRONE2, wind=Wind(mean_mps=w))
    s = fly(quad, quad.initial_state([0.0, 0.0, 3.0]), Command.hover(), 6.0)[-1]
    expected = ARDRONE2.horizontal_time_constant_s * ARDRONE2.drag_per_s * w
    np.testing.assert_allclose(s.velocity[:2], expected[:2], atol=1e-3)
    np.testing.assert_allclose(s.wind_mps, w)


def test_gusts_are_deterministic_per_seed_and_have_their_std():
    wind = Wind(mean_mps=[1.0, 0.0, 0.0], gust_std_mps=0.8, gust_time_constant_s=0.5)

    def run(seed):
        quad = Quadrotor(TUM_SIMULATOR, wind=wind, seed=seed)
        s = quad.initial_state([0.0, 0.0, 20.0])
        return fly(quad, s, Command(vx=0.5, yaw_rate=0.2), 120.0, dt=0.05)

    a, b, c = run(7), run(7), run(8)
    pa = np.array([s.position for s in a])
    np.testing.assert_array_equal(pa, np.array([s.position for s in b]))
    assert np.abs(pa - np.array([s.position for s in c])).max() > 0.1
    gust = np.array([s.wind_mps for s in a]) - wind.mean_mps
    np.testing.assert_allclose(gust.std(axis=0), 0.8, rtol=0.15)
    # The mean of an OU process over T has std ~ sigma * sqrt(2 tau / T): allow 4.5 of those.
    mean_tol = 4.5 * 0.8 * math.sqrt(2 * 0.5 / 120.0)
    np.testing.assert_allclose(gust.mean(axis=0), 0.0, atol=mean_tol)


# --------------------------------------------------------------------- collisions, ground
def _pillar_scene() -> Scene:
    return Scene(
        primitives=(
            Cylinder(1.0, 5.0, Pose.from_axis([5.0, 0.0, 0.0], [0, 0, 1])),
            Box(0.4, 0.4, 3.0, Pose.from_axis([-4.0, 4.0, 0.0], [0, 0, 1])),
        ),
        ground_z=0.0,
    )


def test_flying_into_a_cylinder_stops_at_the_surface():
    scene = _pillar_scene()
    quad = Quadrotor(TUM_SIMULATOR, scene=scene)
    states = fly(quad, quad.initial_state([0.0, 0.0, 2.0]), Command(vx=2.0), 6.0)
    hit = next(i for i, s in enumerate(states) if s.collided)
    s = states[hit]
    np.testing.assert_array_equal(s.velocity, np.zeros(3))
    clearance = float(scene.signed_distance(s.position.reshape(1, 3))[0])
    assert TUM_SIMULATOR.radius_m - 1e-9 <= clearance <= TUM_SIMULATOR.radius_m + 0.01
    # It stays stopped and never gets closer.
    for later in states[hit:]:
        assert later.collided
        np.testing.assert_array_equal(later.position, s.position)
    assert states[-1].t == pytest.approx(6.0)
    assert not any(st.collided for st in states[:hit])


@pytest.mark.parametrize("thickness", [0.02, 0.1])
def test_no_tunnelling_through_a_thin_wall_at_large_steps(thickness):
    # A thin wall across the path; each step moves 1 m, ten times the wall thickness.
    wall = Box(thickness, 20.0, 10.0, Pose.from_axis([3.05, 0.0, 0.0], [0, 0, 1]))
    scene = Scene(primitives=(wall,), ground_z=0.0)
    params = dataclasses.replace(TUM_SIMULATOR, max_horizontal_speed_mps=10.0, max_tilt_rad=1.4,
                                 horizontal_time_constant_s=0.04, tilt_time_constant_s=0.01)
    quad = Quadrotor(params, scene=scene)
    states = fly(quad, quad.initial_state([0.0, 0.0, 2.0]), Command(vx=10.0), 1.0, dt=0.1)
    xs = np.array([s.position[0] for s in states])
    assert xs.max() < 3.05 - thickness / 2
    assert states[-1].collided
    wall_clearance = scene.signed_distance(np.array([s.position for s in states]))
    assert wall_clearance.min() >= params.radius_m - 1e-9
    # Without the wall the same flight goes far past it.
    free = Quadrotor(params)
    end = fly(free, free.initial_state([0.0, 0.0, 2.0]), Command(vx=10.0), 1.0, dt=0.1)[-1]
    assert end.position[0] > 8.0 and not end.collided


def test_random_flights_never_enter_obstacles_or_the_ground():
    """Seeded flights aimed at random primitives (and the ground), with noisy commands."""
    scene = Scene.random(seed=3, n=3)
    rng = np.random.default_rng(11)
    crashes = 0
    for episode in range(16):
        params = (TUM_SIMULATOR, ARDRONE2)[episode % 2]
        quad = Quadrotor(params, scene=scene, seed=episode)
        s = None
        while s is None:
            try:
                s = quad.initial_state(np.r_[rng.uniform(-20, 20, 2), rng.uniform(0.5, 5.0)])
            except ValueError:
                s = None
        target = scene.primitives[episode % 3].centroid() + rng.normal(0.0, 1.0, 3)
        dt = (0.02, 0.1)[episode % 4 // 2]
        for _ in range(round(20.0 / dt)):
            v = target - s.position
            v = 3.0 * v / max(np.linalg.norm(v), 1e-9) + rng.normal(0.0, 0.5, 3)
            s = quad.step(s, command_from_world_velocity(v, s.yaw, rng.uniform(-2, 2)), dt)
            assert s.position[2] >= scene.ground_z
            clearance = float(scene.signed_distance(s.position.reshape(1, 3))[0])
            # Every state is clear by the radius (sampled, then bisected, on the chord).
            assert clearance >= params.radius_m - 1e-9
            if s.collided:
                crashes += 1
                break
    assert crashes >= 12  # the flights did reach the obstacles and stopped at their surface


class _CountingScene:
    """The real scene, counting distance evaluations (one per primitive queried)."""

    def __init__(self, scene: Scene):
        self.scene, self.ground_z, self.queries = scene, scene.ground_z, 0
        self.primitives = tuple(_CountingPrimitive(p, self) for p in scene.primitives)

    def signed_distance(self, points):
        self.queries += len(self.primitives)
        return self.scene.signed_distance(points)


class _CountingPrimitive:
    def __init__(self, primitive, counter: _CountingScene):
        self.primitive, self.counter = primitive, counter

    def signed_distance(self, points):
        self.counter.queries += 1
        return self.primitive.signed_distance(points)


def test_reusing_clearance_gives_the_same_flight_with_fewer_queries():
    up = [0, 0, 1]
    scene = Scene(primitives=(Cylinder(2.0, 6.0, Pose.from_axis([0.0, 0.0, 0.0], up)),
                              Box(1.0, 1.0, 3.0, Pose.from_axis([6.0, 0.0, 0.0], up))),
                  ground_z=0.0)
    runs = {}
    for reuse in (False, True):
        counted = _CountingScene(scene)
        quad = Quadrotor(TUM_SIMULATOR, scene=counted, reuse_clearance=reuse)
        s = quad.initial_state([3.0, 0.0, 2.0], yaw=math.pi / 2)
        # Orbit at 1 m clearance, then turn in and hit the cylinder.
        states = fly(quad, s, Command(vx=1.5, yaw_rate=0.5), 10.0)
        states += fly(quad, states[-1], Command(vy=1.0), 3.0)
        runs[reuse] = (np.array([st.position for st in states]), counted.queries,
                       [st.collided for st in states])
    np.testing.assert_array_equal(runs[True][0], runs[False][0])
    assert runs[True][2] == runs[False][2] and runs[True][2][-1]
    assert runs[True][1] < 0.3 * runs[False][1]


def test_soft_landing_is_not_a_crash_and_the_ground_is_solid():
    quad = Quadrotor(TUM_SIMULATOR)  # no scene: the ground is z = 0
    states = fly(quad, quad.initial_state([0.0, 0.0, 1.0]), Command(vz=-0.5), 5.0)
    zs = np.array([s.position[2] for s in states])
    assert zs.min() == 0.0
    assert not any(s.collided for s in states)
    assert states[-1].velocity[2] == 0.0
    # It can take off again.
    up = fly(quad, states[-1], Command(vz=0.5), 2.0)[-1]
    assert up.position[2] > 0.5 and not up.collided


def test_hard_ground_impact_is_a_crash():
    params = dataclasses.replace(TUM_SIMULATOR, max_vertical_speed_mps=3.0,
                                 max_landing_speed_mps=1.0)
    scene = Scene(primitives=(), ground_z=-2.0)
    quad = Quadrotor(params, scene=scene)
    states = fly(quad, quad.initial_state([0.0, 0.0, 3.0]), Command(vx=1.0, vz=-3.0), 4.0)
    assert states[-1].collided
    assert min(s.position[2] for s in states) == -2.0
    np.testing.assert_array_equal(states[-1].velocity, np.zeros(3))


def test_initial_state_must_be_free():
    quad = Quadrotor(TUM_SIMULATOR, scene=_pillar_scene())
    with pytest.raises(ValueError, match="obstacle"):
        quad.initial_state([5.0, 0.0, 2.0])  # inside the cylinder
    with pytest.raises(ValueError, match="obstacle"):
        quad.initial_state([6.1, 0.0, 2.0])  # 0.1 m from its surface, radius 0.3
    with pytest.raises(ValueError, match="below the ground"):
        quad.initial_state([0.0, 0.0, -0.1])
    s = quad.initial_state([0.0, 0.0, 0.0], yaw=1.0, t=3.0)
    assert (s.t, s.yaw, s.collided) == (3.0, 1.0, False)


# --------------------------------------------------------------------- RotorPy cross-check
@pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None, reason="rotorpy not installed")
@pytest.mark.parametrize("params", [TUM_SIMULATOR, ARDRONE2], ids=lambda p: p.name)
def test_step_response_matches_rotorpy(params):
    """RotorPy's rigid-body quadrotor (motors, attitude PD loop, thrust vectoring) with its
    ``cmd_vel`` loop tuned to our time constants: velocity gain 1 / tau_h, attitude loop
    critically damped with the same lag as ours. The 10-90 % and 95 % times of a horizontal
    velocity step agree within 15 % (measured: within 7 %)."""
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    step = 0.3  # small, so neither model reaches its tilt limit
    omega = 2.0 / params.tilt_time_constant_s  # critically damped PD with ~tau_tilt lag
    qp = dict(quad_params, k_v=1.0 / params.horizontal_time_constant_s,
              kp_att=omega**2, kd_att=2.0 * omega)
    hover = math.sqrt(qp["mass"] * 9.81 / 4 / qp["k_eta"])
    init = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    rp = Multirotor(qp, initial_state=init, control_abstraction="cmd_vel", aero=False)
    dt, duration = 0.01, 4 * params.horizontal_time_constant_s
    n = round(duration / dt)
    t = dt * np.arange(1, n + 1)
    s = {k: v.copy() for k, v in init.items()}
    v_rp = np.empty(n)
    for i in range(n):
        s = rp.step(s, {"cmd_v": np.array([step, 0.0, 0.0])}, dt)
        v_rp[i] = s["v"][0]
    quad = Quadrotor(params)
    v_us = np.array([st.velocity[0] for st in fly(quad, quad.initial_state([0, 0, 1.0]),
                                                   Command(vx=step), duration, dt=dt)])

    def rise(v):
        return (first_time_at_or_above(t, v, 0.9 * step) - first_time_at_or_above(t, v, 0.1 * step),
                first_time_at_or_above(t, v, 0.95 * step))

    (r_us, t95_us), (r_rp, t95_rp) = rise(v_us), rise(v_rp)
    assert r_us == pytest.approx(r_rp, rel=0.15)
    assert t95_us == pytest.approx(t95_rp, rel=0.15)
    assert abs(v_rp[-1] - step) < 0.05 * step and abs(v_us[-1] - step) < 0.05 * step
