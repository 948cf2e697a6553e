"""The wire protocol of ``autocomplete3d fly``: every WebSocket message, defined once.

Each message is a frozen dataclass with a ``type`` tag; ``to_dict`` gives its JSON form and
``parse_client`` / ``parse_server`` turn JSON back into a validated message (``ValueError``
naming the bad field otherwise). :func:`schema` describes every message for the browser,
which reads it from ``/protocol.json`` at start and checks its own builders against it.

Units are SI in the world frame ENU (x east, y north, z up); stick axes are normalised to
[-1, 1]: ``forward`` (+ = body x), ``left`` (+ = body y), ``up`` (+ = climb), ``yaw``
(+ = anticlockwise seen from above).
"""

from __future__ import annotations

import json
import math
import types
import typing
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar, Literal, Union

#: Bumped on any incompatible change; client and server refuse other versions.
#: 2: the study messages (``study`` from the server; ``study_join``, ``study_start``,
#: ``study_tlx``, ``study_leave`` from the page).
PROTOCOL_VERSION = 2

#: A point or vector ``[x, y, z]`` (m or m/s, world ENU).
Vec3 = tuple[float, float, float]

#: Largest text message the server accepts from a client (bytes).
MAX_CLIENT_MESSAGE_BYTES = 4096

RecordAction = Literal["start", "stop"]

#: Phases of a study session (``autocomplete3d fly --study DIR``).
StudyPhase = Literal["participant", "briefing", "flying", "tlx", "complete"]

__all__ = [
    "PROTOCOL_VERSION",
    "Hello", "State", "Suggestion", "Completion", "EventMsg", "Pong", "ErrorMsg", "StudyMsg",
    "Input", "Accept", "Reject", "Record", "Reset", "Ping",
    "StudyJoin", "StudyStart", "StudyTLX", "StudyLeave",
    "CLIENT_MESSAGES", "SERVER_MESSAGES", "parse_client", "parse_server", "schema", "dumps",
]


# ------------------------------------------------------------------------- validation
def _type_name(tp: Any) -> str:
    """Short JSON-side name of a field type, as written in :func:`schema`."""
    origin = typing.get_origin(tp)
    if tp == Vec3:
        return "vec3"
    if tp in (int, float, str, bool):
        return tp.__name__
    if tp is Any:
        return "any"
    if origin is Literal:
        return "enum[" + ",".join(str(a) for a in typing.get_args(tp)) + "]"
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return "|".join(_type_name(a) for a in args) + "|null"
    if origin is tuple:
        (item, _ellipsis) = typing.get_args(tp)
        return f"list[{_type_name(item)}]"
    if origin is dict:
        _k, v = typing.get_args(tp)
        return f"dict[str,{_type_name(v)}]"
    raise TypeError(f"unsupported field type {tp!r}")


def _coerce(value: Any, tp: Any, name: str) -> Any:
    """Return ``value`` checked against ``tp`` (lists become tuples); ValueError otherwise."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be a boolean; got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be an integer; got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number; got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite; got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string; got {value!r}")
        return value
    if tp == Vec3:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise ValueError(f"{name} must be a list of 3 numbers; got {value!r}")
        return tuple(_coerce(v, float, f"{name}[{i}]") for i, v in enumerate(value))
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ValueError(f"{name} must be one of {list(typing.get_args(tp))}; got {value!r}")
        return value
    if origin in (Union, types.UnionType):
        if value is None:
            return None
        (inner,) = [a for a in typing.get_args(tp) if a is not type(None)]
        return _coerce(value, inner, name)
    if origin is tuple:
        (item, _ellipsis) = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be a list; got {type(value).__name__}")
        return tuple(_coerce(v, item, f"{name}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        _k, vt = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ValueError(f"{name} must be an object; got {type(value).__name__}")
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{name} keys must be strings; got {k!r}")
            out[k] = _coerce(v, vt, f"{name}.{k}")
        return out
    raise TypeError(f"unsupported field type {tp!r}")


def _plain(value: Any) -> Any:
    """JSON-ready form of a field value (tuples become lists)."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class _Message:
    """Behaviour shared by every message: validation, ``to_dict`` and ``from_dict``."""

    type: ClassVar[str]
    _hints: ClassVar[dict[str, Any]]

    def __post_init__(self) -> None:
        hints = type(self)._field_types()
        for f in fields(self):  # type: ignore[arg-type]
            value = _coerce(getattr(self, f.name), hints[f.name], f"{self.type}.{f.name}")
            object.__setattr__(self, f.name, value)
        self._check()

    def _check(self) -> None:
        """Checks beyond types (ranges); subclasses override."""

    @classmethod
    def _field_types(cls) -> dict[str, Any]:
        if "_hints" not in cls.__dict__:
            cls._hints = typing.get_type_hints(cls, globalns=globals())
        return cls._hints

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of this message, ``type`` first."""
        out: dict[str, Any] = {"type": self.type}
        for f in fields(self):  # type: ignore[arg-type]
            out[f.name] = _plain(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> _Message:
        """Validate a decoded JSON object (with its ``type``) and build the message."""
        if not isinstance(d, dict):
            raise ValueError(f"a message must be a JSON object; got {type(d).__name__}")
        if d.get("type") != cls.type:
            raise ValueError(f"expected a {cls.type!r} message; got type {d.get('type')!r}")
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        required = {f.name for f in fields(cls) if _required(f)}  # type: ignore[arg-type]
        given = set(d) - {"type"}
        unknown = sorted(given - names)
        if unknown:
            raise ValueError(f"{cls.type} message has unknown field(s) {unknown}")
        missing = sorted(required - given)
        if missing:
            raise ValueError(f"{cls.type} message is missing field(s) {missing}")
        return cls(**{k: d[k] for k in given})


def _required(f: Any) -> bool:
    return f.default is MISSING and f.default_factory is MISSING


def _unit(name: str, value: float) -> None:
    if not -1.0 <= value <= 1.0:
        raise ValueError(f"{name} must be in [-1, 1]; got {value!r}")


# ---------------------------------------------------------------- server -> client
@dataclass(frozen=True)
class Hello(_Message):
    """First message on every connection: versions, the scene and the vehicle.

    ``session_id`` changes when the server restarts (the page then rebuilds its scene);
    ``scene`` is :meth:`Scene.to_json` decoded; ``vehicle`` holds the limits and camera
    field of view (deg) of the simulated drone; ``assistant`` says which assistant runs
    (or why none does).
    """

    type: ClassVar[str] = "hello"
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


@dataclass(frozen=True)
class State(_Message):
    """The vehicle and assistant at sim time ``t`` (s), sent at the state rate.

    ``ack_seq`` is the last ``input.seq`` the simulation applied; ``suggestion_id`` and
    ``completion_id`` name the latest :class:`Suggestion` / :class:`Completion` sent (0 =
    none); ``change_points`` are the positions (m) detected since the previous state.
    """

    type: ClassVar[str] = "state"
    seq: int
    t: float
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


@dataclass(frozen=True)
class Suggestion(_Message):
    """A suggested motion (``active``) or its withdrawal (``active`` false, empty fields).

    ``preview`` (m, world) is the exact fitted completion; the icon is the helix of
    ``shape`` drawn at ``anchor`` with its axis along ``display_axis`` turned to the nearest
    of 8 orientations ``display_angle_deg``.
    """

    type: ClassVar[str] = "suggestion"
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


@dataclass(frozen=True)
class Completion(_Message):
    """The path (m, world) the autopilot flies (``active``), or its end."""

    type: ClassVar[str] = "completion"
    id: int
    active: bool
    shape: str | None
    path: tuple[Vec3, ...]


@dataclass(frozen=True)
class EventMsg(_Message):
    """A transition of the assistant's state machine, or a session event (reset, record)."""

    type: ClassVar[str] = "event"
    t: float
    kind: str
    state_from: str
    state_to: str
    reason: str


@dataclass(frozen=True)
class Pong(_Message):
    """Answer to :class:`Ping`, echoing its ``nonce``; ``t`` is the sim time (s)."""

    type: ClassVar[str] = "pong"
    nonce: int
    t: float


@dataclass(frozen=True)
class ErrorMsg(_Message):
    """A client message was dropped; ``dropped`` counts them on this connection."""

    type: ClassVar[str] = "error"
    message: str
    dropped: int


@dataclass(frozen=True)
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

    type: ClassVar[str] = "study"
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
@dataclass(frozen=True)
class Input(_Message):
    """Stick axes in [-1, 1], before dead zone and rates (applied server-side)."""

    type: ClassVar[str] = "input"
    seq: int
    forward: float
    left: float
    up: float
    yaw: float

    def _check(self) -> None:
        if self.seq < 0:
            raise ValueError(f"input.seq must be non-negative; got {self.seq}")
        for name in ("forward", "left", "up", "yaw"):
            _unit(f"input.{name}", getattr(self, name))


@dataclass(frozen=True)
class Accept(_Message):
    """Accept the current suggestion: the autopilot flies its completion."""

    type: ClassVar[str] = "accept"


@dataclass(frozen=True)
class Reject(_Message):
    """Reject the current suggestion (or abort the autopilot)."""

    type: ClassVar[str] = "reject"


@dataclass(frozen=True)
class Record(_Message):
    """Start recording a flight labelled ``label`` (a shape name), or stop and save it."""

    type: ClassVar[str] = "record"
    action: RecordAction
    label: str | None = None


@dataclass(frozen=True)
class Reset(_Message):
    """Put the drone back at the start (or at ``position`` m facing ``yaw`` rad), hovering,
    and reset the assistant."""

    type: ClassVar[str] = "reset"
    position: Vec3 | None = None
    yaw: float | None = None


@dataclass(frozen=True)
class Ping(_Message):
    """Round-trip probe; the server answers :class:`Pong` with the same ``nonce``."""

    type: ClassVar[str] = "ping"
    nonce: int = field(default=0)


@dataclass(frozen=True)
class StudyJoin(_Message):
    """The operator enters a participant id: their plan is created or reloaded and the
    study resumes at their next unfinished step."""

    type: ClassVar[str] = "study_join"
    participant_id: str


@dataclass(frozen=True)
class StudyStart(_Message):
    """Start the flight shown in the briefing."""

    type: ClassVar[str] = "study_start"


@dataclass(frozen=True)
class StudyTLX(_Message):
    """The NASA-TLX form of ``trial`` / ``condition``: the six ``ratings`` (0-100) and
    optionally the 15 pairwise ``choices`` (the winner of each pair, in ``pairs`` order)."""

    type: ClassVar[str] = "study_tlx"
    trial: int
    condition: Literal["manual", "assisted"]
    ratings: dict[str, float]
    choices: tuple[str, ...] | None = None

    def _check(self) -> None:
        for k, v in self.ratings.items():
            if not 0.0 <= v <= 100.0:
                raise ValueError(f"study_tlx.ratings.{k} must be in [0, 100]; got {v!r}")


@dataclass(frozen=True)
class StudyLeave(_Message):
    """Back to the participant screen (a flight in progress is dropped, to be flown again)."""

    type: ClassVar[str] = "study_leave"


SERVER_MESSAGES: dict[str, type[_Message]] = {
    m.type: m for m in (Hello, State, Suggestion, Completion, EventMsg, Pong, ErrorMsg,
                        StudyMsg)
}
CLIENT_MESSAGES: dict[str, type[_Message]] = {
    m.type: m for m in (Input, Accept, Reject, Record, Reset, Ping, StudyJoin, StudyStart,
                        StudyTLX, StudyLeave)
}


def _parse(data: str | bytes | dict[str, Any], table: dict[str, type[_Message]]) -> _Message:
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
    return cls.from_dict(data)


def parse_client(data: str | bytes | dict[str, Any]) -> _Message:
    """Validate a message from the browser (JSON text or decoded); ValueError if bad."""
    return _parse(data, CLIENT_MESSAGES)


def parse_server(data: str | bytes | dict[str, Any]) -> _Message:
    """Validate a message from the server (used by tests, benchmarks and tools)."""
    return _parse(data, SERVER_MESSAGES)


def dumps(msg: _Message) -> str:
    """Compact JSON text of a message."""
    return json.dumps(msg.to_dict(), separators=(",", ":"), allow_nan=False)


def schema() -> dict[str, Any]:
    """Description of the protocol: version and, per direction, each message's fields.

    ``{"version": 1, "client": {"input": {"fields": {"seq": "int", ...},
    "required": [...], "doc": "..."}}, "server": {...}}``
    """

    def describe(cls: type[_Message]) -> dict[str, Any]:
        hints = cls._field_types()
        fs = fields(cls)  # type: ignore[arg-type]
        return {
            "fields": {f.name: _type_name(hints[f.name]) for f in fs},
            "required": [f.name for f in fs if _required(f)],
            "doc": (cls.__doc__ or "").strip().splitlines()[0],
        }

    return {
        "version": PROTOCOL_VERSION,
        "client": {k: describe(v) for k, v in CLIENT_MESSAGES.items()},
        "server": {k: describe(v) for k, v in SERVER_MESSAGES.items()},
    }
