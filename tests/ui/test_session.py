"""The fixed-rate session: stick input flies the drone, input loss hovers, reset, ping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command
from autocomplete3d.ui import messages as m
from autocomplete3d.ui.pipeline import ManualPipeline
from autocomplete3d.ui.session import FlySession, InputConfig, SessionConfig, start_pose


def _session(tmp_path, **kw) -> FlySession:
    cfg = SessionConfig(seed=3, record_dir=str(tmp_path), **kw)
    return FlySession(cfg, pipeline=ManualPipeline(cfg.input.timeout_s))


def _fly(s: FlySession, seconds: float, inp: m.Input | None = None) -> None:
    """Step for ``seconds``, sending ``inp`` every tick like a 60 Hz client would."""
    for _ in range(round(seconds / s.dt)):
        if inp is not None:
            s.handle(inp)
        s.step()


def test_forward_stick_flies_along_the_heading(tmp_path):
    s = _session(tmp_path)
    p0 = s.state.position.copy()
    assert s.state.yaw == pytest.approx(math.pi / 2)  # facing north
    _fly(s, 2.0, m.Input(seq=5, forward=1.0, left=0, up=0, yaw=0))
    d = s.state.position - p0
    assert d[1] > 2.5 and abs(d[0]) < 0.05  # north, at up to 2 m/s
    st = s.state_message()
    assert st.ack_seq == 5 and st.pilot_active and st.assistant == "manual"
    assert st.velocity[1] == pytest.approx(TUM_SIMULATOR.max_horizontal_speed_mps, rel=0.05)


def test_sim_time_advances_by_the_fixed_step(tmp_path):
    s = _session(tmp_path, sim_rate_hz=50.0)
    _fly(s, 1.0)
    assert s.counters["ticks"] == 50
    assert s.t == pytest.approx(1.0)


def test_stick_within_the_dead_zone_does_nothing(tmp_path):
    s = _session(tmp_path, input=InputConfig(dead_zone=0.2))
    p0 = s.state.position.copy()
    _fly(s, 1.0, m.Input(seq=1, forward=0.19, left=-0.19, up=0.1, yaw=0.2))
    assert np.allclose(s.state.position, p0, atol=1e-9)


def test_input_mapping_rates_and_inverse():
    cfg = InputConfig(dead_zone=0.1, max_speed_mps=1.0, max_climb_mps=0.4, max_yaw_rate_radps=1.0)
    cmd = cfg.command(m.Input(seq=0, forward=1, left=-1, up=0.55, yaw=-0.1), TUM_SIMULATOR)
    assert (cmd.vx, cmd.vy, cmd.yaw_rate) == (1.0, -1.0, 0.0)
    assert cmd.vz == pytest.approx(0.4 * 0.5)
    want = Command(vx=0.3, vy=-0.7, vz=0.1, yaw_rate=0.25)
    back = cfg.command(cfg.axes(want, TUM_SIMULATOR), TUM_SIMULATOR)
    assert back.as_array() == pytest.approx(want.as_array())


def test_input_loss_hands_the_assistant_no_pilot(tmp_path):
    s = _session(tmp_path, input=InputConfig(timeout_s=0.3))
    s.handle(m.Input(seq=1, forward=1.0, left=0, up=0, yaw=0))
    _fly(s, 0.25)
    assert s.state_message().assistant == "manual"
    _fly(s, 0.2)  # no input for 0.45 s > 0.3 s
    st = s.state_message()
    assert st.assistant == "hover" and not st.pilot_active
    _fly(s, 2.0)
    assert np.linalg.norm(s.state.velocity) < 0.05  # hovering


def test_reset_returns_to_the_start_and_says_so(tmp_path):
    s = _session(tmp_path)
    start = s.state.position.copy()
    _fly(s, 1.0, m.Input(seq=1, forward=1.0, left=0, up=1.0, yaw=0.5))
    assert np.linalg.norm(s.state.position - start) > 1.0
    s.handle(m.Reset())
    out = s.step()
    kinds = [x.kind for x in out if isinstance(x, m.EventMsg)]
    assert kinds == ["reset"]
    assert np.linalg.norm(s.state.position - start) < 0.01
    assert s.state_message().ack_seq == 0


def test_ping_answers_pong_with_the_nonce(tmp_path):
    s = _session(tmp_path)
    (reply,) = s.handle(m.Ping(nonce=77))
    assert isinstance(reply, m.Pong) and reply.nonce == 77


def test_change_points_are_handed_over_once(tmp_path):
    s = _session(tmp_path)
    s._change_points.append((1.0, 2.0, 3.0))
    assert s.state_message().change_points == ((1.0, 2.0, 3.0),)
    assert s.state_message().change_points == ()


def test_start_pose_sees_every_primitive():
    s = SessionConfig(seed=0)
    sess = FlySession(s, pipeline=ManualPipeline())
    pos, yaw = start_pose(sess.scene, 0.3)
    for prim in sess.scene.primitives:
        rel = prim.base_center[:2] - pos[:2]
        bearing = math.atan2(rel[1], rel[0])
        assert abs(bearing - yaw) < math.radians(30)
    assert float(sess.scene.signed_distance(pos)) > 3.0


@pytest.mark.parametrize("kw, needle", [
    ({"sim_rate_hz": 30.0}, "sim_rate_hz must be in [50, 1000]"),
    ({"state_rate_hz": 60.0}, "state_rate_hz must be <= 30"),
    ({"seed": 1.5}, "seed must be an int"),
    ({"n_primitives": 9}, "n_primitives"),
])
def test_bad_config_is_refused(kw, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        SessionConfig(**kw)


def test_bad_input_config_is_refused():
    with pytest.raises(ValueError, match="dead_zone"):
        InputConfig(dead_zone=0.7)
    with pytest.raises(ValueError, match="timeout_s"):
        InputConfig(timeout_s=0)


def test_recording_writes_a_labelled_motion_that_loads(tmp_path):
    from autocomplete3d.dataset.io import load_dataset

    s = _session(tmp_path)
    s.handle(m.Record(action="start", label="cone"))
    out = s.step()
    assert [e.kind for e in out if isinstance(e, m.EventMsg)] == ["record_start"]
    _fly(s, 1.0, m.Input(seq=1, forward=1.0, left=0, up=0, yaw=0))
    st = s.state_message()
    assert st.recording and st.record_label == "cone" and st.recorded_samples == 61
    s.handle(m.Record(action="stop"))
    (ev,) = [e for e in s.step() if isinstance(e, m.EventMsg)]
    assert ev.kind == "record_stop" and ev.reason.endswith("samples.parquet")
    ds = load_dataset(tmp_path)
    assert ds.warnings == ()
    (motion,) = ds.motions
    assert motion.shape.value == "cone" and motion.source == "ui"
    assert motion.pilot_id == "ui-pilot" and len(motion) == 61
    assert np.all(np.diff(motion.t) > 0)
    # the world-frame command points north (the heading) at 2 m/s once the stick is held
    assert motion.velocity[-1] == pytest.approx([0.0, 2.0, 0.0], abs=1e-6)
    assert motion.position[-1, 1] > motion.position[0, 1] + 1.0
    assert motion.truth["scene"]["primitives"] == [p.to_dict() for p in s.scene.primitives]
    assert motion.truth["assistant_states"] == ["manual"]


def test_recording_survives_without_stop(tmp_path):
    from autocomplete3d.dataset.io import load_dataset

    s = _session(tmp_path)
    s.handle(m.Record(action="start", label="box"))
    _fly(s, 0.5, m.Input(seq=1, forward=0.5, left=0, up=0, yaw=0))
    # no stop (as if the process died): every row so far is already on disk
    ds = load_dataset(tmp_path)
    assert ds.motions == () and any("ui-" in w for w in ds.warnings)
    (csv,) = (tmp_path / "motions").glob("*.csv")
    assert len(csv.read_text().splitlines()) == 1 + 30


def test_record_with_a_bad_label_is_refused(tmp_path):
    s = _session(tmp_path)
    with pytest.raises(ValueError, match="record label must be one of"):
        s.handle(m.Record(action="start", label="sphere"))
    with pytest.raises(ValueError, match="record label"):
        s.handle(m.Record(action="start"))
    assert not s.recorder.active


def test_reset_to_a_given_pose_and_refuse_one_inside_an_obstacle(tmp_path):
    s = _session(tmp_path)
    s.handle(m.Reset(position=(0.0, -30.0, 3.0), yaw=0.5))
    s.step()
    assert s.state.position[:2] == pytest.approx([0.0, -30.0], abs=1e-6)
    assert s.state.yaw == pytest.approx(0.5)
    inside = s.scene.primitives[0].centroid()
    with pytest.raises(ValueError, match="obstacle"):
        s.handle(m.Reset(position=tuple(inside), yaw=0.0))


class _Gated:
    """ManualPipeline whose steps wait for a gate: a stand-in for a slow fit, made exact."""

    def __init__(self) -> None:
        import threading

        self.inner = ManualPipeline()
        self.gate = threading.Event()
        self.steps: list[float] = []

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, pilot, state, *, accept=False, reject=False):
        self.gate.wait()
        self.steps.append(t)
        return self.inner.step(t, pilot, state, accept=accept, reject=reject)


def test_threaded_pipeline_never_blocks_and_keeps_every_sample_in_order():
    from autocomplete3d.sim.vehicle import Quadrotor
    from autocomplete3d.ui.pipeline import ThreadedPipeline

    gated = _Gated()
    tp = ThreadedPipeline(gated, budget_s=0.001)
    quad = Quadrotor(TUM_SIMULATOR)
    state = quad.initial_state([0.0, 0.0, 2.0])
    fwd = Command(vx=1.0)
    outs = []
    for k in range(5):  # the worker is stuck: the pilot's command still flies the drone
        outs.append(tp.step(k * 0.1, fwd, state))
    assert all(o.command == fwd and o.state == "manual" for o in outs)
    assert tp.late == 5 and tp.backlog == 5
    assert tp.step(0.6, None, state).command == fwd  # no input this tick: held
    assert tp.step(1.0, None, state).command == Command.hover()  # none for 0.6 s: hover
    gated.gate.set()
    tp.budget_s = 5.0
    out = tp.step(1.1, fwd, state)
    assert gated.steps == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 1.0, 1.1])  # in order
    assert out.command == fwd and tp.backlog == 0


def _model() -> str | None:
    import os

    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR

    if os.environ.get("AC3D_MODEL"):
        return os.environ["AC3D_MODEL"]
    return str(DEFAULT_MODEL_DIR) if (DEFAULT_MODEL_DIR / "model.json").is_file() else None


def _orbit(tmp_path, threaded: bool, seconds: float = 16.0):
    """Fly a scripted box orbit in-process; returns (event kinds and times, final position)."""
    import json

    from fly_helpers import ScriptedPilot

    cfg = SessionConfig(seed=3, record_dir=str(tmp_path), model=_model(),
                        threaded_assistant=threaded)
    s = FlySession(cfg)
    if threaded:
        s.pipeline.budget_s = 60.0  # always wait: must equal the synchronous run
    pilot, start = ScriptedPilot(0, seed=1, shape="box")._plan(json.loads(m.dumps(s.hello())))
    s.handle(m.Reset(position=tuple(start.position), yaw=start.yaw))
    s.step()
    mapping, events = InputConfig(), []
    for k in range(round(seconds / s.dt)):
        if k % 2 == 0:
            cmd = pilot.step(s.state.t, s.state)
            a = mapping.axes(cmd or Command.hover(), TUM_SIMULATOR)
            s.handle(m.Input(seq=k + 1, forward=a.forward, left=a.left, up=a.up, yaw=a.yaw))
        events += [(e.kind, e.t) for e in s.step() if isinstance(e, m.EventMsg)]
    return events, s.state.position.copy()


@pytest.mark.slow
@pytest.mark.skipif(_model() is None, reason="needs a trained classifier")
def test_threaded_assistant_equals_the_synchronous_one_when_it_keeps_up(tmp_path):
    ev_sync, p_sync = _orbit(tmp_path / "a", threaded=False)
    ev_thr, p_thr = _orbit(tmp_path / "b", threaded=True)
    assert ev_thr == ev_sync
    assert p_thr == pytest.approx(p_sync, abs=1e-9)
    assert any(kind == "suggested" for kind, _ in ev_sync)
