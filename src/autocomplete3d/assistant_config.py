"""Settings of the assistant (:class:`AssistantConfig`), validated when made.

They are read by the state machine (:mod:`autocomplete3d.assistant`: when to fit, offer,
withdraw, hand over and back) and by its planning (:mod:`autocomplete3d.planning`: what a
completion is and how fast it is flown), so they live apart from both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from autocomplete3d.autopilot import AutopilotConfig
from autocomplete3d.geometry.fit import (
    KNOWN_AXIS_PRIOR_RAD,
    KNOWN_CENTRE_PRIOR_M,
    ReliabilityConfig,
)
from autocomplete3d.safety import SafetyConfig

__all__ = ["AssistantConfig", "SPEED_MODES"]

#: Values of :attr:`AssistantConfig.speed_mode`.
SPEED_MODES = ("cruise", "pilot")


def _check(name: str, value: float, *, positive: bool = True, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and positive and not allow_zero):
        raise ValueError(f"{name} must be finite and {'>' if not allow_zero else '>='} 0, "
                         f"got {value!r}")
    return v


@dataclass(frozen=True)
class AssistantConfig:
    """Settings of :class:`~autocomplete3d.assistant.Assistant` (SI units).

    Parameters
    ----------
    revolutions : revolutions of one motion round its object; the completion flies the rest.
    min_completion_rev : least the completion flies, revolutions; a motion with less than
        this to go is not offered (the pilot is nearly done: a hand-over would only add the
        difference).
    suggestion_timeout_s : an unanswered suggestion is withdrawn after this, s.
    refresh_interval_s : the preview is refitted this often while on offer, s.
    refit_interval_s : a recognised motion with no safe reliable fit is refitted this often, s.
    reject_memory_s : a rejected (or ignored) shape is not offered again for this long, s.
    takeover_threshold : stick deflection (fraction of full) that takes control back.
    takeover_blend_s : how long the command blends from autopilot (or hover) to the pilot, s.
    input_timeout_s : no pilot input for this long -> HOVER, s.
    offer_unreliable : offer suggestions whose fit is flagged unreliable.
    offer_round : while the recogniser has not committed but is sure the motion is a round
        orbit (its probabilities of cylinder and cone together reach its threshold: over
        half a turn the two look alike), fit both and offer the better reliable one under
        its own label (the "round orbit" offer; see
        :func:`~autocomplete3d.planning.round_choice`). On by default: an offer comes earlier
        in the motion, so more of it is flown by the autopilot; the cost is that over half a
        turn the fits cannot tell a cone from a cylinder either, so a cone orbit is often
        first offered as a cylinder (and rejected). The simulated study
        (``autocomplete3d study``) measures both sides.
    speed_mode : how fast the completion is flown. ``"cruise"`` (default): the autopilot
        tracks far better than a hand on a stick, so it flies at ``cruise_speed_mps`` (never
        slower than the pilot was flying), bounded by the vehicle's and the autopilot's speed
        limits, by ``v^2 kappa <= max_lateral_accel_mps2`` on the completion's curvature
        (box corners, tight cones), by the vehicle's climb rate, and changing speed at most
        ``max_accel_mps2`` (from the vehicle's speed at the hand-over, down to a stop at the
        end). ``"pilot"``: at the pilot's current speed (the thesis's behaviour).
    completion_speed_mps : a fixed completion speed instead (m/s, bounded by the vehicle);
        ``None`` = as ``speed_mode`` says.
    cruise_speed_mps, max_lateral_accel_mps2, max_accel_mps2 : see ``speed_mode``.
    min_speed_mps : slowest completion speed, m/s.
    spacing_m : point spacing of the completion, m.
    synchronous : fit the helix inside
        :meth:`Assistant.step <autocomplete3d.assistant.Assistant.step>` (default:
        deterministic, for simulation, replay and tests). ``False``: fits run in a background
        thread (:class:`~autocomplete3d.fitworker.FitWorker`) and their result is picked up
        by a later step, so no step waits for a fit (for live flight and the UI; results
        then depend on the machine's timing).
    fit_max_points : the partial motion is subsampled evenly in arc length to at most this
        many samples before fitting (the fit's cost grows with the samples; 50 Hz input gives
        far more than a helix's handful of parameters need); ``None`` = every sample.
    refit_on_accept : on *accept*, fit again on everything flown so far (the step blocks on
        the fit in synchronous mode). Default: the fit behind the preview the pilot saw is
        used, advanced along the helix to where the vehicle is now.
    keep_standoff_fraction : with the circled obstacle in the scene and a reliable fit, the
        completion keeps at least this fraction of the pilot's median clearance on the
        partial motion (the standoff the pilot chose), not only ``safety.min_clearance_m``: a
        side the pilot has not flown is placed from the fit and its prior, and may come
        closer than the pilot would. When that would push the completion further than
        ``safety.max_adjust_m``, the plain minimum applies; an unreliable fit's completion
        (offered only with ``offer_unreliable``) is a guess and is not pushed. 0 turns it off.
    scene_axis_prior_rad : with the circled obstacle in the scene (the simulator; a mixed-
        reality scene of known objects), the fit's tilt prior is centred on that obstacle's
        axis with this sigma (rad), not on the vertical: over a partial turn a tilted axis and
        a climb look alike, and the object says which it is. Radius, centre, climb and phase
        still come from the partial motion. ``None``: the vertical prior, as without a scene.
    scene_centre_prior_m : with the circled obstacle in the scene, a Gaussian prior with this
        sigma (m) on the fitted axis line's offset from the obstacle's axis line (a pilot
        circles the object, so the orbit's axis passes through it; ``fit_helix(axis_point=)``),
        with the tilt prior on the obstacle's axis (``scene_axis_prior_rad``, which it needs:
        the line runs along that axis, so without it this is ``None``; default
        :data:`~autocomplete3d.geometry.fit.KNOWN_CENTRE_PRIOR_M`). ``None``: the centre
        comes from the partial motion alone.
    reliability : the fit's thresholds of :attr:`FitResult.reliable
        <autocomplete3d.geometry.fit.FitResult>`: what is reliable enough to offer (unless
        ``offer_unreliable``). The default also offers a fit of a weaving pilot's orbit once
        it is pinned and its completion is expected closer to the orbit than the pilot's own
        flying (``ReliabilityConfig.wander_gate``; benchmarks/bench_weaving.py).
    autopilot, safety : settings of those stages.
    """

    revolutions: float = 1.0
    min_completion_rev: float = 0.2
    suggestion_timeout_s: float = 10.0
    refresh_interval_s: float = 1.0
    refit_interval_s: float = 2.0
    reject_memory_s: float = 30.0
    takeover_threshold: float = 0.3
    takeover_blend_s: float = 0.6
    input_timeout_s: float = 0.5
    offer_unreliable: bool = False
    offer_round: bool = True
    speed_mode: str = "cruise"
    completion_speed_mps: float | None = None
    cruise_speed_mps: float = 1.6
    max_lateral_accel_mps2: float = 0.8
    max_accel_mps2: float = 0.5
    min_speed_mps: float = 0.3
    spacing_m: float = 0.1
    synchronous: bool = True
    fit_max_points: int | None = 150
    refit_on_accept: bool = False
    keep_standoff_fraction: float = 0.7
    scene_axis_prior_rad: float | None = KNOWN_AXIS_PRIOR_RAD
    scene_centre_prior_m: float | None = KNOWN_CENTRE_PRIOR_M
    reliability: ReliabilityConfig = field(
        default_factory=lambda: ReliabilityConfig(wander_gate=True))
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        for name in ("revolutions", "min_completion_rev", "suggestion_timeout_s",
                     "refresh_interval_s", "refit_interval_s", "input_timeout_s",
                     "min_speed_mps", "spacing_m", "cruise_speed_mps", "max_lateral_accel_mps2",
                     "max_accel_mps2"):
            object.__setattr__(self, name, _check(name, getattr(self, name)))
        for name in ("reject_memory_s", "takeover_blend_s"):
            object.__setattr__(self, name, _check(name, getattr(self, name), allow_zero=True))
        keep = float(self.keep_standoff_fraction)
        if not (math.isfinite(keep) and 0.0 <= keep <= 1.0):
            raise ValueError(f"keep_standoff_fraction must be in [0, 1], got "
                             f"{self.keep_standoff_fraction!r}")
        object.__setattr__(self, "keep_standoff_fraction", keep)
        thr = float(self.takeover_threshold)
        if not 0.0 < thr < 1.0:
            raise ValueError(
                f"takeover_threshold must be in (0, 1), got {self.takeover_threshold!r}")
        object.__setattr__(self, "takeover_threshold", thr)
        if self.completion_speed_mps is not None:
            object.__setattr__(self, "completion_speed_mps",
                               _check("completion_speed_mps", self.completion_speed_mps))
        if not isinstance(self.autopilot, AutopilotConfig):
            raise ValueError(f"autopilot must be an AutopilotConfig, got {self.autopilot!r}")
        if not isinstance(self.safety, SafetyConfig):
            raise ValueError(f"safety must be a SafetyConfig, got {self.safety!r}")
        if not isinstance(self.reliability, ReliabilityConfig):
            raise ValueError(f"reliability must be a ReliabilityConfig, got {self.reliability!r}")
        if self.reliability.wander_gate:  # the gate judges what is left of this orbit
            object.__setattr__(self, "reliability", replace(
                self.reliability, orbit_rev=min(max(float(self.revolutions), 0.2), 1.0)))
        object.__setattr__(self, "offer_unreliable", bool(self.offer_unreliable))
        object.__setattr__(self, "offer_round", bool(self.offer_round))
        if self.speed_mode not in SPEED_MODES:
            raise ValueError(f"speed_mode must be one of {SPEED_MODES}, got {self.speed_mode!r}")
        object.__setattr__(self, "synchronous", bool(self.synchronous))
        object.__setattr__(self, "refit_on_accept", bool(self.refit_on_accept))
        if self.scene_axis_prior_rad is not None:
            object.__setattr__(self, "scene_axis_prior_rad",
                               _check("scene_axis_prior_rad", self.scene_axis_prior_rad))
        if self.scene_centre_prior_m is not None:
            object.__setattr__(self, "scene_centre_prior_m",
                               _check("scene_centre_prior_m", self.scene_centre_prior_m))
            if self.scene_axis_prior_rad is None:  # the line runs along the object's axis
                object.__setattr__(self, "scene_centre_prior_m", None)
        if self.fit_max_points is not None:
            n = self.fit_max_points
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 10:
                raise ValueError(f"fit_max_points must be an integer >= 10 or None, got {n!r}")
            object.__setattr__(self, "fit_max_points", int(n))
