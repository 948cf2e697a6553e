"""Flying the page from the keyboard as a person would, in a real browser (Debian's chromium).

A closed-loop key-press driver (:class:`fly_helpers.KeyboardPilot`) approaches a cylinder,
strafes round it with D, keeps it centred with Q/E and its distance with W/S, reading only the
HUD's words (the DOM) and, for the drone's pose, ``/api/state`` as a second screen would. Over
five scenes: a suggestion within 20 s of the orbit's start on at least four, the cylinder
accepted with Enter and completed, a key press taking over, and words on the HUD for every
state. Then the study flow: participant id, briefing, a flight flown by keys, the NASA-TLX
form refusing untouched sliders.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from fly_helpers import HUD_JS, FlyServer, KeyboardPilot, StudyServer, free_port

from autocomplete3d.sim.world import Scene

CHROMIUM = "/usr/bin/chromium"
pytestmark = [pytest.mark.browser, pytest.mark.slow]
sync_api = pytest.importorskip("playwright.sync_api")

ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-component-update",
        "--no-first-run", "--disable-sync"]
VIEWPORT = {"width": 480, "height": 360}
#: Scenes (``--primitives 1``) whose one object is a cylinder, and the keys' settings.
SEEDS = (11, 21, 23, 27, 30)
KEYS = "?keyspeed=6&keyyaw=30"
#: Most orbit time (s, flight time) before a suggestion, and how many scenes must make it.
SUGGEST_WITHIN_S = 20.0
MIN_SUGGESTED = 4


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _page(browser, url: str):
    ctx = browser.new_context(viewport=VIEWPORT)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("console", lambda msg: msg.type == "error" and errors.append(msg.text))
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(url)
    page.wait_for_function("window.__ac3d && window.__ac3d.state && "
                           "window.__ac3d.world.frames > 2", timeout=30_000)
    return ctx, page, errors


def _server(seed: int, root: Path) -> FlyServer:
    # a generous input timeout: under CPU load the page's inputs can stall for a while
    return FlyServer(free_port(), seed, root / f"rec{seed}", "--primitives", "1",
                     "--input-timeout-s", "3.0")


def _fly_one(browser, srv: FlyServer, seed: int, take_over: bool) -> dict:
    """One scene: orbit the cylinder by keys; accept its suggestion, then let the autopilot
    complete it or take over with a key. Returns what happened and the HUD's log."""
    prim = Scene.random(seed, n=1).primitives[0]
    assert prim.kind.value == "cylinder"
    ctx, page, errors = _page(browser, srv.url + "/" + KEYS)
    pilot = KeyboardPilot(page, srv, prim.base_center[:2], max(5.0, prim.radius + 3.0))
    out = {"seed": seed, "suggested_after_s": None, "accepted": False, "ended": None,
           "errors": errors}
    try:
        pilot.observe()
        for _ in range(600):  # until the page's first input reaches the server (a hover before)
            if not pilot.hud["headline"].startswith("No input"):
                break
            pilot.observe()
        assert pilot.hud["headline"].startswith("Watching")
        assert pilot.hud["badge"] == "MANUAL"

        def offered_or_late(hud, st):
            late = (pilot.orbit_start_s is not None
                    and st["flight_time_s"] - pilot.orbit_start_s > SUGGEST_WITHIN_S + 15.0)
            return hud["state"] == "suggesting" or late

        while True:
            hud = pilot.fly(offered_or_late, timeout_s=120.0)
            if hud["state"] != "suggesting":
                break  # no suggestion well past the limit: the HUD says why (in the log)
            after = pilot.state["flight_time_s"] - pilot.orbit_start_s
            out["suggested_after_s"] = out["suggested_after_s"] or after
            assert "% sure" in hud["headline"] and "Enter accepts" in hud["detail"]
            if hud["headline"].startswith("Circling a cylinder?"):
                break
            pilot.press("Backspace")  # the wrong shape: refused, fly on
            pilot.fly(lambda h, s: h["notice_kind"] == "withdrawn", timeout_s=20.0)
        if hud["state"] != "suggesting":
            return out
        pilot.release()
        pilot.press("Enter")
        hud = pilot.watch(lambda h, s: h["state"] == "autopilot", timeout_s=20.0)
        out["accepted"] = True
        assert hud["headline"].startswith("Autopilot completing the cylinder orbit")
        assert hud["badge"] == "AUTOPILOT"
        t_ap = pilot.state["flight_time_s"]
        if take_over:
            hud = pilot.watch(lambda h, s: s["flight_time_s"] > t_ap + 1.5
                              or h["state"] != "autopilot", timeout_s=30.0)
            assert hud["state"] == "autopilot", pilot.log[-3:]
            page.keyboard.down("KeyS")  # back off: a key takes over
            try:
                hud = pilot.watch(lambda h, s: h["notice_kind"] == "taken_over", timeout_s=20.0)
            finally:
                page.keyboard.up("KeyS")
            out["ended"] = "taken_over"
        else:
            hud = pilot.watch(lambda h, s: h["notice_kind"] == "completed", timeout_s=90.0)
            out["ended"] = "completed"
        assert hud["state"] == "manual" and hud["badge"] == "MANUAL"
        assert hud["headline"].startswith("Watching")
        return out
    finally:
        pilot.release()
        out["log"] = pilot.log
        ctx.close()


def test_keyboard_orbits_are_suggested_accepted_and_completed(browser, tmp_path):
    import threading

    servers = [_server(seed, tmp_path) for seed in SEEDS]
    servers[0].start()
    results = []
    try:
        for i, (seed, srv) in enumerate(zip(SEEDS, servers, strict=True)):
            starting = None
            if i + 1 < len(SEEDS):  # the next scene's server starts while this one flies
                starting = threading.Thread(target=servers[i + 1].start, daemon=True)
                starting.start()
            done = sum(r["ended"] == "completed" for r in results)
            taken = any(r["ended"] == "taken_over" for r in results)
            results.append(_fly_one(browser, srv, seed, take_over=not taken and done >= 2))
            srv.stop()
            if starting is not None:
                starting.join(timeout=60)
    finally:
        for s in servers:
            s.stop()
    summary = [(r["seed"], r["suggested_after_s"], r["ended"]) for r in results]
    print("seed, orbit time to the suggestion (s), end:", summary)
    in_time = [r for r in results
               if r["suggested_after_s"] is not None and r["suggested_after_s"] <= SUGGEST_WITHIN_S]
    assert len(in_time) >= MIN_SUGGESTED, summary
    assert all(r["accepted"] and r["ended"] for r in results if r["suggested_after_s"]), summary
    assert sum(r["ended"] == "completed" for r in results) >= MIN_SUGGESTED - 1, summary
    assert sum(r["ended"] == "taken_over" for r in results) == 1, summary
    for r in results:
        states = {h["state"] for _t, h in r["log"]}
        assert all(h["headline"] for _t, h in r["log"])  # words on the HUD at every change
        if r["ended"]:
            assert {"manual", "suggesting", "autopilot"} <= states, (r["seed"], states)
            kinds = {h["notice_kind"] for _t, h in r["log"]}
            assert r["ended"] in kinds
        else:  # no suggestion: the HUD said why nothing was offered
            assert any(h["detail"] for _t, h in r["log"]), (r["seed"], r["log"][-3:])
        # while watching, the HUD said how far round the orbit the pilot was
        watched = [h["headline"] for _t, h in r["log"] if "flown round a centre" in h["headline"]]
        assert watched, r["seed"]
        assert r["errors"] == [], r["errors"]


# --------------------------------------------------------------------------- the study
def _boxes_overlap(a: dict, b: dict) -> bool:
    return not (a["x"] + a["width"] <= b["x"] or b["x"] + b["width"] <= a["x"]
                or a["y"] + a["height"] <= b["y"] or b["y"] + b["height"] <= a["y"])


def _class_share(png: bytes) -> tuple[float, float]:
    """Share of the canvas in the object's colours (any class) and of sky."""
    import io

    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB").resize((160, 120)), dtype=float)
    r, g, b = (rgb[..., i] for i in range(3))
    mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1), 0.0)
    sky = (np.abs(r - 0xA9) < 14) & (np.abs(g - 0xCB) < 14) & (np.abs(b - 0xE8) < 14)
    vivid = (sat > 0.45) & (mx > 50) & ~sky
    return float(vivid.mean()), float(sky.mean())


def test_study_flown_by_keyboard_from_participant_id_to_the_form(browser, tmp_path):
    root = tmp_path / "study"
    srv = StudyServer(free_port(), 0, root, "--study-trials", "1", "--study-revolutions", "0.2",
                      "--input-timeout-s", "3.0").start()
    try:
        ctx, page, errors = _page(browser, srv.url + "/" + KEYS)
        page.wait_for_function("document.getElementById('study-pid') && "
                               "!document.getElementById('study').classList.contains('hidden')")
        page.fill("#study-pid", "K01")
        page.click("#study-join-go")
        page.wait_for_function("document.getElementById('study-start').offsetParent !== null")
        text = page.inner_text("#study-text")
        clearance = page.inner_text("#clearance")
        assert f"clearance on the HUD at about {clearance} m" in text  # one number, both places
        if "climbing" in text or "descending" in text:
            assert "m per revolution as you go" in text
        hints = page.evaluate("document.getElementById('hud-bottom-right').textContent")
        assert "R record" not in hints and "X reset" not in hints and "Enter accept" in hints
        # the briefing shows the object whole, not a wall in front of the camera
        page.evaluate("document.getElementById('hud').style.visibility = 'hidden'")
        frames = page.evaluate("window.__ac3d.world.frames")
        page.wait_for_function(f"window.__ac3d.world.frames > {frames + 3}")
        vivid, sky = _class_share(page.locator("#view canvas").screenshot())
        page.evaluate("document.getElementById('hud').style.visibility = 'visible'")
        assert 0.01 < vivid < 0.5 and sky > 0.15, (vivid, sky)

        plan = json.loads((root / "participants" / "K01" / "plan.json").read_text())
        task = plan["trials"][0]["task"]
        for _flight in range(2):  # both conditions of the trial, each followed by the form
            page.click("#study-start")
            page.wait_for_function("document.getElementById('study-strip').offsetParent !== null")
            strip = page.locator("#study-strip").bounding_box()
            vr = page.locator("#VRButton").bounding_box()
            assert strip and vr and not _boxes_overlap(strip, vr), (strip, vr)
            _fly_study_flight(page, srv, task)
            page.wait_for_function("document.getElementById('study-tlx').offsetParent !== null",
                                   timeout=30_000)
            page.click("#study-tlx-go")  # every slider untouched: refused
            assert "rate every scale" in page.inner_text("#study-error")
            page.fill("#tlx-effort", "35")
            page.click("#study-tlx-go")  # still five untouched: refused, naming them
            err = page.inner_text("#study-error")
            assert "Mental demand" in err and "Effort" not in err
            assert page.is_visible("#study-tlx")
            for name, value in (("mental_demand", 60), ("physical_demand", 25),
                                ("temporal_demand", 40), ("performance", 50),
                                ("frustration", 10)):
                page.fill(f"#tlx-{name}", str(value))
            page.click("#study-tlx-go")
            page.wait_for_function("document.getElementById('study-start').offsetParent || "
                                   "document.getElementById('study-next').offsetParent")
        assert "Study complete for participant K01" in page.inner_text("#study-text")
        assert errors == []
        ctx.close()
    finally:
        srv.stop()
    tlx = sorted((root / "participants" / "K01").glob("t1-*.tlx.json"))
    assert len(tlx) == 2
    assert json.loads(tlx[0].read_text())["ratings"]["performance"] == 50.0


def _fly_study_flight(page, srv, task: dict) -> None:
    """Fly the study's orbit by keys until the form is due: round the primitive's axis in the
    task's direction at the distance of the start."""
    prim = task["primitive"]
    centre = prim["pose"]["position"][:2]
    st = srv.state()
    dist = math.hypot(st["position"][0] - centre[0], st["position"][1] - centre[1])
    pilot = KeyboardPilot(page, srv, centre, dist)
    pilot.orbit_start_s = st["flight_time_s"]  # at the start already: orbit at once
    strafe = "KeyD" if task["direction"] > 0 else "KeyA"

    def tlx_due(hud, state) -> bool:  # the form shows: the flight is over
        return page.evaluate("document.getElementById('study-tlx').offsetParent !== null")

    pilot.strafe = strafe
    try:
        pilot.fly(tlx_due, timeout_s=120.0)
    finally:
        pilot.release()
    assert page.evaluate(HUD_JS)["headline"]
