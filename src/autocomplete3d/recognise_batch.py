"""Batch recognition: :func:`recognise_many` gives what streaming each log through a fresh
:class:`~autocomplete3d.recognise.Recogniser` gives, for many logs at once and several times
faster (the ``predict`` command uses it).

A log is made ready in array form (:func:`_prepare`: the usable samples, the turn-angle
detector's array form, the decision points a recogniser that never commits would take, with
:func:`decision_points` or, when decisions wait for the orbit, :func:`gated_decision_points`),
then the decisions of all logs are classified in batches. The gates themselves
(:func:`~autocomplete3d.recognise.lead_in_cut`, ``_turned_enough``, ``_orbit_settled``,
``_cut_start``) live in :mod:`autocomplete3d.recognise`, one piece of code for both forms.
Every public name here is importable from :mod:`autocomplete3d.recognise` too.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from autocomplete3d.changepoints import DETECTORS
from autocomplete3d.recognise import (
    RecogniserConfig,
    Recognition,
    RecognitionResult,
    _orbit_settled,
    _turned_enough,
    default_classifier,
    lead_in_cut,
    moving_span,
)
from autocomplete3d.segment import Source
from autocomplete3d.types import SHAPES, Shape


def decision_points(t, change_points, config: RecogniserConfig) -> list[int]:
    """Positions in ``t`` (usable samples) at which a recogniser that never commits decides.

    ``change_points`` are positions in ``t`` (sorted). The recogniser decides at its
    ``min_change_points``-th change point, at every later one, and whenever
    ``decision_interval_s`` has passed since its previous decision (the same comparison as
    :meth:`Recogniser.step`, so the same samples).
    """
    # Python floats and bisect: a decision costs a few scalar steps, which NumPy scalars
    # and searchsorted would make several times dearer (the same float arithmetic).
    t = np.asarray(t, dtype=float).tolist()
    cps = [int(k) for k in change_points]
    m = config.min_change_points
    if len(cps) < m:
        return []
    interval = config.decision_interval_s
    out = [cps[m - 1]]
    n = len(t)
    while True:
        last = out[-1]
        k = bisect.bisect_right(cps, last)
        nxt = cps[k] if k < len(cps) else n
        if interval > 0:
            nxt = min(nxt, _interval_due(t, last, interval))
        if nxt >= n:
            return out
        out.append(nxt)


def _interval_due(t: list[float], last: int, interval: float) -> int:
    """The first position after ``last`` at least ``interval`` after it (the comparison of
    :meth:`Recogniser.step`); ``len(t)`` if none."""
    n = len(t)
    last_t = t[last]
    j = max(bisect.bisect_left(t, last_t + interval), last + 1)
    while j > last + 1 and t[j - 1] - last_t >= interval:
        j -= 1  # the sum rounded up: an earlier sample already qualifies
    while j < n and not (t[j] - last_t >= interval):
        j += 1  # rounded down: this one does not qualify yet
    return j


def gated_decision_points(t, change_points, config: RecogniserConfig, track,
                          lead_in: tuple[int, int] | None = None) -> tuple[list[int], list[int]]:
    """Positions in ``t`` at which a recogniser that never commits decides, and where the
    classified part begins at each, when decisions wait for the orbit
    (``config.segments_orbit``): :func:`decision_points`' rule, except that a decision due
    while the pilot has not yet turned ``min_orbit_turn_rad`` round the orbit's centre is
    not taken (and the next sample is due if the interval had passed).

    ``track`` is the motion's :class:`~autocomplete3d.segment.LazyOrbitTrack` (positions in
    ``t``), ``lead_in`` its :func:`lead_in_cut` if that rule is also on. The gate changes only
    at the track's knots, so a closed gate skips to the next knot.
    """
    pairs = list(_gated_decisions(t, change_points, config, track, lead_in))
    return [j for j, _ in pairs], [start for _, start in pairs]


def _gated_decisions(t, change_points, config: RecogniserConfig, track, lead_in):
    """:func:`gated_decision_points` one decision at a time: ``(position, start)``."""
    t = np.asarray(t, dtype=float).tolist()
    cps = [int(k) for k in change_points]
    m = config.min_change_points
    if len(cps) < m:
        return
    interval = config.decision_interval_s
    knots = track.knots.tolist()
    n = len(t)
    # the estimates are wanted at the decisions of a recogniser that never waits
    track.hint(decision_points(t, cps, config))
    due_from = cps[m - 1] if interval > 0 else n  # from here every sample is due by time
    cursor = cps[m - 1]
    while cursor < n:
        k = bisect.bisect_left(cps, cursor)
        j = min(cps[k] if k < len(cps) else n, max(cursor, due_from))
        if j >= n:
            return
        orbit = track.at(j)
        if not _turned_enough(orbit, config):
            nxt = bisect.bisect_right(knots, j)
            cursor = knots[nxt] if nxt < len(knots) else n  # the gate holds until then
            continue
        if config.orbit_settle_s > 0:
            # the estimates of the window: at its first sample and at every knot after it
            i0 = bisect.bisect_left(t, t[j] - config.orbit_settle_s)
            seen = [i0, *knots[bisect.bisect_right(knots, i0):bisect.bisect_right(knots, j)]]
            if not _orbit_settled([track.at(i).start for i in seen], orbit.start, t, config):
                cursor = j + 1  # settles with time, not only at a knot
                continue
        lead = lead_in[0] if lead_in is not None and j >= lead_in[1] else 0
        yield j, max(lead, orbit.start or 0)
        due_from = _interval_due(t, j, interval) if interval > 0 else n
        cursor = j + 1


@dataclass(frozen=True, eq=False)
class _Prepared:
    """One log made ready for :func:`recognise_many`: its usable samples and decision points."""

    index: np.ndarray  # (k,) stream index of each usable sample
    t: np.ndarray  # (k,) s
    v: np.ndarray  # (k, 3) m/s
    change_points: list[int]  # positions in t
    decisions: list[int]  # positions in t, as if never committing (see more)
    starts: list[int]  # position in t where the classified part of each decision begins
    dropped: int
    pending: object = None  # iterator of further (decision, start), or None

    def more(self, count: int) -> int:
        """Make at least ``count`` decisions known if the log has them; how many are known.
        (Decisions that wait for the orbit are found as needed: a log's estimates of the
        orbit after its commit are never computed.)"""
        while len(self.decisions) < count and self.pending is not None:
            nxt = next(self.pending, None)
            if nxt is None:
                object.__setattr__(self, "pending", None)
                break
            self.decisions.append(nxt[0])
            self.starts.append(nxt[1])
        return len(self.decisions)


def _prepare(t, v, config: RecogniserConfig, detector=None) -> _Prepared:
    """``detector``: one of ``config``'s settings, to share between logs (its running state
    is reset before use, or not used)."""
    from autocomplete3d.changepoints import accepted_mask, detect, track_positions, turn_track

    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float)
    keep = accepted_mask(t, v, config.max_speed_mps)  # checks v is (n, 3)
    index = np.flatnonzero(keep)
    start, _ = moving_span(v[index], config.idle_speed_mps)  # the motion's first sample
    index = index[start:]
    ta, va = t[index], v[index]
    if detector is None:
        detector = DETECTORS[config.detector](max_speed_mps=config.max_speed_mps)
    lead = None
    if config.detector == "turn":
        track = turn_track(detector, ta, va)
        at = track_positions(detector, ta, track)
        lead = lead_in_cut(ta, track, config)
    else:
        at = [cp.index for cp in detect(detector, ta, va)]
    pending = None
    if config.segments_orbit:
        from autocomplete3d.segment import LazyOrbitTrack

        orbit = LazyOrbitTrack(ta, va, Source.VELOCITY, config.segment)
        decisions, starts = [], []
        pending = _gated_decisions(ta, at, config, orbit, lead)
    else:
        decisions = decision_points(ta, at, config)
        starts = [lead[0] if lead is not None and k >= lead[1] else 0 for k in decisions]
    return _Prepared(
        index=index, t=ta, v=va, change_points=at, decisions=decisions, starts=starts,
        dropped=int(len(t) - int(keep.sum())), pending=pending,
    )


def change_points_of(t, v, config: RecogniserConfig | None = None) -> tuple[int, ...]:
    """Stream indices of the change points a :class:`Recogniser` finds in a whole log."""
    p = _prepare(t, v, config or RecogniserConfig())
    return tuple(int(p.index[k]) for k in p.change_points)


#: Decisions a batch of :func:`recognise_many` aims to hold: a call of the classifier costs
#: about a millisecond on top of its ~0.4 ms per decision (tens of NumPy calls for the
#: features, the ONNX run), so once few logs are undecided each contributes several.
MIN_BATCH = 32


def recognise_many(
    streams, classifier=None, config: RecogniserConfig | None = None, *,
    min_batch: int = MIN_BATCH,
) -> list[RecognitionResult]:  # fmt: skip
    """:func:`recognise` over many logs at once, with the same results, much faster.

    ``streams`` is a sequence of ``(t (n,), v (n, 3))``. Each log gives what streaming it
    through a fresh :class:`Recogniser` gives (the same change points, decisions, label and
    dropped count, and the same probabilities up to rounding; tested): the usable samples
    are selected with :func:`changepoints.accepted_mask`, the turn-angle detector runs in
    its array form, and the decisions are classified in rounds, one batch per round holding
    the next decision of every log not yet committed, or, when fewer than ``min_batch``
    logs are left, the next ``ceil(min_batch / left)`` of each. A log's decisions are read
    in order and stop at its commit: those after it in the same batch (only in such
    shared batches) are computed and dropped. A batch is handed to the classifier as
    :class:`classify.features.Prefixes` of the logs' usable samples (a sequence of
    ``(m, 3)`` arrays that the shipped classifier's features read without copying).
    """
    if isinstance(min_batch, bool) or not isinstance(min_batch, int) or min_batch < 1:
        raise ValueError(f"min_batch must be a positive integer; got {min_batch!r}")
    clf = classifier if classifier is not None else default_classifier()
    cfg = config or RecogniserConfig()
    from autocomplete3d.classify.features import Motions

    detector = DETECTORS[cfg.detector](max_speed_mps=cfg.max_speed_mps)
    logs = [_prepare(t, v, cfg, detector) for t, v in streams]
    # Each decision classifies a prefix of its motion from where its classified part begins
    # (the orbit's start, after a lead-in, or the first sample): each log and start is a
    # source, summed once when first needed; a round's batch holds the sources it reads.
    pieces: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    decisions: list[list[Recognition]] = [[] for _ in logs]
    labels: list[Shape | None] = [None] * len(logs)
    while True:
        todo = [
            i for i, p in enumerate(logs)
            if labels[i] is None and len(decisions[i]) < p.more(len(decisions[i]) + 1)
        ]  # fmt: skip
        if not todo:
            break
        ahead = -(-min_batch // len(todo))
        batch = []
        for i in todo:
            p, done = logs[i], len(decisions[i])
            p.more(done + ahead)
            for k, start in zip(p.decisions[done:done + ahead], p.starts[done:done + ahead],
                                strict=True):
                if (i, start) not in pieces:
                    pieces[i, start] = _piece(p.v[start:])
                batch.append((i, k, start))
        used = list(dict.fromkeys((i, start) for i, _, start in batch))
        slot = {key: j for j, key in enumerate(used)}
        motions = _motions(Motions, [pieces[key] for key in used])
        which = [slot[i, start] for i, _, start in batch]
        lengths = [k + 1 - start for _, k, start in batch]
        prefixes = motions.prefixes(which, lengths)
        probs = np.asarray(clf.predict_proba(prefixes), dtype=float)
        best = np.argmax(probs, axis=1)
        commits = (probs[np.arange(len(probs)), best] >= cfg.threshold).tolist()
        for (i, k, _), pr, b, committed in zip(batch, probs, best.tolist(), commits, strict=True):
            if labels[i] is not None:
                continue  # committed at an earlier decision of this batch
            p = logs[i]
            if committed:
                labels[i] = SHAPES[b]
            decisions[i].append(Recognition(
                index=int(p.index[k]), t=float(p.t[k]), probabilities=pr, label=labels[i],
                committed=committed,
                change_points=bisect.bisect_right(p.change_points, k),
            ))
    return [
        RecognitionResult(
            label=label,
            # the committing decision is the last one kept; else the last decision
            probabilities=recs[-1].probabilities if recs else None,
            decided_at=recs[-1].index if label is not None else None,
            change_points=tuple(int(p.index[k]) for k in p.change_points),
            recognitions=tuple(recs),
            dropped=p.dropped,
        )
        for p, recs, label in zip(logs, decisions, labels, strict=True)
    ]


def _piece(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A source of :func:`_motions`: the samples and their running sums after a zero row
    (the sums ``classify.features.Motions.of`` makes of it)."""
    return v, np.cumsum(np.vstack([np.zeros((1, 3)), v]), axis=0)


def _motions(kind, pieces):
    """``kind`` (:class:`classify.features.Motions`) of the sources ``pieces`` (from
    :func:`_piece`): the arrays ``Motions.of`` makes of them, each source summed once."""
    length = np.array([len(v) for v, _ in pieces], dtype=np.int64)
    zero = np.zeros((0, 3))

    def starts(n):
        return np.concatenate(([0], np.cumsum(n)[:-1])).astype(np.int64)

    return kind(flat=np.concatenate([zero, *(v for v, _ in pieces)]), start=starts(length),
                length=length, sums=np.concatenate([zero, *(c for _, c in pieces)]),
                sums_start=starts(length + 1))
