"""Streaming recogniser: change points -> resampling -> classifier, abstaining when unsure.

Input: joystick velocity samples ``(t, v)`` one at a time (``t`` s, ``v`` (3,) world ENU m/s).
Output: a :class:`Recognition` at every decision point (every change point from the
``min_change_points``-th on, and every ``decision_interval_s`` after that while undecided),
``None`` otherwise. The recogniser commits to a label the first time the calibrated
probability of the best class reaches ``threshold``; before that it abstains
(``label is None``) rather than suggest the wrong motion.

A motion begins with the first sample at least ``idle_speed_mps`` fast: the samples before it
(a hover before the orbit, or after :meth:`Recogniser.rearm`) are not part of it. The flight
to the object is not classified either: the classified part begins where the orbit begins
(:mod:`autocomplete3d.segment`: where the path starts to sweep round one centre; a take-off,
a climb, a straight or curved transit, the leg out from the object's foot are left out), and
no decision is taken before the pilot has turned ``min_orbit_turn_rad`` round that centre
(the classifier learnt orbits flown from their first sample, and takes an approach into a
circle for a shrinking cone or a box's corner). A straight lead-in is also cut once the
heading has turned (:func:`lead_in_cut`; the later of the two starts is kept), which alone
is ``classify_from="lead_in"``.
A bad sample (wrong shape, NaN/inf, absurd speed, time not increasing) never raises: it is
dropped and counted in ``dropped``. Indices are those of the caller's stream (every sample
given to :meth:`Recogniser.step` counts, dropped ones included), so they index rows of a log.
The offline form :func:`recognise` is a loop over :meth:`Recogniser.step`.
:func:`recognise_many` (:mod:`autocomplete3d.recognise_batch`, importable from here) gives
the same results for many logs at once, several times faster (array-form change points, the
decisions of all logs classified in batches); the ``predict`` command uses it.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from autocomplete3d.changepoints import DETECTORS, MAX_SPEED_MPS, ChangePoint, accept_sample
from autocomplete3d.segment import NO_ORBIT, OrbitSegmenter, SegmentConfig, Source, orbit_span
from autocomplete3d.types import SHAPES, Shape, check_times

_DEFAULT_CLASSIFIER = None

#: Commands slower than this before a motion (m/s) are a pilot not yet flying it: a hover,
#: sticks at rest. Simulated pilots start at 0.2-2 m/s; an idle stick is 0 (dead zone).
IDLE_SPEED_MPS = 0.05
#: Turn of the heading (rad) that ends a straight lead-in, and how much of it (s) is kept.
LEAD_IN_TURN_RAD = math.radians(15.0)
LEAD_IN_KEEP_S = 1.5
#: No decision before the pilot has turned this far round one centre (rad, both the sweep round
#: it and the turn of the direction of travel; segment.OrbitEstimate.turned_round_rad). A
#: quarter turn is not enough: a transit's last metres and the first quarter of the orbit look
#: like a box's corner, the leg out from the object's foot and the arc after it too, and
#: orbits begin with the pilot's own curls; from a third of a turn on the orbit's centre is
#: the one found (crafted flights in tests/test_segment.py). Flights flown from the orbit are
#: rarely held back: the recogniser's first decision comes at its 2nd change point, about
#: half a turn in.
MIN_ORBIT_TURN_RAD = math.radians(120.0)
#: No decision while the orbit's start has moved in the last ORBIT_SETTLE_S (s) by more than
#: ORBIT_START_TOL_S (s of flight): the segmentation is revising where the orbit is. After a
#: take-off at the object's centre, the leg out and the first arc fit a smaller circle off
#: the centre, with 120 deg turned round it, until the orbit itself takes over (a public PX4
#: SITL circle flown from its centre: the two estimates alternate for about 2 s).
ORBIT_SETTLE_S = 1.5
ORBIT_START_TOL_S = 1.0
#: Where the classified part of a motion begins (RecogniserConfig.classify_from).
CLASSIFY_FROM = ("orbit", "orbit_or_lead_in", "lead_in")
#: The most of a whole motion's sweep round its centre (rad) the network classifies: it learnt
#: motions of 1-1.25 revolutions (99 % of such motions below 1.5 by this measure, which
#: weaving inflates).
WHOLE_SWEEP_RAD = 1.6 * 2.0 * math.pi


def default_classifier():
    """The classifier shipped in the package, loaded once per process."""
    global _DEFAULT_CLASSIFIER
    if _DEFAULT_CLASSIFIER is None:
        from autocomplete3d.classify.classifier import load_default

        _DEFAULT_CLASSIFIER = load_default()
    return _DEFAULT_CLASSIFIER


@dataclass(frozen=True)
class RecogniserConfig:
    """Settings of the :class:`Recogniser`.

    Attributes
    ----------
    detector : str
        Change-point detector: ``"turn"`` (quarter turns of the heading; default) or
        ``"thesis"`` (Algorithm 1, dot product with > 5 consecutive negatives).
    min_change_points : int
        First decision at this change point (the thesis predicts after the 2nd).
    threshold : float
        Commit to a label when its calibrated probability reaches this, in (1/3, 1].
    decision_interval_s : float
        While undecided after ``min_change_points``, decide again at least this often, s
        (0 disables time-based decisions: change points only).
    max_speed_mps : float
        Faster samples are dropped as invalid.
    idle_speed_mps : float
        A motion begins with the first sample at least this fast (m/s); slower ones before
        it are left out of it (not dropped: they are valid, and keep the clock). 0: every
        sample belongs to the motion.
    classify_from : str
        Where the classified part of a motion begins (turn-angle detector only; with
        Algorithm 1 every sample of the motion is classified): ``"orbit"`` where the orbit
        begins (:mod:`autocomplete3d.segment`), ``"lead_in"`` after a straight lead-in
        (:func:`lead_in_cut`), ``"orbit_or_lead_in"`` (default) the later of the two: a
        transit that meets the orbit at a tangent looks like a box's side to the
        segmentation, and the heading rule cuts it (benchmarks/bench_approaches.py).
    min_orbit_turn_rad : float
        With ``classify_from`` ``"orbit"`` or ``"orbit_or_lead_in"``: no decision before the
        pilot has turned this far round the orbit's centre (:data:`MIN_ORBIT_TURN_RAD`);
        0 disables the rule.
    orbit_settle_s : float
        With the same settings: no decision while the orbit's start estimate has moved by
        more than :data:`ORBIT_START_TOL_S` within the last ``orbit_settle_s`` s
        (:data:`ORBIT_SETTLE_S`); 0 disables the rule.
    segment : SegmentConfig
        Settings of the orbit's segmentation.
    lead_in_turn_rad, lead_in_keep_s : float
        Straight lead-ins left out of what is classified (``classify_from`` ``"lead_in"``
        or ``"orbit_or_lead_in"``; see :func:`lead_in_cut`): once the heading has turned
        twice ``lead_in_turn_rad``, the classified part begins ``lead_in_keep_s`` before the
        turn began (extrapolated from when it had turned once and twice
        ``lead_in_turn_rad``). 0 rad: no lead-in is cut.
    """

    detector: str = "turn"
    min_change_points: int = 2
    threshold: float = 0.9
    decision_interval_s: float = 1.0
    max_speed_mps: float = MAX_SPEED_MPS
    idle_speed_mps: float = IDLE_SPEED_MPS
    classify_from: str = "orbit_or_lead_in"
    min_orbit_turn_rad: float = MIN_ORBIT_TURN_RAD
    orbit_settle_s: float = ORBIT_SETTLE_S
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    lead_in_turn_rad: float = LEAD_IN_TURN_RAD
    lead_in_keep_s: float = LEAD_IN_KEEP_S

    def __post_init__(self) -> None:
        if self.classify_from not in CLASSIFY_FROM:
            raise ValueError(
                f"classify_from must be one of {', '.join(CLASSIFY_FROM)}; got {self.classify_from!r}"
            )
        if not (math.isfinite(self.min_orbit_turn_rad) and 0 <= self.min_orbit_turn_rad <= 4 * math.pi):
            raise ValueError(f"min_orbit_turn_rad must be in [0, 4 pi]; got {self.min_orbit_turn_rad}")
        if not (math.isfinite(self.orbit_settle_s) and 0 <= self.orbit_settle_s <= 60):
            raise ValueError(f"orbit_settle_s must be in [0, 60] s; got {self.orbit_settle_s}")
        if not isinstance(self.segment, SegmentConfig):
            raise ValueError(f"segment must be a SegmentConfig; got {self.segment!r}")
        if self.detector not in DETECTORS:
            raise ValueError(
                f"detector must be one of {', '.join(sorted(DETECTORS))}; got {self.detector!r}"
            )
        if int(self.min_change_points) != self.min_change_points or self.min_change_points < 1:
            raise ValueError(f"min_change_points must be an integer >= 1; got {self.min_change_points}")
        if not (1.0 / 3.0 < self.threshold <= 1.0):
            raise ValueError(f"threshold must be in (1/3, 1]; got {self.threshold}")
        if not (math.isfinite(self.decision_interval_s) and self.decision_interval_s >= 0):
            raise ValueError(f"decision_interval_s must be >= 0; got {self.decision_interval_s}")
        if not (math.isfinite(self.max_speed_mps) and self.max_speed_mps > 0):
            raise ValueError(f"max_speed_mps must be > 0; got {self.max_speed_mps}")
        if not (math.isfinite(self.idle_speed_mps) and 0 <= self.idle_speed_mps < self.max_speed_mps):
            raise ValueError(
                f"idle_speed_mps must be >= 0 and below max_speed_mps; got {self.idle_speed_mps}"
            )
        if not (math.isfinite(self.lead_in_turn_rad) and 0 <= self.lead_in_turn_rad <= math.pi / 2):
            raise ValueError(f"lead_in_turn_rad must be in [0, pi/2]; got {self.lead_in_turn_rad}")
        if not (math.isfinite(self.lead_in_keep_s) and self.lead_in_keep_s >= 0):
            raise ValueError(f"lead_in_keep_s must be >= 0; got {self.lead_in_keep_s}")

    @property
    def cuts_lead_in(self) -> bool:
        """Whether straight lead-ins are left out of what is classified."""
        return (self.detector == "turn" and self.classify_from != "orbit"
                and self.lead_in_turn_rad > 0)

    @property
    def segments_orbit(self) -> bool:
        """Whether the classified part begins where the orbit begins (and decisions wait
        for ``min_orbit_turn_rad`` of it)."""
        return self.detector == "turn" and self.classify_from != "lead_in"


@dataclass(frozen=True, eq=False)
class Recognition:
    """One decision of the recogniser.

    Attributes
    ----------
    index : int
        Stream index of the sample at which the decision was taken.
    t : float
        Its time, s.
    probabilities : np.ndarray
        (3,) calibrated probabilities in :data:`types.SHAPES` order.
    label : Shape or None
        The committed label (this decision or an earlier one), ``None`` while abstaining.
    committed : bool
        True when this decision is the one that committed.
    change_points : int
        Change points seen so far in the current motion.
    """

    index: int
    t: float
    probabilities: np.ndarray
    label: Shape | None
    committed: bool
    change_points: int

    def as_dict(self) -> dict[str, float]:
        """Probabilities by shape name."""
        return {s.value: float(p) for s, p in zip(SHAPES, self.probabilities, strict=True)}


class Recogniser:
    """Streaming motion recogniser (see the module docstring).

    Parameters
    ----------
    classifier : MotionClassifier, optional
        Anything with ``predict_proba(list_of_(m,3)_arrays) -> (b, 3)``; the shipped model
        when omitted.
    config : RecogniserConfig, optional
    """

    def __init__(self, classifier=None, config: RecogniserConfig | None = None) -> None:
        self.classifier = classifier if classifier is not None else default_classifier()
        self.config = config or RecogniserConfig()
        self.dropped = 0
        self.reset()

    def reset(self) -> None:
        """Forget everything, including the dropped-sample count and stream index."""
        self._next_index = 0
        self._last_t = -math.inf
        self.dropped = 0
        self.rearm()

    def rearm(self) -> None:
        """Start a new motion from the next sample (after a completion or a reject).

        The stream index and dropped count carry on, so indices still refer to the stream.
        """
        self._detector = DETECTORS[self.config.detector](max_speed_mps=self.config.max_speed_mps)
        self._t: list[float] = []
        self._v: list[np.ndarray] = []
        self._index: list[int] = []
        self.change_points: list[ChangePoint] = []
        self.recognitions: list[Recognition] = []
        self.label: Shape | None = None
        self.decided_at: int | None = None
        self.probabilities: np.ndarray | None = None
        self._last_decision_t = -math.inf
        self._turn_at: list[int] = []  # positions where the heading had turned once, twice
        self._lead_from = 0  # position where a lead-in ends (lead_in_cut)
        self.classified_from = 0  # position in samples where the classified part begins
        self._segmenter = (OrbitSegmenter(Source.VELOCITY, self.config.segment)
                           if self.config.segments_orbit else None)
        #: where the orbit is (segment.OrbitEstimate; positions in :attr:`samples`)
        self.orbit = NO_ORBIT
        self._starts: deque[tuple[float, int | None]] = deque()  # (t, orbit start) of late

    @property
    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t (n,), v (n, 3))`` of the accepted samples of the current motion."""
        if not self._t:
            return np.empty(0), np.empty((0, 3))
        return np.asarray(self._t), np.asarray(self._v)

    @property
    def classified_from_index(self) -> int | None:
        """Stream index of the first sample of what is classified (where the orbit begins,
        with ``classify_from="orbit"``): where a fit of the pilot's orbit should begin too.
        ``None`` before the motion has begun."""
        return self._index[self.classified_from] if self._index else None

    def _accept(self, t, v) -> tuple[float, np.ndarray] | None:
        try:  # a (1, 3) row is a sample too
            v = np.asarray(v, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return None
        return accept_sample(t, v, self._last_t, self.config.max_speed_mps)

    def step(self, t: float, v) -> Recognition | None:
        """Feed one sample; return a :class:`Recognition` at a decision point, else ``None``."""
        index = self._next_index
        self._next_index += 1
        sample = self._accept(t, v)
        if sample is None:
            self.dropped += 1
            return None
        t, vv = sample
        self._last_t = t
        if not self._t and not _moving(vv, self.config.idle_speed_mps):
            return None  # the pilot is not flying a motion yet
        self._t.append(t)
        self._v.append(vv)
        self._index.append(index)
        cp = self._detector.step(t, vv)
        if len(self._turn_at) < 2 and self.config.cuts_lead_in:
            self._watch_turn()
        if self._segmenter is not None:
            self.orbit = self._segmenter.step(t, vv)
            self.classified_from = max(self._lead_from, self.orbit.start or 0)
            self._starts.append((t, self.orbit.start))
            while self._starts[0][0] < t - self.config.orbit_settle_s:
                self._starts.popleft()
        if cp is not None:
            # The detector sees only accepted samples: map its index back to the stream.
            cp = ChangePoint(index=self._index[cp.index], t=cp.t, velocity=cp.velocity)
            self.change_points.append(cp)
        if self.label is not None or len(self.change_points) < self.config.min_change_points:
            return None
        if self._segmenter is not None and not _turned_enough(self.orbit, self.config):
            return None  # not yet round one centre: what there is may be the approach
        if self._segmenter is not None and not _orbit_settled(
                [st for _, st in self._starts], self.orbit.start, self._t, self.config):
            return None  # where the orbit begins is still being revised
        due = cp is not None or (
            self.config.decision_interval_s > 0
            and t - self._last_decision_t >= self.config.decision_interval_s
        )
        if not due:
            return None
        return self._decide(index, t)

    def _watch_turn(self) -> None:
        """Note where the heading first turned ``lead_in_turn_rad`` and twice that."""
        turned = abs(self._detector.turned_rad)
        while len(self._turn_at) < 2 and turned >= (len(self._turn_at) + 1) * self.config.lead_in_turn_rad:
            self._turn_at.append(len(self._t) - 1)
        if len(self._turn_at) == 2:
            self._lead_from = _cut_start(self._t, *self._turn_at, self.config.lead_in_keep_s)
            self.classified_from = max(self.classified_from, self._lead_from)

    def _decide(self, index: int, t: float) -> Recognition:
        self._last_decision_t = t
        probs = np.asarray(
            self.classifier.predict_proba([np.asarray(self._v[self.classified_from:])]),
            dtype=float,
        ).reshape(-1)
        self.probabilities = probs
        best = int(np.argmax(probs))
        committed = bool(probs[best] >= self.config.threshold)
        if committed:
            self.label = SHAPES[best]
            self.decided_at = index
        rec = Recognition(
            index=index,
            t=t,
            probabilities=probs,
            label=self.label,
            committed=committed,
            change_points=len(self.change_points),
        )
        self.recognitions.append(rec)
        return rec


@dataclass(frozen=True, eq=False)
class RecognitionResult:
    """Outcome of :func:`recognise` over a whole log.

    ``probabilities`` are those of the committing decision, else of the last decision, else
    ``None`` (the motion never reached ``min_change_points``).
    """

    label: Shape | None
    probabilities: np.ndarray | None
    decided_at: int | None
    change_points: tuple[int, ...]
    recognitions: tuple[Recognition, ...] = field(default_factory=tuple)
    dropped: int = 0


def recognise(t, v, classifier=None, config: RecogniserConfig | None = None) -> RecognitionResult:
    """Stream a whole log ``t (n,)``, ``v (n, 3)`` through a :class:`Recogniser`."""
    rec = Recogniser(classifier, config)
    return run(rec, t, v)


def run(recogniser: Recogniser, t, v) -> RecognitionResult:
    """Reset ``recogniser`` and feed it every sample; the offline form of streaming."""
    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) != len(t):
        raise ValueError(f"v must be (n, 3) with n = len(t) = {len(t)}; got {v.shape}")
    recogniser.reset()
    for ti, vi in zip(t, v, strict=True):
        recogniser.step(ti, vi)
    probs = recogniser.probabilities
    if recogniser.label is not None:
        probs = next(r.probabilities for r in recogniser.recognitions if r.committed)
    return RecognitionResult(
        label=recogniser.label,
        probabilities=None if probs is None else np.asarray(probs),
        decided_at=recogniser.decided_at,
        change_points=tuple(cp.index for cp in recogniser.change_points),
        recognitions=tuple(recogniser.recognitions),
        dropped=recogniser.dropped,
    )


def moving_span(v, idle_speed_mps: float = IDLE_SPEED_MPS) -> tuple[int, int]:
    """``(start, stop)``: the first sample of ``v`` (n, 3) m/s at least ``idle_speed_mps``
    fast, and one past the last; ``(n, n)`` if none is (and ``(0, n)`` for a threshold of 0).
    What lies outside is idle stick (a hover before or after the motion)."""
    v = np.asarray(v, dtype=float)
    n = len(v)
    if idle_speed_mps <= 0:
        return 0, n
    moving = np.flatnonzero(_moving(v.T, idle_speed_mps))
    return (n, n) if not len(moving) else (int(moving[0]), int(moving[-1]) + 1)


def _moving(v, idle_speed_mps: float):
    """Whether velocity ``v`` (3, ...) is at least ``idle_speed_mps``: one formula for a
    sample and for arrays, so streaming and batch agree at the boundary."""
    return v[0] * v[0] + v[1] * v[1] + v[2] * v[2] >= idle_speed_mps * idle_speed_mps


def _turned_enough(orbit, config: RecogniserConfig) -> bool:
    """Whether the pilot has turned ``config.min_orbit_turn_rad`` round the orbit's centre:
    one comparison for streaming and arrays."""
    return config.min_orbit_turn_rad <= 0 or orbit.turned_round_rad >= config.min_orbit_turn_rad


def _orbit_settled(starts, current: int | None, t, config: RecogniserConfig) -> bool:
    """Whether every orbit start in ``starts`` (the estimates of the last
    ``config.orbit_settle_s`` s, positions in ``t``) is within :data:`ORBIT_START_TOL_S` of
    ``current``'s: one test for streaming and arrays."""
    if config.orbit_settle_s <= 0:
        return True
    if current is None:
        return False
    tc = t[current]
    return all(s is not None and abs(t[s] - tc) <= ORBIT_START_TOL_S for s in starts)


def lead_in_cut(t, track, config: RecogniserConfig) -> tuple[int, int] | None:
    """``(start, after)``: a motion's straight lead-in, left out of what is classified from
    position ``after`` on; ``None`` if it has none (or ``config`` cuts none).

    ``t`` (n,) s are the motion's samples and ``track`` the turn-angle detector's
    :class:`~autocomplete3d.changepoints.TurnTrack` of them. ``after`` is where the heading
    has first turned ``2 * lead_in_turn_rad`` (either way), at ``t2``, having turned
    ``lead_in_turn_rad`` at ``t1``: the turn began about ``t1 - (t2 - t1)`` (at the same
    rate; this also takes out the heading filter's lag), and the classified part begins
    ``lead_in_keep_s`` before that, at ``start``. An orbit flown from its first sample turns
    at once and keeps every sample; a box keeps ``lead_in_keep_s`` of the side before its
    first corner (the classifier learnt boxes begun anywhere on a side). The classifier
    takes more than a second or two of straight flight into a circle for a shrinking cone.
    """
    if not config.cuts_lead_in or not len(track.pos):
        return None
    turned = np.abs(track.turned)
    at = [np.flatnonzero(turned >= k * config.lead_in_turn_rad)[:1] for k in (1, 2)]
    if not len(at[1]):
        return None
    first, after = int(track.pos[at[0][0]]), int(track.pos[at[1][0]])
    start = _cut_start(t, first, after, config.lead_in_keep_s)
    return (start, after) if start > 0 else None


def _cut_start(t, first: int, after: int, keep_s: float) -> int:
    """Position in ``t`` of the first sample at most ``keep_s`` before ``2 t[first] -
    t[after]`` (:func:`lead_in_cut`): one formula for streaming and arrays."""
    t1, t2 = float(t[first]), float(t[after])
    return int(bisect.bisect_left(t, t1 - (t2 - t1) - keep_s, 0, first + 1))


def first_commit(recognitions, threshold: float) -> Recognition | None:
    """The decision at which a recogniser with ``threshold`` would have committed.

    Until it commits, a recogniser decides at the same points whatever its threshold, so
    the decisions of one run that never commits (threshold 1) replay every lower threshold:
    the trade-off between confidence and decision time is measured from a single stream.
    """
    if not (1.0 / 3.0 < threshold <= 1.0):
        raise ValueError(f"threshold must be in (1/3, 1]; got {threshold}")
    for rec in recognitions:
        if float(np.max(rec.probabilities)) >= threshold:
            return rec
    return None


def classify_whole(v, classifier=None, t=None, config: RecogniserConfig | None = None) -> np.ndarray:
    """Calibrated probabilities (3,) of an entire motion ``v (n, 3)`` classified at once
    (from its first sample faster than idle stick, as streaming: :func:`moving_span`; with
    ``t``, from where the orbit begins, as streaming: :func:`classified_start`; ``config``'s
    settings of both, the defaults when omitted).

    With the sample times ``t`` (n,) s and a classifier that has a geometric-evidence
    combiner (:mod:`autocomplete3d.classify.evidence`), the network's probabilities are
    combined with how well each helix fits the integrated path (three fits: tens of ms).
    A path no helix can be fitted to (a straight line) keeps the network's answer. With
    ``t``, the network sees at most the motion's first :data:`WHOLE_SWEEP_RAD` of sweep
    round the centre of its integrated path (:func:`sweep_end`; the helix fits see all of
    it): a motion flown round two or more times is otherwise unlike the ones it learnt.
    """
    clf = classifier if classifier is not None else default_classifier()
    v = np.asarray(v, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 2:
        raise ValueError(f"motion must be (n >= 2, 3); got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("motion contains NaN or inf")
    if t is not None:
        t = check_times(t, len(v))
    cfg = config or RecogniserConfig()
    start, _ = moving_span(v, cfg.idle_speed_mps)
    if len(v) - start >= 2:  # idle stick before the motion is not part of it
        v = v[start:]
        t = None if t is None else t[start:]
    if t is not None:
        begin = classified_start(t, v, cfg)
        if len(v) - begin >= 2:
            v, t = v[begin:], t[begin:]
    end = len(v) if t is None else max(2, sweep_end(t, v))
    probs = np.asarray(clf.predict_proba([v[:end]]), dtype=float).reshape(-1)
    combiner = getattr(clf, "evidence_", None)
    if t is None or combiner is None:
        return probs
    from autocomplete3d.classify.evidence import geometric_features

    try:
        feats = geometric_features(t, v)
    except ValueError:
        return probs
    return combiner.probabilities(probs, feats).reshape(-1)


def classified_start(t, v, config: RecogniserConfig | None = None) -> int:
    """Where the classified part of a whole motion ``t`` (n,) s, ``v`` (n, 3) m/s begins, as
    a :class:`Recogniser` sees it after its last sample: the orbit's start
    (:func:`segment.orbit_span`) and/or the end of a straight lead-in (:func:`lead_in_cut`),
    as ``config.classify_from`` says; 0 for Algorithm 1 or when neither is found."""
    cfg = config or RecogniserConfig()
    begin = 0
    if cfg.cuts_lead_in:
        from autocomplete3d.changepoints import TurnAngleDetector, turn_track

        lead = lead_in_cut(t, turn_track(TurnAngleDetector(max_speed_mps=cfg.max_speed_mps), t, v), cfg)
        begin = 0 if lead is None else lead[0]
    if cfg.segments_orbit:
        begin = max(begin, orbit_span(t, v, cfg.segment).start or 0)
    return begin


def sweep_end(t, v, sweep_rad: float = WHOLE_SWEEP_RAD) -> int:
    """How many leading samples of a motion ``t`` (n,) s, ``v`` (n, 3) m/s sweep less than
    ``sweep_rad`` round the horizontal centroid of the path integrated from them (the first
    sample that reaches it included); ``n`` if none does. The sweep of the position round
    the centre, not the heading's turn, which a weaving pilot turns back and forth."""
    from autocomplete3d.classify.evidence import path_from_velocity

    q = path_from_velocity(t, v)[:, :2]
    q = q - q.mean(axis=0)
    a = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    hit = np.flatnonzero(np.abs(a - a[0]) >= sweep_rad)
    return int(hit[0]) + 1 if len(hit) else len(v)


def velocities_from_positions(t, positions) -> np.ndarray:
    """World velocities (n, 3) m/s of a position log by finite differences."""
    t = np.asarray(t, dtype=float)
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) != len(t) or len(t) < 2:
        raise ValueError(f"positions must be (n >= 2, 3) with n = len(t); got {p.shape}")
    return np.gradient(p, t, axis=0)


def label_from_positions(
    t, positions, classifier=None, config: RecogniserConfig | None = None
) -> Shape | None:
    """The motion type of a position log: the streaming label, else a confident whole-motion one.

    A partial motion handed to ``complete`` is what the pilot flew before accepting, so when
    the streaming recogniser never committed, the whole motion is classified at once and its
    label kept only if it reaches the same confidence threshold.
    """
    cfg = config or RecogniserConfig()
    v = velocities_from_positions(t, positions)
    result = recognise(t, v, classifier, cfg)
    if result.label is not None:
        return result.label
    probs = classify_whole(v, classifier)
    best = int(np.argmax(probs))
    return SHAPES[best] if probs[best] >= cfg.threshold else None


#: Names defined in :mod:`autocomplete3d.recognise_batch` and importable from here as well.
_BATCH_NAMES = frozenset({
    "MIN_BATCH", "change_points_of", "decision_points", "gated_decision_points",
    "recognise_many", "_Prepared", "_gated_decisions", "_interval_due", "_motions", "_piece",
    "_prepare",
})


def __getattr__(name: str):
    """The batch form's names, imported on first use (the batch module imports this one)."""
    if name in _BATCH_NAMES:
        from autocomplete3d import recognise_batch

        return getattr(recognise_batch, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
