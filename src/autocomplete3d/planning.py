"""The assistant's planning: from a helix fit of the partial motion to a checked completion.

Pure functions (no state, no clock): which round shape a round orbit is
(:func:`round_choice`), the motion to fit (:func:`moving_part`, :func:`subsample_by_arc`), the
fit's options from a known scene (:func:`fit_options`), the fitted helix continued to where
the vehicle is (:func:`advanced_helix`), the obstacle presumed inside an unknown orbit
(:func:`estimate_clear_of_flown`), the completion's speeds (:func:`completion_speeds`) and the
whole plan (:func:`plan_completion`): completed, safety-checked and timed, or refused with a
:class:`RefusalCode` and a sentence saying why. :class:`~autocomplete3d.assistant.Assistant`
decides when to plan and what to do with the plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol, TypedDict, runtime_checkable

import numpy as np

from autocomplete3d.assistant_config import AssistantConfig
from autocomplete3d.autopilot import Trajectory
from autocomplete3d.geometry.arc import cumulative_arc_length
from autocomplete3d.geometry.fit import FitResult, ReliabilityConfig
from autocomplete3d.geometry.helices import HelixParams
from autocomplete3d.safety import SafetyChecker, SafetyReport, estimated_obstacle
from autocomplete3d.types import Shape

if TYPE_CHECKING:  # types only: the scene's obstacles
    from autocomplete3d.geometry.primitives import Pose, Primitive

__all__ = [
    "RefusalCode",
    "SceneLike",
    "VehicleLimits",
    "FitOptions",
    "Fitted",
    "Plan",
    "ROUND_SHAPES",
    "WANDER_SKIP_FACTOR",
    "round_probability",
    "tapered",
    "wandering",
    "round_choice",
    "arc_about",
    "moving_part",
    "subsample_by_arc",
    "fit_options",
    "advanced_helix",
    "completion_speeds",
    "estimate_clear_of_flown",
    "plan_completion",
]

#: Largest shrink (m) of an estimated obstacle to clear the path the pilot flew.
MAX_DEMONSTRATED_SHRINK_M = 0.5

#: Speed (m/s) above which a sample of the partial motion counts as moving (the stationary
#: lead-in before it is not part of the motion).
MOVING_SPEED_MPS = 0.2

#: The round orbits, which a partial motion often cannot tell apart: the cone's model nests
#: the cylinder's (radius slope 0).
ROUND_SHAPES: tuple[Shape, ...] = (Shape.CYLINDER, Shape.CONE)

#: A round-orbit fit whose rms residual exceeds this many times the reliability limit (over
#: the size) is not followed by the other model's: the cone nests the cylinder, and over the
#: partial turns of round offers its taper changes the residual by centimetres
#: (``benchmarks/cone_arc_ambiguity.py``), not by a factor of two.
WANDER_SKIP_FACTOR = 2.0


class RefusalCode(StrEnum):
    """Why a plan has no completion to offer or fly (the plan's ``reason`` says it in words).
    """

    #: The partial motion cannot be fitted (too short, degenerate).
    NOT_FITTED = "not_fitted"
    #: The fit is not reliable (and ``AssistantConfig.offer_unreliable`` is off).
    UNRELIABLE = "unreliable"
    #: The pilot has flown the whole motion by hand: nothing is left to complete.
    ALREADY_FLOWN = "already_flown"
    #: Less than ``AssistantConfig.min_completion_rev`` is left: not worth a hand-over.
    TOO_LITTLE_LEFT = "too_little_left"
    #: The fitted helix cannot be turned into a completion from where the vehicle is.
    NOT_COMPLETABLE = "not_completable"
    #: The completion fails the safety check (its report says how).
    UNSAFE = "unsafe"


@runtime_checkable
class SceneLike(Protocol):
    """What the assistant reads from a scene of known obstacles
    (:class:`~autocomplete3d.sim.world.Scene` is one): its primitives and its ground."""

    @property
    def primitives(self) -> Sequence[Primitive]: ...

    @property
    def ground_z(self) -> float: ...


class VehicleLimits(Protocol):
    """What planning reads from the vehicle's parameters (m/s, m)."""

    @property
    def max_horizontal_speed_mps(self) -> float: ...

    @property
    def max_vertical_speed_mps(self) -> float: ...

    @property
    def radius_m(self) -> float: ...


class FitOptions(TypedDict, total=False):
    """Keyword options the assistant passes to :func:`~autocomplete3d.geometry.fit.fit_helix`."""

    config: ReliabilityConfig
    up: np.ndarray
    tilt_prior_rad: float
    axis_point: np.ndarray
    axis_point_sigma_m: float
    cone_slope_prior: float


@dataclass(frozen=True, eq=False, kw_only=True)
class Fitted:
    """A helix fit of the partial motion of motion ``gen`` whose last sample was at ``t`` s;
    ``fit`` is ``None`` (and ``error`` says why) when the motion could not be fitted.

    ``covered_rad`` is the angle the whole partial motion travels round the fit's axis;
    ``round_of`` the round shapes weighed for a round-orbit fit (``()`` otherwise).
    """

    shape: Shape
    gen: int
    t: float
    fit: FitResult | None
    error: str
    display_angle_deg: int
    display_axis: np.ndarray
    covered_rad: float = 0.0
    round_of: tuple[Shape, ...] = ()


@dataclass(frozen=True, eq=False, kw_only=True)
class Plan:
    """A checked completion: what a suggestion shows and the autopilot would fly.

    ``trajectory`` is ``None`` when the plan is refused: ``code`` says why and ``reason`` in
    a sentence (for an offered plan ``code`` is ``None`` and ``reason`` describes it).
    ``to_go_rev`` is what the motion still has to go, revolutions (``None`` without a fit).
    ``estimate`` is the obstacle presumed inside the orbit when the scene does not know it.
    """

    shape: Shape
    trajectory: Trajectory | None
    report: SafetyReport | None
    reliable: bool
    reason: str
    estimate: Primitive | None
    display_angle_deg: int
    display_axis: np.ndarray
    code: RefusalCode | None = None
    to_go_rev: float | None = None
    fitted: Fitted | None = None

    @property
    def ok(self) -> bool:
        """Whether there is a completion to offer or fly."""
        return self.trajectory is not None

    @property
    def done(self) -> bool:
        """Whether the pilot has flown the whole motion by hand."""
        return self.code is RefusalCode.ALREADY_FLOWN


# ---------------------------------------------------------------------------- round orbits
def round_probability(probabilities: dict[str, float] | None) -> float:
    """Probability (0 if none) that the motion is a round orbit, a cylinder or a cone."""
    if not probabilities:
        return 0.0
    return float(sum(probabilities.get(s.value, 0.0) for s in ROUND_SHAPES))


def tapered(fit: FitResult) -> bool:
    """Whether a cone fit kept its taper: the fit holds it at exactly 0 unless it stands out
    of the pilot's wander (its evidence test), which is then a cylinder."""
    par = fit.params
    return par.shape is Shape.CONE and (par.radius_slope != 0.0 or par.taper_per_rad != 0.0)


def wandering(fit: FitResult | None, config: ReliabilityConfig | None = None) -> bool:
    """Whether a fit's residual is far above what a reliable fit allows (by ``config``, the
    thresholds the fit was judged by; the default ones if ``None``)."""
    if fit is None:
        return False
    size = max(float(fit.params.size_m), 1e-9)
    return fit.rmse / size > WANDER_SKIP_FACTOR * (config or ReliabilityConfig()).max_rmse_ratio


def round_choice(fits: dict[Shape, FitResult | None]) -> tuple[Shape, FitResult | None]:
    """The label and fit of a round orbit, from its cylinder and cone fits (``None``: failed).

    The cone model nests the cylinder, so the cone's own evidence test for a taper is the
    penalty for its extra parameter: a cone fit that kept a taper says cone, one that held it
    at 0 says cylinder. The label's own fit is used; a cylinder whose fit is unreliable may
    use the reliable cone fit without taper (the same curve with its climb kept). With only
    one shape fitted (the other refused by the pilot, or failing), that one.
    """
    cyl, cone = fits.get(Shape.CYLINDER), fits.get(Shape.CONE)
    if cone is None:
        return Shape.CYLINDER, cyl
    if cyl is None and Shape.CYLINDER not in fits:
        return Shape.CONE, cone
    if tapered(cone):
        return Shape.CONE, cone
    if (cyl is None or not cyl.reliable) and cone.reliable:
        return Shape.CYLINDER, cone
    return Shape.CYLINDER, cyl


# ---------------------------------------------------------------------------- the motion
def arc_about(params: HelixParams, positions: np.ndarray) -> float:
    """Angle (rad) the positions (n, 3) travel round the helix axis, first to last."""
    q = (positions - np.asarray(params.translation)) @ np.asarray(params.rotation)
    return float(abs(np.unwrap(np.arctan2(q[:, 1], q[:, 0]))[[0, -1]] @ [-1, 1]))


def moving_part(t: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A partial motion (``t`` (n,) s, ``positions`` (n, 3) m) from its first sample faster
    than :data:`MOVING_SPEED_MPS` on: a stationary lead-in is no part of the orbit."""
    if len(positions) < 3:
        return t, positions
    sp = np.linalg.norm(np.gradient(positions, t, axis=0), axis=1)
    moving = np.flatnonzero(sp > MOVING_SPEED_MPS)
    start = int(moving[0]) if moving.size else 0
    return t[start:], positions[start:]


def subsample_by_arc(t: np.ndarray, positions: np.ndarray, max_points: int | None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` samples of a motion (``t`` (n,) s, ``positions`` (n, 3) m),
    evenly spaced in arc length, first and last kept (all of them if ``None`` or n is small).

    Unlike :func:`~autocomplete3d.geometry.fit.subsample_by_arc_length`, a path that does not
    move at all is subsampled evenly in time (not cut to one sample), and a path that ends at
    a standstill keeps the first sample of it as well as the last.
    """
    n = len(t)
    if max_points is None or n <= max_points:
        return t, positions
    cum = cumulative_arc_length(positions)
    if cum[-1] <= 0.0:
        idx = np.linspace(0, n - 1, max_points).round().astype(int)
    else:
        idx = np.searchsorted(cum, np.linspace(0.0, cum[-1], max_points), side="left")
        idx = np.clip(idx, 0, n - 1)
    idx = np.unique(np.concatenate([[0], idx, [n - 1]]))
    return t[idx], positions[idx]


def fit_options(reliability: ReliabilityConfig, target_pose: Pose | None,
                axis_prior_rad: float | None, centre_prior_m: float | None) -> FitOptions:
    """Fit options: the reliability thresholds and, with the circled obstacle known (its
    ``target_pose``, base centre on its axis), its axis as the tilt prior's centre with
    sigma ``axis_prior_rad`` and its axis line as the centre prior's with sigma
    ``centre_prior_m`` (``None``: that prior is not used)."""
    kw: FitOptions = {"config": reliability}
    if target_pose is not None and axis_prior_rad is not None:
        kw.update(up=np.asarray(target_pose.rotation, dtype=float)[:, 2],
                  tilt_prior_rad=axis_prior_rad)
        if centre_prior_m is not None:  # the local base centre, on the object's axis
            kw.update(axis_point=np.asarray(target_pose.position, dtype=float),
                      axis_point_sigma_m=centre_prior_m)
    return kw


# ---------------------------------------------------------------------------- the completion
def advanced_helix(params: HelixParams, ds: float) -> HelixParams:
    """The same helix re-parametrised to start ``ds`` rad further along it:
    ``advanced_helix(p, ds).points(s) == p.points(s + ds)`` (and ``s = 0`` at the time it
    reaches that point at its fitted rate)."""
    ds = float(ds)
    if ds == 0.0:
        return params
    rot = np.asarray(params.rotation, dtype=float)
    kw: dict[str, float | np.ndarray] = {
        "phase0_rad": params.phase0_rad + params.direction * ds,
        "translation": np.asarray(params.translation) + rot[:, 2] * params.pitch_m_per_rad * ds,
    }
    if params.angular_rate_radps > 0.0:
        kw["t_ref_s"] = params.t_ref_s + ds / params.angular_rate_radps
    if params.shape is Shape.CONE:
        if params.cone_model == "exponential":
            kw["radius_m"] = params.radius_m * math.exp(-params.taper_per_rad * ds)
        else:
            grown = params.radius_slope * params.pitch_m_per_rad * ds
            kw["radius_m"] = max(params.radius_m + grown, 1e-3)
    return replace(params, **kw)


def completion_speeds(positions: np.ndarray, pilot_speed_mps: float, vehicle_speed_mps: float,
                      config: AssistantConfig, vehicle: VehicleLimits
                      ) -> tuple[np.ndarray, str]:
    """(m,) speeds (m/s) along a completion ``positions`` (m, 3) and a phrase saying how they
    were chosen (see :attr:`AssistantConfig.speed_mode
    <autocomplete3d.assistant_config.AssistantConfig>`); ``vehicle_speed_mps`` is the vehicle's
    speed at the hand-over."""
    cfg = config
    v_max = min(vehicle.max_horizontal_speed_mps, cfg.autopilot.max_speed_mps)
    if cfg.completion_speed_mps is not None or cfg.speed_mode == "pilot":
        v = cfg.completion_speed_mps or pilot_speed_mps
        v = min(max(v, cfg.min_speed_mps), v_max)
        return np.full(len(positions), v), f"at {v:.2f} m/s"
    from autocomplete3d.autopilot import cruise_speeds

    cruise = min(max(cfg.cruise_speed_mps, pilot_speed_mps), v_max)
    v = cruise_speeds(positions, cruise, cfg.max_lateral_accel_mps2, cfg.max_accel_mps2,
                      vehicle_speed_mps,
                      max_vertical_speed_mps=0.9 * min(vehicle.max_vertical_speed_mps,
                                                       cfg.autopilot.max_speed_mps),
                      min_speed_mps=cfg.min_speed_mps)
    return v, f"cruising at up to {float(v.max()):.2f} m/s"


def estimate_clear_of_flown(params: HelixParams, s_range: tuple[float, float],
                            flown: np.ndarray, standoff_m: float, min_clearance_m: float,
                            vehicle_radius_m: float) -> Primitive | None:
    """The obstacle presumed inside the helix (the scene does not know it), kept clear of
    the path ``flown`` (k, 3) m: a pilot who flew somewhere showed there is no obstacle
    there, so the estimate (:func:`~autocomplete3d.safety.estimated_obstacle`, ``standoff_m``
    inside the helix) shrinks until every flown point has ``min_clearance_m``, by at most
    :data:`MAX_DEMONSTRATED_SHRINK_M` (a pilot's wobble; a fit the pilot strays much further
    inside of is suspect and should not be trusted on that account)."""
    est = estimated_obstacle(params, s_range, standoff_m)
    if est is None or len(flown) == 0:
        return est
    gap = float(np.min(np.asarray(est.signed_distance(flown)).reshape(-1))) - vehicle_radius_m
    need = min_clearance_m + 0.05 - gap
    if need <= 0.0:
        return est
    return estimated_obstacle(params, s_range, standoff_m + min(need, MAX_DEMONSTRATED_SHRINK_M))


def plan_completion(fitted: Fitted, t: float, position: np.ndarray, velocity: np.ndarray,
                    partial: tuple[np.ndarray, np.ndarray], *, config: AssistantConfig,
                    vehicle: VehicleLimits, safety: SafetyChecker, offer: bool = False) -> Plan:
    """Complete and check a fit from where the vehicle is now (cheap: no fitting).

    Parameters
    ----------
    fitted : the fit of the partial motion up to ``fitted.t``.
    t : now, s; ``position`` (3,) m and ``velocity`` (3,) m/s the vehicle's.
    partial : ``(t (n,), positions (n, 3))`` of the partial motion flown so far.
    config : the assistant's settings; ``vehicle`` its limits; ``safety`` the checker.
    offer : planning a new offer (a motion nearly flown by hand is not offered).
    """
    from autocomplete3d.complete import completion_from_fit, current_speed

    cfg = config
    shape, angle, axis = fitted.shape, fitted.display_angle_deg, fitted.display_axis

    def refuse(code: RefusalCode, reason: str, reliable: bool = False,
               to_go_rev: float | None = None, report: SafetyReport | None = None,
               estimate: Primitive | None = None) -> Plan:
        return Plan(shape=shape, trajectory=None, report=report, reliable=reliable,
                    reason=reason, estimate=estimate, display_angle_deg=angle,
                    display_axis=axis, code=code, to_go_rev=to_go_rev, fitted=fitted)

    fit = fitted.fit
    if fit is None:
        return refuse(RefusalCode.NOT_FITTED, f"the motion cannot be fitted yet: {fitted.error}")
    if not fit.reliable and not cfg.offer_unreliable:
        return refuse(RefusalCode.UNRELIABLE,
                      f"the {shape.value} fit is not reliable yet: {fit.reason}", False)
    tt, pp = partial
    pos = np.asarray(position, dtype=float)
    # A fit of samples up to fitted.t: continue it from the vehicle's place on it now.
    ds = 0.0
    if t > fitted.t:
        par = fit.params
        guess = par.angular_rate_radps * (t - fitted.t)
        s = np.linspace(-0.25, 2.0 * guess + 0.5, 256)
        ds = max(float(s[int(np.argmin(np.linalg.norm(par.points(s) - pos, axis=1)))]), 0.0)
    params = advanced_helix(fit.params, ds)
    covered = (max(fitted.covered_rad, fit.arc_rad) + ds) / (2.0 * math.pi)
    to_go = cfg.revolutions - covered
    if covered >= cfg.revolutions:
        return refuse(RefusalCode.ALREADY_FLOWN, "the pilot has flown the whole motion",
                      fit.reliable, to_go)
    if offer and to_go < cfg.min_completion_rev:
        # Nearly flown by hand: a hand-over now would cost the pilot a glance and the
        # completion's minimum, more than the few metres left.
        return refuse(RefusalCode.TOO_LITTLE_LEFT,
                      f"only {to_go:.2f} rev to go, less than "
                      f"{cfg.min_completion_rev:.2f}: not worth handing over", fit.reliable, to_go)
    revs = max(cfg.revolutions - covered, cfg.min_completion_rev)
    pilot_speed = current_speed(tt, pp) if len(tt) >= 3 else 0.0
    fit_now = fit if ds == 0.0 else replace(fit, params=params)
    try:
        comp = completion_from_fit(fit_now, pos, max(pilot_speed, cfg.min_speed_mps), t,
                                   revolutions=revs, spacing_m=cfg.spacing_m)
    except ValueError as exc:
        return refuse(RefusalCode.NOT_COMPLETABLE,
                      f"the {shape.value} fit cannot be completed: {exc}", fit.reliable, to_go)
    s0 = float(params.s_at(np.array([tt[0]]))[0]) if len(tt) else 0.0
    target = safety.target_index(pp) if len(pp) else None
    estimate = None
    if target is None:
        flown = np.vstack([subsample_by_arc(tt, pp, 200)[1], pos[None, :]])
        estimate = estimate_clear_of_flown(params, (min(s0, 0.0), 2 * math.pi * revs), flown,
                                           cfg.safety.assumed_standoff_m,
                                           cfg.safety.min_clearance_m, vehicle.radius_m)
    report = None
    if target is not None and cfg.keep_standoff_fraction > 0 and fit.reliable and len(pp) >= 2:
        # The standoff the pilot demonstrated round the known obstacle, kept in part.
        keep = cfg.keep_standoff_fraction * float(np.median(safety.clearance(pp)))
        if keep > cfg.safety.min_clearance_m:
            report = safety.check(comp.positions, target=target, min_gap_m=keep)
            if not report.ok:
                report = None  # too far to push: the plain minimum decides
    if report is None:
        report = safety.check(comp.positions, estimate=estimate, target=target)
    fit_note = "reliable fit" if fit.reliable else f"unreliable fit ({fit.reason})"
    if not report.ok:
        return refuse(RefusalCode.UNSAFE, report.reason, fit.reliable, to_go, report, estimate)
    speeds, how = completion_speeds(comp.positions, pilot_speed,
                                    float(np.linalg.norm(velocity)), cfg, vehicle)
    traj = Trajectory.from_speeds(comp.positions, speeds, t0=t,
                                  axis_point=params.translation, axis=params.axis)
    if report.adjusted:  # the same profile, slower where the pushed path bends more
        traj = traj.retimed(report.positions, max_lateral_accel_mps2=cfg.max_lateral_accel_mps2)
    reason = (f"{shape.value}, {fit_note}, {revs:.2f} rev to go {how}; {report.reason}")
    return Plan(shape=shape, trajectory=traj, report=report, reliable=fit.reliable,
                reason=reason, estimate=estimate, display_angle_deg=angle, display_axis=axis,
                to_go_rev=to_go, fitted=fitted)
