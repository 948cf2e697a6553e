"""The HUD's lines: what the assistant watches, why it does not offer, what it offers and how
sure it is (the number that triggered the offer), and the notices after a transition."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from autocomplete3d.assistant import (
    AssistantOutput,
    AssistantState,
    Event,
    EventKind,
    Suggestion,
)
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command
from autocomplete3d.ui import messages as m
from autocomplete3d.ui.session import FlySession, InputConfig, SessionConfig
from autocomplete3d.ui.status import (
    NOTICE_S,
    StatusTracker,
    StatusView,
    offer_confidence,
    status_text,
    swept_angle_deg,
)

A = AssistantState


def _out(state: AssistantState, events=(), suggestion=None, probabilities=None,
         completion=None, change_points=()) -> AssistantOutput:
    return AssistantOutput(command=Command.hover(), state=state, events=tuple(events),
                           suggestion=suggestion, probabilities=probabilities,
                           change_points=tuple(change_points), completion=completion,
                           clearance_m=None)


def _event(t, kind, a, b, reason="why") -> Event:
    return Event(t=t, kind=kind, state_from=a, state_to=b, reason=reason)


def _suggestion(shape: str, probs: dict[str, float]) -> Suggestion:
    from autocomplete3d.types import Shape

    return Suggestion(shape=Shape(shape), probabilities=probs, preview=np.zeros((2, 3)),
                      display_angle_deg=0, display_axis=np.array([1.0, 0, 0]), reliable=True,
                      reason="ok")


@pytest.mark.parametrize("shape, probs, want", [
    ("cylinder", {"cylinder": 0.95, "cone": 0.03, "box": 0.02}, (0.95, "recognised")),
    ("cylinder", {"cylinder": 0.59, "cone": 0.34, "box": 0.07}, (0.93, "round orbit")),
    ("cone", {"cylinder": 0.25, "cone": 0.70, "box": 0.05}, (0.95, "round orbit")),
    ("box", {"cylinder": 0.05, "cone": 0.03, "box": 0.92}, (0.92, "recognised")),
])
def test_the_confidence_is_the_number_that_triggered_the_offer(shape, probs, want):
    conf, basis = offer_confidence(shape, probs, threshold=0.9)
    assert conf == pytest.approx(want[0]) and basis == want[1]


def test_swept_angle_round_the_centre_after_a_straight_lead_in():
    a = np.linspace(-math.pi / 2, math.pi / 3, 80)  # 150 deg of a 5 m circle round (3, 4)
    arc = np.column_stack([3 + 5 * np.cos(a), 4 + 5 * np.sin(a)])
    deg, dist = swept_angle_deg(arc)
    assert deg == pytest.approx(150.0, abs=0.5) and dist == pytest.approx(5.0, abs=0.01)
    lead = np.column_stack([np.full(30, 3.0), np.linspace(-9.0, -1.1, 30)])  # north, then round
    deg, dist = swept_angle_deg(np.vstack([lead, arc]))
    assert 100.0 < deg <= 151.0 and dist == pytest.approx(5.0, abs=0.1)
    assert swept_angle_deg(np.column_stack([np.arange(20.0), np.zeros(20)])) is None
    assert swept_angle_deg(arc[:3]) is None


def test_every_state_has_words():
    watch = status_text(StatusView(t=3.0, state="manual", watched_deg=140.2, centre_m=5.16,
                                   change_points=2))
    assert watch.headline == "Watching: 140° flown round a centre 5.2 m away · 2 change points"
    assert watch.detail == "" and watch.watched_deg == 140.2
    idle = status_text(StatusView(t=0.0, state="manual"))
    assert idle.headline.startswith("Watching: fly round an object")
    why = "cylinder recognised (p=0.95) but not offered: the cylinder fit is not reliable yet"
    refused = status_text(StatusView(t=3.0, state="manual", refusal=("unreliable", why)))
    assert refused.detail == "C" + why[1:] and refused.refusal == "unreliable"
    offer = status_text(StatusView(t=3.0, state="suggesting",
                                   offer=("box", 0.934, "recognised")))
    assert offer.headline.startswith("Circling a box? ") and "93 % sure (p(box))" in \
        offer.headline
    assert "Enter accepts" in offer.detail and offer.confidence == 0.934
    round_ = status_text(StatusView(t=3.0, state="suggesting",
                                    offer=("cylinder", 0.93, "round orbit")))
    assert "93 % sure (p(cylinder) + p(cone): a round orbit)" in round_.headline
    ap = status_text(StatusView(t=3.0, state="autopilot", offer=("cone", 0.9, "recognised"),
                                progress=0.4))
    assert ap.headline == "Autopilot completing the cone orbit, 40 % flown"
    assert "takes over" in ap.detail
    assert status_text(StatusView(t=3.0, state="hover")).headline == "No input: hovering"


def test_a_notice_shows_for_a_while_then_goes():
    v = StatusView(t=10.0, state="manual", notice=("completed", 10.0, "cylinder", "done"))
    assert status_text(v).notice.startswith("Completed the cylinder orbit")
    assert status_text(v).notice_kind == "completed"
    later = StatusView(t=10.0 + NOTICE_S + 0.1, state="manual", notice=v.notice)
    assert status_text(later).notice == "" and status_text(later).notice_kind == ""


def test_the_tracker_follows_a_round_offer_through_the_autopilot_to_its_end():
    tr = StatusTracker(threshold=0.9)
    probs = {"cylinder": 0.59, "cone": 0.34, "box": 0.07}
    a = np.linspace(-math.pi / 2, 0.0, 60)  # a quarter circle of 5 m round the origin
    for k, ang in enumerate(a):
        p = (5 * math.cos(ang), 5 * math.sin(ang), 2.0)
        tr.step(k * 0.1, _out(A.MANUAL, change_points=[np.zeros(3)] if k in (20, 40) else ()),
                p, speed_mps=1.0)
    s = tr.status()
    assert s.watched_deg == pytest.approx(90.0, abs=6.0) and "2 change points" in s.headline
    t = 6.0
    tr.step(t, _out(A.MANUAL, [_event(t, EventKind.NOT_OFFERED, A.MANUAL, A.MANUAL,
                                      "cylinder not offered: not reliable yet")]), p, 1.0)
    assert tr.status().detail == "Cylinder not offered: not reliable yet"
    assert tr.status().refusal == "not_offered"  # no code on the event: keyed by its kind
    t = 7.0
    tr.step(t, _out(A.SUGGESTING, [_event(t, EventKind.SUGGESTED, A.MANUAL, A.SUGGESTING)],
                    _suggestion("cylinder", probs), probs), p, 1.0)
    s = tr.status()
    assert s.state == "suggesting" and s.offer_shape == "cylinder"
    assert s.confidence == pytest.approx(0.93) and s.basis == "round orbit"
    assert "Circling a cylinder?" in s.headline and s.detail.startswith("Enter accepts")
    changed = {"cylinder": 0.30, "cone": 0.30, "box": 0.40}  # later decisions do not change it
    tr.step(7.5, _out(A.SUGGESTING, (), _suggestion("cylinder", changed), changed), p, 1.0)
    assert tr.status().confidence == pytest.approx(0.93)
    path = np.array([[5.0 * math.cos(x), 5.0 * math.sin(x), 2.0]
                     for x in np.linspace(0.0, math.pi, 50)])
    t = 8.0
    tr.step(t, _out(A.AUTOPILOT, [_event(t, EventKind.ACCEPTED, A.SUGGESTING, A.AUTOPILOT)],
                    completion=path), path[0], 1.0)
    tr.step(9.0, _out(A.AUTOPILOT, completion=path), path[25], 1.0)
    s = tr.status()
    assert s.headline == "Autopilot completing the cylinder orbit, 51 % flown"
    t = 12.0
    tr.step(t, _out(A.MANUAL, [_event(t, EventKind.COMPLETED, A.AUTOPILOT, A.MANUAL)]),
            path[-1], 0.0)
    s = tr.status()
    assert s.state == "manual" and s.notice_kind == "completed"
    assert s.notice.startswith("Completed the cylinder orbit")
    assert s.offer_shape is None and s.watched_deg is None  # a new motion is watched
    assert "2 change points" not in s.headline
    tr.step(t + NOTICE_S + 1.0, _out(A.MANUAL), path[-1], 0.0)
    assert tr.status().notice == ""


@pytest.mark.parametrize("kind, notice_kind, words", [
    (EventKind.TAKEOVER, "taken_over", "Taken over"),
    (EventKind.REJECTED, "withdrawn", "you rejected the box"),
    (EventKind.EXPIRED, "withdrawn", "no answer in time"),
])
def test_takeover_and_withdrawals_have_notices(kind, notice_kind, words):
    tr = StatusTracker()
    probs = {"cylinder": 0.02, "cone": 0.03, "box": 0.95}
    tr.step(1.0, _out(A.SUGGESTING, [_event(1.0, EventKind.SUGGESTED, A.MANUAL, A.SUGGESTING)],
                      _suggestion("box", probs), probs), (0, 0, 2), 1.0)
    tr.step(2.0, _out(A.MANUAL, [_event(2.0, kind, A.SUGGESTING, A.MANUAL, "r")]), (0, 0, 2), 1.0)
    s = tr.status()
    assert s.notice_kind == notice_kind and words in s.notice and s.offer_shape is None


def test_a_reset_shows_a_notice_and_restarts_the_watch(tmp_path):
    from autocomplete3d.ui.pipeline import ManualPipeline

    cfg = SessionConfig(seed=3, record_dir=str(tmp_path))
    s = FlySession(cfg, pipeline=ManualPipeline(cfg.input.timeout_s))
    for k in range(120):
        s.handle(m.Input(seq=k + 1, forward=1.0, left=0, up=0, yaw=0.3))
        s.step()
    st = s.state_message()
    assert st.flight_time_s == pytest.approx(2.0, abs=0.02) and st.t == pytest.approx(2.0, 0.02)
    assert st.status.state == "manual" and st.status.headline.startswith("Watching")
    s.handle(m.Reset())
    s.step()
    st = s.state_message()
    assert st.flight_time_s == pytest.approx(s.dt, abs=1e-3) and st.t > 2.0  # a new flight
    assert st.status.notice == "Back at the start" and st.status.notice_kind == "reset"
    assert st.status.watched_deg is None


def _model() -> str | None:
    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR

    return str(DEFAULT_MODEL_DIR) if (DEFAULT_MODEL_DIR / "model.json").is_file() else None


@pytest.mark.skipif(_model() is None, reason="needs a trained classifier")
def test_a_scripted_orbit_shows_the_assistants_own_trigger_number(tmp_path):
    """In the fly session: while the assistant watches the HUD says how far round it is; its
    offer shows the number in the assistant's own SUGGESTED reason."""
    from fly_helpers import ScriptedPilot

    s = FlySession(SessionConfig(seed=3, record_dir=str(tmp_path)))
    pilot, start = ScriptedPilot(0, seed=1, shape="box")._plan(json.loads(m.dumps(s.hello())))
    s.handle(m.Reset(position=tuple(start.position), yaw=start.yaw))
    s.step()
    mapping, watched, offer = InputConfig(), [], None
    for k in range(round(40.0 / s.dt)):
        if k % 2 == 0:
            cmd = pilot.step(s.state.t, s.state)
            a = mapping.axes(cmd or Command.hover(), TUM_SIMULATOR)
            s.handle(m.Input(seq=k + 1, forward=a.forward, left=a.left, up=a.up, yaw=a.yaw))
        out = s.step()
        st = s.state_message().status
        if st.state == "manual" and st.watched_deg is not None:
            watched.append(st.watched_deg)
        sug = [e for e in out if isinstance(e, m.EventMsg) and e.kind == "suggested"]
        if sug:
            offer = (sug[0].reason, st)
            break
    assert offer is not None, "no suggestion in 40 s"
    reason, st = offer
    assert max(watched) > 45.0  # it said how far round the orbit was before offering
    number = re.search(r"p\(cylinder\)\+p\(cone\)=([0-9.]+)|\(p=([0-9.]+)\)", reason)
    trigger = float(number.group(1) or number.group(2))
    assert st.state == "suggesting" and st.confidence == pytest.approx(trigger, abs=0.006)
    assert f"Circling a {st.offer_shape}?" in st.headline and st.offer_shape in reason
