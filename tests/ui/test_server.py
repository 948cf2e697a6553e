"""The real server process: HTTP routes, the WebSocket protocol, dropping bad messages."""

from __future__ import annotations

import json
import time
import urllib.request

import pytest
from websockets.sync.client import connect

from autocomplete3d.ui import messages as m


def _recv_until(ws, pred, limit: int = 400):
    """Receive parsed server messages until ``pred(msg)``; returns (msg, all received)."""
    seen = []
    for _ in range(limit):
        msg = m.parse_server(ws.recv(timeout=10))
        seen.append(msg)
        if pred(msg):
            return msg, seen
    raise AssertionError(f"condition not met in {limit} messages: {[x.type for x in seen]}")


def _ws(server):
    return connect(f"ws://127.0.0.1:{server.port}/ws", open_timeout=10)


def test_http_routes(fly_server):
    srv = fly_server(3)
    assert srv.get("/protocol.json") == m.schema()
    with urllib.request.urlopen(srv.url + "/", timeout=5) as r:
        html = r.read().decode()
    assert '"three": "/static/vendor/three/three.module.js"' in html
    for path in ("/static/js/app.js", "/static/vendor/three/three.module.js",
                 "/static/vendor/three/three.core.js", "/static/vendor/three/VRButton.js"):
        with urllib.request.urlopen(srv.url + path, timeout=5) as r:
            assert "javascript" in r.headers["content-type"], path
    with urllib.request.urlopen(srv.url + "/static/vendor/three/LICENSE", timeout=5) as r:
        assert "MIT" in r.read().decode()
    st = srv.state()
    assert st["type"] == "state" and m.parse_server(st)


def test_hello_then_states_at_the_state_rate(fly_server):
    srv = fly_server(3)
    with _ws(srv) as ws:
        hello = m.parse_server(ws.recv(timeout=10))
        assert isinstance(hello, m.Hello)
        assert hello.version == m.PROTOCOL_VERSION and hello.seed == 3
        assert hello.vehicle["camera_hfov_deg"] == 73.5
        assert hello.vehicle["camera_vfov_deg"] == 58.5
        assert len(hello.scene["primitives"]) == 3
        assert hello.sim_rate_hz >= 50
        states = []
        while len(states) < 12:
            msg = m.parse_server(ws.recv(timeout=10))
            if isinstance(msg, m.State):
                states.append(msg)
    dts = [b.t - a.t for a, b in zip(states, states[1:], strict=False)]
    # sim time: one state every 2 ticks of 1/60 s (a late loop may merge, never split)
    assert all(dt == pytest.approx(2 / 60, abs=1e-3) or dt > 2 / 60 for dt in dts)
    assert sorted(dts)[len(dts) // 2] == pytest.approx(2 / 60, abs=1e-3)
    last = states[-1]
    assert last.counters["ticks"] == pytest.approx(last.t * 60, abs=1)
    for key in ("jitter_p50_ms", "jitter_p99_ms", "overruns", "dropped"):
        assert key in last.counters


def test_websocket_input_moves_the_drone_and_is_acknowledged(fly_server):
    srv = fly_server(3)
    with _ws(srv) as ws:
        hello = m.parse_server(ws.recv(timeout=10))
        start = hello.vehicle["start_position"]
        for seq in range(1, 41):
            ws.send(m.dumps(m.Input(seq=seq, forward=1.0, left=0, up=0.5, yaw=0)))
            _recv_until(ws, lambda x: isinstance(x, m.State))
        st, _ = _recv_until(ws, lambda x: isinstance(x, m.State) and x.ack_seq == 40)
    assert st.pilot_active
    assert st.position[1] > start[1] + 0.5  # flew north
    assert st.position[2] > start[2] + 0.1  # climbed


def test_bad_messages_are_dropped_counted_and_answered(fly_server):
    srv = fly_server(3)
    with _ws(srv) as ws:
        m.parse_server(ws.recv(timeout=10))
        bad = ["{", "[]", '{"type": "warp"}',
               '{"type": "input", "seq": 1, "forward": 9, "left": 0, "up": 0, "yaw": 0}',
               '{"type": "record", "action": "start", "label": "sphere"}']
        for text in bad:
            ws.send(text)
        ws.send(b"\x00\x01binary")
        errors = []
        while len(errors) < len(bad) + 1:
            msg = m.parse_server(ws.recv(timeout=10))
            if isinstance(msg, m.ErrorMsg):
                errors.append(msg)
        assert [e.dropped for e in errors] == list(range(1, len(bad) + 2))
        assert "unknown message type 'warp'" in errors[2].message
        assert "sphere" in errors[4].message
        ws.send(m.dumps(m.Ping(nonce=123)))  # the connection still works
        pong, _ = _recv_until(ws, lambda x: isinstance(x, m.Pong))
        assert pong.nonce == 123
        st, _ = _recv_until(ws, lambda x: isinstance(x, m.State))
        assert st.counters["dropped"] == len(bad) + 1


def test_every_client_gets_states_and_input_loss_hovers(fly_server):
    srv = fly_server(3, "--input-timeout-s", "0.2")
    with _ws(srv) as a, _ws(srv) as b:
        for ws in (a, b):
            m.parse_server(ws.recv(timeout=10))
        a.send(m.dumps(m.Input(seq=1, forward=0.5, left=0, up=0, yaw=0)))
        st, _ = _recv_until(a, lambda x: isinstance(x, m.State) and x.ack_seq == 1)
        assert st.pilot_active
        later, _ = _recv_until(b, lambda x: isinstance(x, m.State) and x.t > st.t + 0.3)
        assert not later.pilot_active
        assert later.assistant == "hover"
        assert later.counters["clients"] == 2


def test_state_endpoint_reflects_the_simulation(fly_server):
    srv = fly_server(3)
    a = srv.state()
    deadline = time.monotonic() + 20.0  # the first ticks may wait for the model under load
    while True:
        b = srv.state()
        if b["t"] > a["t"] or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert b["t"] > a["t"]
    assert json.dumps(b)


def test_recording_survives_a_killed_server_and_a_stopped_one_loads(fly_server):
    from autocomplete3d.dataset.io import load_dataset

    srv = fly_server(3)
    with _ws(srv) as ws:
        m.parse_server(ws.recv(timeout=10))
        ws.send(m.dumps(m.Record(action="start", label="cylinder")))
        ev, _ = _recv_until(ws, lambda x: isinstance(x, m.EventMsg))
        assert ev.kind == "record_start"
        for seq in range(1, 16):
            ws.send(m.dumps(m.Input(seq=seq, forward=0.5, left=0, up=0, yaw=0)))
            _recv_until(ws, lambda x: isinstance(x, m.State))
        ws.send(m.dumps(m.Record(action="stop")))
        ev, _ = _recv_until(ws, lambda x: isinstance(x, m.EventMsg))
        assert ev.kind == "record_stop"
        ws.send(m.dumps(m.Record(action="start", label="box")))
        st, _ = _recv_until(ws, lambda x: isinstance(x, m.State) and x.recorded_samples > 30)
        assert st.recording and st.record_label == "box"
    srv.proc.kill()  # SIGKILL mid-recording: no chance to close anything
    srv.proc.wait()
    ds = load_dataset(srv.record_dir)
    (motion,) = ds.motions  # the stopped one, labelled as picked
    assert motion.shape.value == "cylinder" and motion.source == "ui" and len(motion) > 20
    assert any("never closed" in w or "ui-" in w for w in ds.warnings)  # the killed one
    (csv,) = (srv.record_dir / "motions").glob("*-002.csv")
    assert len(csv.read_text().splitlines()) > 30  # every flushed row is on disk


def _until(pred, timeout_s: float, what: str, poll_s: float = 0.1):
    """Call ``pred()`` until it returns something true; AssertionError naming ``what``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = pred()
        if got:
            return got
        time.sleep(poll_s)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.slow
def test_demo_ui_flies_itself_to_the_autopilot_and_hovers(tmp_path):
    """``demo --ui``: the demo's scene; the server-side pilot flies with no browser input,
    accepts, the autopilot completes, the drone hovers; the report is the headless one's."""
    from fly_helpers import DemoServer, free_port

    from autocomplete3d.demo import DEMO_SEED, run_demo

    srv = DemoServer(free_port(), DEMO_SEED, tmp_path / "demo", "--no-manual").start()
    try:
        with _ws(srv) as ws:
            hello = m.parse_server(ws.recv(timeout=10))
        assert [p["kind"] for p in hello.scene["primitives"]] == ["box"]  # the demo's, alone
        assert hello.seed == DEMO_SEED and "simulated pilot" in hello.assistant
        seen: list[str] = []

        def hovering_after_autopilot():
            st = srv.state()
            if not seen or seen[-1] != st["assistant"]:
                seen.append(st["assistant"])
            speed = sum(v * v for v in st["velocity"]) ** 0.5
            return ("autopilot" in seen and st["assistant"] == "manual" and speed < 0.1
                    and st)

        st = _until(hovering_after_autopilot, 150, "the autopilot, then hover")
        assert seen[0] == "manual" and "autopilot" in seen and "hover" not in seen, seen
        assert st["counters"]["inputs"] == 0  # nothing came from a browser
        assert st["pilot_active"] and not st["collided"]
        _until(lambda: "Wrote" in srv.output(), 60, "the report")
        t = st["t"]
        later = _until(lambda: (s := srv.state())["t"] > t + 1.0 and s, 30, "more states")
        assert later["assistant"] == "manual"  # still serving, hovering
        assert max(abs(a - b) for a, b in zip(later["position"], st["position"],
                                              strict=True)) < 0.2
    finally:
        srv.stop()
    text = srv.output()
    headless = run_demo(seed=DEMO_SEED, out=None, compare_manual=False)
    for line in headless.timeline:  # the same run: the headless demo's timeline, line for line
        assert line in text, line
    assert (tmp_path / "demo" / "flight.png").is_file()
