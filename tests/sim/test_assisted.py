"""End-to-end assisted flights: real vehicle, real simulated pilots, real recogniser.

The recogniser uses the shipped model (or the one in ``$AUTOCOMPLETE3D_MODEL``); without a
model these tests are skipped with the reason.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from autocomplete3d.assistant import AssistantConfig, AssistantState, EventKind
from autocomplete3d.demo import demo_task
from autocomplete3d.sim.assisted import PilotBehaviour, fly_assisted
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.vehicle import Command, world_from_body


@pytest.fixture(scope="module")
def make_recogniser():
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.recognise import Recogniser, RecogniserConfig, default_classifier

    path = os.environ.get("AUTOCOMPLETE3D_MODEL")
    if path:
        clf = MotionClassifier.load(path)
    else:
        try:
            clf = default_classifier()
        except ValueError as exc:
            pytest.skip(f"no classifier to recognise with: {exc}")
    thr = float(os.environ.get("AUTOCOMPLETE3D_TEST_THRESHOLD", RecogniserConfig().threshold))
    return lambda: Recogniser(clf, RecogniserConfig(threshold=thr))


PILOT = PilotParams.preset(Skill.INTERMEDIATE)


def _fly(shape, seed, make_recogniser, **kw):
    return fly_assisted(demo_task(seed, shape), PILOT, seed=seed,
                        recogniser=make_recogniser(), **kw)


def _check_completed(f):
    kinds = f.event_kinds()
    assert not f.collided
    assert EventKind.ACCEPTED in kinds and EventKind.COMPLETED in kinds, kinds
    acc = kinds.index(EventKind.ACCEPTED)
    # The accepted suggestion is the task's shape; any other was rejected first.
    offered = [s.shape for _, s in f.suggestions]
    assert f.task.shape in offered
    for _, s in f.suggestions:
        if s.shape != f.task.shape:
            assert EventKind.REJECTED in kinds[:acc]
    # The task was covered, with clearance, and the vehicle hovers at the end.
    angle = f.task.orbit_angle(f.position)
    assert angle.max() >= 0.9 * 2 * math.pi
    assert f.metrics().min_clearance_m > 0.3
    assert np.linalg.norm(f.velocity[-1]) < 0.2
    assert f.in_state(AssistantState.AUTOPILOT).sum() > 0


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["cylinder", "cone", "box"])
@pytest.mark.parametrize("seed", [0, 1])
def test_right_suggestion_accepted_and_completed(shape, seed, make_recogniser):
    _check_completed(_fly(shape, seed, make_recogniser))


def test_rejected_suggestion_pilot_carries_on_without_nagging(make_recogniser):
    f = _fly("box", 0, make_recogniser, behaviour=PilotBehaviour(answer="reject"))
    kinds = f.event_kinds()
    assert EventKind.REJECTED in kinds
    assert EventKind.ACCEPTED not in kinds and not f.in_state(AssistantState.AUTOPILOT).any()
    rej = f.first_event(EventKind.REJECTED)
    memory = AssistantConfig().reject_memory_s
    again = [t for t, s in f.suggestions
             if s.shape == f.task.shape and rej.t < t < rej.t + memory]
    assert again == []
    # The pilot flew the whole task by hand, clear of the box.
    assert f.task.orbit_angle(f.position).max() >= 2 * math.pi - 0.05
    assert not f.collided


def _takeover(make_recogniser, blend_s):
    cfg = AssistantConfig(takeover_blend_s=blend_s)
    beh = PilotBehaviour(takeover_at_progress=0.4, takeover_command=Command(vz=0.4),
                         takeover_duration_s=2.0)
    return _fly("cylinder", 0, make_recogniser, config=cfg, behaviour=beh)


def _world_cmd(f):
    return np.array([np.concatenate([world_from_body(c[:3], y), c[3:]])
                     for c, y in zip(f.command, f.yaw, strict=True)])


def test_takeover_mid_completion_is_blended(make_recogniser):
    f = _takeover(make_recogniser, 0.6)
    ev = f.first_event(EventKind.TAKEOVER)
    assert ev is not None and ev.state_from == AssistantState.AUTOPILOT
    k = int(np.searchsorted(f.t, ev.t))
    assert f.state[k] != f.state[k - 1]  # control returned at once
    w = _world_cmd(f)[k - 1:k + 20, :3]
    jump = float(np.linalg.norm(w[-1] - w[0]))
    assert jump > 0.5  # the pilot asked for something quite different
    step = np.linalg.norm(np.diff(w, axis=0), axis=1)
    assert step.max() < 0.2 * jump  # spread over the window, no jump
    # Against an abrupt hand-back (no blend) the largest one-tick change is much bigger.
    g = _takeover(make_recogniser, 0.0)
    kg = int(np.searchsorted(g.t, g.first_event(EventKind.TAKEOVER).t))
    wg = _world_cmd(g)[kg - 1:kg + 20, :3]
    assert np.linalg.norm(np.diff(wg, axis=0), axis=1).max() > 2.5 * step.max()
    # The vehicle's acceleration peaks lower than with the abrupt hand-back; no collision.
    def peak_accel(fl, i):
        dv = np.diff(fl.velocity[i - 1:i + 20], axis=0)
        return float(np.linalg.norm(dv, axis=1).max()) * PILOT.sample_rate_hz

    assert peak_accel(f, k) < 0.85 * peak_accel(g, kg)
    assert not f.collided and not g.collided


def test_input_dropout_hovers_then_resumes(make_recogniser):
    beh = PilotBehaviour(dropout_at_s=4.0, dropout_s=3.0)
    f = _fly("cylinder", 1, make_recogniser, behaviour=beh)
    lost = f.first_event(EventKind.INPUT_LOST)
    back = f.first_event(EventKind.INPUT_RESTORED)
    assert lost is not None and back is not None
    timeout = AssistantConfig().input_timeout_s
    assert lost.t - f.t[0] == pytest.approx(4.0 + timeout, abs=2.0 / PILOT.sample_rate_hz)
    assert back.t - f.t[0] == pytest.approx(7.0, abs=1.0 / PILOT.sample_rate_hz)
    hover = f.in_state(AssistantState.HOVER)
    k_end = np.flatnonzero(hover)[-1]
    assert np.linalg.norm(f.velocity[k_end]) < 0.15  # it stopped
    np.testing.assert_allclose(f.command[hover], 0.0)
    assert f.state[k_end + 1] == f.state[0]  # MANUAL again
    # Control resumed cleanly and the flight went on to its completion.
    w = _world_cmd(f)[k_end:k_end + 15, :3]
    assert np.linalg.norm(np.diff(w, axis=0), axis=1).max() < 0.3
    # The assistant works on afterwards: it suggests again and the task gets covered.
    assert any(t > back.t for t, _ in f.suggestions)
    assert f.task.orbit_angle(f.position).max() >= 0.9 * 2 * math.pi
    assert not f.collided
