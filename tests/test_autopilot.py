"""Autopilot: tracking a timed helix on the real vehicle model, no jolt, progress not clock,
slowing down and hovering at the end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.autopilot import (
    Autopilot,
    AutopilotConfig,
    AutopilotStatus,
    Trajectory,
)
from autocomplete3d.sim.vehicle import (
    ARDRONE2,
    TUM_SIMULATOR,
    Quadrotor,
    Wind,
    world_from_body,
)

DT = 0.02


def helix(radius=4.0, climb_per_rev=2.0, revs=1.0, z0=2.0, n=500, centre=(0.0, 0.0)):
    s = np.linspace(0.0, 2.0 * math.pi * revs, n)
    return np.column_stack([centre[0] + radius * np.cos(s), centre[1] + radius * np.sin(s),
                            z0 + climb_per_rev * s / (2.0 * math.pi)])


def fly(ap, quad, state, steps, dt=DT):
    """Run the autopilot for ``steps`` ticks; returns states, outputs, world commands."""
    states, outs, cmds = [state], [], []
    for _ in range(steps):
        out = ap.step(state.t, state)
        outs.append(out)
        c = out.command
        cmds.append(world_from_body([c.vx, c.vy, c.vz], state.yaw))
        state = quad.step(state, c, dt)
        states.append(state)
    return states, outs, np.array(cmds)


@pytest.mark.parametrize("vehicle", [TUM_SIMULATOR, ARDRONE2], ids=lambda v: v.name)
def test_tracks_helix_finishes_and_hovers(vehicle):
    path = helix()
    tr = Trajectory.from_path(path, 0.8, axis_point=[0, 0, 0], axis=[0, 0, 1])
    quad = Quadrotor(vehicle, seed=1)
    state = quad.initial_state(path[0] + [0.5, -0.3, 0.2], yaw=1.0)
    ap = Autopilot(vehicle)
    ap.start(tr, state)
    states, outs, _ = fly(ap, quad, state, int((tr.duration_s + 15.0) / DT))
    status = [o.status for o in outs]
    assert AutopilotStatus.FINISHED in status
    k_fin = status.index(AutopilotStatus.FINISHED)
    # Finished close to the planned time (progress, not clock: no long lag behind).
    assert k_fin * DT < tr.duration_s + 5.0
    cross = np.array([o.cross_track_m for o in outs[int(4.0 / DT):k_fin]])
    assert np.sqrt(np.mean(cross**2)) < 0.1
    assert cross.max() < 0.35
    # It hovers at the end instead of flying off on the last tangent.
    last = states[-1]
    assert np.linalg.norm(last.position - path[-1]) < 0.3
    assert np.linalg.norm(last.velocity) < 0.1
    assert outs[-1].status is AutopilotStatus.FINISHED and ap.finished
    assert outs[-1].progress == pytest.approx(1.0, abs=0.05)
    progress = np.array([o.progress for o in outs])
    assert np.all(np.diff(progress) >= 0.0)


def test_starts_from_current_velocity_without_a_jolt():
    path = helix()
    tr = Trajectory.from_path(path, 1.0)
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    state = quad.initial_state(path[0], yaw=0.3)
    # Fly away from the path first at 1.5 m/s (the pilot's motion at the hand-over).
    from autocomplete3d.sim.vehicle import Command

    for _ in range(100):
        state = quad.step(state, Command(vx=1.5, vy=0.0), DT)
    cfg = AutopilotConfig(max_accel_mps2=1.0)
    ap = Autopilot(TUM_SIMULATOR, cfg)
    ap.start(tr, state)
    _, _, cmds = fly(ap, quad, state, 300)
    np.testing.assert_allclose(cmds[0], state.velocity, atol=1e-9)
    dh = np.linalg.norm(np.diff(cmds[:, :2], axis=0), axis=1)
    assert dh.max() <= cfg.max_accel_mps2 * DT + 1e-9
    assert np.all(np.abs(np.diff(cmds[:, 2])) <= cfg.max_vertical_accel_mps2 * DT + 1e-9)


def test_within_vehicle_limits():
    path = helix(radius=3.0, climb_per_rev=6.0)
    tr = Trajectory.from_path(path, 3.5)  # asks more than the vehicle can do
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    state = quad.initial_state(path[0])
    ap = Autopilot(TUM_SIMULATOR)
    ap.start(tr, state)
    _, outs, _ = fly(ap, quad, state, 600)
    arr = np.array([o.command.as_array() for o in outs])
    assert np.hypot(arr[:, 0], arr[:, 1]).max() <= TUM_SIMULATOR.max_horizontal_speed_mps + 1e-9
    assert np.abs(arr[:, 2]).max() <= TUM_SIMULATOR.max_vertical_speed_mps + 1e-9
    assert np.abs(arr[:, 3]).max() <= TUM_SIMULATOR.max_yaw_rate_radps + 1e-9


def test_progress_not_clock_after_falling_behind():
    """A trajectory whose times are long past, and a headwind: the autopilot still flies the
    whole path in order instead of cutting across to where the clock says it should be."""
    path = helix(revs=1.0)
    tr = Trajectory.from_path(path, 0.8, t0=-100.0)
    quad = Quadrotor(TUM_SIMULATOR, wind=Wind(mean_mps=np.array([0.6, 0.0, 0.0])), seed=0)
    state = quad.initial_state(path[0])
    ap = Autopilot(TUM_SIMULATOR)
    ap.start(tr, state)
    states, outs, _ = fly(ap, quad, state, int(60.0 / DT))
    assert ap.finished and ap.status is AutopilotStatus.FINISHED
    pos = np.array([s.position for s in states])
    # Every point of the path was passed close by, in order.
    d = np.linalg.norm(pos[:, None, :] - path[::25][None, :, :], axis=2)
    assert d.min(axis=0).max() < 0.4
    order = d.argmin(axis=0)
    assert np.all(np.diff(order) >= 0)


def test_self_crossing_path_is_followed_in_order():
    """A level orbit of 1.5 revolutions passes its own start: the end is the true end."""
    path = helix(climb_per_rev=0.0, revs=1.5, n=700)
    tr = Trajectory.from_path(path, 1.0)
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    state = quad.initial_state(path[0])
    ap = Autopilot(TUM_SIMULATOR)
    ap.start(tr, state)
    states, outs, _ = fly(ap, quad, state, int((tr.duration_s + 10.0) / DT))
    assert ap.status is AutopilotStatus.FINISHED
    assert np.linalg.norm(states[-1].position - path[-1]) < 0.3
    # It went round 1.5 times: the unwrapped azimuth covers 3 pi.
    pos = np.array([s.position for s in states])
    az = np.unwrap(np.arctan2(pos[:, 1], pos[:, 0]))
    assert az[-1] - az[0] == pytest.approx(3.0 * math.pi, abs=0.15)


def test_face_axis_keeps_the_camera_on_the_object():
    path = helix()
    tr = Trajectory.from_path(path, 0.8, axis_point=[0, 0, 0], axis=[0, 0, 1])
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    state = quad.initial_state(path[0], yaw=0.0)
    ap = Autopilot(TUM_SIMULATOR)
    ap.start(tr, state)
    states, _, _ = fly(ap, quad, state, int(20.0 / DT))
    for s in states[int(6.0 / DT):]:
        goal = math.atan2(-s.position[1], -s.position[0])
        assert abs((s.yaw - goal + math.pi) % (2 * math.pi) - math.pi) < math.radians(15)


def test_gives_up_and_hovers_when_far_off_the_path():
    path = helix()
    tr = Trajectory.from_path(path, 0.8)
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    state = quad.initial_state(path[0] + [10.0, 0.0, 0.0])
    ap = Autopilot(TUM_SIMULATOR)
    ap.start(tr, state)
    states, outs, _ = fly(ap, quad, state, 200)
    assert outs[0].status is AutopilotStatus.LOST and ap.finished
    assert np.linalg.norm(states[-1].position - states[0].position) < 0.05


def test_trajectory_retimed_keeps_speed_profile():
    path = helix()
    tr = Trajectory.from_path(path, 0.8, t0=3.0)
    moved = path * [1.1, 1.1, 1.0]
    rt = tr.retimed(moved)
    assert rt.t[0] == 3.0
    np.testing.assert_allclose(np.linalg.norm(rt.velocities, axis=1), 0.8, rtol=1e-6)
    assert rt.duration_s == pytest.approx(rt.length_m / 0.8, rel=1e-6)
    p, v, _ = tr.at_arc(tr.length_m / 2)
    assert np.linalg.norm(v) == pytest.approx(0.8, rel=1e-3)


def test_trajectory_retimed_slows_where_the_new_path_bends_more():
    path = helix()
    tr = Trajectory.from_path(path, 2.0, t0=0.0)
    bent = path * [0.5, 0.5, 1.0]  # half the radius: twice the curvature
    rt = tr.retimed(bent, max_lateral_accel_mps2=0.8)
    v = np.linalg.norm(rt.velocities, axis=1)
    from autocomplete3d.autopilot import path_curvature

    kappa = path_curvature(rt.positions)
    assert np.all(v**2 * kappa <= 0.8 * 1.001)
    assert v.max() < 2.0  # capped, where the plain retime keeps 2 m/s
    np.testing.assert_allclose(np.linalg.norm(tr.retimed(bent).velocities, axis=1), 2.0,
                               rtol=1e-6)


def test_validation_names_the_bad_value():
    with pytest.raises(ValueError, match="kp_per_s"):
        AutopilotConfig(kp_per_s=-1.0)
    with pytest.raises(ValueError, match="yaw_mode"):
        AutopilotConfig(yaw_mode="spin")
    with pytest.raises(ValueError, match="lookahead_s"):
        AutopilotConfig(lookahead_s=float("nan"))
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory(t=[0.0, 0.0], positions=[[0, 0, 0], [1, 0, 0]], velocities=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="start"):
        Autopilot(TUM_SIMULATOR).step(0.0, Quadrotor().initial_state([0, 0, 1]))
    with pytest.raises(ValueError, match="speed_mps"):
        Trajectory.from_path(helix(), 0.0)


def test_default_lookahead_is_the_vehicle_lag():
    ap = Autopilot(ARDRONE2)
    assert ap.lookahead_s == pytest.approx(
        ARDRONE2.horizontal_time_constant_s + ARDRONE2.tilt_time_constant_s)


def test_cruise_speeds_respect_curvature_climb_and_acceleration():
    from autocomplete3d.autopilot import cruise_speeds, path_curvature

    # A rounded rectangle (corners r = 0.5 m) climbing 1 m, at 0.1 m spacing.
    from autocomplete3d.geometry.helices import resample_polyline, rounded_rectangle

    u = np.linspace(0.0, 2 * math.pi, 4000)
    xy = rounded_rectangle(4.0, 3.0, 0.5, u)
    path = resample_polyline(np.column_stack([xy, np.linspace(2.0, 3.0, len(u))]), 0.1)
    v = cruise_speeds(path, 1.8, 0.8, 0.5, 0.9, max_vertical_speed_mps=0.2)
    kappa = path_curvature(path)
    assert v.max() <= 1.8 + 1e-9 and v.min() >= 0.3 - 1e-9
    assert np.all(v**2 * kappa <= 0.8 + 1e-6)  # v^2 kappa <= a_lat
    assert v.min() < 0.8  # it slows for the corners (sqrt(0.8 / 2) = 0.63 m/s)...
    assert v.max() > 1.7  # ...and cruises on the sides
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    tan_z = np.abs(np.diff(path[:, 2])) / seg
    assert np.all(0.5 * (v[1:] + v[:-1]) * tan_z <= 0.2 + 1e-3)  # climb rate
    dv2 = np.diff(v**2)
    assert np.all(np.abs(dv2[v[1:] > 0.31]) <= 2 * 0.5 * seg[v[1:] > 0.31] + 1e-6)
    assert v[0] == pytest.approx(0.9)  # starts at the vehicle's speed
    # A 45 degree climb: v sin(45 deg) <= 0.5 m/s binds (0.71 m/s, not the 1.8 cruise).
    line = np.column_stack([np.linspace(0, 10, 101), np.zeros(101), np.linspace(2, 12, 101)])
    vl = cruise_speeds(line, 1.8, 0.8, 0.5, 0.71, max_vertical_speed_mps=0.5)
    assert vl.max() == pytest.approx(0.5 / math.sqrt(0.5), rel=1e-6)
    # Timed by those speeds: dt = ds / mean speed.
    tr = Trajectory.from_speeds(path, v, t0=5.0)
    assert tr.t[0] == 5.0
    np.testing.assert_allclose(np.diff(tr.t), seg / (0.5 * (v[1:] + v[:-1])), rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(tr.velocities, axis=1), v, rtol=1e-9)
    with pytest.raises(ValueError, match="speeds_mps"):
        Trajectory.from_speeds(path, -v)
