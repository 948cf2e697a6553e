"""What the assistant is doing, in words: the HUD's lines for any front end.

:func:`status_text` is a pure function of a :class:`StatusView` (the assistant's state and
what it last said) and returns a frozen :class:`HudStatus`: a headline (what it watches, what
it offers and how sure it is, what the autopilot flies), a detail line (why nothing is offered
yet, which keys answer) and a short notice after a transition (completed, taken over,
withdrawn). :class:`StatusTracker` is the streaming side: fed every assistant output
(``step``), it keeps the view and the partial motion's angle round its centre, and
``status(t)`` returns the lines at time ``t``. The fly page shows them; the ROS node and the
recordings can carry the same record.

The confidence shown with an offer is the number that triggered it: the offered shape's
probability when the recogniser committed to it, or p(cylinder) + p(cone) for a round-orbit
offer (the recogniser not committed, but sure the motion is round). A suggestion carrying its
own ``confidence`` attribute is taken at its word.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = ["HudStatus", "StatusView", "StatusTracker", "status_text", "offer_confidence",
           "refusal_text", "notice_text", "swept_angle_deg", "NOTICE_S", "REFUSAL_LEADS",
           "NOTICES"]

#: How long (s, sim time) a notice stays on the HUD after its event.
NOTICE_S = 5.0

#: Shortest travel (m) between two positions kept for the watched angle.
_STEP_M = 0.15
#: Most positions kept for the watched angle (the oldest are thinned out beyond).
_MAX_POINTS = 1500
#: Speed (m/s) below which the vehicle counts as not flying a motion (as the assistant's).
_MOVING_MPS = 0.2

#: Short text of a refusal, by its code (the assistant's RefusalCode value) or, for an event
#: without a code, its kind: the detail line when the event gives no reason, and a short
#: form for front ends with little room (the record's ``refusal`` holds the key).
REFUSAL_LEADS: dict[str, str] = {
    "not_fitted": "Not offered yet: the motion cannot be fitted",
    "unreliable": "Not offered yet: the fit is not reliable",
    "already_flown": "Not offered: the motion is already flown",
    "too_little_left": "Not offered: too little left to hand over",
    "not_completable": "Not offered: no completion from here",
    "unsafe": "Not offered: the completion is not safe",
    "not_offered": "Not offered yet",
}

#: Notice of each transition: (kind of notice, text); ``{shape}`` and ``{reason}`` are filled
#: from the offer and the event. Input loss has none: the HOVER headline says it.
NOTICES: dict[str, tuple[str, str]] = {
    "completed": ("completed", "Completed the {shape} orbit: hovering at its end; "
                              "you fly again"),
    "takeover": ("taken_over", "Taken over: you fly again (the autopilot let go)"),
    "rejected": ("withdrawn", "Offer withdrawn: you rejected the {shape}"),
    "expired": ("withdrawn", "Offer withdrawn: no answer in time"),
    "not_flown": ("withdrawn", "Accepted but not flown: {reason}"),
    "safety_stop": ("stopped", "Safety stop: {reason}"),
    "aborted": ("stopped", "Autopilot stopped: {reason}"),
    "input_restored": ("input_restored", "Input back: you fly"),
    "reset": ("reset", "Back at the start"),
    "study_collision": ("collision", "Collision: {reason}"),
}

#: Events after which the assistant watches a new motion (its partial motion restarts).
_REARM_KINDS = frozenset({"completed", "takeover", "aborted", "safety_stop", "not_flown",
                          "input_restored", "reset"})


@dataclass(frozen=True)
class HudStatus:
    """The HUD's lines at one time.

    ``state``: the assistant's state (``manual``, ``suggesting``, ``autopilot``, ``hover``);
    ``headline``: one sentence, always set; ``detail``: why nothing is offered yet, or which
    keys answer ("" if nothing to add); ``notice`` / ``notice_kind``: the last transition's
    short notice and its kind (``completed``, ``taken_over``, ``withdrawn``, ...; "" once it
    has expired); ``offer_shape`` / ``confidence`` (0-1) / ``basis`` (``recognised`` or
    ``round orbit``): the offer on the HUD; ``refusal``: the code (or event kind) of the
    refusal in ``detail`` ("" if none); ``watched_deg``: angle flown round the partial
    motion's centre (None before there is one).
    """

    state: str
    headline: str
    detail: str = ""
    notice: str = ""
    notice_kind: str = ""
    offer_shape: str | None = None
    confidence: float | None = None
    basis: str = ""
    refusal: str = ""
    watched_deg: float | None = None


@dataclass(frozen=True)
class StatusView:
    """What :func:`status_text` reads: the assistant now and what it last said.

    ``t`` (s) is now; ``offer`` is ``(shape, confidence, basis)`` of the suggestion on
    offer (or the one being flown); ``refusal`` is ``(code or kind, reason)`` of the latest
    refusal of this motion; ``notice`` is ``(event kind, t, shape, reason)`` of the last
    transition; ``watched_deg`` / ``centre_m`` the angle flown round the partial motion's
    centre and the horizontal distance to it; ``change_points`` of this motion; ``progress``
    of a completion being flown (0-1).
    """

    t: float
    state: str
    offer: tuple[str, float, str] | None = None
    refusal: tuple[str, str] | None = None
    notice: tuple[str, float, str, str] | None = None
    watched_deg: float | None = None
    centre_m: float | None = None
    change_points: int = 0
    progress: float | None = None
    notice_s: float = NOTICE_S


def _pct(x: float) -> str:
    return f"{100.0 * x:.0f} %"


def refusal_text(key: str, reason: str) -> str:
    """The detail line of a refusal: its reason sentence (the assistant's words, which say
    what was recognised and why it is not offered), or the short text of its code (or kind)
    when it has none."""
    reason = " ".join(str(reason).split())
    if not reason:
        return REFUSAL_LEADS.get(key, "Not offered yet") + "."
    return f"{reason[0].upper()}{reason[1:]}"


def notice_text(kind: str, shape: str, reason: str) -> tuple[str, str] | None:
    """``(notice kind, text)`` of a transition event, or None if it has no notice."""
    entry = NOTICES.get(kind)
    if entry is None:
        return None
    notice_kind, template = entry
    reason = " ".join(str(reason).split())
    return notice_kind, template.format(shape=shape or "motion", reason=reason)


def offer_confidence(shape: str, probabilities: dict[str, float] | None,
                     threshold: float) -> tuple[float, str]:
    """``(confidence, basis)`` that made the assistant offer ``shape``.

    The recogniser commits to a shape when its probability reaches ``threshold``: that
    probability triggered the offer (``recognised``). A round shape offered below it was a
    round-orbit offer, triggered by p(cylinder) + p(cone) reaching it (``round orbit``).
    """
    from autocomplete3d.assistant import ROUND_SHAPES, round_probability

    probs = probabilities or {}
    p = float(probs.get(shape, float("nan")))
    round_p = round_probability(probs)
    if not p >= threshold and shape in {s.value for s in ROUND_SHAPES} \
            and round_p >= threshold:
        return round_p, "round orbit"
    return p, "recognised"


def status_text(view: StatusView) -> HudStatus:
    """The HUD's lines for ``view`` (pure: the same view gives the same lines)."""
    st = view.state
    offer_shape = confidence = None
    basis = refusal = detail = ""
    if st == "suggesting" and view.offer is not None:
        offer_shape, confidence, basis = view.offer
        sure = "?" if not math.isfinite(confidence) else _pct(confidence)
        why = ("p(cylinder) + p(cone): a round orbit" if basis == "round orbit"
               else f"p({offer_shape})")
        headline = f"Circling a {offer_shape}? Offer to complete it: {sure} sure ({why})"
        detail = "Enter accepts (the autopilot flies the rest) · Backspace rejects"
    elif st == "autopilot":
        shape = view.offer[0] if view.offer is not None else "motion"
        done = "" if view.progress is None else f", {_pct(view.progress)} flown"
        headline = f"Autopilot completing the {shape} orbit{done}"
        detail = "Any flight key or stick takes over"
    elif st == "suggesting":
        headline = "Offer on its way"
    elif st == "hover":
        headline = "No input: hovering"
        detail = "Touch a key or stick to fly again"
    else:
        if view.watched_deg is None or view.centre_m is None:
            headline = "Watching: fly round an object and the assistant offers to finish"
        else:
            n = view.change_points
            headline = (f"Watching: {view.watched_deg:.0f}° flown round a centre "
                        f"{view.centre_m:.1f} m away · {n} change point{'s' if n != 1 else ''}")
        if view.refusal is not None:
            refusal, reason = view.refusal
            detail = refusal_text(refusal, reason)
    notice = notice_kind = ""
    if view.notice is not None:
        kind, t0, shape, reason = view.notice
        made = notice_text(kind, shape, reason)
        if made is not None and 0.0 <= view.t - t0 <= view.notice_s:
            notice_kind, notice = made
    return HudStatus(state=st, headline=headline, detail=detail, notice=notice,
                     notice_kind=notice_kind, offer_shape=offer_shape,
                     confidence=None if confidence is None or not math.isfinite(confidence)
                     else round(float(confidence), 3),
                     basis=basis, refusal=refusal,
                     watched_deg=None if view.watched_deg is None
                     else round(float(view.watched_deg), 1))


def _circle_fit(xy: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centre (2,) and radius (m) of the circle fitted to ``xy`` (n, 2) by algebraic least
    squares; None for a (nearly) straight path."""
    mean = xy.mean(axis=0)
    q = xy - mean
    spread = np.linalg.svd(q, compute_uv=False)
    if len(q) < 5 or spread[1] < 0.02 * spread[0]:
        return None
    a = np.column_stack([2.0 * q, np.ones(len(q))])
    sol, *_ = np.linalg.lstsq(a, (q ** 2).sum(axis=1), rcond=None)
    r2 = float(sol[2] + sol[:2] @ sol[:2])
    if not (math.isfinite(r2) and r2 > 0.0):
        return None
    return sol[:2] + mean, math.sqrt(r2)


#: Largest rms distance of the path from its fitted circle, as a fraction of the radius, for
#: the path to count as flown round that circle's centre.
ROUND_RMS_FRACTION = 0.12


#: Shortest path (m) and smallest radius (m) worth calling a flight round a centre (a hover's
#: drift is neither).
MIN_ARC_M = 2.0
MIN_RADIUS_M = 0.5


def swept_angle_deg(xy: np.ndarray, max_rms_fraction: float = ROUND_RMS_FRACTION
                    ) -> tuple[float, float] | None:
    """How far a horizontal path ``xy`` (n, 2) m has flown round a centre: the angle (deg)
    swept round the centre of the circle fitted to its end, and the distance (m) from its last
    point to that centre. The end is the longest tail (from the start, 1/4, 1/2 or 3/4 of the
    way) that stays within ``max_rms_fraction`` of the circle's radius, so a straight lead-in
    is left out. None if no tail of 5 points or more, :data:`MIN_ARC_M` long, is round on a
    circle of :data:`MIN_RADIUS_M` or more."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    for frac in (0.0, 0.25, 0.5, 0.75):
        tail = xy[int(frac * len(xy)):]
        length = float(np.linalg.norm(np.diff(tail, axis=0), axis=1).sum()) if len(tail) else 0.0
        fit = _circle_fit(tail) if len(tail) >= 5 and length >= MIN_ARC_M else None
        if fit is None or fit[1] < MIN_RADIUS_M:
            continue
        centre, radius = fit
        rel = tail - centre
        dist = np.linalg.norm(rel, axis=1)
        if float(np.sqrt(np.mean((dist - radius) ** 2))) > max_rms_fraction * radius:
            continue
        ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
        return float(abs(math.degrees(ang[-1] - ang[0]))), float(dist[-1])
    return None


@dataclass
class _Motion:
    """The partial motion as the tracker sees it (positions thinned by travel)."""

    xy: list[tuple[float, float]] = field(default_factory=list)
    last: np.ndarray | None = None
    change_points: int = 0


class StatusTracker:
    """The HUD's lines of a running assistant (see the module docstring).

    Parameters
    ----------
    threshold : the recogniser's commit threshold (for :func:`offer_confidence`).
    notice_s : how long a notice stays, s.
    """

    def __init__(self, threshold: float = 0.9, notice_s: float = NOTICE_S) -> None:
        self.threshold = float(threshold)
        self.notice_s = float(notice_s)
        self.reset(0.0)

    @classmethod
    def for_pipeline(cls, pipeline: Any, notice_s: float = NOTICE_S) -> StatusTracker:
        """A tracker with the commit threshold of ``pipeline``'s recogniser (an assistant, or
        one wrapped in a ``ThreadedPipeline``; 0.9, the recogniser's default, without one)."""
        inner = getattr(pipeline, "inner", pipeline)
        config = getattr(getattr(inner, "recogniser", None), "config", None)
        return cls(float(getattr(config, "threshold", 0.9)), notice_s)

    def reset(self, t: float, notice: str | None = None) -> None:
        """A new flight at ``t`` s (``notice``: the kind of notice to show, e.g. ``reset``)."""
        self._view = StatusView(t=float(t), state="manual", notice_s=self.notice_s,
                                notice=None if notice is None else (notice, float(t), "", ""))
        self._motion = _Motion()
        self._completion: np.ndarray | None = None
        self._position: np.ndarray | None = None

    def note(self, t: float, kind: str, reason: str = "") -> None:
        """A session event (e.g. ``reset``) shown as a notice."""
        self._view = replace(self._view, notice=(kind, float(t), "", reason))

    def step(self, t: float, output: Any, position: Any, speed_mps: float | None = None
             ) -> None:
        """Read one assistant output at ``t`` s, with the vehicle's ``position`` (3,) m and
        speed (m/s; None = from the positions)."""
        v = self._view
        state = str(getattr(output.state, "value", output.state))
        offer, refusal, notice = v.offer, v.refusal, v.notice
        sug = output.suggestion
        for ev in output.events:
            kind = str(getattr(ev.kind, "value", ev.kind))
            if kind == "suggested" and sug is not None:
                shape = str(getattr(sug.shape, "value", sug.shape))
                conf = getattr(sug, "confidence", None)
                if conf is not None:
                    offer = (shape, float(conf), str(getattr(sug, "basis", "recognised")))
                else:
                    offer = (shape, *offer_confidence(shape, output.probabilities,
                                                      self.threshold))
                refusal = None
            elif kind == "not_offered":
                code = getattr(ev, "code", None)
                refusal = (str(getattr(code, "value", code) or kind), str(ev.reason))
            made = notice_text(kind, offer[0] if offer else "", str(ev.reason))
            if made is not None:
                notice = (kind, float(ev.t), offer[0] if offer else "", str(ev.reason))
            if kind in _REARM_KINDS:  # a new motion: its angle, change points and refusals
                self._motion = _Motion()
                refusal = None
            if kind in _REARM_KINDS or kind in ("rejected", "expired"):
                offer = None
        if state == "autopilot" and output.completion is not None:
            self._completion = np.asarray(output.completion, dtype=float).reshape(-1, 3)
        elif state != "autopilot":
            self._completion = None
        self._motion.change_points += len(output.change_points)
        p = np.asarray(position, dtype=float).reshape(3)
        self._position = p
        moving = True if speed_mps is None else speed_mps >= _MOVING_MPS
        mo = self._motion
        if state in ("manual", "suggesting") and moving and (
                mo.last is None or np.linalg.norm(p[:2] - mo.last[:2]) >= _STEP_M):
            mo.xy.append((float(p[0]), float(p[1])))
            mo.last = p
            if len(mo.xy) > _MAX_POINTS:
                mo.xy = mo.xy[::2]
        self._view = replace(v, t=float(t), state=state, offer=offer, refusal=refusal,
                             notice=notice)

    def view(self, t: float | None = None) -> StatusView:
        """The view at ``t`` s (default: the last step's time), with the watched angle."""
        v = self._view if t is None else replace(self._view, t=float(t))
        swept = swept_angle_deg(np.asarray(self._motion.xy)) if self._motion.xy else None
        progress = None
        if self._completion is not None and len(self._completion) >= 2 \
                and self._position is not None:
            c = self._completion
            seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            i = int(np.argmin(np.linalg.norm(c - self._position, axis=1)))
            progress = float(cum[i] / cum[-1]) if cum[-1] > 0 else 1.0
        return replace(v, watched_deg=None if swept is None else swept[0],
                       centre_m=None if swept is None else swept[1],
                       change_points=self._motion.change_points, progress=progress)

    def status(self, t: float | None = None) -> HudStatus:
        """The HUD's lines at ``t`` s (default: the last step's time)."""
        return status_text(self.view(t))
