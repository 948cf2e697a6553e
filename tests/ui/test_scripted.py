"""The server-side scripted pilot: a fly session flying it is the headless assisted flight."""

from __future__ import annotations

import numpy as np

from autocomplete3d.assistant import Assistant
from autocomplete3d.demo import DEMO_SEED, demo_task
from autocomplete3d.sim.assisted import fly_assisted
from autocomplete3d.sim.pilots import PilotParams
from autocomplete3d.sim.vehicle import TUM_SIMULATOR
from autocomplete3d.sim.world import Scene
from autocomplete3d.ui.scripted import ScriptedPilot
from autocomplete3d.ui.session import FlySession, SessionConfig


def test_session_with_the_scripted_pilot_is_the_headless_flight(tmp_path):
    task = demo_task(DEMO_SEED, "box")
    pilot = PilotParams.preset("intermediate")
    scene = Scene((task.primitive,))
    ref = fly_assisted(task, pilot, scene=scene, vehicle_params=TUM_SIMULATOR, seed=DEMO_SEED)
    done = []
    sp = ScriptedPilot(task, pilot, scene=scene, seed=DEMO_SEED, on_finish=done.append)
    cfg = SessionConfig(seed=DEMO_SEED, scene=scene, sim_rate_hz=100.0, state_rate_hz=25.0,
                        record_dir=str(tmp_path))
    session = FlySession(cfg, pipeline=Assistant(TUM_SIMULATOR, scene=scene, seed=DEMO_SEED),
                         scripted=sp)
    assert json_kinds(session) == ["box"]
    for _ in range(20_000):
        session.step()
        if sp.finished:
            break
    assert done == [sp.flight]
    f = sp.flight
    assert f.event_kinds() == ref.event_kinds()
    assert "accepted" in f.event_kinds() and "completed" in f.event_kinds()
    assert [e.t for e in f.events] == [e.t for e in ref.events]
    np.testing.assert_array_equal(f.t, ref.t)
    np.testing.assert_allclose(f.position, ref.position, atol=1e-9)
    for _ in range(100):  # after the run: centred sticks, the drone hovers, input present
        session.step()
    st = session.state_message()
    assert st.assistant == "manual" and st.pilot_active
    assert np.linalg.norm(st.velocity) < 0.1


def json_kinds(session: FlySession) -> list[str]:
    return [p["kind"] for p in session.hello().scene["primitives"]]
