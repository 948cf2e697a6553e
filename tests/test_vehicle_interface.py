"""The vehicle interface below the pipeline, and the simulator as one backend of it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import autocomplete3d.sim.vehicle as sim_vehicle
from autocomplete3d import vehicle
from autocomplete3d.sim.vehicle import Quadrotor, SimState, SimulatedVehicle, integration_steps
from autocomplete3d.vehicle import (
    TUM_SIMULATOR,
    Backend,
    Command,
    SimulatedBackend,
    VehicleState,
)


def test_the_simulator_re_exports_the_interface_objects():
    for name in ("VehicleParams", "Command", "VehicleState", "TUM_SIMULATOR", "ARDRONE2",
                 "PRESETS", "GRAVITY_MPS2", "world_from_body", "body_from_world",
                 "command_from_world_velocity"):
        assert getattr(sim_vehicle, name) is getattr(vehicle, name)


def test_what_the_simulator_produces_is_a_vehicle_state_of_both_names():
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    s0 = quad.initial_state([0.0, 0.0, 2.0], yaw=0.3)
    s1 = quad.step(s0, Command(vx=1.0), 0.02)
    for s in (s0, s1):
        assert isinstance(s, SimState)
        assert isinstance(s, vehicle.VehicleState)
        assert isinstance(s, sim_vehicle.VehicleState)
        assert s.collided is False and s.wind_mps.shape == (3,)


def test_vehicle_state_holds_only_what_any_backend_knows():
    s = VehicleState(t=1.5, position=[1.0, 2.0, 3.0], velocity=(0.0, 0.5, 0.0), yaw=3 * math.pi,
                     yaw_rate=0.1)
    assert s.yaw == pytest.approx(-math.pi)
    assert not s.position.flags.writeable and not s.velocity.flags.writeable
    for name in ("collided", "wind_mps", "horizontal_thrust_mps2"):
        assert not hasattr(s, name)
    with pytest.raises(ValueError, match="position"):
        VehicleState(t=0.0, position=[0.0, 0.0], velocity=np.zeros(3), yaw=0.0)
    with pytest.raises(ValueError, match="velocity"):
        VehicleState(t=0.0, position=np.zeros(3), velocity=[0.0, np.inf, 0.0], yaw=0.0)
    with pytest.raises(ValueError, match="t must be finite"):
        VehicleState(t=math.nan, position=np.zeros(3), velocity=np.zeros(3), yaw=0.0)


def test_a_state_from_elsewhere_enters_the_simulator_in_still_air():
    plain = VehicleState(t=2.0, position=[0.0, 0.0, 2.0], velocity=[1.0, 0.0, 0.0], yaw=0.0)
    lifted = SimState.from_state(plain)
    assert isinstance(lifted, SimState) and lifted.t == 2.0 and not lifted.collided
    np.testing.assert_array_equal(lifted.velocity, plain.velocity)
    assert SimState.from_state(lifted) is lifted
    with pytest.raises(ValueError, match="VehicleState"):
        SimState.from_state("state")
    quad = Quadrotor(TUM_SIMULATOR)
    a = quad.step(plain, Command(vx=1.0), 0.05)
    b = quad.step(lifted, Command(vx=1.0), 0.05)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.velocity, b.velocity)


def test_integration_steps_split_a_duration_evenly():
    assert integration_steps(0.1, 100.0) == (10, 0.01)
    n, dt = integration_steps(1 / 60, 60.0)
    assert n == 1 and dt == 1 / 60
    n, dt = integration_steps(0.1, 33.0)
    assert n == 4 and dt == pytest.approx(0.025)
    n, dt = integration_steps(1e-4, 100.0)  # shorter than one step: one step
    assert n == 1 and dt == 1e-4


def test_the_simulated_vehicle_is_a_backend_flying_the_last_command():
    quad = Quadrotor(TUM_SIMULATOR, seed=3)
    start = quad.initial_state([0.0, 0.0, 2.0])
    backend = SimulatedVehicle(quad, start, sim_rate_hz=100.0)
    assert isinstance(backend, Backend) and isinstance(backend, SimulatedBackend)
    assert backend.params is TUM_SIMULATOR and backend.state() is start
    backend.advance(0.1)  # nothing sent yet: hover
    np.testing.assert_allclose(backend.state().position, start.position, atol=1e-12)
    cmd = Command(vx=1.0, yaw_rate=0.2)
    backend.send(cmd)
    backend.advance(0.25)
    ref = Quadrotor(TUM_SIMULATOR, seed=3)
    s = ref.initial_state([0.0, 0.0, 2.0])
    for _ in range(10):
        s = ref.step(s, Command(), 0.01)
    for _ in range(25):
        s = ref.step(s, cmd, 0.01)
    np.testing.assert_array_equal(backend.state().position, s.position)
    assert backend.state().t == pytest.approx(0.35)
    with pytest.raises(ValueError, match="duration_s"):
        backend.advance(0.0)
    with pytest.raises(ValueError, match="command"):
        backend.send([1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="quadrotor"):
        SimulatedVehicle(TUM_SIMULATOR, start)
