"""One control loop: the assistant between a pilot and any vehicle backend.

Every tick, :meth:`ControlLoop.step` reads the vehicle's state, asks the pilot for its
command and its answer to a suggestion, steps the assistant (without one, the pilot's
command is flown as it is), lets the pilot see the assistant's output, sends the command to
the vehicle and records the tick. The caller says when a tick happens and passes its time:
a simulated flight calls :meth:`ControlLoop.run`, which lets simulated time pass between
ticks; a live vehicle or a fixed-rate session calls :meth:`ControlLoop.step` at its own rate.
Nothing here reads a clock or knows which backend it drives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from autocomplete3d.vehicle import Backend, Command, SimulatedBackend, VehicleState

__all__ = ["Pilot", "Stepper", "Tick", "ControlLoop"]


class Pilot(Protocol):
    """Where the pilot's input comes from (a person's stick, a simulated pilot, a topic)."""

    def decide(self, t: float, state: VehicleState,
               assistant: Any) -> tuple[Command | None, bool, bool]:
        """``(command, accept, reject)`` at time ``t`` s for the vehicle's ``state``; the
        command is ``None`` when no input reached the assistant this tick. ``assistant`` is
        the loop's, read before this tick's step (``None`` without one)."""
        ...

    def observe(self, t: float, output: Any, assistant: Any) -> Any:
        """See the assistant's ``output`` of this tick (``None`` without an assistant); what
        it returns is kept as the tick's :attr:`Tick.note`."""
        ...


class Stepper(Protocol):
    """The assistant as the loop steps it (:class:`~autocomplete3d.assistant.Assistant`, or
    anything with its ``step``); its output has at least ``command``."""

    def step(self, t: float, pilot: Command | None, state: VehicleState, *,
             accept: bool = False, reject: bool = False) -> Any:
        ...


@dataclass(frozen=True, eq=False)
class Tick:
    """One pass of the loop.

    Parameters
    ----------
    index : ticks before this one.  t : its time, s.
    state : the vehicle's state the command was computed from.
    pilot : the pilot's command (``None``: no input reached the assistant).
    accept, reject : the pilot's answer to a suggestion.
    output : the assistant's output (``None`` without an assistant).
    command : what was sent to the vehicle.
    note : what the pilot's ``observe`` returned.
    """

    index: int
    t: float
    state: VehicleState
    pilot: Command | None
    accept: bool
    reject: bool
    output: Any
    command: Command
    note: Any = None


class ControlLoop:
    """The assistant between ``pilot`` and the vehicle ``backend``.

    Parameters
    ----------
    backend : the vehicle (:class:`~autocomplete3d.vehicle.Backend`).
    pilot : the pilot's input (:class:`Pilot`).
    assistant : what turns the pilot's command into the vehicle's (:class:`Stepper`);
        ``None`` flies the pilot's command, and hovers when none arrived.
    record : called with every :class:`Tick`, after the command is sent.
    """

    def __init__(self, backend: Backend, pilot: Pilot, assistant: Stepper | None = None,
                 record: Callable[[Tick], Any] | None = None) -> None:
        for name in ("state", "send"):
            if not callable(getattr(backend, name, None)):
                raise ValueError(f"backend must have {name}(), got {type(backend).__name__}")
        if not callable(getattr(pilot, "decide", None)) or not callable(
                getattr(pilot, "observe", None)):
            raise ValueError(f"pilot must have decide() and observe(), got "
                             f"{type(pilot).__name__}")
        if assistant is not None and not callable(getattr(assistant, "step", None)):
            raise ValueError(f"assistant must have step(), got {type(assistant).__name__}")
        self.backend = backend
        self.pilot = pilot
        self.assistant = assistant
        self.record = record
        self.ticks = 0

    def step(self, t: float) -> Tick:
        """One tick at time ``t`` s: read, decide, assist, observe, send, record."""
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        state = self.backend.state()
        assistant = self.assistant
        pilot_in, accept, reject = self.pilot.decide(t, state, assistant)
        if assistant is None:
            output = None
            command = Command.hover() if pilot_in is None else pilot_in
        else:
            output = assistant.step(t, pilot_in, state, accept=accept, reject=reject)
            command = output.command
        note = self.pilot.observe(t, output, assistant)
        self.backend.send(command)
        tick = Tick(self.ticks, t, state, pilot_in, bool(accept), bool(reject), output, command,
                    note)
        self.ticks += 1
        if self.record is not None:
            self.record(tick)
        return tick

    def run(self, t0: float, rate_hz: float, n_ticks: int,
            stop: Callable[[Tick], bool] | None = None) -> Tick | None:
        """Tick at ``t0 + k / rate_hz`` s for ``k < n_ticks`` on a simulated backend, letting
        the time to the next tick pass after each (under the command just sent); stops after
        the first tick for which ``stop(tick)`` is true (no time passes after it). Returns the
        last tick (``None`` if ``n_ticks`` is 0)."""
        if not isinstance(self.backend, SimulatedBackend):
            raise ValueError("run() needs a simulated backend (one with advance()); tick a "
                             "live vehicle with step() at its own rate")
        t0, rate_hz = float(t0), float(rate_hz)
        if not (math.isfinite(t0) and math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"t0 must be finite and rate_hz finite and > 0, got {t0!r}, "
                             f"{rate_hz!r}")
        tick = None
        for k in range(int(n_ticks)):
            t = t0 + k / rate_hz
            tick = self.step(t)
            if stop is not None and stop(tick):
                break
            self.backend.advance(t0 + (k + 1) / rate_hz - t)
        return tick
