"""The assistant seam of the fly session: manual flight, the real assistant, and a worker
thread that keeps slow assistant steps off the fixed-rate loop.

Anything with ``reset()`` and ``step(t, pilot, state, *, accept, reject)`` returning an
``AssistantOutput``-like value (``command``, ``state``, ``events``, ``suggestion``,
``probabilities``, ``change_points``, ``completion``, ``clearance_m``) is a pipeline.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from autocomplete3d.sim.vehicle import Command, VehicleParams, VehicleState
from autocomplete3d.sim.world import Scene

__all__ = ["Pipeline", "ManualOutput", "ManualPipeline", "ThreadedPipeline", "default_pipeline"]


def _name(v: Any) -> str:
    return str(getattr(v, "value", v))


class Pipeline(Protocol):
    """What the session needs of the assistant (``autocomplete3d.assistant.Assistant``)."""

    def reset(self) -> None: ...

    def step(self, t: float, pilot: Command | None, state: VehicleState, *,
             accept: bool = False, reject: bool = False) -> Any: ...


@dataclass(frozen=True)
class ManualOutput:
    """The fields of an ``AssistantOutput`` that a manual pipeline fills."""

    command: Command
    state: str
    events: tuple = ()
    suggestion: Any = None
    probabilities: dict[str, float] | None = None
    change_points: tuple = ()
    completion: np.ndarray | None = None
    clearance_m: float | None = None


class ManualPipeline:
    """No assistance: the pilot's command goes straight to the vehicle.

    Like the assistant, ``pilot=None`` means no input arrived this tick: the last command is
    held, and after ``input_timeout_s`` (s) without input the drone hovers.
    """

    def __init__(self, input_timeout_s: float = 0.5) -> None:
        self.input_timeout_s = float(input_timeout_s)
        self.reset()

    def reset(self) -> None:
        """Forget the held command."""
        self._held = Command.hover()
        self._last_input_t: float | None = None

    def step(self, t: float, pilot: Command | None, state: VehicleState, *,
             accept: bool = False, reject: bool = False) -> ManualOutput:
        if self._last_input_t is None:
            self._last_input_t = t
        if pilot is not None:
            self._held, self._last_input_t = pilot, t
        if t - self._last_input_t > self.input_timeout_s:
            return ManualOutput(Command.hover(), "hover")
        return ManualOutput(self._held, "manual")


_STOP = object()  # the worker thread's end marker


class ThreadedPipeline:
    """Runs a pipeline's steps in order in a worker thread, so a slow step (a fit taking a
    second) never stalls the fixed-rate loop.

    :meth:`step` queues the sample and waits at most ``budget_s`` for its output; usually it
    comes in time and the result is the same as calling the pipeline directly. When the worker
    is behind, the vehicle gets the pilot's own command (hover without input), or the last
    autopilot command while the autopilot flies, until the worker catches up; the events,
    change points and suggestions of every sample still arrive, in order, a little late.
    A step that raises is counted in :attr:`errors` and skipped.
    """

    def __init__(self, inner: Pipeline, budget_s: float = 0.008,
                 input_timeout_s: float = 0.5) -> None:
        self.inner = inner
        self.budget_s = float(budget_s)
        self._held = ManualPipeline(input_timeout_s)  # the pilot's command while behind
        self.errors = 0
        self.late = 0
        self._q: queue.Queue = queue.Queue()
        self._cond = threading.Condition()
        self._done: list[tuple[int, Any]] = []  # (epoch, output), guarded by _cond
        self._sent = self._finished = 0
        self._epoch = 0
        self._latest: Any = None
        self._thread = threading.Thread(target=self._work, name="assistant", daemon=True)
        self._thread.start()

    @property
    def backlog(self) -> int:
        """Samples queued but not yet stepped."""
        return self._sent - self._finished

    def _work(self) -> None:
        while True:
            epoch, item = self._q.get()
            if item is _STOP:
                return
            if item is None:
                self.inner.reset()
                out = None
            else:
                try:
                    t, pilot, state, accept, reject = item
                    out = self.inner.step(t, pilot, state, accept=accept, reject=reject)
                except Exception:  # noqa: BLE001 - one bad step must not end the assistant
                    self.errors += 1
                    out = None
            with self._cond:
                self._finished += 1
                if out is not None:
                    self._done.append((epoch, out))
                self._cond.notify_all()

    def close(self) -> None:
        """End the worker thread (after the steps already queued); the pipeline is done."""
        self._q.put((self._epoch, _STOP))

    def reset(self) -> None:
        self._held.reset()
        self._epoch += 1
        self._sent += 1
        self._q.put((self._epoch, None))
        self._latest = None

    def step(self, t: float, pilot: Command | None, state: VehicleState, *,
             accept: bool = False, reject: bool = False) -> Any:
        self._sent += 1
        mine = self._sent
        self._q.put((self._epoch, (t, pilot, state, accept, reject)))
        held = self._held.step(t, pilot, state).command
        with self._cond:
            self._cond.wait_for(lambda: self._finished >= mine, timeout=self.budget_s)
            done, self._done = self._done, []
            caught_up = self._finished >= mine
        outs = [o for e, o in done if e == self._epoch]
        if not caught_up:
            self.late += 1
        if not outs:
            return self._fallback(held, (), ())
        self._latest = outs[-1]
        if caught_up:
            if len(outs) == 1:
                return outs[0]
            return _merged(outs, outs[-1].command)
        return _merged(outs, self._fallback(held, (), ()).command)

    def _fallback(self, held: Command, events: tuple, cps: tuple) -> Any:
        last = self._latest
        state = _name(last.state) if last is not None else "manual"
        cmd = last.command if state == "autopilot" else held
        if last is None:
            return ManualOutput(cmd, state)
        return _merged([last], cmd, events=events, change_points=cps)


def _merged(outs: list[Any], command: Command, events: tuple | None = None,
            change_points: tuple | None = None) -> ManualOutput:
    """One output standing for several: their events and change points, the last's rest."""
    last = outs[-1]
    return ManualOutput(
        command=command, state=last.state,
        events=tuple(e for o in outs for e in o.events) if events is None else events,
        suggestion=last.suggestion, probabilities=last.probabilities,
        change_points=(tuple(c for o in outs for c in o.change_points)
                       if change_points is None else change_points),
        completion=last.completion, clearance_m=last.clearance_m)


def default_pipeline(params: VehicleParams, scene: Scene, seed: int,
                     model: str | None = None, input_timeout_s: float = 0.5
                     ) -> tuple[Pipeline, str]:
    """The assistant and a sentence saying what it is.

    With ``model`` (a directory written by ``autocomplete3d train``) the assistant uses that
    classifier, and a bad model raises ``ValueError``. Without it, the shipped model; if the
    package has none, the pilot flies unassisted (:class:`ManualPipeline`) and the sentence
    says why. ``input_timeout_s`` (s) is the input-loss failsafe of either.
    """
    try:
        from autocomplete3d.assistant import Assistant, AssistantConfig
    except ImportError as exc:
        if model is not None:
            raise ValueError(f"--model needs autocomplete3d.assistant: {exc}") from None
        return ManualPipeline(input_timeout_s), f"no assistant ({exc})"
    config = AssistantConfig(input_timeout_s=input_timeout_s)
    if model is not None:
        from autocomplete3d.classify.classifier import MotionClassifier
        from autocomplete3d.recognise import Recogniser

        recogniser = Recogniser(MotionClassifier.load(model))
        return (Assistant(params, scene=scene, config=config, seed=seed, recogniser=recogniser),
                f"assistant with the model in {model}")
    try:
        return (Assistant(params, scene=scene, config=config, seed=seed),
                "assistant with the shipped model")
    except ValueError as exc:  # no shipped model: still flyable, and the page says so
        return ManualPipeline(input_timeout_s), f"no assistant ({exc})"
