"""The study mode of the fly server (``autocomplete3d fly --study DIR``): in-process checks of
the coverage rule and the session's bookkeeping, then real server processes walked through by
WebSocket: a participant id, a collision restart, both conditions of a trial, the TLX forms,
a reconnect and a server restart resuming at the next step, the files, and the analysis."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fly_helpers import StudyPilot, StudyServer, free_port

from autocomplete3d.study.human import next_step
from autocomplete3d.study.plan import TrialSpec
from autocomplete3d.ui import messages as m
from autocomplete3d.ui.session import SessionConfig
from autocomplete3d.ui.study import Coverage, StudyConfig, StudySession, trial_start

RATINGS = {"mental_demand": 65, "physical_demand": 30, "temporal_demand": 45,
           "performance": 25, "effort": 55, "frustration": 15}


def _session(tmp_path: Path, **kw) -> StudySession:
    return StudySession(StudyConfig(study_dir=str(tmp_path / "study"), n_trials=1,
                                    session=SessionConfig(), **kw))


def _spec(tmp_path: Path, pid: str = "P01") -> TrialSpec:
    return next_step(tmp_path / "study", pid).spec


# ------------------------------------------------------------------ in process
def test_coverage_counts_the_angle_round_the_axis_in_the_task_direction(tmp_path):
    s = _session(tmp_path)
    s.handle(m.StudyJoin(participant_id="P01"))
    task = _spec(tmp_path).task
    c = Coverage(task)
    centre = task.primitive.base_center
    r = task.primitive.pose.local_from_world(np.array([task.intended_point(0.0)]))[0]
    radius = float(np.hypot(r[0], r[1]))
    # a circle about the axis from the start angle, in the task's direction, 350 deg then 370
    for deg in np.arange(0.0, 350.5, 5.0):
        a = task.start_angle_rad + task.direction * math.radians(deg)
        local = np.array([radius * math.cos(a), radius * math.sin(a), 2.0])
        c.update(task.primitive.pose.world_from_local(local[None])[0])
    assert c.angle_rad == pytest.approx(math.radians(350.0), abs=1e-6)
    assert not c.covered and c.progress == pytest.approx(350 / 360, abs=1e-6)
    for deg in (360.0, 370.0):
        a = task.start_angle_rad + task.direction * math.radians(deg)
        local = np.array([radius * math.cos(a), radius * math.sin(a), 2.0])
        c.update(task.primitive.pose.world_from_local(local[None])[0])
    assert c.covered and c.progress == 1.0
    # the other way round counts negative: never covered
    back = Coverage(task)
    for deg in np.arange(0.0, 400.0, 5.0):
        a = task.start_angle_rad - task.direction * math.radians(deg)
        back.update(centre + task.primitive.pose.rotation @ [radius * math.cos(a),
                                                             radius * math.sin(a), 2.0])
    assert back.angle_rad < -6.0 and not back.covered and back.progress == 0.0
    # half the goal with revolutions=0.5
    half = Coverage(task, 0.5)
    assert half.goal_rad == pytest.approx(math.pi)


@pytest.mark.parametrize("pid", ["P01", "P02", "P03"])
def test_the_briefing_states_the_clearance_the_hud_reads_at_the_start(tmp_path, pid):
    s = _session(tmp_path, seed=4)
    s.handle(m.StudyJoin(participant_id=pid))
    s.step()
    text = s.message().instructions
    hud = s.state_message().clearance_m  # what the HUD reads before the flight starts
    assert f"clearance on the HUD at about {hud:.1f} m" in text
    task = _spec(tmp_path, pid).task
    if task.vertical:
        way = "climbing" if task.vertical > 0 else "descending"
        assert f"{way} {task.climb_per_rev_m:.1f} m per revolution as you go" in text
    else:
        assert "at a constant height" in text


def test_trial_start_is_on_the_task_path_facing_the_axis(tmp_path):
    s = _session(tmp_path)
    s.handle(m.StudyJoin(participant_id="P01"))
    s.step()
    task = _spec(tmp_path).task
    pos, yaw = trial_start(task)
    assert np.allclose(pos, task.intended_point(0.0))
    to_axis = task.primitive.base_center[:2] - np.asarray(pos[:2])
    assert abs(math.remainder(math.atan2(to_axis[1], to_axis[0]) - yaw, math.tau)) < 1e-9
    # the briefing's flight is that trial's scene and start
    hello = s.hello()
    assert len(hello.scene["primitives"]) == 1
    assert hello.scene["primitives"][0]["kind"] == task.shape.value
    assert np.allclose(hello.vehicle["start_position"], pos, atol=1e-3)


def test_collision_is_an_attempt_and_the_flight_restarts(tmp_path):
    s = _session(tmp_path)
    s.handle(m.StudyJoin(participant_id="P01"))
    s.handle(m.StudyStart())
    s.step()
    assert s.phase == "flying"
    start = np.array(s.flight.state.position)
    msgs = []
    for k in range(60 * 30):  # straight ahead: the nose is at the axis
        s.handle(m.Input(seq=k + 1, forward=1.0, left=0.0, up=0.0, yaw=0.0))
        msgs += s.step()
        if s.recorder is not None and s.recorder.collisions:
            break
    assert s.recorder.collisions == 1
    assert any(isinstance(x, m.StudyMsg) and x.attempts == 1 for x in msgs)
    msgs = s.step() + s.step()  # the reset tick: back at the start, hovering
    assert np.allclose(s.flight.state.position, start, atol=0.05)
    assert any(isinstance(x, m.EventMsg) and x.kind == "reset" for x in msgs)
    pdir = tmp_path / "study" / "participants" / "P01"
    stem = f"t1-{s.step_info.condition}"
    rows = (pdir / f"{stem}.attempt1.csv").read_text().splitlines()
    assert rows[0] == "t,x,y,z,autopilot" and len(rows) > 10
    assert (pdir / f"{stem}.csv").read_text().splitlines()[0] == "t,x,y,z,autopilot"
    assert not (pdir / f"{stem}.json").exists()  # not finished: next_step still flies it


def test_bad_requests_are_answered_with_a_clear_error(tmp_path):
    s = _session(tmp_path)
    (reply,) = s.handle(m.StudyJoin(participant_id="../x"))
    assert reply.phase == "participant" and "participant id must be" in reply.error
    (reply,) = s.handle(m.StudyStart())
    assert "no flight to start" in reply.error
    (reply,) = s.handle(m.StudyTLX(trial=1, condition="manual", ratings=RATINGS))
    assert "no NASA-TLX form is due" in reply.error
    with pytest.raises(ValueError, match="not available in a study"):
        s.handle(m.Record(action="start", label="box"))
    s.handle(m.StudyJoin(participant_id="P01"))
    (reply,) = s.handle(m.StudyJoin(participant_id="P02"))
    assert "leave first" in reply.error
    with pytest.raises(ValueError, match=r"ratings.effort: input should be less than or equal to "
                       r"100"):
        m.parse_client({"type": "study_tlx", "trial": 1, "condition": "manual",
                        "ratings": {**RATINGS, "effort": 101}})


def test_participants_get_consecutive_indices_and_alternate_orders(tmp_path):
    s = _session(tmp_path)
    orders = []
    for pid in ("A1", "B2", "C3", "D4"):
        s.handle(m.StudyJoin(participant_id=pid))
        plan = json.loads((tmp_path / "study" / "participants" / pid / "plan.json").read_text())
        orders.append((plan["participant_index"], tuple(plan["trials"][0]["order"])))
        s.handle(m.StudyLeave())
    assert [i for i, _ in orders] == [0, 1, 2, 3]
    assert orders[0][1] != orders[1][1] and orders[2][1] != orders[3][1]  # pairs balanced
    s.handle(m.StudyJoin(participant_id="B2"))  # rejoining keeps the index
    plan = json.loads((tmp_path / "study" / "participants" / "B2" / "plan.json").read_text())
    assert plan["participant_index"] == 1


# ------------------------------------------------------------------ real server
class Client:
    """A control connection: sends study requests, keeps the latest study message."""

    def __init__(self, port: int) -> None:
        from websockets.sync.client import connect

        self._conn = connect(f"ws://127.0.0.1:{port}/ws", open_timeout=10)
        self.ws = self._conn.__enter__()
        self.study: dict | None = None
        self.hellos: list[dict] = []
        self.errors: list[str] = []

    def send(self, msg: m._Message | dict) -> None:
        self.ws.send(json.dumps(msg) if isinstance(msg, dict) else m.dumps(msg))

    def until(self, pred, timeout_s: float = 60.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                d = json.loads(self.ws.recv(timeout=0.5))
            except TimeoutError:
                continue
            if d["type"] == "hello":
                self.hellos.append(d)
            elif d["type"] == "error":
                self.errors.append(d["message"])
            elif d["type"] == "study":
                self.study = d
                if pred(d):
                    return d
        raise AssertionError(f"the study never got there; last: {self.study}")

    def close(self) -> None:
        self._conn.__exit__(None, None, None)


@pytest.fixture
def study_server(tmp_path):
    servers = []

    def make(*extra: str) -> StudyServer:
        s = StudyServer(free_port(), 0, tmp_path / "study", "--study-trials", "1",
                        "--study-revolutions", "0.25", *extra).start()
        servers.append(s)
        return s

    yield make
    for s in servers:
        s.stop()


def _fly_until_tlx(c: Client, pilot: StudyPilot) -> dict:
    d = c.until(lambda d: d["phase"] == "flying" or d["error"])
    assert d["error"] is None, d["error"]
    d = c.until(lambda d: d["phase"] == "tlx", timeout_s=90.0)
    assert pilot.error is None
    return d


def test_a_participant_walks_through_a_trial_by_websocket(study_server, tmp_path):
    srv = study_server()
    root = tmp_path / "study"
    assert json.loads((root / "study.json").read_text())["n_trials"] == 1
    c = Client(srv.port)
    d = c.until(lambda d: True)
    assert d["phase"] == "participant" and d["participant_id"] is None
    c.send(m.StudyJoin(participant_id="no spaces"))
    d = c.until(lambda d: d["error"] is not None)
    assert "participant id must be" in d["error"] and d["phase"] == "participant"

    pilot = StudyPilot(srv.port, root, crash_first=True).start()
    try:
        c.send(m.StudyJoin(participant_id="P07"))
        d = c.until(lambda d: d["phase"] == "briefing")
        first = d["condition"]
        assert d["trial"] == 1 and d["position"] == 1 and d["n_steps"] == 4 and d["step"] == 0
        assert d["shape"] in ("cylinder", "cone", "box") and d["shape"] in d["instructions"]
        assert c.hellos[-1]["scene"]["primitives"][0]["kind"] == d["shape"]
        c.send(m.StudyStart())
        c.until(lambda d: d["attempts"] == 1, timeout_s=60.0)  # crashed: restarted
        d = _fly_until_tlx(c, pilot)
        assert d["condition"] == first and d["step"] == 1
        pdir = root / "participants" / "P07"
        out = json.loads((pdir / f"t1-{first}.json").read_text())
        assert out["completed"] and out["collisions"] == 1
        assert (pdir / f"t1-{first}.attempt1.csv").exists()

        # a bad form is refused with the reason; the page's form is still due
        c.send({"type": "study_tlx", "trial": 1, "condition": first,
                "ratings": {**RATINGS, "effort": 140}})
        c.send(m.StudyTLX(trial=1, condition=first, ratings={"effort": 50}))
        d = c.until(lambda d: d["error"] is not None)
        assert "missing" in d["error"] and d["phase"] == "tlx"
        assert any("ratings.effort: input should be less than or equal to 100" in e
                   for e in c.errors)
        c.send(m.StudyTLX(trial=1, condition=first, ratings=RATINGS))
        d = c.until(lambda d: d["phase"] == "briefing")
        second = d["condition"]
        assert second != first and d["position"] == 2
        assert json.loads((pdir / f"t1-{first}.tlx.json").read_text())["raw"] == \
            pytest.approx(sum(RATINGS.values()) / 6)

        # a page that reconnects is told where the study is
        c.close()
        c = Client(srv.port)
        d = c.until(lambda d: True)
        assert (d["phase"], d["condition"], d["participant_id"]) == ("briefing", second, "P07")
        c.send(m.StudyStart())
        d = _fly_until_tlx(c, pilot)
        assert d["condition"] == second
        assert json.loads((pdir / f"t1-{second}.json").read_text())["collisions"] == 0
    finally:
        pilot.stop()
        c.close()

    # the server restarts: rejoining resumes at the form still due
    srv.restart()
    c = Client(srv.port)
    try:
        assert c.until(lambda d: True)["phase"] == "participant"
        c.send(m.StudyJoin(participant_id="P07"))
        d = c.until(lambda d: d["phase"] != "participant")
        assert (d["phase"], d["condition"], d["step"]) == ("tlx", second, 3)
        choices = [a for a, _b in (p.split("|") for p in d["pairs"])]
        c.send(m.StudyTLX(trial=1, condition=second, ratings=RATINGS, choices=tuple(choices)))
        d = c.until(lambda d: d["phase"] == "complete")
        assert d["step"] == d["n_steps"] == 4 and "complete" in d["instructions"]
    finally:
        c.close()
    tlx = json.loads((pdir / f"t1-{second}.tlx.json").read_text())
    assert sum(tlx["weights"].values()) == 15 and tlx["weighted"] is not None
    srv.stop()

    done = subprocess.run([sys.executable, "-m", "autocomplete3d", "study", "analyze",
                           str(root)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads((root / "report" / "summary.json").read_text())
    assert (summary["pairs"], summary["trials"], summary["tlx"]["forms"]) == (1, 2, 2)
    assert summary["collisions"] == {"manual": int(first == "manual"),
                                     "assisted": int(first == "assisted")}
    assert (root / "report" / "report.md").exists()


def test_bad_study_options_are_one_line_errors(tmp_path):
    for args, needle in ((["--study-revolutions", "0"], "revolutions must be in (0, 1]"),
                         (["--study-trials", "2"], None)):
        cmd = [sys.executable, "-m", "autocomplete3d", "fly", "--no-browser", "--port",
               str(free_port()), *args]
        if needle is None:  # --study-trials without --study
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            assert done.returncode != 0 and "--study-trials needs --study DIR" in done.stderr
        else:
            done = subprocess.run([*cmd, "--study", str(tmp_path / "s")], capture_output=True,
                                  text=True, timeout=60)
            assert done.returncode != 0 and needle in done.stderr
        assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    (tmp_path / "s2").mkdir()
    subprocess.run([sys.executable, "-c", "from autocomplete3d.study.human import init_study;"
                    f"init_study({str(tmp_path / 's2')!r}, seed=4, n_trials=2)"], check=True)
    done = subprocess.run([sys.executable, "-m", "autocomplete3d", "fly", "--no-browser",
                           "--port", str(free_port()), "--study", str(tmp_path / "s2"),
                           "--study-trials", "3"], capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and "not 4 and 3" in done.stderr


def test_leaving_mid_flight_keeps_the_rows_and_the_flight_is_flown_again(tmp_path):
    s = _session(tmp_path)
    s.handle(m.StudyJoin(participant_id="P01"))
    cond = s.step_info.condition
    s.handle(m.StudyStart())
    for k in range(30):
        s.handle(m.Input(seq=k + 1, forward=0.0, left=0.5, up=0.0, yaw=0.0))
        s.step()
    s.handle(m.StudyLeave())
    assert [x.phase for x in s.step() if isinstance(x, m.StudyMsg)] == ["participant"]
    s.handle(m.StudyJoin(participant_id="P01"))
    s.step()
    assert (s.phase, s.step_info.condition) == ("briefing", cond)
    s.handle(m.StudyStart())
    pdir = tmp_path / "study" / "participants" / "P01"
    rows = (pdir / f"t1-{cond}.interrupted1.csv").read_text().splitlines()
    assert len(rows) == 1 + 31  # the start sample and one a tick
    assert s.message().attempts == 0


def test_an_assisted_flight_accepted_and_completed_by_the_autopilot(tmp_path):
    """Study seed 0, participant 0: trial 1 is a box flown assisted first. A simulated
    participant flies it by hand and accepts the shipped model's right suggestion; the
    autopilot flies the rest, and the flight ends only once it has handed back."""
    from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
    from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Command
    from autocomplete3d.study.human import load_human_study
    from autocomplete3d.ui.session import InputConfig

    s = StudySession(StudyConfig(study_dir=str(tmp_path / "study"), n_trials=1, seed=0,
                                 session=SessionConfig()))
    s.handle(m.StudyJoin(participant_id="P01"))
    ns = s.step_info
    assert (ns.condition, ns.spec.shape.value) == ("assisted", "box")
    s.handle(m.StudyStart())
    s.step()
    pilot = SimulatedPilot(replace(PilotParams.preset("intermediate"), sample_rate_hz=30.0),
                           ns.spec.task, TUM_SIMULATOR, seed=1)
    mapping, kinds, n = InputConfig(), [], 0
    while s.phase == "flying" and n < 60 * 150:
        if n % 2 == 0:  # the pilot's 30 Hz
            st = s.flight.state
            a = mapping.axes(pilot.step(st.t, st) or Command.hover(), TUM_SIMULATOR)
            s.handle(m.Input(seq=n, forward=a.forward, left=a.left, up=a.up, yaw=a.yaw))
        for msg in s.step():
            if isinstance(msg, m.Suggestion) and msg.active and msg.shape == "box":
                s.handle(m.Accept())
            elif isinstance(msg, m.EventMsg):
                kinds.append(msg.kind)
                if msg.kind == "accepted":
                    pilot.hand_over()
                elif msg.state_from == "autopilot" and not pilot.engaged:
                    pilot.take_back()
        n += 1
    assert s.phase == "tlx"
    # (a "not_offered" event comes first while the fit is not reliable yet)
    assert [k for k in kinds if k != "not_offered"][:3] == ["suggested", "accepted", "completed"]
    pdir = tmp_path / "study" / "participants" / "P01"
    out = json.loads((pdir / "t1-assisted.json").read_text())
    assert out["suggested"] == "box" and out["accepted_at_s"] > out["suggested_at_s"] - 0.01
    rows = np.loadtxt(pdir / "t1-assisted.csv", delimiter=",", skiprows=1)
    auto = rows[:, 4] > 0.5
    assert auto.any() and not auto[-1]  # the autopilot flew, then handed back
    assert Coverage(ns.spec.task).update(rows[0, 1:4]) == pytest.approx(0.0, abs=0.05)
    angle = ns.spec.task.orbit_angle(rows[:, 1:4])
    assert angle[-1] >= 2 * math.pi and angle[-2] < 2 * math.pi + 0.2
    records, *_ = load_human_study(tmp_path / "study")
    (rec,) = records
    assert rec.accepted and rec.suggestion_right and 0.2 < rec.hand_fraction < 0.9
