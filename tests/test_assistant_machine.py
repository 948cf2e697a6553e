"""The assistant's state machine under any mix of inputs (hypothesis ``RuleBasedStateMachine``).

The real :class:`Assistant` (shipped classifier, synchronous fits) flies the real simulated
quadrotor round a demo obstacle. Each rule feeds it ticks: the simulated pilot's stick, a held
stick deflection, link dropouts (no pilot command), malformed samples (time not finite or not
increasing, no vehicle state, a command that is not a Command), an accept or a reject, a
full-stick takeover. After every tick: it did not raise, the command is finite and within
the vehicle's limits, every event is an allowed transition and the events chain from the
state before the step to the state after it, refusal codes sit on refusals only, and a
malformed sample is dropped and counted with nothing else changing.

Deterministic in every hypothesis profile (derandomized, no example database) and small:
each example is a few thousand 20 Hz ticks.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from hypothesis import HealthCheck, event, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, rule

from autocomplete3d.assistant import (
    Assistant,
    AssistantConfig,
    AssistantOutput,
    AssistantState,
    EventKind,
    RefusalCode,
)
from autocomplete3d.demo import demo_task
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot, Skill
from autocomplete3d.sim.runner import start_state_for
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command, Quadrotor
from autocomplete3d.sim.world import Scene

M, S, A, H = (AssistantState.MANUAL, AssistantState.SUGGESTING, AssistantState.AUTOPILOT,
              AssistantState.HOVER)
K = EventKind
#: (from, kind, to) of every transition the assistant may make.
ALLOWED = {
    (M, K.SUGGESTED, S), (M, K.NOT_OFFERED, M), (S, K.NOT_OFFERED, S),
    (S, K.REJECTED, M), (S, K.EXPIRED, M), (S, K.NOT_FLOWN, M), (S, K.ACCEPTED, A),
    (A, K.COMPLETED, M), (A, K.TAKEOVER, M), (A, K.SAFETY_STOP, M), (A, K.ABORTED, M),
    (M, K.INPUT_LOST, H), (S, K.INPUT_LOST, H), (A, K.INPUT_LOST, H), (H, K.INPUT_RESTORED, M),
}
REFUSALS = {K.NOT_OFFERED, K.NOT_FLOWN}
VP = TUM_SIMULATOR
PILOT = PilotParams.preset(Skill.INTERMEDIATE)
DT = 1.0 / PILOT.sample_rate_hz
SUBSTEPS = 5  # vehicle integration at 100 Hz, as the simulated study flies
BAD = ("nan", "inf", "repeat", "past", "no_state", "not_command")


@cache
def _classifier():
    from autocomplete3d.recognise import default_classifier

    return default_classifier()


def _stick_command(fx: float, fy: float, fz: float, fyaw: float) -> Command:
    """A stick deflection (fractions of full, horizontal within the unit circle) as the
    vehicle's command."""
    h = math.hypot(fx, fy)
    if h > 1.0:
        fx, fy = fx / h, fy / h
    return Command(vx=fx * VP.max_horizontal_speed_mps, vy=fy * VP.max_horizontal_speed_mps,
                   vz=fz * VP.max_vertical_speed_mps, yaw_rate=fyaw * VP.max_yaw_rate_radps)


fraction = st.floats(-1.0, 1.0, allow_nan=False)


class AssistantMachine(RuleBasedStateMachine):
    @initialize(shape=st.sampled_from(["cylinder", "cone", "box"]), seed=st.integers(0, 3),
                offer_unreliable=st.booleans())
    def start(self, shape: str, seed: int, offer_unreliable: bool) -> None:
        from autocomplete3d.recognise import Recogniser

        task = demo_task(seed, shape)
        scene = Scene((task.primitive,))
        self.quad = Quadrotor(VP, scene=scene, seed=seed)
        self.state = start_state_for(task, PILOT, self.quad)
        self.pilot = SimulatedPilot(PILOT, task, VP, seed=seed)
        self.assistant = Assistant(VP, scene=scene, seed=seed,
                                   config=AssistantConfig(offer_unreliable=offer_unreliable),
                                   recogniser=Recogniser(_classifier()))
        self.k = 0  # ticks so far
        self.t0 = float(self.state.t)
        self.t_last: float | None = None  # time of the last good sample
        self.visited = {M}

    # ------------------------------------------------------------------ one tick
    def _stick(self, t: float) -> Command:
        """The simulated pilot's command at ``t`` (centred while the autopilot flies)."""
        c = self.pilot.step(t, self.state)
        return Command.hover() if c is None else c

    def _tick(self, pilot: Command | None, accept: bool = False, reject: bool = False
              ) -> AssistantOutput:
        a = self.assistant
        t = self.t0 + self.k * DT
        before, n_events, dropped = a.state, len(a.events), a.dropped
        out = a.step(t, pilot, self.state, accept=accept, reject=reject)
        self._check_output(out)
        assert a.dropped == dropped
        assert list(out.events) == a.events[n_events:]
        prev = before
        for e in out.events:
            assert e.t == t and e.state_from is prev, (e, prev)
            assert (e.state_from, e.kind, e.state_to) in ALLOWED, e
            assert (e.code is not None) == (e.kind in REFUSALS), e
            assert e.code is None or isinstance(e.code, RefusalCode)
            assert e.kind is not K.ACCEPTED or accept
            assert e.kind is not K.REJECTED or reject
            prev = e.state_to
        assert prev is out.state
        self.visited.add(out.state)
        # The simulated pilot lets go of the stick while the autopilot flies, as it would.
        kinds = {e.kind for e in out.events}
        if K.ACCEPTED in kinds:
            self.pilot.hand_over()
        elif out.state is not A and not self.pilot.engaged:
            self.pilot.take_back()
        for _ in range(SUBSTEPS):
            self.state = self.quad.step(self.state, out.command, DT / SUBSTEPS)
        self.k += 1
        self.t_last = t
        return out

    def _check_output(self, out: AssistantOutput) -> None:
        c = out.command
        assert isinstance(c, Command)
        assert all(math.isfinite(x) for x in (c.vx, c.vy, c.vz, c.yaw_rate)), c
        assert math.hypot(c.vx, c.vy) <= VP.max_horizontal_speed_mps + 1e-9, c
        assert abs(c.vz) <= VP.max_vertical_speed_mps + 1e-9, c
        assert abs(c.yaw_rate) <= VP.max_yaw_rate_radps + 1e-9, c
        assert out.state is self.assistant.state
        assert (out.suggestion is not None) == (out.state is S)
        assert (out.completion is not None) == (out.state is A)
        if out.state is H:
            assert c == Command.hover()
        if out.probabilities is not None:
            p = np.array(list(out.probabilities.values()))
            assert p.shape == (3,) and np.all(np.isfinite(p)) and abs(p.sum() - 1.0) < 1e-6
        if out.clearance_m is not None:
            assert not math.isnan(out.clearance_m)

    # ------------------------------------------------------------------ rules
    @rule(n=st.integers(1, 120))
    def fly(self, n: int) -> None:
        """The simulated pilot flies its orbit for ``n`` ticks."""
        for _ in range(n):
            self._tick(self._stick(self.t0 + self.k * DT))

    @rule(limit=st.integers(100, 700))
    def fly_until_something_happens(self, limit: int) -> None:
        """The pilot flies until the assistant changes state (or ``limit`` ticks)."""
        start = self.assistant.state
        for _ in range(limit):
            if self._tick(self._stick(self.t0 + self.k * DT)).state is not start:
                break

    @rule(fx=fraction, fy=fraction, fz=fraction, fyaw=fraction, n=st.integers(1, 30))
    def hold_stick(self, fx: float, fy: float, fz: float, fyaw: float, n: int) -> None:
        """A stick held anywhere within its range for ``n`` ticks (a takeover when large)."""
        cmd = _stick_command(fx, fy, fz, fyaw)
        for _ in range(n):
            self.pilot.step(self.t0 + self.k * DT, self.state)  # the pilot still watches
            self._tick(cmd)

    @rule(n=st.integers(1, 30))
    def dropout(self, n: int) -> None:
        """No pilot command reaches the assistant for ``n`` ticks (longer than 10: HOVER)."""
        for _ in range(n):
            self._tick(None)

    @rule(accept=st.booleans())
    def answer(self, accept: bool) -> None:
        """The pilot accepts or rejects (whatever is, or is not, on offer)."""
        t = self.t0 + self.k * DT
        self._tick(self._stick(t), accept=accept, reject=not accept)

    @rule(kind=st.sampled_from(BAD))
    def bad_sample(self, kind: str) -> None:
        """A malformed sample: dropped and counted, the state and events unchanged."""
        a = self.assistant
        t_next = self.t0 + self.k * DT
        t_prev = self.t_last if self.t_last is not None else self.t0
        t, pilot, state = t_next, Command(vx=0.5), self.state
        if kind == "nan":
            t = math.nan
        elif kind == "inf":
            t = math.inf
        elif kind == "repeat":
            if self.t_last is None:
                return  # nothing to repeat yet
            t = t_prev
        elif kind == "past":
            if self.t_last is None:
                return
            t = t_prev - 1.0
        elif kind == "no_state":
            state = None
        else:
            pilot = (0.5, 0.0, 0.0, 0.0)
        before, n_events, dropped = a.state, len(a.events), a.dropped
        out = a.step(t, pilot, state)  # type: ignore[arg-type]
        self._check_output(out)
        assert a.dropped == dropped + 1 and out.events == () and len(a.events) == n_events
        assert out.state is before


    def teardown(self) -> None:
        if hasattr(self, "assistant"):  # statistics (--hypothesis-show-statistics)
            event("states " + " ".join(sorted(s.value for s in self.visited)))
            for kind in sorted({e.kind.value for e in self.assistant.events}):
                event(f"event {kind}")


TestAssistantMachine = AssistantMachine.TestCase
TestAssistantMachine.settings = settings(
    max_examples=8, stateful_step_count=25, deadline=None, derandomize=True, database=None,
    suppress_health_check=[HealthCheck.too_slow])


def test_the_rules_reach_every_state():
    """One fixed run of the rules above visits MANUAL, SUGGESTING, AUTOPILOT and HOVER (the
    property test is not vacuous)."""
    m = AssistantMachine()
    m.start(shape="box", seed=1, offer_unreliable=False)
    for _ in range(3):
        m.fly_until_something_happens(limit=900)
        if m.assistant.state is S:
            break
    assert m.assistant.state is S, [e.reason for e in m.assistant.events]
    m.answer(accept=True)
    assert m.assistant.state is A
    m.fly(n=40)
    m.hold_stick(1.0, 0.0, 0.0, 0.0, n=5)  # full stick: the pilot takes over
    assert m.assistant.state is M and any(e.kind is K.TAKEOVER for e in m.assistant.events)
    m.dropout(n=15)
    assert m.assistant.state is H
    m.fly(n=2)
    assert m.assistant.state is M
    for kind in BAD:
        m.bad_sample(kind)
    assert m.assistant.dropped == len(BAD)
    assert m.visited == {M, S, A, H}
