"""The wire protocol of ``autocomplete3d fly``: every WebSocket message, defined once.

Each message is a frozen pydantic model with a ``type`` tag (its class attribute ``TYPE``);
``to_dict`` gives its JSON form and ``parse_client`` / ``parse_server`` turn JSON back into a
validated message (``ValueError`` naming the bad field otherwise). Validation is strict: no
string is read as a number, no float as an integer, no NaN or infinity. :func:`schema` gives
each message's JSON Schema, generated from the models; the browser reads it from
``/protocol.json`` at start and checks its own builders against it (``static/js/protocol.js``).

Units are SI in the world frame ENU (x east, y north, z up); stick axes are normalised to
[-1, 1]: ``forward`` (+ = body x), ``left`` (+ = body y), ``up`` (+ = climb), ``yaw``
(+ = anticlockwise seen from above).
"""

from __future__ import annotations

import json
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from autocomplete3d.ui.status import HudStatus

#: Bumped on any incompatible change; client and server refuse other versions.
#: 2: the study messages (``study`` from the server; ``study_join``, ``study_start``,
#: ``study_tlx``, ``study_leave`` from the page). 3: JSON Schema in ``/protocol.json``;
#: ``state`` carries ``flight_time_s`` and the HUD's ``status`` lines.
PROTOCOL_VERSION = 3

#: A point or vector ``[x, y, z]`` (m or m/s, world ENU).
Vec3 = tuple[float, float, float]

#: A stick axis, normalised.
Unit = Annotated[float, Field(ge=-1.0, le=1.0)]

#: Largest text message the server accepts from a client (bytes).
MAX_CLIENT_MESSAGE_BYTES = 4096

RecordAction = Literal["start", "stop"]

#: Phases of a study session (``autocomplete3d fly --study DIR``).
StudyPhase = Literal["participant", "briefing", "flying", "tlx", "complete"]

__all__ = [
    "PROTOCOL_VERSION",
    "Hello", "State", "Suggestion", "Completion", "EventMsg", "Pong", "ErrorMsg", "StudyMsg",
    "Input", "Accept", "Reject", "Record", "Reset", "Ping",
    "StudyJoin", "StudyStart", "StudyTLX", "StudyLeave", "HudStatus",
    "CLIENT_MESSAGES", "SERVER_MESSAGES", "parse_client", "parse_server", "schema", "dumps",
]


class _Message(BaseModel):
    """Behaviour shared by every message: strict validation, ``to_dict`` and ``from_dict``."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)

    #: The ``type`` tag of the message class (the default of its ``type`` field).
    TYPE: ClassVar[str] = ""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        cls.TYPE = cls.model_fields["type"].default

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of this message, ``type`` first."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> _Message:
        """Validate a decoded JSON object (with its ``type``) and build the message."""
        if not isinstance(d, dict):
            raise ValueError(f"a message must be a JSON object; got {type(d).__name__}")
        return cls.from_json(json.dumps(d))

    @classmethod
    def from_json(cls, text: str | bytes) -> _Message:
        """Validate JSON text of this message type and build the message."""
        try:
            return cls.model_validate_json(text)
        except ValidationError as exc:
            raise _invalid(cls.TYPE, exc) from None


def _invalid(tag: str, exc: ValidationError) -> ValueError:
    """A one-line ValueError naming the bad field(s) of a ``tag`` message."""
    errors = exc.errors(include_url=False)
    top = [e for e in errors if len(e["loc"]) == 1]
    unknown = sorted(str(e["loc"][0]) for e in top if e["type"] == "extra_forbidden")
    if unknown:
        return ValueError(f"{tag} message has unknown field(s) {unknown}")
    missing = sorted(str(e["loc"][0]) for e in top if e["type"] == "missing")
    if missing:
        return ValueError(f"{tag} message is missing field(s) {missing}")
    e = errors[0]
    where = tag
    for part in e["loc"]:
        if isinstance(part, int):
            where += f"[{part}]"
        elif "[" not in part and "-" not in part:  # not a union member's name
            where += f".{part}"
    msg = e["msg"][:1].lower() + e["msg"][1:]
    return ValueError(f"{where}: {msg}; got {e['input']!r}")


# ---------------------------------------------------------------- server -> client
class Hello(_Message):
    """First message on every connection: versions, the scene and the vehicle.

    ``session_id`` changes when the server restarts (the page then rebuilds its scene);
    ``scene`` is :meth:`Scene.to_json` decoded; ``vehicle`` holds the limits and camera
    field of view (deg) of the simulated drone; ``assistant`` says which assistant runs
    (or why none does).
    """

    type: Literal["hello"] = "hello"
    version: int
    session_id: str
    seed: int
    scene: dict[str, Any]
    vehicle: dict[str, Any]
    sim_rate_hz: float
    state_rate_hz: float
    input_timeout_s: float
    labels: tuple[str, ...]
    colors: dict[str, str]
    assistant: str


class State(_Message):
    """The vehicle and assistant at sim time ``t`` (s), sent at the state rate.

    ``ack_seq`` is the last ``input.seq`` the simulation applied; ``suggestion_id`` and
    ``completion_id`` name the latest :class:`Suggestion` / :class:`Completion` sent (0 =
    none); ``change_points`` are the positions (m) detected since the previous state.
    ``t`` runs on from the server's start; ``flight_time_s`` from the start of this flight
    (reset to 0 by a reset). ``status`` is what the assistant is doing, in words
    (:class:`~autocomplete3d.ui.status.HudStatus`).
    """

    type: Literal["state"] = "state"
    seq: int
    t: float
    flight_time_s: float
    position: Vec3
    velocity: Vec3
    yaw: float
    yaw_rate: float
    collided: bool
    assistant: str
    probabilities: dict[str, float] | None
    clearance_m: float | None
    suggestion_id: int
    completion_id: int
    change_points: tuple[Vec3, ...]
    recording: bool
    record_label: str | None
    recorded_samples: int
    ack_seq: int
    pilot_active: bool
    counters: dict[str, float]
    status: HudStatus


class Suggestion(_Message):
    """A suggested motion (``active``) or its withdrawal (``active`` false, empty fields).

    ``preview`` (m, world) is the exact fitted completion; the icon is the helix of
    ``shape`` drawn at ``anchor`` with its axis along ``display_axis`` turned to the nearest
    of 8 orientations ``display_angle_deg``.
    """

    type: Literal["suggestion"] = "suggestion"
    id: int
    active: bool
    shape: str | None
    probabilities: dict[str, float] | None
    preview: tuple[Vec3, ...]
    display_angle_deg: int | None
    display_axis: Vec3 | None
    anchor: Vec3 | None
    reliable: bool
    reason: str


class Completion(_Message):
    """The path (m, world) the autopilot flies (``active``), or its end."""

    type: Literal["completion"] = "completion"
    id: int
    active: bool
    shape: str | None
    path: tuple[Vec3, ...]


class EventMsg(_Message):
    """A transition of the assistant's state machine, or a session event (reset, record)."""

    type: Literal["event"] = "event"
    t: float
    kind: str
    state_from: str
    state_to: str
    reason: str


class Pong(_Message):
    """Answer to :class:`Ping`, echoing its ``nonce``; ``t`` is the sim time (s)."""

    type: Literal["pong"] = "pong"
    nonce: int
    t: float


class ErrorMsg(_Message):
    """A client message was dropped; ``dropped`` counts them on this connection."""

    type: Literal["error"] = "error"
    message: str
    dropped: int


class StudyMsg(_Message):
    """Where the study session is: sent on connect, on every change and while flying.

    ``phase``: ``participant`` (waiting for an id), ``briefing`` (the next flight, not yet
    started), ``flying``, ``tlx`` (the form after the flight), ``complete``. ``trial`` (1-based, 0 = none) of ``n_trials``, ``condition``
    (``manual`` / ``assisted``) and its ``position`` (1 or 2) in the trial's order;
    ``step`` of ``n_steps`` finished steps (a flight or a form each); ``attempts``: flights
    of this trial and condition ended by a collision; ``progress``: fraction of the shape
    covered (0-1); ``subscales`` and ``pairs`` (``"a|b"``) of the TLX form; ``error``: why
    the page's last study request was refused (only in the reply to that page). A server
    running no study never sends it.
    """

    type: Literal["study"] = "study"
    phase: StudyPhase
    participant_id: str | None
    trial: int
    n_trials: int
    condition: str | None
    position: int
    shape: str | None
    instructions: str
    step: int
    n_steps: int
    attempts: int
    progress: float
    subscales: tuple[str, ...]
    pairs: tuple[str, ...]
    error: str | None = None


# ---------------------------------------------------------------- client -> server
class Input(_Message):
    """Stick axes in [-1, 1], before dead zone and rates (applied server-side)."""

    type: Literal["input"] = "input"
    seq: Annotated[int, Field(ge=0)]
    forward: Unit
    left: Unit
    up: Unit
    yaw: Unit


class Accept(_Message):
    """Accept the current suggestion: the autopilot flies its completion."""

    type: Literal["accept"] = "accept"


class Reject(_Message):
    """Reject the current suggestion (or abort the autopilot)."""

    type: Literal["reject"] = "reject"


class Record(_Message):
    """Start recording a flight labelled ``label`` (a shape name), or stop and save it."""

    type: Literal["record"] = "record"
    action: RecordAction
    label: str | None = None


class Reset(_Message):
    """Put the drone back at the start (or at ``position`` m facing ``yaw`` rad), hovering,
    and reset the assistant."""

    type: Literal["reset"] = "reset"
    position: Vec3 | None = None
    yaw: float | None = None


class Ping(_Message):
    """Round-trip probe; the server answers :class:`Pong` with the same ``nonce``."""

    type: Literal["ping"] = "ping"
    nonce: int = 0


class StudyJoin(_Message):
    """The operator enters a participant id: their plan is created or reloaded and the
    study resumes at their next unfinished step."""

    type: Literal["study_join"] = "study_join"
    participant_id: str


class StudyStart(_Message):
    """Start the flight shown in the briefing."""

    type: Literal["study_start"] = "study_start"


class StudyTLX(_Message):
    """The NASA-TLX form of ``trial`` / ``condition``: the six ``ratings`` (0-100) and
    optionally the 15 pairwise ``choices`` (the winner of each pair, in ``pairs`` order)."""

    type: Literal["study_tlx"] = "study_tlx"
    trial: int
    condition: Literal["manual", "assisted"]
    ratings: dict[str, Annotated[float, Field(ge=0.0, le=100.0)]]
    choices: tuple[str, ...] | None = None


class StudyLeave(_Message):
    """Back to the participant screen (a flight in progress is dropped, to be flown again)."""

    type: Literal["study_leave"] = "study_leave"


SERVER_MESSAGES: dict[str, type[_Message]] = {
    m.TYPE: m for m in (Hello, State, Suggestion, Completion, EventMsg, Pong, ErrorMsg,
                        StudyMsg)
}
CLIENT_MESSAGES: dict[str, type[_Message]] = {
    m.TYPE: m for m in (Input, Accept, Reject, Record, Reset, Ping, StudyJoin, StudyStart,
                        StudyTLX, StudyLeave)
}


def _parse(data: str | bytes | dict[str, Any], table: dict[str, type[_Message]]) -> _Message:
    text = data
    if isinstance(data, (str, bytes)):
        if len(data) > MAX_CLIENT_MESSAGE_BYTES and table is CLIENT_MESSAGES:
            raise ValueError(f"message of {len(data)} bytes exceeds {MAX_CLIENT_MESSAGE_BYTES}")
        try:
            data = json.loads(data)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"message is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"a message must be a JSON object; got {type(data).__name__}")
    kind = data.get("type")
    cls = table.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ValueError(f"unknown message type {kind!r}; expected one of {sorted(table)}")
    return cls.from_json(text) if isinstance(text, (str, bytes)) else cls.from_dict(data)


def parse_client(data: str | bytes | dict[str, Any]) -> _Message:
    """Validate a message from the browser (JSON text or decoded); ValueError if bad."""
    return _parse(data, CLIENT_MESSAGES)


def parse_server(data: str | bytes | dict[str, Any]) -> _Message:
    """Validate a message from the server (used by tests, benchmarks and tools)."""
    return _parse(data, SERVER_MESSAGES)


def dumps(msg: _Message) -> str:
    """Compact JSON text of a message."""
    return msg.model_dump_json()


def schema() -> dict[str, Any]:
    """The protocol: its version and, per direction, the JSON Schema of each message.

    ``{"version": 3, "client": {"input": {<JSON Schema of Input>}, ...}, "server": {...}}``;
    each schema is self-contained (nested types under its own ``$defs``).
    """
    return {
        "version": PROTOCOL_VERSION,
        "client": {k: v.model_json_schema() for k, v in CLIENT_MESSAGES.items()},
        "server": {k: v.model_json_schema() for k, v in SERVER_MESSAGES.items()},
    }
