"""Assistant: bad samples dropped, input loss -> hover -> blended resume, settings checked,
and a completion that would clip an obstacle is not flown as is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.assistant import (
    Assistant,
    AssistantConfig,
    AssistantState,
    EventKind,
    RefusalCode,
)
from autocomplete3d.demo import demo_task
from autocomplete3d.fitworker import fit_round, fit_shape
from autocomplete3d.geometry.fit import ReliabilityConfig
from autocomplete3d.planning import wandering
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command, Quadrotor, VehicleState
from autocomplete3d.sim.world import Cylinder, Pose, Scene
from autocomplete3d.types import Shape


@pytest.fixture(scope="module")
def make_recogniser():
    """Recognisers with the shipped classifier (always in the package: no skip)."""
    from autocomplete3d.recognise import Recogniser, default_classifier

    clf = default_classifier()
    return lambda: Recogniser(clf)


def test_bad_samples_are_dropped_and_counted(make_recogniser):
    a = Assistant(TUM_SIMULATOR, recogniser=make_recogniser())
    quad = Quadrotor(TUM_SIMULATOR)
    s = quad.initial_state([0.0, 0.0, 2.0])
    out = a.step(0.0, Command(vx=1.0), s)
    assert out.state is AssistantState.MANUAL and out.command == Command(vx=1.0)
    for t, state in ((float("nan"), s), (0.0, s), (-1.0, s), (0.1, None), ("x", s)):
        out = a.step(t, Command(), state)  # never raises
        assert out.state is AssistantState.MANUAL
    assert a.dropped == 5
    assert a.step(0.05, Command(vy=0.5), s).command == Command(vy=0.5)


def test_input_loss_hovers_and_resumes_with_a_blend(make_recogniser):
    cfg = AssistantConfig(input_timeout_s=0.5, takeover_blend_s=0.6)
    a = Assistant(TUM_SIMULATOR, config=cfg, recogniser=make_recogniser())
    quad = Quadrotor(TUM_SIMULATOR, seed=0)
    s = quad.initial_state([0.0, 0.0, 2.0])
    dt, fly_cmd = 0.05, Command(vx=1.0, vz=0.2)
    outs = []
    for k in range(200):
        t = k * dt
        pilot = None if 40 <= k < 100 else fly_cmd  # the link drops for 3 s at t = 2 s
        out = a.step(t, pilot, s)
        outs.append((t, out, s))
        s = quad.step(s, out.command, dt)
    states = [o.state for _, o, _ in outs]
    lost = next(e for e in a.events if e.kind == EventKind.INPUT_LOST)
    back = next(e for e in a.events if e.kind == EventKind.INPUT_RESTORED)
    # Until the timeout the last command is held; then hover.
    assert lost.t == pytest.approx(2.5, abs=1e-9)  # first tick > 0.5 s after the last (1.95 s)
    assert all(o.command == fly_cmd for t, o, _ in outs if 2.0 <= t < lost.t)
    assert all(o.command == Command.hover() for t, o, _ in outs if lost.t <= t < back.t)
    assert states[int(round(lost.t / dt))] is AssistantState.HOVER
    assert back.t == pytest.approx(5.0) and back.state_to is AssistantState.MANUAL
    speed = [np.linalg.norm(st.velocity) for t, _, st in outs if t == pytest.approx(back.t)]
    assert speed[0] < 0.05  # it had stopped
    # Resume: the command fades in from hover over the blend window, monotone, no jump.
    vx = np.array([o.command.vx for t, o, _ in outs if back.t <= t <= back.t + 0.8])
    assert vx[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(vx) >= -1e-9) and np.diff(vx).max() < 0.2
    assert vx[-1] == pytest.approx(1.0)
    assert states[-1] is AssistantState.MANUAL and a.dropped == 0
    assert [e.kind for e in a.events] == [EventKind.INPUT_LOST, EventKind.INPUT_RESTORED]


def test_settings_are_checked():
    with pytest.raises(ValueError, match="takeover_threshold"):
        AssistantConfig(takeover_threshold=1.5)
    with pytest.raises(ValueError, match="input_timeout_s"):
        AssistantConfig(input_timeout_s=0.0)
    with pytest.raises(ValueError, match="completion_speed_mps"):
        AssistantConfig(completion_speed_mps=-1.0)
    with pytest.raises(ValueError, match="vehicle_params"):
        Assistant("tum", recogniser=object())
    with pytest.raises(ValueError, match="scene must have primitives"):
        Assistant(TUM_SIMULATOR, scene=object())


def test_a_completion_that_would_clip_an_obstacle_is_not_flown_as_is(make_recogniser):
    """Replay a manual box orbit; the assistant's scene has a pole standing on the rest of
    the orbit. Every suggestion it offers keeps clear of the pole (pushed out), or it is
    refused as unsafe; without the pole nothing is refused as unsafe."""
    task = demo_task(1, "box")
    flight = fly(task, PilotParams.preset(Skill.INTERMEDIATE), seed=1)
    on_path = task.intended_point(0.85 * 2 * math.pi)
    pole = Cylinder(0.3, 12.0, Pose([on_path[0], on_path[1], 0.0], np.eye(3)))
    cfg = AssistantConfig()
    reports = []

    def on_offer(ass):
        if ass.state is AssistantState.SUGGESTING:
            reports.append(ass._plan.report)

    def unsafe(ass):
        return [e for e in ass.events
                if e.kind == EventKind.NOT_OFFERED and e.code is RefusalCode.UNSAFE]

    a = Assistant(TUM_SIMULATOR, scene=Scene((task.primitive, pole)), config=cfg,
                  recogniser=make_recogniser())
    outs = _replay(a, flight, on_offer)
    previews = [o.suggestion.preview for o in outs if o.suggestion is not None]
    for p in previews:
        gap = float(np.min(pole.signed_distance(p))) - TUM_SIMULATOR.radius_m
        assert gap >= cfg.safety.min_clearance_m - 1e-3
    assert unsafe(a) or any(r.adjusted for r in reports), [e.reason for e in a.events]
    free = Assistant(TUM_SIMULATOR, scene=Scene((task.primitive,)), config=cfg,
                     recogniser=make_recogniser())
    _replay(free, flight)
    assert not unsafe(free), [e.reason for e in free.events]


# ---------------------------------------------------------------------------- helpers
def _replay(assistant, flight, between=None):
    """Feed a recorded manual flight to ``assistant``; returns the outputs."""
    outs = []
    for i in range(len(flight)):
        st = VehicleState(t=float(flight.t[i]), position=flight.position[i],
                          velocity=flight.velocity[i], yaw=float(flight.yaw[i]))
        outs.append(assistant.step(float(flight.t[i]),
                                   Command(*map(float, flight.command_body[i])), st))
        if between is not None:
            between(assistant)
    return outs


def _first_plan(assistant, flight):
    """The trajectory of the first suggestion the assistant offers on ``flight``."""
    assistant.reset()
    for i in range(len(flight)):
        st = VehicleState(t=float(flight.t[i]), position=flight.position[i],
                          velocity=flight.velocity[i], yaw=float(flight.yaw[i]))
        assistant.step(float(flight.t[i]), Command(*map(float, flight.command_body[i])), st)
        if assistant.state is AssistantState.SUGGESTING:
            return assistant._plan.trajectory
    raise AssertionError([e.reason for e in assistant.events])


@pytest.fixture(scope="module")
def box_flight():
    return fly(demo_task(1, "box"), PilotParams.preset(Skill.INTERMEDIATE), seed=1)


def test_subsample_by_arc_keeps_the_ends_and_spaces_evenly():
    from autocomplete3d.assistant import subsample_by_arc

    t = np.linspace(0.0, 10.0, 1001)
    # Speed varies 1..3 m/s: even in time is uneven in arc length.
    s = t + 0.1 * t**2
    p = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    ts, ps = subsample_by_arc(t, p, 50)
    assert len(ts) <= 52 and ts[0] == t[0] and ts[-1] == t[-1]
    gaps = np.diff(ps[:, 0])
    assert gaps.max() < 1.2 * gaps[1:-1].mean()  # even in arc length, not in time
    assert np.all(np.diff(ts) > 0)
    t2, p2 = subsample_by_arc(t[:30], p[:30], 50)  # short motions are kept whole
    assert len(t2) == 30
    assert subsample_by_arc(t, p, None)[0] is t


@pytest.mark.parametrize("kind", ["cylinder", "cone", "cone_exp", "box"])
def test_advanced_helix_is_the_same_curve_further_on(kind):
    from autocomplete3d.assistant import advanced_helix
    from autocomplete3d.geometry.frames import rotation_from_rotvec
    from autocomplete3d.geometry.helices import HelixParams

    rot = rotation_from_rotvec(np.array([0.2, -0.1, 0.7]))
    common = dict(rotation=rot, translation=np.array([1.0, -2.0, 3.0]), pitch_m_per_rad=0.3,
                  phase0_rad=0.4, direction=-1, angular_rate_radps=0.25, t_ref_s=7.0)
    params = {
        "cylinder": HelixParams(Shape.CYLINDER, radius_m=4.0, **common),
        "cone": HelixParams(Shape.CONE, radius_m=4.0, radius_slope=-0.3, **common),
        "cone_exp": HelixParams(Shape.CONE, radius_m=4.0, cone_model="exponential",
                                taper_per_rad=0.05, **common),
        "box": HelixParams(Shape.BOX, half_sizes_m=(3.0, 4.0), corner_radius_m=1.0, **common),
    }[kind]
    s = np.linspace(0.0, 5.0, 200)
    for ds in (0.0, 0.3, 2.5):
        adv = advanced_helix(params, ds)
        np.testing.assert_allclose(adv.points(s), params.points(s + ds), atol=1e-9)
        # s = 0 is reached ds / rate later, and the rate is unchanged.
        assert adv.t_ref_s == pytest.approx(params.t_ref_s + ds / params.angular_rate_radps)
        np.testing.assert_allclose(adv.positions_at(np.array([9.0])),
                                   params.positions_at(np.array([9.0])), atol=1e-9)


def test_synchronous_mode_is_identical_run_to_run(make_recogniser, box_flight):
    """The default (synchronous) mode: two replays give the same commands and events."""
    runs = []
    for _ in range(2):
        a = Assistant(TUM_SIMULATOR, scene=Scene((box_flight.task.primitive,)),
                      recogniser=make_recogniser())
        outs = _replay(a, box_flight)
        runs.append(([o.command for o in outs], [(e.t, e.kind, e.reason) for e in a.events],
                     [o.suggestion.preview for o in outs if o.suggestion is not None]))
    assert runs[0][0] == runs[1][0]
    assert runs[0][1] == runs[1][1] and any(k == EventKind.SUGGESTED for _, k, _ in runs[0][1])
    assert len(runs[0][2]) == len(runs[1][2]) > 0
    for p, q in zip(runs[0][2], runs[1][2], strict=True):
        np.testing.assert_array_equal(p, q)


def test_asynchronous_mode_never_fits_in_the_step(make_recogniser, box_flight, monkeypatch):
    """``synchronous=False``: every fit runs on the worker thread and its result is used by
    a later step (here each fit is let finish before the next tick, as a slow tick would)."""
    import threading

    import autocomplete3d.geometry.fit as fitmod

    threads = []
    real = fitmod.fit_helix

    def spy(*args, **kwargs):
        threads.append(threading.current_thread() is threading.main_thread())
        return real(*args, **kwargs)

    monkeypatch.setattr(fitmod, "fit_helix", spy)
    cfg = AssistantConfig(synchronous=False)
    a = Assistant(TUM_SIMULATOR, scene=Scene((box_flight.task.primitive,)), config=cfg,
                  recogniser=make_recogniser())
    submitted = []

    def settle(ass):
        if ass._fit_worker.busy:
            submitted.append(ass._t_last)
            ass._fit_worker.wait()

    try:
        _replay(a, box_flight, settle)
    finally:
        a.close()
    assert threads and not any(threads)  # fitted, never on the step's thread
    sugg = next(e for e in a.events if e.kind == EventKind.SUGGESTED)
    assert sugg.t > min(submitted)  # picked up by a step after the one that started it
    assert a.dropped == 0


def test_cruise_completion_is_faster_than_the_pilot_within_limits(make_recogniser, box_flight):
    """Default speed mode: the preview is timed at the cruise speed (faster than this pilot's
    0.9 m/s), slower where it curves (v^2 kappa <= a_lat) and within the vehicle's limits;
    ``speed_mode="pilot"`` flies at the pilot's speed."""
    from autocomplete3d.autopilot import path_curvature

    trajs = {}
    for mode in ("cruise", "pilot"):
        cfg = AssistantConfig(speed_mode=mode)
        a = Assistant(TUM_SIMULATOR, scene=Scene((box_flight.task.primitive,)), config=cfg,
                      recogniser=make_recogniser())
        trajs[mode] = _first_plan(a, box_flight)
    cruise, pilot = trajs["cruise"], trajs["pilot"]
    v_c = np.linalg.norm(cruise.velocities, axis=1)
    v_p = np.linalg.norm(pilot.velocities, axis=1)
    cfg = AssistantConfig()
    assert np.ptp(v_p) < 1e-9 and 0.5 < v_p[0] < 1.3  # constant, the pilot's speed
    assert v_c.max() == pytest.approx(cfg.cruise_speed_mps, rel=1e-6)
    assert v_c.max() <= TUM_SIMULATOR.max_horizontal_speed_mps
    kappa = path_curvature(cruise.positions)
    assert np.all(v_c**2 * kappa <= cfg.max_lateral_accel_mps2 * 1.001 + 1e-9)
    assert np.all(np.abs(cruise.velocities[:, 2]) <= TUM_SIMULATOR.max_vertical_speed_mps)
    assert cruise.duration_s < 0.85 * pilot.duration_s


def test_completion_keeps_the_pilots_standoff_round_a_known_box(make_recogniser, box_flight):
    """With the box in the scene, the side the pilot has not flown is kept at 0.7 of the
    pilot's median clearance (not just the 0.5 m minimum); with the option off it comes
    closer. (Fitted about the box's axis but with its centre free: held near the box's axis
    line, as by default, the fit itself keeps the unflown side away.)"""
    box = box_flight.task.primitive
    gap = TUM_SIMULATOR.radius_m
    flown = float(np.median(box.signed_distance(box_flight.position))) - gap
    gaps = {}
    for keep, centre in ((0.7, None), (0.0, None), (0.0, 0.1)):
        a = Assistant(TUM_SIMULATOR, scene=Scene((box,)),
                      config=AssistantConfig(keep_standoff_fraction=keep,
                                             scene_centre_prior_m=centre),
                      recogniser=make_recogniser())
        traj = _first_plan(a, box_flight)
        gaps[keep, centre] = float(np.min(box.signed_distance(traj.positions))) - gap
    assert gaps[0.7, None] >= 0.7 * flown - 0.05
    assert gaps[0.0, None] < gaps[0.7, None] - 0.3
    assert gaps[0.0, None] >= AssistantConfig().safety.min_clearance_m - 1e-3
    assert gaps[0.0, 0.1] >= 0.7 * flown - 0.05  # measured: 1.77 m, the pilot flew 1.65 m
    with pytest.raises(ValueError, match="keep_standoff_fraction"):
        AssistantConfig(keep_standoff_fraction=1.5)


def test_unknown_box_is_estimated_with_its_rounded_corners(make_recogniser, box_flight):
    """No scene (obstacle unknown): the box is estimated from the fit. The estimate keeps
    the fitted path's rounded corners in mind (a sharp box 1 m inside the sides came within
    0.6 m of them, and the completion was refused because the pilot, cutting the corner, was
    inside it). Now the box completion is offered, and it keeps clear of the true box."""
    a = Assistant(TUM_SIMULATOR, scene=None, recogniser=make_recogniser())
    outs = _replay(a, box_flight)
    refusals = [e for e in a.events if e.kind == EventKind.NOT_OFFERED]
    assert not any(e.code is RefusalCode.UNSAFE for e in refusals), refusals  # the estimate
    previews = [o.suggestion.preview for o in outs if o.suggestion is not None]
    assert previews, refusals
    box = box_flight.task.primitive
    for p in previews:
        assert float(np.min(box.signed_distance(p))) - TUM_SIMULATOR.radius_m > 0.5
    clear = [o.clearance_m for o in outs if o.suggestion is not None]
    assert all(c is not None and c > 0.0 for c in clear)  # measured to the estimate


# ---------------------------------------------------------------------------- round orbits
class _FixedProbabilities:
    """A classifier whose every answer is ``probs`` (cylinder, cone, box): a recogniser with
    it decides on schedule but commits only if one of them reaches its threshold."""

    def __init__(self, probs):
        self.probs = np.asarray(probs, dtype=float)

    def predict_proba(self, motions):
        return np.tile(self.probs, (len(motions), 1))


def _fixed_recogniser(probs):
    from autocomplete3d.recognise import Recogniser

    return Recogniser(_FixedProbabilities(probs))


@pytest.fixture(scope="module")
def cylinder_flight():
    """A level cylinder orbit (a descending one's cone fit may keep a taper: then the round
    offer is a cone, as for demo seeds 0 and 2)."""
    task = demo_task(1, "cylinder")
    assert task.vertical == 0
    return fly(task, PilotParams.preset(Skill.INTERMEDIATE), seed=1)


def _suggested(assistant):
    return [e for e in assistant.events if e.kind == EventKind.SUGGESTED]


def test_an_uncommitted_round_orbit_is_offered_only_with_offer_round(cylinder_flight):
    """p(cylinder) 0.5 + p(cone) 0.45 never commits at 0.9, but says "round": with
    ``offer_round`` the cylinder is offered (the cone fit keeps no taper) under its own
    label, its preview the reliable cylinder completion; without it nothing happens at all."""
    probs = [0.5, 0.45, 0.05]
    scene = Scene((cylinder_flight.task.primitive,))
    on = Assistant(TUM_SIMULATOR, scene=scene, config=AssistantConfig(offer_round=True),
                   recogniser=_fixed_recogniser(probs))
    outs = _replay(on, cylinder_flight)
    assert on.recogniser.label is None  # it never committed: a round-orbit offer
    assert _suggested(on), [e.reason for e in on.events]
    first = next(o.suggestion for o in outs if o.suggestion is not None)
    assert first.shape.value == "cylinder" and first.reliable
    gap = cylinder_flight.task.primitive.signed_distance(first.preview) - TUM_SIMULATOR.radius_m
    assert float(np.min(gap)) >= AssistantConfig().safety.min_clearance_m - 1e-3

    off = Assistant(TUM_SIMULATOR, scene=scene, config=AssistantConfig(offer_round=False),
                    recogniser=_fixed_recogniser(probs))
    outs_off = _replay(off, cylinder_flight)
    assert off.events == [] and all(o.suggestion is None for o in outs_off)


def test_no_round_offer_when_the_motion_may_be_a_box(cylinder_flight):
    """p(cylinder) + p(cone) = 0.55 < 0.9: not sure it is round, nothing is offered."""
    a = Assistant(TUM_SIMULATOR, config=AssistantConfig(offer_round=True),
                  recogniser=_fixed_recogniser([0.45, 0.1, 0.45]))
    _replay(a, cylinder_flight)
    assert a.events == []


def test_offer_round_changes_nothing_once_the_recogniser_commits(box_flight):
    """A recogniser that commits at its first decision: the events, commands and previews
    are the same with and without ``offer_round`` (the round offer only fills its silence)."""
    runs = []
    for flag in (False, True):
        a = Assistant(TUM_SIMULATOR, scene=Scene((box_flight.task.primitive,)),
                      config=AssistantConfig(offer_round=flag),
                      recogniser=_fixed_recogniser([0.02, 0.03, 0.95]))
        outs = _replay(a, box_flight)
        runs.append(([o.command for o in outs], [(e.t, e.kind, e.reason) for e in a.events],
                     [o.suggestion.preview for o in outs if o.suggestion is not None]))
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert any(k == EventKind.SUGGESTED for _, k, _ in runs[0][1])
    for p, q in zip(runs[0][2], runs[1][2], strict=True):
        np.testing.assert_array_equal(p, q)


def test_a_rejected_round_offer_keeps_the_recogniser_and_is_not_repeated(cylinder_flight):
    """Rejecting a round offer tells the assistant "not that shape": the recogniser, which
    had decided nothing, keeps its decisions, and the rejected label is not offered again
    within ``reject_memory_s`` (only the other round shape may be)."""
    a = Assistant(TUM_SIMULATOR, config=AssistantConfig(offer_round=True),
                  recogniser=_fixed_recogniser([0.5, 0.45, 0.05]))
    rejected_at = None
    offered = []  # (t, shape) of each new suggestion
    for i in range(len(cylinder_flight)):
        f = cylinder_flight
        st = VehicleState(t=float(f.t[i]), position=f.position[i], velocity=f.velocity[i],
                          yaw=float(f.yaw[i]))
        reject = a.state is AssistantState.SUGGESTING and rejected_at is None
        if reject:
            refused = a._plan.shape
        n_dec = len(a.recogniser.recognitions)
        out = a.step(float(f.t[i]), Command(*map(float, f.command_body[i])), st, reject=reject)
        if any(e.kind == EventKind.SUGGESTED for e in out.events):
            offered.append((float(f.t[i]), out.suggestion.shape))
        if reject:
            rejected_at = float(f.t[i])
            assert out.state is AssistantState.MANUAL
            assert len(a.recogniser.recognitions) >= n_dec > 0  # not re-armed
    assert rejected_at is not None
    memory = AssistantConfig().reject_memory_s
    assert not any(shape is refused for t, shape in offered if 0.0 < t - rejected_at < memory)
    assert any(e.kind == EventKind.REJECTED for e in a.events)


def test_round_offer_in_asynchronous_mode(cylinder_flight):
    """The round fit also runs on the worker thread and is picked up by a later step."""
    a = Assistant(TUM_SIMULATOR, config=AssistantConfig(offer_round=True, synchronous=False),
                  recogniser=_fixed_recogniser([0.5, 0.45, 0.05]))

    def settle(ass):
        ass._fit_worker.wait()

    try:
        outs = _replay(a, cylinder_flight, settle)
    finally:
        a.close()
    assert a.recogniser.label is None and _suggested(a)  # a round-orbit offer
    assert any(o.suggestion is not None and o.suggestion.shape is Shape.CYLINDER for o in outs)


def test_round_choice_follows_the_cone_fits_taper():
    """The cone nests the cylinder: a cone fit that kept a taper says cone; one that held it
    at 0 says cylinder, flown as the cylinder's fit, or as the untapered cone's when only
    that is reliable; one shape alone is that shape."""
    from types import SimpleNamespace

    from autocomplete3d.assistant import round_choice

    def fit(shape, reliable, slope=0.0):
        return SimpleNamespace(reliable=reliable, params=SimpleNamespace(
            shape=shape, radius_slope=slope, taper_per_rad=0.0))

    cyl, cyl_bad = fit(Shape.CYLINDER, True), fit(Shape.CYLINDER, False)
    tapered, flat = fit(Shape.CONE, False, -0.4), fit(Shape.CONE, True)
    C, K = Shape.CYLINDER, Shape.CONE
    assert round_choice({C: cyl, K: tapered}) == (K, tapered)
    assert round_choice({C: cyl, K: flat}) == (C, cyl)
    assert round_choice({C: cyl_bad, K: flat}) == (C, flat)
    assert round_choice({C: None, K: flat}) == (C, flat)
    assert round_choice({C: cyl, K: None}) == (C, cyl)
    assert round_choice({K: flat}) == (K, flat)
    assert round_choice({C: cyl_bad}) == (C, cyl_bad)


def test_round_fit_skips_the_cone_when_the_path_wanders_far(monkeypatch):
    """A round-orbit fit whose cylinder residual is far above a reliable one's does not
    also fit the cone (over a partial turn its taper cannot halve the residual)."""
    from autocomplete3d import fitworker

    calls: list[Shape] = []
    fit_one = fitworker.fit_shape

    def counting(shape, *args, **kwargs):
        calls.append(shape)
        return fit_one(shape, *args, **kwargs)

    monkeypatch.setattr(fitworker, "fit_shape", counting)
    th = np.linspace(0.0, math.radians(200.0), 200)
    t = th / 0.4
    clean = np.c_[3.0 * np.cos(th), 3.0 * np.sin(th), 2.0 + 0.2 * th]
    rng = np.random.default_rng(0)
    weaving = clean + np.c_[0.9 * np.sin(7 * th), 0.9 * np.cos(5 * th), 0.0 * th]
    weaving += rng.normal(0.0, 0.05, weaving.shape)
    shapes = (Shape.CYLINDER, Shape.CONE)
    done = fit_round(shapes, 0, t, clean)
    assert calls == [Shape.CYLINDER, Shape.CONE] and done.round_of == shapes
    calls.clear()
    done = fit_round(shapes, 0, t, weaving)
    assert calls == [Shape.CYLINDER]
    assert done.shape is Shape.CYLINDER and done.round_of == shapes
    assert done.fit is not None and not done.fit.reliable


def _tilted_cylinder_flight(seed: int, tilt_rad: float = 0.18):
    """A steady pilot's partial orbit (about 200 deg) round a cylinder tilted ``tilt_rad``."""
    from autocomplete3d.sim.orbits import random_task

    rng = np.random.default_rng(seed)
    yaw = rng.uniform(0.0, 2 * math.pi)
    axis = np.array([math.sin(tilt_rad) * math.cos(yaw), math.sin(tilt_rad) * math.sin(yaw),
                     math.cos(tilt_rad)])
    from autocomplete3d.geometry.frames import rotation_from_rotvec

    rot = rotation_from_rotvec(np.cross([0.0, 0.0, 1.0], axis) / math.sin(tilt_rad) * tilt_rad)
    prim = Cylinder(2.0, 8.0, Pose([0.0, 0.0, 0.0], rot))
    task = random_task(rng, prim, revolutions=1.0)
    f = fly(task, PilotParams.preset(Skill.INTERMEDIATE), seed=seed)
    i = int(np.searchsorted(f.orbit_angle, math.radians(200.0)))
    return prim, f.t[: i + 1], f.position[: i + 1]


def test_the_fit_takes_the_circled_objects_axis_from_the_scene():
    """Over 200 deg a tilted axis and a climb look alike; the scene knows the object, so its
    axis centres the tilt prior, and the fitted axis follows the object instead of the
    vertical."""
    from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD

    err = {"scene": [], "free": []}
    for seed in range(4):
        prim, t, x = _tilted_cylinder_flight(seed)
        axis = prim.pose.rotation[:, 2]
        a = Assistant(TUM_SIMULATOR, scene=Scene((prim,)))
        kw = a._fit_kw(x)
        assert np.allclose(kw["up"], axis) and kw["tilt_prior_rad"] == KNOWN_AXIS_PRIOR_RAD
        off = Assistant(TUM_SIMULATOR, scene=Scene((prim,)),
                        config=AssistantConfig(scene_axis_prior_rad=None))
        assert set(off._fit_kw(x)) == {"config"} == set(Assistant(TUM_SIMULATOR)._fit_kw(x))
        for name, opts in (("scene", kw), ("free", {})):
            fit = fit_shape(Shape.CYLINDER, 0, t, x, None, **opts).fit
            cos = min(1.0, abs(fit.params.rotation[:, 2] @ axis))
            err[name].append(math.degrees(math.acos(cos)))
    assert max(err["scene"]) < 2.0  # measured: 0.1-1.2 deg; free 3-10 deg
    assert np.mean(err["scene"]) < 0.5 * np.mean(err["free"])


def test_scene_axis_prior_is_checked():
    with pytest.raises(ValueError):
        AssistantConfig(scene_axis_prior_rad=0.0)
    assert AssistantConfig(scene_axis_prior_rad=None).scene_axis_prior_rad is None


def test_the_assistants_reliability_thresholds_reach_the_fit():
    from autocomplete3d.geometry.fit import ReliabilityConfig

    prim, t, x = _tilted_cylinder_flight(2)
    strict = ReliabilityConfig(max_rmse_ratio=1e-6)
    for cfg, reliable in ((AssistantConfig(), True),
                          (AssistantConfig(reliability=strict), False)):
        a = Assistant(TUM_SIMULATOR, scene=Scene((prim,)), config=cfg)
        assert a._fit_kw(x)["config"] is cfg.reliability
        assert fit_shape(Shape.CYLINDER, 0, t, x, None, **a._fit_kw(x)).fit.reliable is reliable
    with pytest.raises(ValueError):
        AssistantConfig(reliability="strict")


def test_wandering_is_judged_by_the_thresholds_the_fit_was_judged_by():
    """The round-fit skip reads the assistant's reliability thresholds, not the defaults."""
    from types import SimpleNamespace

    default = ReliabilityConfig().max_rmse_ratio
    fit = SimpleNamespace(params=SimpleNamespace(size_m=2.0), rmse=2.0 * 2.5 * default)
    assert wandering(fit) and wandering(fit, ReliabilityConfig())
    relaxed = ReliabilityConfig(max_rmse_ratio=3.0 * default)
    assert not wandering(fit, relaxed)
    assert not wandering(None, relaxed)


def test_the_fit_takes_the_circled_objects_axis_line_from_the_scene_when_asked():
    """An intermittent pilot's weaving half turn leaves the orbit's centre loose (measured:
    0.5-4 m off); with ``scene_centre_prior_m`` the fit's axis line is held near the
    object's, which the scene knows (measured: 0.01-2.1 m, median 0.07)."""
    from autocomplete3d.sim.orbits import random_task

    err = {None: [], 0.1: []}
    for seed in range(6):
        rng = np.random.default_rng(seed)
        prim = Cylinder(0.7, 6.0, Pose([3.0, -2.0, 0.0], np.eye(3)))
        task = random_task(rng, prim, revolutions=1.0, standoff_range_m=(1.8, 2.5))
        f = fly(task, PilotParams.random(rng, Skill.NOVICE, style="intermittent"), seed=seed)
        i = int(np.searchsorted(f.orbit_angle, math.radians(170.0)))
        t, x = f.t[: i + 1], f.position[: i + 1]
        for sigma in err:
            a = Assistant(TUM_SIMULATOR, scene=Scene((prim,)),
                          config=AssistantConfig(scene_centre_prior_m=sigma))
            kw = a._fit_kw(x)
            assert ("axis_point" in kw) == (sigma is not None)
            if sigma is not None:
                assert np.allclose(kw["axis_point"], [3.0, -2.0, 0.0])
                assert kw["axis_point_sigma_m"] == sigma
            fit = fit_shape(Shape.CYLINDER, 0, t, x, None, **kw).fit
            err[sigma].append(float(np.hypot(*(fit.params.translation[:2] - [3.0, -2.0]))))
    assert np.mean(err[0.1]) < 0.4 * np.mean(err[None])
    assert np.median(err[0.1]) < 0.25 < np.median(err[None])
    assert "axis_point" not in Assistant(TUM_SIMULATOR)._fit_kw(x)  # no scene, no centre
    with pytest.raises(ValueError, match="scene_centre_prior_m"):
        AssistantConfig(scene_centre_prior_m=-0.1)


def _takeoff_transit_orbit(rate_hz: float = 30.0, radius_m: float = 4.0, speed_mps: float = 1.0,
                           height_m: float = 3.0, transit_m: float = 8.0):
    """A crafted flight: 0.5 s on the ground, a climb at 0.8 m/s, a straight transit at 45 deg
    to the orbit's tangent, then 1.25 revolutions of a level circle anticlockwise round the
    origin. Returns ``t`` (n,), positions and velocities (n, 3) (exact kinematics) and the
    sample where the orbit begins."""
    dt = 1.0 / rate_hz
    into = np.array([-math.sqrt(0.5), math.sqrt(0.5), 0.0])
    start = np.array([radius_m, 0.0, 0.0]) - transit_m * into
    vel = [np.zeros(3)] * int(round(0.5 * rate_hz))
    vel += [np.array([0.0, 0.0, 0.8])] * int(round(height_m / 0.8 * rate_hz))
    vel += [speed_mps * into] * int(round(transit_m / speed_mps * rate_hz))
    k_orbit = len(vel)
    w = speed_mps / radius_m
    for k in range(int(round(1.25 * 2.0 * math.pi / w * rate_hz))):
        a = w * (k + 0.5) * dt
        vel.append(speed_mps * np.array([-math.sin(a), math.cos(a), 0.0]))
    vel = np.array(vel)
    pos = start + np.vstack([np.zeros(3), np.cumsum(vel[:-1] * dt, axis=0)])
    return np.arange(len(vel)) * dt, pos, vel, k_orbit


def test_no_suggestion_during_an_approach_and_the_fit_starts_at_the_orbit(make_recogniser):
    """Take-off, a straight transit and a circle round a known pole: the assistant, on from
    the first sample, offers nothing before the pilot has turned a quarter round the pole,
    and fits from where the recogniser sees the orbit begin, not from the take-off."""
    t, pos, vel, k_orbit = _takeoff_transit_orbit()
    t_orbit = float(t[k_orbit])
    quarter_s = 0.25 * 2.0 * math.pi * 4.0 / 1.0
    a = Assistant(TUM_SIMULATOR, scene=Scene((Cylinder(2.0, 6.0, Pose([0, 0, 0], np.eye(3))),)),
                  recogniser=make_recogniser())
    first = start = None
    for i in range(len(t)):
        st = VehicleState(t=float(t[i]), position=pos[i], velocity=vel[i], yaw=0.0)
        out = a.step(float(t[i]), Command(*map(float, vel[i])), st)
        if first is None and any(e.kind == EventKind.SUGGESTED for e in out.events):
            first, start = float(t[i]), a.orbit_start_t
            tt, _ = a._partial()
            assert start is not None and tt[0] == pytest.approx(start, abs=1e-9)
    assert first is not None, [e.reason for e in a.events]
    assert first >= t_orbit + quarter_s
    # what was fitted leaves out the take-off and most of the transit (8 s long)
    assert t_orbit - 2.0 <= start <= t_orbit + quarter_s


def test_a_rejected_suggestion_keeps_the_orbits_start(make_recogniser):
    """After a reject the recogniser decides afresh from the next sample, but the motion goes
    on: its fit still starts where the orbit began, not where the recogniser restarted."""
    t, pos, vel, _ = _takeoff_transit_orbit()
    a = Assistant(TUM_SIMULATOR, scene=Scene((Cylinder(2.0, 6.0, Pose([0, 0, 0], np.eye(3))),)),
                  recogniser=make_recogniser())
    before = rejected_at = None
    for i in range(len(t)):
        st = VehicleState(t=float(t[i]), position=pos[i], velocity=vel[i], yaw=0.0)
        reject = a.state is AssistantState.SUGGESTING and rejected_at is None
        if reject:
            before = a.orbit_start_t
        out = a.step(float(t[i]), Command(*map(float, vel[i])), st, reject=reject)
        if reject:
            rejected_at = i
            assert any(e.kind == EventKind.REJECTED for e in out.events)
        if rejected_at is not None and i > rejected_at:
            assert a.orbit_start_t == before
            assert a._partial()[0][0] == pytest.approx(before, abs=1e-9)
    assert before is not None and rejected_at is not None and rejected_at < len(t) - 30
