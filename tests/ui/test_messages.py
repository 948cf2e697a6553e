"""The wire schema: every message round-trips, bad messages are refused with clear errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from autocomplete3d.ui import messages as m


def _example(cls: type) -> object:
    """A valid instance of each message type."""
    examples = {
        m.Hello: m.Hello(version=1, session_id="abc", seed=3, scene={"primitives": []},
                         vehicle={"camera_vfov_deg": 58.5}, sim_rate_hz=60.0, state_rate_hz=30.0,
                         input_timeout_s=0.5, labels=("cylinder", "cone", "box"),
                         colors={"cone": "#f97316"}, assistant="manual"),
        m.State: m.State(seq=1, t=0.5, position=(1, 2, 3), velocity=(0, 0, 0), yaw=0.1,
                         yaw_rate=0.0, collided=False, assistant="manual",
                         probabilities={"cone": 0.7}, clearance_m=None, suggestion_id=0,
                         completion_id=0, change_points=((1, 2, 3),), recording=False,
                         record_label=None, recorded_samples=0, ack_seq=4, pilot_active=True,
                         counters={"ticks": 3.0}),
        m.Suggestion: m.Suggestion(id=1, active=True, shape="cone", probabilities=None,
                                   preview=((0, 0, 1), (1, 0, 1)), display_angle_deg=45,
                                   display_axis=(1, 0, 0), anchor=(0, 0, 1), reliable=True,
                                   reason="ok"),
        m.Completion: m.Completion(id=2, active=True, shape="box", path=((0, 0, 1),)),
        m.EventMsg: m.EventMsg(t=1.0, kind="accept", state_from="suggesting",
                               state_to="autopilot", reason="pilot accepted"),
        m.Pong: m.Pong(nonce=5, t=1.0),
        m.ErrorMsg: m.ErrorMsg(message="bad", dropped=1),
        m.Input: m.Input(seq=3, forward=0.5, left=-1, up=0, yaw=1),
        m.Accept: m.Accept(), m.Reject: m.Reject(), m.Reset: m.Reset(position=(1, 2, 3), yaw=0.5),
        m.Record: m.Record(action="start", label="box"), m.Ping: m.Ping(nonce=9),
        m.StudyMsg: m.StudyMsg(phase="tlx", participant_id="P01", trial=2, n_trials=5,
                               condition="assisted", position=1, shape="cone",
                               instructions="rate it", step=5, n_steps=20, attempts=1,
                               progress=1.0, subscales=("effort",), pairs=("effort|performance",),
                               error=None),
        m.StudyJoin: m.StudyJoin(participant_id="P01"), m.StudyStart: m.StudyStart(),
        m.StudyTLX: m.StudyTLX(trial=2, condition="manual", ratings={"effort": 55},
                               choices=("effort",)),
        m.StudyLeave: m.StudyLeave(),
    }
    return examples[cls]


ALL = [*m.SERVER_MESSAGES.values(), *m.CLIENT_MESSAGES.values()]


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.type)
def test_round_trip_through_json(cls):
    msg = _example(cls)
    text = m.dumps(msg)
    parse = m.parse_client if cls.type in m.CLIENT_MESSAGES else m.parse_server
    back = parse(text)
    assert type(back) is cls
    assert back == msg
    assert json.loads(text)["type"] == cls.type


def test_schema_lists_every_message_and_field():
    s = m.schema()
    assert s["version"] == m.PROTOCOL_VERSION
    assert set(s["client"]) == {"input", "accept", "reject", "record", "reset", "ping",
                                "study_join", "study_start", "study_tlx", "study_leave"}
    assert set(s["server"]) == {"hello", "state", "suggestion", "completion", "event", "pong",
                                "error", "study"}
    assert s["client"]["study_tlx"]["fields"] == {
        "trial": "int", "condition": "enum[manual,assisted]", "ratings": "dict[str,float]",
        "choices": "list[str]|null"}
    assert s["server"]["study"]["fields"]["phase"] == \
        "enum[participant,briefing,flying,tlx,complete]"
    assert s["client"]["input"]["fields"] == {"seq": "int", "forward": "float",
                                              "left": "float", "up": "float", "yaw": "float"}
    assert s["client"]["record"]["fields"]["action"] == "enum[start,stop]"
    assert s["client"]["record"]["required"] == ["action"]
    assert s["server"]["state"]["fields"]["position"] == "vec3"
    assert s["server"]["state"]["fields"]["change_points"] == "list[vec3]"
    assert s["server"]["state"]["fields"]["clearance_m"] == "float|null"
    assert s["server"]["state"]["fields"]["probabilities"] == "dict[str,float]|null"
    json.dumps(s)  # JSON-ready


@pytest.mark.parametrize("text, needle", [
    ("not json", "not valid JSON"),
    ("[1, 2]", "JSON object"),
    ('{"type": "fly"}', "unknown message type 'fly'"),
    ('{"seq": 1}', "unknown message type None"),
    ('{"type": "input", "seq": 1}', "missing field(s) ['forward', 'left', 'up', 'yaw']"),
    ('{"type": "input", "seq": 1, "forward": 1.5, "left": 0, "up": 0, "yaw": 0}',
     "input.forward must be in [-1, 1]"),
    ('{"type": "input", "seq": -1, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq must be non-negative"),
    ('{"type": "input", "seq": 1.5, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq must be an integer"),
    ('{"type": "input", "seq": 1, "forward": NaN, "left": 0, "up": 0, "yaw": 0}',
     "input.forward must be finite"),
    ('{"type": "input", "seq": 1, "forward": "1", "left": 0, "up": 0, "yaw": 0}',
     "input.forward must be a number"),
    ('{"type": "input", "seq": true, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq must be an integer"),
    ('{"type": "accept", "now": true}', "unknown field(s) ['now']"),
    ('{"type": "record", "action": "pause"}', "record.action must be one of"),
    ('{"type": "record", "action": "start", "label": 3}', "record.label must be a string"),
    ('{"type": "study_join"}', "missing field(s) ['participant_id']"),
    ('{"type": "study_join", "participant_id": 7}', "study_join.participant_id must be a string"),
    ('{"type": "study_tlx", "trial": 1, "condition": "both", "ratings": {}}',
     "study_tlx.condition must be one of"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {"effort": -1}}',
     "study_tlx.ratings.effort must be in [0, 100]"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {"effort": "a"}}',
     "study_tlx.ratings.effort must be a number"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {}, "choices": [1]}',
     "study_tlx.choices[0] must be a string"),
])
def test_bad_client_messages_are_refused_with_a_reason(text, needle):
    with pytest.raises(ValueError) as err:
        m.parse_client(text)
    assert needle in str(err.value)


def test_oversized_client_message_is_refused():
    text = json.dumps({"type": "ping", "nonce": 1, "pad": "x" * m.MAX_CLIENT_MESSAGE_BYTES})
    with pytest.raises(ValueError, match="exceeds"):
        m.parse_client(text)


def test_server_message_types_are_not_accepted_from_clients():
    with pytest.raises(ValueError, match="unknown message type 'pong'"):
        m.parse_client(m.dumps(m.Pong(nonce=1, t=0.0)))


def test_constructor_validates_and_normalises():
    s = _example(m.State)
    assert s.position == (1.0, 2.0, 3.0) and isinstance(s.position, tuple)
    with pytest.raises(ValueError, match=r"state.position must be a list of 3 numbers"):
        replace(s, position=(1, 2))
    with pytest.raises(ValueError, match=r"pong.t must be finite"):
        m.Pong(nonce=1, t=math.inf)
    assert m.Input(seq=0, forward=1, left=0, up=0, yaw=0).forward == 1.0
