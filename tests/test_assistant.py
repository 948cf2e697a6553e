"""Assistant: bad samples dropped, input loss -> hover -> blended resume, settings checked,
and a completion that would clip an obstacle is not flown as is."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from autocomplete3d.assistant import (
    Assistant,
    AssistantConfig,
    AssistantState,
    EventKind,
)
from autocomplete3d.demo import demo_task
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command, Quadrotor, VehicleState
from autocomplete3d.sim.world import Cylinder, Pose, Scene


@pytest.fixture(scope="module")
def make_recogniser():
    from autocomplete3d.classify.classifier import MotionClassifier
    from autocomplete3d.recognise import Recogniser, default_classifier

    path = os.environ.get("AUTOCOMPLETE3D_MODEL")
    if path:
        clf = MotionClassifier.load(path)
    else:
        try:
            clf = default_classifier()
        except ValueError as exc:
            pytest.skip(f"no classifier to recognise with: {exc}")
    return lambda: Recogniser(clf)


def test_bad_samples_are_dropped_and_counted(make_recogniser):
    a = Assistant(TUM_SIMULATOR, recogniser=make_recogniser())
    quad = Quadrotor(TUM_SIMULATOR)
    s = quad.initial_state([0.0, 0.0, 2.0])
    out = a.step(0.0, Command(vx=1.0), s)
    assert out.state is AssistantState.MANUAL and out.command == Command(vx=1.0)
    for t, state in ((float("nan"), s), (0.0, s), (-1.0, s), (0.1, None), ("x", s)):
        out = a.step(t, Command(), state)  # never raises
        assert out.state is AssistantState.MANUAL
    assert a.dropped == 5
    assert a.step(0.05, Command(vy=0.5), s).command == Command(vy=0.5)


def test_input_loss_hovers_and_resumes_with_a_blend(make_recogniser):
    cfg = AssistantConfig(input_timeout_s=0.5, takeover_blend_s=0.6)
    a = Assistant(TUM_SIMULATOR, config=cfg, recogniser=make_recogniser())
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    s = quad.initial_state([0.0, 0.0, 2.0])
    dt, fly_cmd = 0.05, Command(vx=1.0, vz=0.2)
    outs = []
    for k in range(200):
        t = k * dt
        pilot = None if 40 <= k < 100 else fly_cmd  # the link drops for 3 s at t = 2 s
        out = a.step(t, pilot, s)
        outs.append((t, out, s))
        s = quad.step(s, out.command, dt)
    states = [o.state for _, o, _ in outs]
    lost = next(e for e in a.events if e.kind == EventKind.INPUT_LOST)
    back = next(e for e in a.events if e.kind == EventKind.INPUT_RESTORED)
    # Until the timeout the last command is held; then hover.
    assert lost.t == pytest.approx(2.5, abs=1e-9)  # first tick > 0.5 s after the last (1.95 s)
    assert all(o.command == fly_cmd for t, o, _ in outs if 2.0 <= t < lost.t)
    assert all(o.command == Command.hover() for t, o, _ in outs if lost.t <= t < back.t)
    assert states[int(round(lost.t / dt))] is AssistantState.HOVER
    assert back.t == pytest.approx(5.0) and back.state_to is AssistantState.MANUAL
    speed = [np.linalg.norm(st.velocity) for t, _, st in outs if t == pytest.approx(back.t)]
    assert speed[0] < 0.05  # it had stopped
    # Resume: the command fades in from hover over the blend window, monotone, no jump.
    vx = np.array([o.command.vx for t, o, _ in outs if back.t <= t <= back.t + 0.8])
    assert vx[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(vx) >= -1e-9) and np.diff(vx).max() < 0.2
    assert vx[-1] == pytest.approx(1.0)
    assert states[-1] is AssistantState.MANUAL and a.dropped == 0
    assert [e.kind for e in a.events] == [EventKind.INPUT_LOST, EventKind.INPUT_RESTORED]


def test_settings_are_checked():
    with pytest.raises(ValueError, match="takeover_threshold"):
        AssistantConfig(takeover_threshold=1.5)
    with pytest.raises(ValueError, match="input_timeout_s"):
        AssistantConfig(input_timeout_s=0.0)
    with pytest.raises(ValueError, match="completion_speed_mps"):
        AssistantConfig(completion_speed_mps=-1.0)
    with pytest.raises(ValueError, match="vehicle_params"):
        Assistant("tum", recogniser=object())


def test_a_completion_that_would_clip_an_obstacle_is_not_flown_as_is(make_recogniser):
    """Replay a manual box orbit; the assistant's scene has a pole standing on the rest of
    the orbit. Every suggestion it offers keeps clear of the pole (pushed out), or it is
    not offered, and the reason says so."""
    task = demo_task(0, "box")
    flight = fly(task, PilotParams.preset(Skill.INTERMEDIATE), seed=0)
    on_path = task.intended_point(0.85 * 2 * math.pi)
    pole = Cylinder(0.3, 12.0, Pose([on_path[0], on_path[1], 0.0], np.eye(3)))
    scene = Scene((task.primitive, pole))
    cfg = AssistantConfig()
    a = Assistant(TUM_SIMULATOR, scene=scene, config=cfg, recogniser=make_recogniser())
    previews, reasons = [], []
    for i in range(len(flight)):
        st = VehicleState(t=float(flight.t[i]), position=flight.position[i],
                          velocity=flight.velocity[i], yaw=float(flight.yaw[i]))
        c = flight.command_body[i]
        out = a.step(float(flight.t[i]), Command(*map(float, c)), st)
        reasons += [e.reason for e in out.events]
        if out.suggestion is not None:
            previews.append(out.suggestion.preview)
            reasons.append(out.suggestion.reason)
    assert previews or any("not offered" in r for r in reasons), reasons
    for p in previews:
        gap = float(np.min(pole.signed_distance(p))) - TUM_SIMULATOR.radius_m
        assert gap >= cfg.safety.min_clearance_m - 1e-3
    assert any("cylinder" in r and ("moved" in r or "not offered" in r) for r in reasons), reasons
