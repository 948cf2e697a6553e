"""The page in a real browser: Debian's chromium, headless, driven by Playwright.

Software WebGL comes from chromium's default flags (SwiftShader). The WebXR tests inject
the IWER emulator (tests/ui/vendor/iwer, test-only). Set ``AC3D_SCREENSHOTS=1`` to write the
README screenshots to docs/img/.
"""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from autocomplete3d.ui import messages as m

CHROMIUM = "/usr/bin/chromium"
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="needs Debian chromium"),
]
sync_api = pytest.importorskip("playwright.sync_api")
Image = pytest.importorskip("PIL.Image")

VIEWPORT = {"width": 480, "height": 360}
ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-component-update",
        "--no-first-run", "--disable-sync"]
IWER = Path(__file__).parent / "vendor" / "iwer" / "iwer.min.js"
DOCS_IMG = Path(__file__).resolve().parents[2] / "docs" / "img"
#: Hue (deg) of each class colour of the page (cylinder #3b82f6, cone #f97316, box #22c55e).
CLASS_HUES = {"cylinder": 217.0, "cone": 25.0, "box": 142.0}

PAD_STUB = """
window.__pad = { axes: [0, 0, 0, 0],
                 buttons: Array.from({ length: 17 }, () => ({ pressed: false, value: 0 })) };
navigator.getGamepads = () => [{ id: "stub pad", index: 0, connected: true, mapping: "standard",
  axes: window.__pad.axes, buttons: window.__pad.buttons, timestamp: performance.now() }];
"""


@pytest.fixture(scope="module")
def browser() -> Iterator:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Page:
    """A page of the fly UI with its console errors collected."""

    def __init__(self, browser, url: str, init_scripts: tuple[str, ...] = (),
                 query: str = "") -> None:
        self.ctx = browser.new_context(viewport=VIEWPORT)
        for script in init_scripts:
            self.ctx.add_init_script(script)
        self.page = self.ctx.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda msg: msg.type == "error" and self.errors.append(msg.text))
        self.page.on("pageerror", lambda exc: self.errors.append(str(exc)))
        self.page.goto(url + "/" + query)
        self.wait("window.__ac3d && window.__ac3d.state && window.__ac3d.world.frames > 2")

    def wait(self, expr: str, timeout_s: float = 20.0) -> None:
        self.page.wait_for_function(expr, timeout=timeout_s * 1000)

    def js(self, expr: str):
        return self.page.evaluate(expr)

    def close(self) -> None:
        self.ctx.close()


@pytest.fixture
def open_page(browser) -> Iterator:
    pages: list[Page] = []

    def make(url: str, *init_scripts: str, query: str = "") -> Page:
        pg = Page(browser, url, init_scripts, query)
        pages.append(pg)
        return pg

    yield make
    for pg in pages:
        pg.close()


def _wait_state(server, pred, timeout_s: float = 15.0) -> dict:
    """Poll the server's state until ``pred(state)``."""
    deadline = time.monotonic() + timeout_s
    st = server.state()
    while not pred(st):
        if time.monotonic() > deadline:
            raise AssertionError(f"server state never satisfied the condition: {st}")
        time.sleep(0.05)
        st = server.state()
    return st


def _class_pixels(png: bytes) -> dict[str, int]:
    """Pixels per class colour (by hue, saturated, not too dark), plus sky and ground."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB").resize((160, 120)), dtype=float)
    r, g, b = (rgb[..., i] for i in range(3))
    mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1), 0.0)
    val = mx / 255
    hue = np.degrees(np.arctan2(np.sqrt(3) * (g - b), 2 * r - g - b)) % 360
    sky = (np.abs(r - 0xA9) < 14) & (np.abs(g - 0xCB) < 14) & (np.abs(b - 0xE8) < 14)
    counts = {"sky": int(sky.sum()),
              "ground": int(((sat < 0.25) & (val > 0.15) & (val < 0.6) & ~sky).sum())}
    vivid = (sat > 0.45) & (val > 0.2) & ~sky
    for name, h in CLASS_HUES.items():
        counts[name] = int((vivid & (np.abs((hue - h + 180) % 360 - 180) < 15)).sum())
    return counts


def _readme_shot(pg: Page, name: str, views: int = 0) -> None:
    """Write a README screenshot at 640x480 after cycling the view ``views`` times."""
    for _ in range(views):
        pg.page.keyboard.press("KeyC")
    pg.page.set_viewport_size({"width": 640, "height": 480})
    frames = pg.js("window.__ac3d.world.frames")
    pg.wait(f"window.__ac3d.world.frames > {frames + 3}")
    DOCS_IMG.mkdir(parents=True, exist_ok=True)
    pg.page.screenshot(path=str(DOCS_IMG / name))
    pg.page.set_viewport_size(VIEWPORT)


def test_page_renders_the_scene_without_console_errors(shared_fly_server, open_page):
    pg = open_page(shared_fly_server.url)
    hello_kinds = set(pg.js("window.__ac3d.hello.scene.primitives.map((p) => p.kind)"))
    assert hello_kinds == {"box", "cylinder"}  # seed 3: no cone, so no orange either
    pg.js("document.getElementById('hud').style.visibility = 'hidden';"
          "document.getElementById('VRButton').style.visibility = 'hidden'")
    pg.wait("window.__ac3d.world.frames > 8")
    png = pg.page.locator("#view canvas").screenshot()
    counts = _class_pixels(png)
    total = 160 * 120
    assert counts["sky"] > 0.2 * total, counts
    assert counts["ground"] > 0.2 * total, counts
    for kind in CLASS_HUES:  # the scene's primitives show in their class colour, only those
        if kind in hello_kinds:
            assert counts[kind] > 0.005 * total, (kind, counts)
        else:
            assert counts[kind] < 0.0005 * total, (kind, counts)
    assert pg.js("window.__ac3d.connected") is True
    assert pg.js("window.__ac3d.protocolProblems") == []
    assert pg.errors == []
    if os.environ.get("AC3D_SCREENSHOTS"):
        pg.js("document.getElementById('hud').style.visibility = 'visible';"
              "document.getElementById('VRButton').style.visibility = 'visible'")
        _readme_shot(pg, "fly_fpv.png")


def test_js_protocol_agrees_with_the_python_schema(shared_fly_server, open_page):
    pg = open_page(shared_fly_server.url)
    out = pg.js("""async () => {
        const p = await import('/static/js/protocol.js');
        const schema = window.__ac3d.protocol;
        const candidates = [
          {type: 'input', seq: 1, forward: 0, left: 0, up: 0, yaw: 0},
          {type: 'input', seq: 1.5, forward: 0, left: 0, up: 0, yaw: 0},
          {type: 'input', seq: 1, forward: '0', left: 0, up: 0, yaw: 0},
          {type: 'input', seq: 1, forward: 0, left: 0, up: 0},
          {type: 'input', seq: 1, forward: 0, left: 0, up: 0, yaw: 0, roll: 0},
          {type: 'input', seq: 1, forward: 1.5, left: 0, up: 0, yaw: 0},
          {type: 'input', seq: -1, forward: 0, left: 0, up: 0, yaw: -1},
          {type: 'input', seq: 2, forward: -1, left: 1, up: 0.5, yaw: 0},
          {type: 'reset', position: [1, 2, 3], yaw: 0.5}, {type: 'reset', position: [1, 2]},
          {type: 'reset', position: [1, 2, 3, 4]}, {type: 'reset', position: null},
          {type: 'record', action: 'start', label: 'cone'},
          {type: 'record', action: 'pause'},
          {type: 'record', action: 'stop', label: null},
          {type: 'record', label: 'box'},
          {type: 'ping'}, {type: 'ping', nonce: 'x'}, {type: 'accept', now: true},
          {type: 'warp'},
          {type: 'study_join', participant_id: 'P01'}, {type: 'study_join'},
          {type: 'study_join', participant_id: 7}, {type: 'study_start'},
          {type: 'study_start', now: 1}, {type: 'study_leave'},
          {type: 'study_tlx', trial: 1, condition: 'manual', ratings: {effort: 40}},
          {type: 'study_tlx', trial: 1, condition: 'assisted', ratings: {effort: 40},
           choices: ['effort']},
          {type: 'study_tlx', trial: 1, condition: 'both', ratings: {effort: 40}},
          {type: 'study_tlx', trial: 1.5, condition: 'manual', ratings: {effort: 40}},
          {type: 'study_tlx', trial: 1, condition: 'manual', ratings: {effort: '40'}},
          {type: 'study_tlx', trial: 1, condition: 'manual', ratings: {effort: 40}, choices: [3]},
          {type: 'study_tlx', trial: 1, condition: 'manual', ratings: {effort: 101}},
          {type: 'study_tlx', trial: 1, condition: 'manual'},
        ];
        return {
          examples: p.examples(),
          builders: Object.keys(p.BUILDERS), serverTypes: p.SERVER_TYPES,
          problems: p.checkAgainst(schema),
          verdicts: candidates.map((c) => [c, p.validate(c, schema, 'client') === null]),
          stateOk: p.validate(window.__ac3d.state, schema, 'server'),
          version: p.PROTOCOL_VERSION,
        };
    }""")
    assert out["version"] == m.PROTOCOL_VERSION
    assert sorted(out["builders"]) == sorted(m.CLIENT_MESSAGES)
    assert sorted(out["serverTypes"]) == sorted(m.SERVER_MESSAGES)
    assert out["problems"] == []
    assert out["stateOk"] is None  # what the server sent validates in JS too
    types_built = set()
    for msg in out["examples"]:  # every JS builder's output is valid for Python
        parsed = m.parse_client(msg)
        assert parsed.to_dict() == {**parsed.to_dict(), **msg}
        types_built.add(parsed.type)
    assert types_built == set(m.CLIENT_MESSAGES)
    for candidate, js_ok in out["verdicts"]:  # JS validate() and Python agree
        try:
            m.parse_client(candidate)
            py_ok = True
        except ValueError:
            py_ok = False
        assert js_ok == py_ok, candidate
    assert pg.errors == []


def test_keyboard_flies_the_drone(shared_fly_server, open_page):
    srv = shared_fly_server
    pg = open_page(srv.url)
    s0 = srv.state()
    pg.page.keyboard.down("KeyW")
    pg.page.keyboard.down("ArrowUp")
    try:
        s1 = _wait_state(srv, lambda s: s["position"][1] > s0["position"][1] + 1.0
                         and s["position"][2] > s0["position"][2] + 0.2)
    finally:
        pg.page.keyboard.up("KeyW")
        pg.page.keyboard.up("ArrowUp")
    assert s1["pilot_active"]
    pg.page.keyboard.down("KeyQ")  # yaw left (anticlockwise)
    try:
        # Hold the key until the heading has turned (not for a fixed time: under CPU load
        # the page's key events and the server's ticks do not keep a fixed pace).
        _wait_state(srv, lambda s: s["yaw_rate"] > 0.25
                    and math.remainder(s["yaw"] - s1["yaw"], math.tau) > 0.2)
    finally:
        pg.page.keyboard.up("KeyQ")
    s2 = _wait_state(srv, lambda s: abs(s["yaw_rate"]) < 0.05 and
                     s["counters"]["inputs"] > s1["counters"]["inputs"])
    assert math.remainder(s2["yaw"] - s1["yaw"], math.tau) > 0.2
    accepts = s2["counters"]["accepts"]
    pg.page.keyboard.press("Enter")
    _wait_state(srv, lambda s: s["counters"]["accepts"] == accepts + 1)
    pg.page.select_option("#label", "cone")
    pg.page.keyboard.press("KeyR")  # record as the label picked, then stop: saved
    _wait_state(srv, lambda s: s["recording"] and s["record_label"] == "cone")
    pg.page.keyboard.press("KeyR")
    _wait_state(srv, lambda s: not s["recording"] and s["counters"]["saved"] >= 1)
    pg.page.keyboard.press("KeyX")  # reset: back to the start
    st = _wait_state(srv, lambda s: s["counters"]["resets"] >= 1 and
                     abs(s["position"][1] - s0["position"][1]) < 0.3)
    assert st["position"][2] == pytest.approx(2.0, abs=0.1)
    assert pg.errors == []


def test_keys_ramp_have_a_speed_level_and_a_yaw_rate_and_m_toggles_the_map(shared_fly_server,
                                                                          open_page):
    pg = open_page(shared_fly_server.url, query="?keyyaw=15&ramp=0.5")
    full = pg.js("window.__ac3d.hello.vehicle")
    # the HUD shows each setting on its next update: wait for it (a frame later under load)
    pg.wait("document.getElementById('keyspeed').textContent.startsWith('5/9')")
    pg.page.keyboard.press("Digit9")
    pg.wait("document.getElementById('keyspeed').textContent.startsWith('9/9')")
    pg.page.mouse.move(200, 150)
    pg.page.mouse.wheel(0, 100)  # down: one level slower
    pg.wait("document.getElementById('keyspeed').textContent.startsWith('8/9')")
    pg.wait("document.getElementById('keyyaw').textContent === '15'")
    pg.page.keyboard.down("KeyW")
    pg.page.keyboard.down("KeyQ")
    try:  # the ramp, on the page's own clock: a quarter, a half, then all of the setting
        # in one go (the page's own 30 Hz reads would move the ramp in between): three
        # reads while held, then the keys let go and two more reads
        ramp = pg.js("""() => { const i = window.__ac3d.input, t = performance.now() + 1e5;
            i._lastT = t; for (const a in i.ramp) i.ramp[a] = 0;
            const out = [t + 125, t + 250, t + 600].map((x) => i._keyAxes(x));
            i.keys.delete("KeyW"); i.keys.delete("KeyQ");
            out.push(i._keyAxes(t + 675), i._keyAxes(t + 760));
            i._lastT = null; return out; }""")
    finally:
        pg.page.keyboard.up("KeyW")
        pg.page.keyboard.up("KeyQ")
    dz = full["stick_dead_zone"]
    yaw_frac = math.radians(15) / full["stick_max_yaw_rate_radps"]
    ramp, released = ramp[:3], ramp[3:]
    for (r, step) in zip((0.25, 0.5, 1.0), ramp, strict=True):
        assert step["forward"] == pytest.approx(dz + r * (8 / 9) * (1 - dz))
        assert step["yaw"] == pytest.approx(dz + r * yaw_frac * (1 - dz))
        assert step["left"] == 0 and step["up"] == 0
    # half of the 0.15 s release, then none
    assert released[0]["forward"] == pytest.approx(dz + 0.5 * (8 / 9) * (1 - dz))
    assert released[1]["forward"] == 0 and released[1]["yaw"] == 0
    # the HUD shows the view on its next update: wait for it (a frame later under load)
    pg.page.keyboard.press("KeyM")
    pg.wait("document.getElementById('viewname').textContent === 'map'")
    pg.page.click("#mapbtn")
    pg.wait("document.getElementById('viewname').textContent === 'FPV'")
    assert pg.errors == []


def test_stubbed_gamepad_flies_the_drone(shared_fly_server, open_page):
    srv = shared_fly_server
    pg = open_page(srv.url, PAD_STUB)
    s0 = srv.state()
    pg.js("window.__pad.axes[3] = -1; window.__pad.axes[0] = -0.6")  # right up, left left
    s1 = _wait_state(srv, lambda s: s["yaw_rate"] > 0.5 and
                     abs(s["velocity"][0]) + abs(s["velocity"][1]) > 1.0)
    pg.js("window.__pad.axes[3] = 0; window.__pad.axes[0] = 0")
    s2 = _wait_state(srv, lambda s: abs(s["yaw_rate"]) < 0.05)
    assert s2["yaw"] != pytest.approx(s0["yaw"], abs=0.05)
    assert s1["pilot_active"]
    accepts = s2["counters"]["accepts"]
    pg.js("window.__pad.buttons[0].pressed = true")  # A / cross: accept
    _wait_state(srv, lambda s: s["counters"]["accepts"] == accepts + 1)
    pg.js("window.__pad.buttons[0].pressed = false")
    assert ["accept", "gamepad"] in pg.js("window.__ac3d.buttons")
    pg.js("window.__pad.buttons[8].pressed = true")  # back / share: reset
    _wait_state(srv, lambda s: abs(s["position"][1] - s0["position"][1]) < 0.3
                and abs(s["yaw"] - s0["yaw"]) < 0.01)
    pg.js("window.__pad.buttons[8].pressed = false")
    assert pg.errors == []


def test_page_recovers_after_the_server_restarts(fly_server, open_page):
    srv = fly_server(3)
    pg = open_page(srv.url)
    first = pg.js("window.__ac3d.sessionId")
    srv.restart()
    pg.wait(f"window.__ac3d.sessionId && window.__ac3d.sessionId !== '{first}' && "
            "window.__ac3d.connected", timeout_s=30)
    # chromium itself logs the refused connections of the outage; nothing else may fail
    outage = [e for e in pg.errors if "ERR_CONNECTION_REFUSED" in e]
    assert outage and len(outage) == len(pg.errors), pg.errors
    pg.errors.clear()
    pg.wait("window.__ac3d.state.t < 20 && window.__ac3d.hellos >= 2")
    pg.page.keyboard.down("KeyW")
    try:
        s0 = srv.state()
        _wait_state(srv, lambda s: s["position"][1] > s0["position"][1] + 0.5)
    finally:
        pg.page.keyboard.up("KeyW")
    assert pg.errors == []


def test_enter_vr_with_the_iwer_emulator_and_accept_by_controller(shared_fly_server, open_page):
    srv = shared_fly_server
    install = ("window.__xrdevice = new IWER.XRDevice(IWER.metaQuest3);"
               "window.__xrdevice.installRuntime({ forceInstall: true });")
    pg = open_page(srv.url, IWER.read_text(), install)
    pg.wait("document.getElementById('VRButton').textContent === 'ENTER VR'")
    pg.page.click("#VRButton")
    pg.wait("window.__ac3d.xrPresenting === true")
    frames = pg.js("window.__ac3d.world.frames")
    pg.wait(f"window.__ac3d.world.frames > {frames + 3}")  # XR frames are rendered
    assert pg.js("window.__ac3d.world.renderer.xr.isPresenting") is True
    s0 = srv.state()
    accepts = s0["counters"]["accepts"]
    pg.js("window.__xrdevice.controllers.right.updateButtonValue('a-button', 1)")
    _wait_state(srv, lambda s: s["counters"]["accepts"] == accepts + 1)
    pg.js("window.__xrdevice.controllers.right.updateButtonValue('a-button', 0)")
    assert ["accept", "xr"] in pg.js("window.__ac3d.buttons")
    pg.js("window.__xrdevice.controllers.right.updateAxes('thumbstick', 0, -1)")  # forward
    s1 = _wait_state(srv, lambda s: abs(s["velocity"][0]) + abs(s["velocity"][1]) > 1.0)
    pg.js("window.__xrdevice.controllers.right.updateAxes('thumbstick', 0, 0)")
    assert s1["pilot_active"]
    assert pg.errors == []


def _model_dir() -> str | None:
    """The classifier for the assistant: $AC3D_MODEL, else the shipped one, else None."""
    env = os.environ.get("AC3D_MODEL")
    if env:
        return env
    from autocomplete3d.classify.classifier import DEFAULT_MODEL_DIR

    return str(DEFAULT_MODEL_DIR) if (DEFAULT_MODEL_DIR / "model.json").is_file() else None


def _explained(pg: Page, wait):
    """Run ``wait()``; on failure add the assistant's events, which say why."""
    try:
        return wait()
    except AssertionError as exc:
        events = [(e["t"], e["kind"], e["reason"]) for e in pg.js("window.__ac3d.events")]
        raise AssertionError(f"{exc}\nassistant events: {events}") from None


@pytest.mark.skipif(_model_dir() is None,
                    reason="needs a trained classifier (shipped model or $AC3D_MODEL)")
def test_scripted_orbit_is_suggested_and_accepting_engages_the_autopilot(fly_server, open_page):
    from fly_helpers import ScriptedPilot

    # A generous input timeout: under CPU load the test's pilot thread can stall for longer
    # than the default 0.5 s, and an input-loss hover would withdraw the suggestion.
    srv = fly_server(3, "--model", _model_dir(), "--input-timeout-s", "3.0")
    pg = open_page(srv.url, query="?observer")  # watches; the scripted pilot flies
    pilot = ScriptedPilot(srv.port, seed=1, shape="box").start()
    try:
        _wait_state(srv, lambda s: s["counters"]["resets"] >= 1 and s["pilot_active"])
        pilot.flying = True
        st = _explained(pg, lambda: _wait_state(
            srv, lambda s: s["assistant"] == "suggesting" or pilot.error, timeout_s=90))
        pilot.flying = False  # hands off the sticks (hovering), still present
        assert pilot.error is None, pilot.error
        shown = pg.page.wait_for_function("""() => {  // read in one go: HUD and overlays
            const d = window.__ac3d, p = document.getElementById("prompt");
            // the suggestion message and the next state message arrive apart: wait for both
            if (!(d.suggestion && d.suggestion.active && d.world.preview !== null &&
                  !p.classList.contains("hidden") && p.dataset.state === "suggesting"))
                return null;
            return { shape: d.suggestion.shape, state: p.dataset.state, text: p.textContent,
                     markers: d.world.changePointCount };
        }""", timeout=20000).json_value()
        assert shown["shape"] in CLASS_HUES
        assert shown["state"] == "suggesting" and shown["shape"] in shown["text"]
        assert shown["markers"] >= 1  # change points drawn
        assert st["probabilities"] is not None
        overlays = pg.js("""() => { const w = window.__ac3d.world;
            return { trimmed: w.preview.geometry.drawRange.start,
                     through: w.preview.children[0].material.depthTest,
                     icon: w.icon.children[0].children[0].children[0].material.depthTest,
                     dots: w.changePoints.material.sizeAttenuation }; }""")
        # the preview starts ahead of the drone, shows through obstacles, the icon is drawn
        # over them, and change points keep their size on screen
        assert overlays == {"trimmed": overlays["trimmed"] or -1, "through": False,
                            "icon": False, "dots": False} and overlays["trimmed"] > 0
        if os.environ.get("AC3D_SCREENSHOTS"):  # README: larger, FPV and chase views
            _readme_shot(pg, "fly_suggestion.png")
        pg.page.keyboard.press("Enter")
        ap = _explained(pg, lambda: _wait_state(srv, lambda s: s["assistant"] == "autopilot"))
        assert ap["completion_id"] > 0
        pg.wait("window.__ac3d.completion && window.__ac3d.completion.active && "
                "window.__ac3d.world.completion !== null && "
                "document.getElementById('prompt').dataset.state === 'autopilot'")
        p0 = ap["position"]
        moved = _explained(pg, lambda: _wait_state(
            srv, lambda s: s["assistant"] == "autopilot" and
            np.hypot(s["position"][0] - p0[0], s["position"][1] - p0[1]) > 1.0))
        assert moved["pilot_active"]  # the autopilot flies while the pilot holds still
        if os.environ.get("AC3D_SCREENSHOTS"):
            _readme_shot(pg, "fly_autopilot_chase.png", views=1)
        assert pg.errors == []
    finally:
        pilot.stop()


@pytest.mark.slow
def test_demo_ui_shows_the_suggestion_and_the_autopilot_in_the_hud(tmp_path, open_page):
    """``demo --ui``: the page only watches (its sticks stay centred); the HUD shows the
    demo pilot's suggestion, then the autopilot flying its completion."""
    from fly_helpers import DemoServer, free_port

    from autocomplete3d.demo import DEMO_SEED

    srv = DemoServer(free_port(), DEMO_SEED, tmp_path / "demo", "--no-manual").start()
    try:
        pg = open_page(srv.url)
        assert pg.js("window.__ac3d.hello.scene.primitives.map((p) => p.kind)") == ["box"]
        prompt = """(want) => {  // read in one go: the HUD prompt and the overlays
            const d = window.__ac3d, p = document.getElementById("prompt");
            if (p.classList.contains("hidden") || p.dataset.state !== want) return null;
            return { text: p.textContent, suggestion: d.suggestion && d.suggestion.active ?
                     d.suggestion.shape : null, preview: d.world.preview !== null,
                     completion: d.world.completion !== null,
                     markers: d.world.changePointCount };
        }"""
        shown = pg.page.wait_for_function(prompt, arg="suggesting",
                                          timeout=90_000).json_value()
        assert shown["suggestion"] == "box" and "box" in shown["text"] and shown["preview"]
        assert shown["markers"] >= 1  # change points drawn
        flying = pg.page.wait_for_function(prompt, arg="autopilot", timeout=30_000).json_value()
        assert flying["completion"]
        st = srv.state()
        assert st["assistant"] in ("autopilot", "manual")  # accepted by the demo's pilot
        assert st["counters"]["accepts"] == 0  # no accept came from the page
        assert pg.errors == []
    finally:
        srv.stop()


def _fill_tlx(pg: Page, ratings: dict[str, int]) -> None:
    for name, value in ratings.items():
        pg.page.fill(f"#tlx-{name}", str(value))
        assert pg.js(f"document.getElementById('tlx-{name}-value').textContent") == str(value)


def test_study_in_the_browser_from_participant_id_to_study_complete(tmp_path, open_page):
    """``fly --study``: the operator enters a participant id in the page; the trial is flown
    both ways (a simulated participant at the sticks over its own WebSocket, the page only
    watching), each flight followed by the NASA-TLX form filled in the page; a reload
    resumes; the files on disk hold it all and ``study analyze`` reports it."""
    import json
    import subprocess
    import sys

    from fly_helpers import StudyPilot, StudyServer, free_port

    root = tmp_path / "study"
    srv = StudyServer(free_port(), 0, root, "--study-trials", "1",
                      "--study-revolutions", "0.25").start()
    pilot = StudyPilot(srv.port, root).start()
    first_ratings = {"mental_demand": 70, "physical_demand": 35, "temporal_demand": 50,
                     "performance": 20, "effort": 60, "frustration": 15}
    second_ratings = {"mental_demand": 30, "physical_demand": 10, "temporal_demand": 25,
                      "performance": 10, "effort": 25, "frustration": 5}
    try:
        pg = open_page(srv.url, query="?observer")
        pg.wait("window.__ac3d.study && window.__ac3d.study.phase === 'participant'")
        assert pg.page.is_visible("#study-pid") and not pg.page.is_visible("#rec")
        pg.page.fill("#study-pid", "bad id")  # refused in the page
        pg.page.click("#study-join-go")
        assert "participant id" in pg.page.inner_text("#study-error")
        pg.js("window.__ac3d.send(window.__ac3d.builders.study_join('-x'))")  # and by the server
        pg.wait("document.getElementById('study-error').textContent.includes('must be 1-64')")
        pg.page.fill("#study-pid", "P42")
        pg.page.click("#study-join-go")
        pg.wait("window.__ac3d.study.phase === 'briefing'")
        study = pg.js("window.__ac3d.study")
        first = study["condition"]
        head = pg.page.inner_text("#study-head")
        assert "P42" in head and "Trial 1 of 1" in head and first.upper() in head
        assert study["shape"] in pg.page.inner_text("#study-text")
        assert pg.page.inner_text("#study-error") == ""
        kinds = pg.js("window.__ac3d.hello.scene.primitives.map((p) => p.kind)")
        assert kinds == [study["shape"]]  # the trial's scene is drawn

        for k, ratings in enumerate((first_ratings, second_ratings)):
            pg.page.click("#study-start")
            pg.wait("window.__ac3d.study.phase === 'flying'")
            assert pg.page.is_visible("#study-strip") and not pg.page.is_visible("#study")
            pg.wait("window.__ac3d.study.phase === 'tlx'", timeout_s=120)
            assert pilot.error is None
            assert pg.page.is_visible("#study-tlx")
            _fill_tlx(pg, ratings)
            if k == 1:  # the pairwise weights: refused until all 15 are answered
                pg.page.check("#study-weights")
                pg.page.check("input[name='pair-0'][value='mental_demand']")
                pg.page.click("#study-tlx-go")
                assert "answer all 15 pairs" in pg.page.inner_text("#study-error")
                pairs = pg.js("window.__ac3d.study.pairs")
                for i, pair in enumerate(pairs):
                    pg.page.check(f"input[name='pair-{i}'][value='{pair.split('|')[1]}']")
            pg.page.click("#study-tlx-go")
            if k == 0:
                pg.wait("window.__ac3d.study.phase === 'briefing'")
                pg.page.reload()  # a reload resumes at the next step
                pg.wait("window.__ac3d && window.__ac3d.study && "
                        "window.__ac3d.study.phase === 'briefing'")
                second = pg.js("window.__ac3d.study.condition")
                assert second != first and pg.page.is_visible("#study-start")
        pg.wait("window.__ac3d.study.phase === 'complete'")
        assert "Study complete for participant P42" in pg.page.inner_text("#study-text")
        assert pg.page.is_visible("#study-next")
        assert pg.errors == []
    finally:
        pilot.stop()
        srv.stop()

    pdir = root / "participants" / "P42"
    plan = json.loads((pdir / "plan.json").read_text())
    assert plan["participant_index"] == 0 and plan["trials"][0]["order"] == [first, second]
    for cond, ratings in ((first, first_ratings), (second, second_ratings)):
        out = json.loads((pdir / f"t1-{cond}.json").read_text())
        assert out["completed"] and out["condition"] == cond
        rows = (pdir / f"t1-{cond}.csv").read_text().splitlines()
        assert rows[0] == "t,x,y,z,autopilot" and len(rows) == out["samples"] + 1
        tlx = json.loads((pdir / f"t1-{cond}.tlx.json").read_text())
        assert tlx["ratings"] == {k: float(v) for k, v in ratings.items()}
    tlx = json.loads((pdir / f"t1-{second}.tlx.json").read_text())
    assert tlx["weights"]["mental_demand"] == 0 and tlx["weights"]["frustration"] == 5
    assert tlx["weighted"] == pytest.approx(
        sum(tlx["weights"][k] * v for k, v in second_ratings.items()) / 15)
    done = subprocess.run([sys.executable, "-m", "autocomplete3d", "study", "analyze",
                           str(root)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads((root / "report" / "summary.json").read_text())
    assert (summary["kind"], summary["pairs"], summary["tlx"]["forms"]) == ("human", 1, 2)
    assert "NASA-TLX" in (root / "report" / "report.md").read_text()
