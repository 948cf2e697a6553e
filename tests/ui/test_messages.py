"""The wire schema: every message round-trips, bad messages are refused with clear errors."""

from __future__ import annotations

import json
import math

import pytest

from autocomplete3d.ui import messages as m
from autocomplete3d.ui.status import HudStatus


def _example(cls: type) -> object:
    """A valid instance of each message type."""
    examples = {
        m.Hello: m.Hello(version=1, session_id="abc", seed=3, scene={"primitives": []},
                         vehicle={"camera_vfov_deg": 58.5}, sim_rate_hz=60.0, state_rate_hz=30.0,
                         input_timeout_s=0.5, labels=("cylinder", "cone", "box"),
                         colors={"cone": "#f97316"}, assistant="manual"),
        m.State: m.State(seq=1, t=0.5, flight_time_s=0.25, position=(1, 2, 3), velocity=(0, 0, 0), yaw=0.1,
                         yaw_rate=0.0, collided=False, assistant="manual",
                         probabilities={"cone": 0.7}, clearance_m=None, suggestion_id=0,
                         completion_id=0, change_points=((1, 2, 3),), recording=False,
                         record_label=None, recorded_samples=0, ack_seq=4, pilot_active=True,
                         counters={"ticks": 3.0},
                         status=HudStatus(state="suggesting", headline="Circling a cone?",
                                          offer_shape="cone", confidence=0.93,
                                          basis="round orbit")),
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


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.TYPE)
def test_round_trip_through_json(cls):
    msg = _example(cls)
    text = m.dumps(msg)
    parse = m.parse_client if cls.TYPE in m.CLIENT_MESSAGES else m.parse_server
    back = parse(text)
    assert type(back) is cls
    assert back == msg
    assert parse(json.loads(text)) == msg  # decoded JSON too
    assert json.loads(text)["type"] == cls.TYPE == msg.type
    assert list(json.loads(text))[0] == "type"  # the tag first, then the fields in order


def test_schema_is_the_json_schema_of_every_message():
    s = m.schema()
    assert s["version"] == m.PROTOCOL_VERSION
    assert set(s["client"]) == {"input", "accept", "reject", "record", "reset", "ping",
                                "study_join", "study_start", "study_tlx", "study_leave"}
    assert set(s["server"]) == {"hello", "state", "suggestion", "completion", "event", "pong",
                                "error", "study"}
    tlx = s["client"]["study_tlx"]
    assert tlx["additionalProperties"] is False
    assert tlx["required"] == ["trial", "condition", "ratings"]
    assert tlx["properties"]["condition"]["enum"] == ["manual", "assisted"]
    assert tlx["properties"]["ratings"]["additionalProperties"] == {
        "type": "number", "minimum": 0.0, "maximum": 100.0}
    assert s["server"]["study"]["properties"]["phase"]["enum"] == [
        "participant", "briefing", "flying", "tlx", "complete"]
    inp = s["client"]["input"]
    assert inp["properties"]["type"]["const"] == "input"
    assert inp["properties"]["seq"] == {"minimum": 0, "title": "Seq", "type": "integer"}
    assert inp["properties"]["forward"]["maximum"] == 1.0
    assert s["client"]["record"]["required"] == ["action"]
    state = s["server"]["state"]
    assert state["properties"]["position"]["prefixItems"] == [{"type": "number"}] * 3
    assert state["properties"]["change_points"]["items"]["maxItems"] == 3
    assert state["properties"]["status"] == {"$ref": "#/$defs/HudStatus"}
    assert "headline" in state["$defs"]["HudStatus"]["required"]
    assert s["server"]["state"]["properties"]["clearance_m"]["anyOf"] == [
        {"type": "number"}, {"type": "null"}]
    json.dumps(s)  # JSON-ready


@pytest.mark.parametrize("text, needle", [
    ("not json", "not valid JSON"),
    ("[1, 2]", "JSON object"),
    ('{"type": "fly"}', "unknown message type 'fly'"),
    ('{"seq": 1}', "unknown message type None"),
    ('{"type": "input", "seq": 1}', "missing field(s) ['forward', 'left', 'up', 'yaw']"),
    ('{"type": "input", "seq": 1, "forward": 1.5, "left": 0, "up": 0, "yaw": 0}',
     "input.forward: input should be less than or equal to 1"),
    ('{"type": "input", "seq": -1, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq: input should be greater than or equal to 0"),
    ('{"type": "input", "seq": 1.5, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq: input should be a valid integer"),
    ('{"type": "input", "seq": 1, "forward": NaN, "left": 0, "up": 0, "yaw": 0}',
     "input.forward: input should be a finite number"),
    ('{"type": "input", "seq": 1, "forward": "1", "left": 0, "up": 0, "yaw": 0}',
     "input.forward: input should be a valid number"),
    ('{"type": "input", "seq": true, "forward": 0, "left": 0, "up": 0, "yaw": 0}',
     "input.seq: input should be a valid integer"),
    ('{"type": "accept", "now": true}', "unknown field(s) ['now']"),
    ('{"type": "record", "action": "pause"}', "record.action: input should be 'start' or 'stop'"),
    ('{"type": "record", "action": "start", "label": 3}', "record.label: input should be a valid string"),
    ('{"type": "study_join"}', "missing field(s) ['participant_id']"),
    ('{"type": "study_join", "participant_id": 7}', "study_join.participant_id: input should be a valid string"),
    ('{"type": "study_tlx", "trial": 1, "condition": "both", "ratings": {}}',
     "study_tlx.condition: input should be 'manual' or 'assisted'"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {"effort": -1}}',
     "study_tlx.ratings.effort: input should be greater than or equal to 0"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {"effort": "a"}}',
     "study_tlx.ratings.effort: input should be a valid number"),
    ('{"type": "study_tlx", "trial": 1, "condition": "manual", "ratings": {}, "choices": [1]}',
     "study_tlx.choices[0]: input should be a valid string"),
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
    with pytest.raises(ValueError, match=r"position.2\n  Field required"):
        m.State(**{**dict(s), "position": (1, 2)})
    with pytest.raises(ValueError, match=r"Input should be a finite number"):
        m.Pong(nonce=1, t=math.inf)
    with pytest.raises(ValueError, match=r"Input should be a valid number"):
        m.Pong(nonce=1, t="1")
    with pytest.raises(ValueError, match=r"frozen"):
        s.t = 2.0  # type: ignore[misc]
    assert m.Input(seq=0, forward=1, left=0, up=0, yaw=0).forward == 1.0
