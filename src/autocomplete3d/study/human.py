"""The human-study toolkit: trial plans for participants, files written while they fly, NASA-TLX
forms, and the analysis of a study directory into the same report as a simulated study.

Files (everything plain text, written as it happens, one study per directory)::

    DIR/study.json                               {"format", "format_version", "seed", "n_trials"}
    DIR/participants/<pid>/plan.json             the participant's randomised, counterbalanced
                                                 trials (shape, size, pose, orbit, order)
    DIR/participants/<pid>/t<k>-<cond>.csv       the flight: t,x,y,z,autopilot (s, m, 0/1),
                                                 one flushed row per sample
    DIR/participants/<pid>/t<k>-<cond>.attempt<j>.csv   a flight ended by a collision
    DIR/participants/<pid>/t<k>-<cond>.interrupted<j>.csv   a flight never finished (the
                                                 program stopped, the participant left)
    DIR/participants/<pid>/t<k>-<cond>.json      the outcome, written when the flight ends
    DIR/participants/<pid>/t<k>-<cond>.tlx.json  the NASA-TLX form filled in after it

``<cond>`` is ``manual`` or ``assisted``. How a UI runs a session: :func:`participant_plan`
(creates or reloads the plan), then repeatedly :func:`next_step` -> fly the returned trial and
condition with a :class:`HumanTrialRecorder` (``sample`` every tick; ``collision`` restarts;
``suggested``/``accepted``; ``finish``) -> :func:`save_tlx` the form -> until ``next_step``
returns ``None``. :func:`analyze` builds the report.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.study.plan import CONDITIONS, StudyConfig, TrialSpec, participant_trials
from autocomplete3d.study.tlx import TLXResponse
from autocomplete3d.study.trials import FlightPath, FlightRecord

__all__ = ["FORMAT", "FORMAT_VERSION", "NextStep", "HumanTrialRecorder", "init_study",
           "open_study", "check_participant_id", "join_participant", "participant_plan",
           "next_step", "steps_done", "save_tlx", "load_human_study", "analyze"]

FORMAT = "autocomplete3d.study"
FORMAT_VERSION = 1
_PID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def _write_json(path: Path, obj: Any) -> None:
    """Write JSON atomically (a reader never sees half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON: {exc}") from None


def _check_pid(pid: str) -> str:
    if not isinstance(pid, str) or not _PID.match(pid):
        raise ValueError(f"participant id must be 1-64 letters, digits, '_', '.', '-' "
                         f"(starting with a letter or digit), got {pid!r}")
    return pid


def init_study(study_dir: str | Path, seed: int = 0, n_trials: int = 5) -> dict:
    """Create ``study_dir/study.json`` (or check it matches ``seed`` and ``n_trials``)."""
    root = Path(study_dir)
    root.mkdir(parents=True, exist_ok=True)
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "seed": int(seed),
            "n_trials": int(n_trials)}
    path = root / "study.json"
    if path.exists():
        old = _read_json(path)
        if old.get("format") != FORMAT:
            raise ValueError(f"{path} is not a {FORMAT} file")
        if (old.get("seed"), old.get("n_trials")) != (meta["seed"], meta["n_trials"]):
            raise ValueError(f"{path} has seed {old.get('seed')} and n_trials "
                             f"{old.get('n_trials')}, not {seed} and {n_trials}")
        return old
    StudyConfig(n_trials=int(n_trials), seed=int(seed))  # validates them
    _write_json(path, meta)
    return meta


def open_study(study_dir: str | Path, seed: int | None = None,
               n_trials: int | None = None) -> dict:
    """The study of ``study_dir``: created with ``seed`` and ``n_trials`` (defaults 0 and 5)
    if it has no ``study.json`` yet, else reloaded (``ValueError`` if a given value differs),
    so an operator restarting the UI need not repeat them."""
    path = Path(study_dir) / "study.json"
    if not path.exists():
        return init_study(study_dir, 0 if seed is None else seed,
                          5 if n_trials is None else n_trials)
    old = _read_json(path)
    return init_study(study_dir, old.get("seed") if seed is None else seed,
                      old.get("n_trials") if n_trials is None else n_trials)


def check_participant_id(pid: Any) -> str:
    """``pid`` if it is a valid participant id (1-64 letters, digits, '_', '.', '-'),
    else ``ValueError`` saying what a valid one looks like."""
    return _check_pid(pid)


def join_participant(study_dir: str | Path, participant_id: str) -> tuple[TrialSpec, ...]:
    """The plan of ``participant_id``: reloaded if they have one, otherwise created with the
    next free participant index (participants are numbered in the order they join, which
    is what the counterbalancing of :func:`participant_plan` expects)."""
    pdir = _pdir(study_dir, participant_id)
    path = pdir / "plan.json"
    if path.exists():
        index = int(_read_json(path)["participant_index"])
    else:
        root = Path(study_dir) / "participants"
        used = [int(_read_json(p / "plan.json")["participant_index"])
                for p in (root.iterdir() if root.is_dir() else ()) if (p / "plan.json").exists()]
        index = max(used, default=-1) + 1
    return participant_plan(study_dir, participant_id, index)


def steps_done(study_dir: str | Path, participant_id: str) -> tuple[int, int]:
    """``(done, total)``: finished steps (a flight or a form each) of the participant's plan
    and how many there are (``4 * n_trials``: two flights and two forms a trial)."""
    pdir = _pdir(study_dir, participant_id)
    trials = _read_json(pdir / "plan.json")["trials"]
    done = sum((pdir / f"{_stem(int(t['trial']), c)}{ext}").exists()
               for t in trials for c in CONDITIONS for ext in (".json", ".tlx.json"))
    return done, 4 * len(trials)


def _pdir(study_dir: str | Path, pid: str) -> Path:
    return Path(study_dir) / "participants" / _check_pid(pid)


def participant_plan(study_dir: str | Path, participant_id: str, participant_index: int,
                     ) -> tuple[TrialSpec, ...]:
    """The trials of a participant: created on first call (from the study's seed, and the
    participant's 0-based ``participant_index``, which sets the counterbalanced order: give
    participants consecutive indices) and reloaded afterwards."""
    meta = _read_json(Path(study_dir) / "study.json") if (
        Path(study_dir) / "study.json").exists() else init_study(study_dir)
    pdir = _pdir(study_dir, participant_id)
    path = pdir / "plan.json"
    if path.exists():
        d = _read_json(path)
        if int(d["participant_index"]) != int(participant_index):
            raise ValueError(f"participant {participant_id} already has index "
                             f"{d['participant_index']}, not {participant_index}")
        return tuple(TrialSpec.from_dict(t) for t in d["trials"])
    config = StudyConfig(n_trials=int(meta["n_trials"]), seed=int(meta["seed"]))
    specs = participant_trials(config, int(participant_index), pilot_id=participant_id)
    pdir.mkdir(parents=True, exist_ok=True)
    _write_json(path, {"participant_id": participant_id,
                       "participant_index": int(participant_index),
                       "seed": config.seed, "trials": [s.to_dict() for s in specs]})
    return specs


def _stem(trial: int, condition: str) -> str:
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    return f"t{int(trial)}-{condition}"


@dataclass(frozen=True)
class NextStep:
    """What a session does next: ``"fly"`` the trial's ``condition`` or fill in the ``"tlx"``
    form for it. ``position`` is 1 or 2, the condition's place in the trial's order."""

    action: str
    spec: TrialSpec
    condition: str
    position: int


def next_step(study_dir: str | Path, participant_id: str) -> NextStep | None:
    """The participant's next step in plan order, or ``None`` when everything is done."""
    pdir = _pdir(study_dir, participant_id)
    if not (pdir / "plan.json").exists():
        raise ValueError(f"participant {participant_id} has no plan: call participant_plan")
    for spec in (TrialSpec.from_dict(t) for t in _read_json(pdir / "plan.json")["trials"]):
        for pos, cond in enumerate(spec.order, start=1):
            stem = _stem(spec.trial, cond)
            if not (pdir / f"{stem}.json").exists():
                return NextStep("fly", spec, cond, pos)
            if not (pdir / f"{stem}.tlx.json").exists():
                return NextStep("tlx", spec, cond, pos)
    return None


class HumanTrialRecorder:
    """Writes one flight of a participant as it happens (see the module docstring).

    Parameters
    ----------
    study_dir : the study directory.  participant_id : who flies.
    spec : the trial (from :func:`participant_plan`).  condition : ``manual``/``assisted``.
    vehicle_radius_m : airframe radius for the clearance, m.
    overwrite : replace a finished flight of the same trial and condition.

    A flight of this trial and condition that was started but never finished is kept: its
    rows as ``.interrupted<j>.csv``, and its collisions (attempt files) count towards this
    flight's, whose attempt files continue their numbering.
    """

    def __init__(self, study_dir: str | Path, participant_id: str, spec: TrialSpec,
                 condition: str, vehicle_radius_m: float = 0.3, overwrite: bool = False) -> None:
        self.dir = _pdir(study_dir, participant_id)
        self.stem = _stem(spec.trial, condition)
        if not isinstance(spec, TrialSpec):
            raise ValueError(f"spec must be a TrialSpec, got {type(spec).__name__}")
        if (self.dir / f"{self.stem}.json").exists() and not overwrite:
            raise ValueError(f"{participant_id} {self.stem} is already recorded")
        self.dir.mkdir(parents=True, exist_ok=True)
        self.participant_id, self.spec, self.condition = participant_id, spec, condition
        self.position = spec.order.index(condition) + 1
        self.vehicle_radius_m = float(vehicle_radius_m)
        self.collisions = 0
        if not overwrite:  # a flight interrupted earlier (crash, participant left): keep it
            self.collisions = len(list(self.dir.glob(f"{self.stem}.attempt*.csv")))
            partial = self.dir / f"{self.stem}.csv"
            if partial.exists():
                k = len(list(self.dir.glob(f"{self.stem}.interrupted*.csv"))) + 1
                os.replace(partial, self.dir / f"{self.stem}.interrupted{k}.csv")
        self.suggestion: str | None = None
        self.suggested_at: float | None = None
        self.accepted_at: float | None = None
        self._t_last = -math.inf
        self._fh = None
        self._open()

    def _open(self) -> None:
        self._fh = (self.dir / f"{self.stem}.csv").open("w", newline="")
        self._w = csv.writer(self._fh)
        self._w.writerow(["t", "x", "y", "z", "autopilot"])
        self._fh.flush()
        self._t_last = -math.inf
        self.n_samples = 0

    def sample(self, t: float, position: Any, autopilot: bool = False) -> None:
        """Record one sample: time ``t`` (s, increasing) and position (3,) m, world ENU."""
        if self._fh is None:
            raise ValueError("the recorder is finished")
        t = float(t)
        p = np.asarray(position, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not math.isfinite(t):
            raise ValueError(f"a sample needs a finite time and position (3,), got {t}, {p}")
        if t <= self._t_last:
            raise ValueError(f"sample times must increase: {t} after {self._t_last}")
        self._w.writerow([f"{t:.4f}", f"{p[0]:.4f}", f"{p[1]:.4f}", f"{p[2]:.4f}",
                          int(bool(autopilot))])
        self._fh.flush()
        self._t_last = t
        self.n_samples += 1

    @property
    def last_t(self) -> float:
        """Time of the last sample of the current file, s (``-inf`` before the first)."""
        return self._t_last

    def collision(self) -> None:
        """Count a collision: the flight so far is kept as an attempt file and the flight
        starts again (the UI resets the vehicle to the trial's start)."""
        self.collisions += 1
        self._fh.close()
        os.replace(self.dir / f"{self.stem}.csv",
                   self.dir / f"{self.stem}.attempt{self.collisions}.csv")
        self.suggestion = self.suggested_at = self.accepted_at = None
        self._open()

    def suggested(self, t: float, shape: str) -> None:
        """The assistant's first suggestion of this flight (later ones are ignored)."""
        if self.suggestion is None:
            self.suggestion, self.suggested_at = str(shape), float(t)

    def accepted(self, t: float) -> None:
        """The participant accepted a suggestion at ``t`` (s)."""
        if self.accepted_at is None:
            self.accepted_at = float(t)

    def abort(self) -> None:
        """Close the flight without an outcome (the participant left mid-flight): its rows
        stay on disk and :func:`next_step` still has the flight to fly."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def finish(self, completed: bool = True, note: str = "") -> Path:
        """Close the flight and write its outcome JSON; returns its path."""
        if self._fh is None:
            raise ValueError("the recorder is already finished")
        self._fh.close()
        self._fh = None
        path = self.dir / f"{self.stem}.json"
        _write_json(path, {
            "participant_id": self.participant_id, "trial": self.spec.trial,
            "condition": self.condition, "position": self.position,
            "shape": self.spec.shape.value, "completed": bool(completed),
            "collisions": self.collisions, "samples": self.n_samples,
            "suggested": self.suggestion, "suggested_at_s": self.suggested_at,
            "accepted_at_s": self.accepted_at, "vehicle_radius_m": self.vehicle_radius_m,
            "note": str(note)})
        return path

    def __enter__(self) -> HumanTrialRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._fh is not None:
            self.finish(completed=False, note="" if exc is None else f"ended by {exc!r}")


def save_tlx(study_dir: str | Path, participant_id: str, trial: int, condition: str,
             ratings: Mapping[str, Any], choices: Mapping | list | None = None) -> dict:
    """Validate, score and save a NASA-TLX form (:mod:`autocomplete3d.study.tlx`): six
    ratings 0-100 and optionally the 15 pairwise choices. Returns the saved dict."""
    resp = TLXResponse.from_dict({"ratings": dict(ratings), "choices": choices})
    pdir = _pdir(study_dir, participant_id)
    pdir.mkdir(parents=True, exist_ok=True)
    d = {"participant_id": participant_id, "trial": int(trial), "condition": condition,
         **resp.to_dict()}
    _write_json(pdir / f"{_stem(trial, condition)}.tlx.json", d)
    return d


def _read_flight(path: Path) -> tuple[FlightPath, float]:
    """The flight of a CSV (times from its first sample) and that first sample's time, s."""
    rows = []
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            try:
                rows.append([float(row["t"]), float(row["x"]), float(row["y"]), float(row["z"]),
                             float(row.get("autopilot") or 0)])
            except (KeyError, TypeError, ValueError):
                continue  # a torn last row of an interrupted flight
    if len(rows) < 2:
        raise ValueError(f"{path}: fewer than 2 samples")
    a = np.asarray(rows)
    return FlightPath(a[:, 0] - a[0, 0], a[:, 1:4], a[:, 4] > 0.5), float(a[0, 0])


def load_human_study(study_dir: str | Path) -> tuple[list[FlightRecord], dict, dict, list]:
    """Records, tasks and paths (keyed by ``"<pid>-t<k>"``) and TLX rows of a study
    directory. Flights without an outcome file (still being flown) are skipped."""
    from autocomplete3d.metrics import flight_metrics, smoothness_rad
    from autocomplete3d.sim.world import Scene

    root = Path(study_dir) / "participants"
    if not root.is_dir():
        raise ValueError(f"{study_dir} has no participants/ directory")
    records, tasks, paths, tlx = [], {}, {}, []
    for pdir in sorted(p for p in root.iterdir() if (p / "plan.json").exists()):
        pid = pdir.name
        for spec in (TrialSpec.from_dict(t) for t in _read_json(pdir / "plan.json")["trials"]):
            key = f"{pid}-t{spec.trial}"
            for cond in CONDITIONS:
                stem = _stem(spec.trial, cond)
                if not (pdir / f"{stem}.json").exists():
                    continue
                out = _read_json(pdir / f"{stem}.json")
                fp, t0 = _read_flight(pdir / f"{stem}.csv")
                m = flight_metrics(fp.t, fp.position, Scene((spec.task.primitive,)),
                                   float(out.get("vehicle_radius_m", 0.3)))
                sug = out.get("suggested")
                acc_t = out.get("accepted_at_s")
                hand = None
                if acc_t is not None:
                    k = int(np.searchsorted(fp.t, acc_t - t0)) + 1
                    ang = spec.task.orbit_angle(fp.position[:max(k, 2)])
                    hand = float(np.clip(np.max(np.abs(ang)) / spec.task.total_angle_rad, 0, 1))
                prim = spec.task.primitive
                size = (0.25 * (prim.size_x + prim.size_y) if hasattr(prim, "size_x")
                        else float(getattr(prim, "radius", getattr(prim, "base_radius", 0))))
                records.append(FlightRecord(
                    pilot_id=pid, skill="human", trial=spec.trial, shape=spec.shape.value,
                    condition=cond, position=spec.order.index(cond) + 1,
                    time_s=m.duration_s, distance_m=m.distance_m,
                    smoothness_rad=m.smoothness_rad, min_clearance_m=m.min_clearance_m,
                    collisions=int(out.get("collisions", 0)),
                    completed=bool(out.get("completed", False)),
                    suggested=sug if cond == "assisted" else None,
                    suggestion_right=None if sug is None or cond != "assisted"
                    else sug == spec.shape.value,
                    accepted=(acc_t is not None) if cond == "assisted" else None,
                    accept_time_s=None if acc_t is None else acc_t - t0,
                    hand_fraction=hand, intended_length_m=spec.task.path_length_m(),
                    intended_turning_rad=smoothness_rad(spec.task.sample_path(0.05)),
                    size_m=size, height_m=float(prim.height)))
                tasks[key] = spec.task
                paths.setdefault(key, {})[cond] = fp
                tlx_path = pdir / f"{stem}.tlx.json"
                if tlx_path.exists():
                    d = _read_json(tlx_path)
                    resp = TLXResponse.from_dict(d)
                    tlx.append({"pilot_id": pid, "trial": spec.trial, "condition": cond,
                                "raw": resp.raw, "weighted": resp.weighted,
                                "ratings": resp.ratings.to_dict()})
    return records, tasks, paths, tlx


def analyze(study_dir: str | Path, out: str | Path | None = None,
            command: str | None = None) -> dict:
    """Build the study report of a human study directory into ``out`` (default
    ``study_dir/report``); returns the summary."""
    from autocomplete3d.study.report import write_report

    records, tasks, paths, tlx = load_human_study(study_dir)
    if not records:
        raise ValueError(f"{study_dir}: no finished flights to analyse")
    meta = {"kind": "human", "study_dir": str(study_dir), "command": command}
    return write_report(Path(study_dir) / "report" if out is None else out, records,
                        tasks=tasks, paths=paths, tlx=tlx, meta=meta)
