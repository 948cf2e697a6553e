"""One trial of the study flown both ways by a simulated pilot.

* **manual**: :func:`~autocomplete3d.sim.runner.fly`, the pilot flies the whole revolution;
* **assisted**: :func:`~autocomplete3d.sim.assisted.fly_assisted`, the pilot starts by hand,
  the assistant suggests, the pilot accepts a right suggestion (rejects a wrong one and flies
  on), the autopilot completes the revolution.

A condition is complete when the shape has been covered (one full revolution, the pilot's own
judgement of its progress, as a participant would see it) and, when assisted, the assistant
is back in manual mode. A collision is counted and the condition flown again from the start
with a fresh flight seed (:func:`~autocomplete3d.study.plan.attempt_seed`), as the thesis
restarted a trial, up to ``max_attempts`` flights. The metrics are those of the completed
flight (:mod:`autocomplete3d.metrics`: time, distance, smoothness = total absolute turning at a
fixed arc-length spacing, minimum clearance).

A trial with an approach (:class:`~autocomplete3d.study.plan.TrialApproach`) starts both
flights where the approach does; the pilot flies to the orbit first and the assistant is on
from the first sample. Time, distance and turning still cover the whole flight from its first
sample; the same metrics of the orbit part alone (from the sample where the pilot began the
orbit, or where the autopilot took over if that came first) are kept beside them, since the
approach, the same in both conditions, would otherwise dilute every reduction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from autocomplete3d.metrics import flight_metrics, smoothness_rad
from autocomplete3d.study.plan import CONDITIONS, StudyConfig, TrialSpec, attempt_seed

__all__ = ["FlightRecord", "FlightPath", "TrialResult", "run_trial", "PATH_DT_S",
           "APPROACH_COLUMNS"]

#: Time step of the stored paths (for plots), s.
PATH_DT_S = 0.2
#: The columns of ``trials.csv`` that only a study with approaches writes.
APPROACH_COLUMNS: tuple[str, ...] = ("approach", "orbit_time_s", "orbit_distance_m",
                                     "orbit_smoothness_rad")


def _opt_float(v: Any) -> float | None:
    if v is None or v == "":
        return None
    f = float(v)
    return None if math.isnan(f) else f


def _opt_bool(v: Any) -> bool | None:
    if v is None or v == "":
        return None
    if isinstance(v, str):
        if v.lower() in ("true", "1", "yes"):
            return True
        if v.lower() in ("false", "0", "no"):
            return False
        raise ValueError(f"not a boolean: {v!r}")
    return bool(v)


@dataclass(frozen=True)
class FlightRecord:
    """One row of ``trials.csv``: one condition of one trial (SI units).

    Parameters
    ----------
    pilot_id, skill : who flew (``skill`` is ``"human"`` for participants).
    trial : 1-based trial number.  shape : the primitive's kind.
    condition : ``"manual"`` or ``"assisted"``.  position : 1 or 2, the order it was flown.
    time_s, distance_m, smoothness_rad, min_clearance_m : metrics of the completed flight.
    collisions : collisions (restarts) before it.  completed : whether the shape was covered.
    suggested : first shape suggested (assisted), or ``None``.
    suggestion_right : whether it was the trial's shape (``None``: nothing suggested).
    accepted : whether a suggestion was accepted.
    accept_time_s : time from the start to the acceptance, s.
    hand_fraction : fraction of the revolution flown by hand before the acceptance.
    intended_length_m : length of one revolution of the intended orbit, m.
    intended_turning_rad : total turning of the intended orbit itself (the floor), rad.
    size_m : the shape's size (radius, base radius, or mean half side), m.
    height_m : the shape's height, m.  seed : the completed flight's seed.
    completion_error : how far the autopilot flew from the intended orbit (assisted flights
        with an autopilot segment; :func:`flown_completion_error`).
    pilot_span_error : its yardstick, on the same row: how far the pilot's manual flight of
        the trial was from the intended orbit over the orbit span the autopilot flew
        (:func:`orbit_span_error`), i.e. what flying that part by hand gave.
    approach : the trial's approach kind (``None``: the flight started on the orbit).
    orbit_time_s, orbit_distance_m, orbit_smoothness_rad : time, distance and turning of the
        orbit part of a flight with an approach (``None`` without one).
    """

    pilot_id: str
    skill: str
    trial: int
    shape: str
    condition: str
    position: int
    time_s: float
    distance_m: float
    smoothness_rad: float
    min_clearance_m: float | None
    collisions: int
    completed: bool
    suggested: str | None = None
    suggestion_right: bool | None = None
    accepted: bool | None = None
    accept_time_s: float | None = None
    hand_fraction: float | None = None
    intended_length_m: float | None = None
    intended_turning_rad: float | None = None
    size_m: float | None = None
    height_m: float | None = None
    seed: int | None = None
    completion_error: float | None = None
    pilot_span_error: float | None = None
    approach: str | None = None
    orbit_time_s: float | None = None
    orbit_distance_m: float | None = None
    orbit_smoothness_rad: float | None = None

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {CONDITIONS}, got {self.condition!r}")
        if self.shape not in ("cylinder", "cone", "box"):
            raise ValueError(f"shape must be cylinder, cone or box, got {self.shape!r}")
        if self.position not in (1, 2):
            raise ValueError(f"position must be 1 or 2, got {self.position!r}")
        for name in ("time_s", "distance_m", "smoothness_rad"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if int(self.collisions) < 0:
            raise ValueError(f"collisions must be >= 0, got {self.collisions!r}")

    @property
    def key(self) -> str:
        """``"<pilot_id>-t<trial>"``: the pair this row belongs to."""
        return f"{self.pilot_id}-t{self.trial}"

    @staticmethod
    def columns(approach: bool = True) -> list[str]:
        """CSV column names, in order (without :data:`APPROACH_COLUMNS` if not
        ``approach``)."""
        return [f.name for f in fields(FlightRecord)
                if approach or f.name not in APPROACH_COLUMNS]

    def to_row(self) -> dict:
        """CSV row: floats rounded to 6 digits, ``None`` as an empty cell."""
        out = {}
        for name in self.columns():
            v = getattr(self, name)
            if v is None:
                out[name] = ""
            elif isinstance(v, float):
                out[name] = f"{v:.6g}" if abs(v) < 1e-3 else f"{v:.6f}".rstrip("0").rstrip(".")
            else:
                out[name] = str(v)
        return out

    @staticmethod
    def from_row(row: dict) -> FlightRecord:
        """Inverse of :meth:`to_row` (strings from ``csv.DictReader``)."""
        try:
            return FlightRecord(
                pilot_id=str(row["pilot_id"]), skill=str(row["skill"]), trial=int(row["trial"]),
                shape=str(row["shape"]), condition=str(row["condition"]),
                position=int(row["position"]), time_s=float(row["time_s"]),
                distance_m=float(row["distance_m"]), smoothness_rad=float(row["smoothness_rad"]),
                min_clearance_m=_opt_float(row.get("min_clearance_m")),
                collisions=int(row["collisions"]), completed=bool(_opt_bool(row["completed"])),
                suggested=row.get("suggested") or None,
                suggestion_right=_opt_bool(row.get("suggestion_right")),
                accepted=_opt_bool(row.get("accepted")),
                accept_time_s=_opt_float(row.get("accept_time_s")),
                hand_fraction=_opt_float(row.get("hand_fraction")),
                intended_length_m=_opt_float(row.get("intended_length_m")),
                intended_turning_rad=_opt_float(row.get("intended_turning_rad")),
                size_m=_opt_float(row.get("size_m")), height_m=_opt_float(row.get("height_m")),
                seed=None if not row.get("seed") else int(row["seed"]),
                completion_error=_opt_float(row.get("completion_error")),
                pilot_span_error=_opt_float(row.get("pilot_span_error")),
                approach=row.get("approach") or None,
                orbit_time_s=_opt_float(row.get("orbit_time_s")),
                orbit_distance_m=_opt_float(row.get("orbit_distance_m")),
                orbit_smoothness_rad=_opt_float(row.get("orbit_smoothness_rad")),
            )
        except KeyError as exc:
            raise ValueError(f"trials row lacks column {exc.args[0]!r}") from None


@dataclass(frozen=True, eq=False)
class FlightPath:
    """A flown path kept for plots: times (n,) s, positions (n, 3) m and whether the autopilot
    flew each sample (n,) bool."""

    t: np.ndarray
    position: np.ndarray
    autopilot: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        p = np.asarray(self.position, dtype=float)
        a = np.asarray(self.autopilot, dtype=bool)
        if p.shape != (len(t), 3) or a.shape != t.shape:
            raise ValueError(f"path arrays disagree: t {t.shape}, position {p.shape}, "
                             f"autopilot {a.shape}")
        for name, arr in (("t", t), ("position", p), ("autopilot", a)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)


@dataclass(frozen=True, eq=False)
class TrialResult:
    """Both conditions of one trial: their records (in the order flown), paths, and the CPU
    time the worker spent on it (s; the only field that differs between runs)."""

    spec: TrialSpec
    records: tuple[FlightRecord, FlightRecord]
    paths: dict[str, FlightPath]
    cpu_s: float = math.nan

    def record(self, condition: str) -> FlightRecord:
        """The record of ``condition``."""
        return next(r for r in self.records if r.condition == condition)


def _decimate(t: np.ndarray, p: np.ndarray, auto: np.ndarray, end: int) -> FlightPath:
    t, p, auto = t[:end], p[:end], auto[:end]
    keep = np.flatnonzero(np.diff(np.floor((t - t[0]) / PATH_DT_S), prepend=-1.0) > 0)
    keep = np.union1d(keep, [len(t) - 1])
    return FlightPath(t[keep] - t[0], p[keep], auto[keep])


def _size(prim: Any) -> float:
    if hasattr(prim, "size_x"):
        return 0.25 * (prim.size_x + prim.size_y)
    return float(getattr(prim, "radius", getattr(prim, "base_radius", 0.0)))


def _approach(spec: TrialSpec, vehicle):
    """The trial's approach for ``vehicle``, or ``None``."""
    return None if spec.approach is None else spec.approach.approach(spec.task, vehicle.radius_m)


def _orbit_part(t: np.ndarray, p: np.ndarray, start: int, end: int) -> dict:
    """Time, distance and turning of samples ``start`` to ``end`` (exclusive) of a flight."""
    start = min(max(int(start), 0), max(end - 1, 0))
    return dict(orbit_time_s=float(t[end - 1] - t[start]),
                orbit_distance_m=float(np.linalg.norm(np.diff(p[start:end], axis=0),
                                                      axis=1).sum()),
                orbit_smoothness_rad=smoothness_rad(p[start:end]))


def _fly_manual(spec: TrialSpec, pilot, config: StudyConfig, vehicle
                ) -> tuple[dict, FlightPath, np.ndarray]:
    from autocomplete3d.sim.runner import fly

    approach = _approach(spec, vehicle)
    collisions, seed = 0, spec.seeds["manual"]
    for attempt in range(config.max_attempts):
        seed = attempt_seed(spec.seeds["manual"], attempt)
        f = fly(spec.task, pilot, vehicle_params=vehicle, seed=seed,
                max_time_s=config.max_time_s, approach=approach)
        if not f.collided:
            break
        collisions += 1
    m = flight_metrics(f.t, f.position, _scene(spec), vehicle.radius_m)
    out = dict(time_s=m.duration_s, distance_m=m.distance_m, smoothness_rad=m.smoothness_rad,
               min_clearance_m=m.min_clearance_m, collisions=collisions,
               completed=bool(f.completed), seed=seed)
    if approach is not None:
        out.update(approach=approach.kind.value,
                   **_orbit_part(f.t, f.position, f.orbit_start_index, len(f)))
    return (out, _decimate(f.t, f.position, np.zeros(len(f), bool), len(f)),
            f.position[f.orbit_start_index:])


def _scene(spec: TrialSpec):
    from autocomplete3d.sim.world import Scene

    return Scene((spec.task.primitive,))


def _error_over_span(task, positions: np.ndarray, lo: float, hi: float) -> float:
    from autocomplete3d.complete import completion_error

    n = max(int(abs(hi - lo) / (2 * math.pi) * 2000), 50)
    intended = task.intended_path(np.linspace(lo, hi, n))
    return float(completion_error(positions, intended, task.mean_axis_distance_m(intended)))


def autopilot_span(task, positions: np.ndarray, auto: np.ndarray) -> tuple[float, float] | None:
    """The orbit-angle span ``(lo, hi)`` rad over which the autopilot flew (``auto`` (n,)
    marks its samples of ``positions`` (n, 3) m); ``None`` without an autopilot segment."""
    auto = np.asarray(auto, dtype=bool)
    if auto.sum() < 2:
        return None
    span = task.orbit_angle(positions)[auto]
    return float(span.min()), float(span.max())


def orbit_span_error(task, positions: np.ndarray, span: tuple[float, float]) -> float | None:
    """How far a flight ``positions`` (n, 3) m was from the intended orbit over the orbit-angle
    ``span`` (lo, hi) rad: its samples within the span against the intended orbit there, as
    :func:`flown_completion_error` measures the autopilot's. With the manual flight of a trial
    and the span its assisted flight's autopilot flew, this is the completion's yardstick:
    how far the pilot flew from the intended orbit there by hand. ``None`` if fewer than 2
    samples fall in the span."""
    lo, hi = span
    angle = task.orbit_angle(positions)
    inside = (angle >= lo) & (angle <= hi)
    if inside.sum() < 2:
        return None
    return _error_over_span(task, np.asarray(positions)[inside], lo, hi)


def flown_completion_error(task, positions: np.ndarray, auto: np.ndarray) -> float | None:
    """The autopilot's flight against the pilot's intended orbit, over its radius.

    ``positions`` (n, 3) m of the whole flight and ``auto`` (n,) where the autopilot flew.
    The flown autopilot samples are compared with the intended orbit over the same span of
    orbit angle by :func:`autocomplete3d.complete.completion_error` (symmetric mean nearest
    distance, divided by the intended orbit's mean radius): the error of the completion as
    flown, safety adjustments and takeovers included. ``None`` without an autopilot segment.
    """
    span = autopilot_span(task, positions, auto)
    if span is None:
        return None
    return _error_over_span(task, np.asarray(positions)[np.asarray(auto, dtype=bool)], *span)


def _fly_assisted(spec: TrialSpec, pilot, config: StudyConfig, vehicle,
                  classifier: Any, acfg: Any = None
                  ) -> tuple[dict, FlightPath, tuple[float, float] | None]:
    from autocomplete3d.assistant import AssistantConfig, AssistantState, EventKind
    from autocomplete3d.recognise import Recogniser, RecogniserConfig
    from autocomplete3d.sim.assisted import STATE_CODES, PilotBehaviour, fly_assisted

    if acfg is None:
        acfg = AssistantConfig(completion_speed_mps=config.completion_speed_mps,
                               offer_round=config.round_offers,
                               offer_unreliable=config.offer_unreliable,
                               scene_centre_prior_m=config.scene_centre_m,
                               **({} if config.scene_axis else {"scene_axis_prior_rad": None}))
    beh = PilotBehaviour(answer_delay_s=config.answer_delay_s)
    approach = _approach(spec, vehicle)
    collisions, seed = 0, spec.seeds["assisted"]
    for attempt in range(config.max_attempts):
        seed = attempt_seed(spec.seeds["assisted"], attempt)
        a = fly_assisted(spec.task, pilot, vehicle_params=vehicle, seed=seed, config=acfg,
                         recogniser=Recogniser(
                             classifier, RecogniserConfig(threshold=config.threshold)),
                         behaviour=beh,
                         max_time_s=config.max_time_s, hover_after_s=0.0, approach=approach)
        if not a.collided:
            break
        collisions += 1
    m = a.metrics()
    end = len(a) if a.done_index is None else a.done_index + 1
    auto = a.state == STATE_CODES[AssistantState.AUTOPILOT]
    # The orbit part begins where the pilot began the orbit, or where the autopilot took over
    # if it did before (0 without an approach).
    i0 = a.orbit_start_index
    if auto[:end].any():
        i0 = min(i0, int(np.argmax(auto)))
    suggested = a.suggestions[0][1].shape.value if a.suggestions else None
    acc = a.first_event(EventKind.ACCEPTED)
    accept_time = hand = None
    if acc is not None:
        accept_time = float(acc.t - a.t[0])
        k = int(np.searchsorted(a.t, acc.t))
        angle = spec.task.orbit_angle(a.position[i0: max(k, i0 + 1) + 1])
        hand = float(np.clip(np.max(np.abs(angle)) / spec.task.total_angle_rad, 0.0, 1.0))
    out = dict(time_s=m.duration_s, distance_m=m.distance_m, smoothness_rad=m.smoothness_rad,
               min_clearance_m=m.min_clearance_m, collisions=collisions,
               completed=bool(a.done_index is not None and not a.collided), seed=seed,
               suggested=suggested,
               suggestion_right=None if suggested is None else suggested == spec.shape.value,
               accepted=acc is not None, accept_time_s=accept_time, hand_fraction=hand)
    if approach is not None:
        out.update(approach=approach.kind.value, **_orbit_part(a.t, a.position, i0, end))
    out["completion_error"] = flown_completion_error(spec.task, a.position[:end], auto[:end])
    return (out, _decimate(a.t, a.position, auto, end),
            autopilot_span(spec.task, a.position[:end], auto[:end]))


def run_trial(spec: TrialSpec, pilot, config: StudyConfig, classifier: Any,
              assistant_config: Any = None) -> TrialResult:
    """Fly ``spec`` both ways, in its order, with ``pilot`` (:class:`PilotParams`).

    ``classifier`` is what the assistant's recogniser classifies with (a
    :class:`~autocomplete3d.classify.classifier.MotionClassifier`, or anything with its
    ``predict_proba``). ``assistant_config`` (an :class:`~autocomplete3d.assistant.
    AssistantConfig`) replaces the one ``config`` gives, for experiments on the assistant.
    """
    import time

    from autocomplete3d.sim.vehicle import PRESETS

    cpu0 = time.process_time()
    vehicle = PRESETS[config.vehicle]
    prim = spec.task.primitive
    common = dict(pilot_id=spec.pilot_id, skill=pilot.skill.value, trial=spec.trial,
                  shape=spec.shape.value, intended_length_m=spec.task.path_length_m(),
                  intended_turning_rad=smoothness_rad(spec.task.sample_path(0.05)),
                  size_m=_size(prim), height_m=float(prim.height))
    records, paths, span, manual = {}, {}, None, None
    for position, condition in enumerate(spec.order, start=1):
        if condition == "manual":
            out, path, manual = _fly_manual(spec, pilot, config, vehicle)
        else:
            out, path, span = _fly_assisted(spec, pilot, config, vehicle, classifier,
                                            assistant_config)
        records[condition] = FlightRecord(condition=condition, position=position, **common, **out)
        paths[condition] = path
    if span is not None:
        records["assisted"] = replace(records["assisted"],
                                      pilot_span_error=orbit_span_error(spec.task, manual, span))
    first, second = (records[c] for c in spec.order)
    return TrialResult(spec, (first, second), paths, time.process_time() - cpu0)
