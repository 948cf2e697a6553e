"""The control loop: read the state, ask the pilot, step the assistant, send, record."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.loop import ControlLoop, Tick
from autocomplete3d.sim.vehicle import Quadrotor, SimulatedVehicle, integration_steps
from autocomplete3d.ui.pipeline import ManualPipeline
from autocomplete3d.vehicle import TUM_SIMULATOR, Command, VehicleState

FWD = Command(vx=1.0)


class StickPilot:
    """Holds ``command`` (``None``: silent) and answers ``accept`` at ``accept_at`` s."""

    def __init__(self, command: Command | None, accept_at: float | None = None) -> None:
        self.command, self.accept_at = command, accept_at
        self.seen: list[tuple[float, VehicleState, object]] = []
        self.outputs: list = []

    def decide(self, t, state, assistant):
        self.seen.append((t, state, assistant))
        return self.command, self.accept_at is not None and t >= self.accept_at, False

    def observe(self, t, output, assistant):
        self.outputs.append(output)
        return len(self.outputs)


class RelayBackend:
    """A live-style vehicle: it reports a fixed state and keeps what it is sent; its time
    passes on its own, so it has no advance()."""

    params = TUM_SIMULATOR

    def __init__(self) -> None:
        self.sent: list[Command] = []
        self._state = VehicleState(t=0.0, position=[0.0, 0.0, 1.0], velocity=np.zeros(3),
                                   yaw=0.0)

    def state(self) -> VehicleState:
        return self._state

    def send(self, command: Command) -> None:
        self.sent.append(command)


def _sim(seed: int = 0) -> SimulatedVehicle:
    quad = Quadrotor(TUM_SIMULATOR, seed=seed)
    return SimulatedVehicle(quad, quad.initial_state([0.0, 0.0, 2.0]), sim_rate_hz=100.0)


def test_without_an_assistant_the_pilots_command_is_flown_and_silence_hovers():
    backend, ticks = RelayBackend(), []
    loop = ControlLoop(backend, StickPilot(FWD), record=ticks.append)
    tick = loop.step(0.5)
    assert backend.sent == [FWD] and ticks == [tick]
    assert (tick.index, tick.t, tick.pilot, tick.command, tick.output, tick.note) == (
        0, 0.5, FWD, FWD, None, 1)
    assert tick.state is backend.state()
    silent = ControlLoop(backend, StickPilot(None))
    assert silent.step(0.6).command == Command.hover()
    assert backend.sent[-1] == Command.hover()


def test_the_assistant_gets_the_pilots_input_and_its_command_is_sent():
    backend, pilot = RelayBackend(), StickPilot(FWD, accept_at=0.2)
    pipeline = ManualPipeline(input_timeout_s=0.5)
    loop = ControlLoop(backend, pilot, pipeline)
    ticks = [loop.step(0.1 * k) for k in range(4)]
    assert [t.accept for t in ticks] == [False, False, True, True]
    assert all(t.output.state == "manual" and t.command == FWD for t in ticks)
    assert all(a is pipeline for _, _, a in pilot.seen)
    assert pilot.outputs == [t.output for t in ticks]
    pilot.command = None  # the link drops: the pipeline holds, then its failsafe hovers
    assert loop.step(0.6).command == FWD
    late = loop.step(1.0)
    assert late.output.state == "hover" and late.command == Command.hover()
    assert backend.sent[-1] == Command.hover() and loop.ticks == 6


def test_run_lets_simulated_time_pass_between_ticks_under_the_command_sent():
    backend, ticks = _sim(), []
    last = ControlLoop(backend, StickPilot(FWD), record=ticks.append).run(0.0, 10.0, 20)
    assert last is ticks[-1] and len(ticks) == 20
    assert [t.t for t in ticks] == [k / 10.0 for k in range(20)]
    assert [t.state.t for t in ticks] == pytest.approx([k / 10.0 for k in range(20)])
    assert backend.state().t == pytest.approx(2.0)  # time passed after the last tick too
    # the same flight stepped by hand on the simulator
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    s = quad.initial_state([0.0, 0.0, 2.0])
    for k in range(20):
        n, dt = integration_steps((k + 1) / 10.0 - k / 10.0, 100.0)
        assert n == 10
        for _ in range(n):
            s = quad.step(s, FWD, dt)
    np.testing.assert_array_equal(backend.state().position, s.position)
    assert backend.state().position[0] > 1.0


def test_run_stops_after_the_tick_stop_names_and_no_time_passes_after_it():
    backend = _sim()
    loop = ControlLoop(backend, StickPilot(FWD))
    last = loop.run(0.0, 10.0, 100, stop=lambda tick: tick.index == 4)
    assert isinstance(last, Tick) and last.index == 4 and loop.ticks == 5
    assert backend.state() is last.state and backend.state().t == pytest.approx(0.4)
    assert ControlLoop(_sim(), StickPilot(FWD)).run(0.0, 10.0, 0) is None


def test_bad_arguments_are_clear_errors():
    backend, pilot = RelayBackend(), StickPilot(FWD)
    with pytest.raises(ValueError, match="backend must have state"):
        ControlLoop(object(), pilot)
    with pytest.raises(ValueError, match="pilot must have decide"):
        ControlLoop(backend, object())
    with pytest.raises(ValueError, match="assistant must have step"):
        ControlLoop(backend, pilot, assistant=object())
    loop = ControlLoop(backend, pilot)
    with pytest.raises(ValueError, match="t must be finite"):
        loop.step(math.nan)
    with pytest.raises(ValueError, match="simulated backend"):
        loop.run(0.0, 10.0, 5)
    with pytest.raises(ValueError, match="rate_hz"):
        ControlLoop(_sim(), pilot).run(0.0, 0.0, 5)
