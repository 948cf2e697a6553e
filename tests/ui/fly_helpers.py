"""Helpers of the UI tests: a real ``autocomplete3d fly`` server process, and a simulated
pilot flying it over the WebSocket. (A uniquely named module: ``conftest`` is ambiguous.)"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class FlyServer:
    """``python -m autocomplete3d fly --no-browser`` as a subprocess."""

    def __init__(self, port: int, seed: int, record_dir: Path, *extra: str) -> None:
        self.port, self.seed, self.record_dir, self.extra = port, seed, record_dir, extra
        self.url = f"http://127.0.0.1:{port}"
        self.proc: subprocess.Popen | None = None

    def command(self) -> list[str]:
        return [sys.executable, "-m", "autocomplete3d", "fly", "--no-browser",
                "--port", str(self.port), "--seed", str(self.seed),
                "--record-dir", str(self.record_dir), *self.extra]

    def start(self, timeout_s: float = 30.0) -> FlyServer:
        self.proc = subprocess.Popen(self.command(), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self._started()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.proc.stdout.read().decode()}")
            try:
                self.get("/protocol.json")
                return self
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("server did not come up")

    def get(self, path: str) -> dict:
        with urllib.request.urlopen(self.url + path, timeout=5) as r:
            return json.loads(r.read())

    def state(self) -> dict:
        return self.get("/api/state")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def restart(self) -> FlyServer:
        self.stop()
        return self.start()

    def _started(self) -> None:
        """Hook run once the process is spawned (before it serves)."""


class DemoServer(FlyServer):
    """``python -m autocomplete3d demo --ui --no-browser`` as a subprocess; its output is
    collected line by line in :attr:`lines` (a reader thread)."""

    def __init__(self, port: int, seed: int, out_dir: Path, *extra: str) -> None:
        super().__init__(port, seed, out_dir, *extra)
        self.lines: list[str] = []

    def command(self) -> list[str]:
        return [sys.executable, "-m", "autocomplete3d", "demo", "--ui", "--no-browser",
                "--port", str(self.port), "--seed", str(self.seed),
                "--out", str(self.record_dir), *self.extra]

    def _started(self) -> None:
        import threading

        proc = self.proc

        def read() -> None:
            for raw in proc.stdout:
                self.lines.append(raw.decode(errors="replace").rstrip("\n"))

        threading.Thread(target=read, daemon=True).start()

    def output(self) -> str:
        return "\n".join(self.lines)




class _SocketThread:
    """A client running ``_run`` on its own daemon thread until :meth:`stop`."""

    _stop = False
    _thread = None

    def start(self):
        import threading

        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop = True
        if self._thread is not None:
            self._thread.join(timeout=10)


class ScriptedPilot(_SocketThread):
    """A simulated pilot flying the server's drone through its own WebSocket (a thread).

    On every ``state`` it sends an ``input``: the :class:`SimulatedPilot`'s stick while
    ``flying``, zero sticks (a pilot who holds still but is present) otherwise.
    """

    def __init__(self, port: int, seed: int = 0, cruise_speed_mps: float = 1.4,
                 shape: str = "cylinder", revolutions: float = 2.0) -> None:
        self.port, self.seed, self.cruise, self.shape = port, seed, cruise_speed_mps, shape
        self.revolutions = revolutions
        self.flying = False
        self.last_state: dict | None = None
        self.error: BaseException | None = None
        self._stop = False
        self._thread = None

    def _plan(self, hello: dict):
        from dataclasses import replace

        from autocomplete3d.sim.orbits import random_task
        from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
        from autocomplete3d.sim.runner import start_state_for
        from autocomplete3d.sim.vehicle import TUM_SIMULATOR, Quadrotor
        from autocomplete3d.sim.world import Scene

        scene = Scene.from_json(json.dumps(hello["scene"]))
        prim = next(p for p in scene.primitives if p.kind.value == self.shape)
        task = random_task(self.seed, prim, vertical=0, direction=1, revolutions=self.revolutions)
        params = replace(PilotParams.preset("expert"), cruise_speed_mps=self.cruise,
                         yaw_mode="face_travel", sample_rate_hz=30.0)
        start = start_state_for(task, params, Quadrotor(TUM_SIMULATOR, scene=scene))
        return SimulatedPilot(params, task, TUM_SIMULATOR, seed=self.seed), start

    def _run(self) -> None:
        import numpy as np
        from websockets.sync.client import connect

        from autocomplete3d.sim.vehicle import TUM_SIMULATOR, VehicleState
        from autocomplete3d.ui import messages as m
        from autocomplete3d.ui.session import InputConfig

        mapping = InputConfig()
        try:
            with connect(f"ws://127.0.0.1:{self.port}/ws", open_timeout=10) as ws:
                hello = json.loads(ws.recv(timeout=10))
                pilot, start = self._plan(hello)
                ws.send(m.dumps(m.Reset(position=tuple(start.position.tolist()), yaw=start.yaw)))
                seq, reset_seen, last = 0, False, None
                while not self._stop:
                    try:
                        d = json.loads(ws.recv(timeout=0.1))
                    except TimeoutError:  # no state for 0.1 s (a busy machine): keep alive
                        if last is not None:
                            seq += 1
                            ws.send(m.dumps(m.Input(seq=seq, forward=last.forward,
                                                    left=last.left, up=last.up, yaw=last.yaw)))
                        continue
                    if d["type"] == "event" and d["kind"] == "reset":
                        reset_seen = True
                    if d["type"] != "state" or not reset_seen:
                        continue
                    self.last_state = d
                    seq += 1
                    cmd = None
                    if self.flying:
                        vs = VehicleState(t=d["t"], position=np.array(d["position"]),
                                          velocity=np.array(d["velocity"]), yaw=d["yaw"],
                                          yaw_rate=d["yaw_rate"])
                        cmd = pilot.step(d["t"], vs)
                    if cmd is None:
                        inp = m.Input(seq=seq, forward=0, left=0, up=0, yaw=0)
                    else:
                        a = mapping.axes(cmd, TUM_SIMULATOR)
                        inp = m.Input(seq=seq, forward=a.forward, left=a.left, up=a.up,
                                      yaw=a.yaw)
                    ws.send(m.dumps(inp))
                    last = inp
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            if not self._stop:
                self.error = exc


class StudyServer(FlyServer):
    """``python -m autocomplete3d fly --study DIR`` as a subprocess (``record_dir`` is the
    study directory)."""

    def command(self) -> list[str]:
        return [sys.executable, "-m", "autocomplete3d", "fly", "--no-browser",
                "--port", str(self.port), "--seed", str(self.seed),
                "--study", str(self.record_dir), *self.extra]

    def study(self) -> dict:
        return self.get("/api/study")


class StudyPilot(_SocketThread):
    """A simulated participant flying the study's flights through its own WebSocket (a
    thread): whenever the study is ``flying``, the :class:`SimulatedPilot` of the trial's task
    (from the participant's ``plan.json``) flies it, a new one for every attempt. With
    ``crash_first`` the first flight begins by flying straight at the shape (a collision)."""

    def __init__(self, port: int, study_dir: Path, crash_first: bool = False) -> None:
        self.port, self.study_dir, self.crash_first = port, Path(study_dir), crash_first
        self.study: dict | None = None
        self.flights: list[tuple] = []  # (participant, trial, condition, attempt) flown
        self.error: BaseException | None = None
        self._stop = False
        self._thread = None

    def _pilot(self, d: dict):
        from dataclasses import replace

        from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
        from autocomplete3d.sim.vehicle import TUM_SIMULATOR
        from autocomplete3d.study.plan import TrialSpec

        plan = json.loads((self.study_dir / "participants" / d["participant_id"]
                           / "plan.json").read_text())
        spec = next(TrialSpec.from_dict(t) for t in plan["trials"] if t["trial"] == d["trial"])
        params = replace(PilotParams.preset("expert"), cruise_speed_mps=1.4,
                         yaw_mode="face_travel", sample_rate_hz=30.0)
        return SimulatedPilot(params, spec.task, TUM_SIMULATOR, seed=d["trial"])

    def _run(self) -> None:
        import numpy as np
        from websockets.sync.client import connect

        from autocomplete3d.sim.vehicle import TUM_SIMULATOR, VehicleState
        from autocomplete3d.ui import messages as m
        from autocomplete3d.ui.session import InputConfig

        mapping = InputConfig()
        try:
            with connect(f"ws://127.0.0.1:{self.port}/ws", open_timeout=10) as ws:
                key, pilot, seq, crash = None, None, 0, self.crash_first
                while not self._stop:
                    try:
                        d = json.loads(ws.recv(timeout=0.1))
                    except TimeoutError:
                        continue
                    if d["type"] == "study":
                        self.study = d
                        k = (d["participant_id"], d["trial"], d["condition"], d["attempts"])
                        if d["phase"] == "flying" and k != key:
                            key, pilot = k, self._pilot(d)
                            self.flights.append(k)
                        elif d["phase"] != "flying":
                            key, pilot = None, None
                        if d["attempts"] > 0:
                            crash = False
                        continue
                    if d["type"] != "state" or pilot is None or d["collided"]:
                        continue
                    seq += 1
                    if crash:  # the start faces the shape's axis: straight ahead hits it
                        inp = m.Input(seq=seq, forward=1.0, left=0.0, up=0.0, yaw=0.0)
                    else:
                        vs = VehicleState(t=d["t"], position=np.array(d["position"]),
                                          velocity=np.array(d["velocity"]), yaw=d["yaw"],
                                          yaw_rate=d["yaw_rate"])
                        cmd = pilot.step(d["t"], vs)
                        a = mapping.axes(cmd, TUM_SIMULATOR) if cmd is not None else None
                        inp = (m.Input(seq=seq, forward=0, left=0, up=0, yaw=0) if a is None
                               else m.Input(seq=seq, forward=a.forward, left=a.left,
                                            up=a.up, yaw=a.yaw))
                    ws.send(m.dumps(inp))
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            if not self._stop:
                self.error = exc


#: What the keyboard pilot reads off the page: the HUD's words, as a person reads them.
HUD_JS = """() => {
  const p = document.getElementById("prompt"), n = document.getElementById("notice");
  return { state: p.dataset.state, badge: document.getElementById("assistant").textContent,
           headline: document.getElementById("status-headline").textContent,
           detail: document.getElementById("status-detail").textContent,
           notice: n.classList.contains("hidden") ? "" : n.textContent,
           notice_kind: n.classList.contains("hidden") ? "" : n.dataset.kind };
}"""


class KeyboardPilot:
    """Flies the fly page with key presses, as a person at the keyboard would.

    It sees the object (``centre`` (2,) m of its axis, from the scene) and the drone's pose as
    a second screen would (``/api/state``), and reads the assistant's words from the HUD
    (:data:`HUD_JS`), never the page's internals. Flying: approach to ``radius_m`` from the
    axis with W, then hold D (strafe right: anticlockwise round the object; :attr:`strafe`
    ``KeyA`` for clockwise) while keeping the
    object centred with Q/E and the distance with W/S, each key held or released on every new
    state (the page ramps held keys, so short holds ask for little). ``log`` collects every
    change of the HUD's words with the flight time it was seen at.
    """

    def __init__(self, page, server, centre, radius_m: float) -> None:
        self.page, self.server = page, server
        self.centre = (float(centre[0]), float(centre[1]))
        self.radius_m = float(radius_m)
        self.held: set[str] = set()
        self.log: list[tuple[float, dict]] = []
        self.hud: dict = {}
        self.state: dict = {}
        self.orbit_start_s: float | None = None
        self.track: list[tuple[float, float, float]] = []  # (flight time, bearing, distance)
        self.strafe = "KeyD"  # right: anticlockwise round the object; KeyA: clockwise
        self._seq = -1

    def _keys(self, want: set[str]) -> None:
        for k in sorted(self.held - want):
            self.page.keyboard.up(k)
        for k in sorted(want - self.held):
            self.page.keyboard.down(k)
        self.held = set(want)

    def release(self) -> None:
        self._keys(set())

    def press(self, key: str) -> None:
        self.page.keyboard.press(key)

    def observe(self, timeout_s: float = 10.0) -> None:
        """Wait for a state newer than the last one seen; read it and the HUD."""
        deadline = time.monotonic() + timeout_s
        while True:
            st = self.server.state()
            if st["seq"] != self._seq:
                break
            if time.monotonic() > deadline:
                raise AssertionError("the server sent no new state")
            time.sleep(0.01)  # polling the second screen, not a synchronisation
        self._seq, self.state = st["seq"], st
        hud = self.page.evaluate(HUD_JS)
        if hud != self.hud:
            self.log.append((st["flight_time_s"], hud))
            self.hud = hud

    def _geometry(self, lead_s: float) -> tuple[float, float]:
        """Bearing of the object's axis off the nose (rad, + = left) and distance to it (m),
        both as they will be ``lead_s`` ahead at the present rates (a pilot's anticipation,
        which also bridges the page's and the server's lag)."""
        import math

        x, y, _z = self.state["position"]
        vx, vy, _vz = self.state["velocity"]
        dx, dy = self.centre[0] - x, self.centre[1] - y
        d2 = dx * dx + dy * dy
        bearing = math.remainder(math.atan2(dy, dx) - self.state["yaw"], math.tau)
        bearing_rate = (dy * vx - dx * vy) / d2 - self.state["yaw_rate"]
        dist = math.sqrt(d2)
        dist_rate = -(vx * dx + vy * dy) / dist
        return bearing + lead_s * bearing_rate, dist + lead_s * dist_rate

    def watch(self, until, timeout_s: float) -> dict:
        """Hands off the keys until ``until(hud, state)`` (the autopilot flies); that HUD."""
        self.release()
        deadline = time.monotonic() + timeout_s
        while True:
            self.observe()
            if until(self.hud, self.state):
                return self.hud
            if time.monotonic() > deadline:
                raise AssertionError(f"not reached in {timeout_s} s; HUD log: {self.log[-8:]}")

    def fly(self, until, timeout_s: float, orbit: bool = True, tol_deg: float = 3.0,
            band_m: float = 0.2, lead_s: float = 0.6) -> dict:
        """Fly (approach, then orbit if ``orbit``) until ``until(hud, state)`` is true;
        returns that HUD. AssertionError after ``timeout_s`` of wall time."""
        import math

        deadline = time.monotonic() + timeout_s
        while True:
            self.observe()
            if until(self.hud, self.state):
                return self.hud
            if time.monotonic() > deadline:
                raise AssertionError(f"not reached in {timeout_s} s; HUD log: {self.log[-8:]}")
            bearing, dist = self._geometry(lead_s)
            if self.orbit_start_s is not None:
                self.track.append((self.state["flight_time_s"], *self._geometry(0.0)))
            want: set[str] = set()
            tol = math.radians(tol_deg)
            if bearing > tol:
                want.add("KeyQ")
            elif bearing < -tol:
                want.add("KeyE")
            err = dist - self.radius_m
            approaching = self.orbit_start_s is None
            if approaching and err <= band_m:
                self.orbit_start_s = self.state["flight_time_s"] if orbit else None
                approaching = not orbit
            if err > band_m or (approaching and err > 0):
                want.add("KeyW")
            elif err < -band_m:
                want.add("KeyS")
            if not approaching and orbit:
                want.add(self.strafe)
            self._keys(want)
