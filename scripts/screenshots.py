"""Write the README's screenshots of the fly page's HUD states to docs/img/.

Flies ``autocomplete3d fly`` (a one-cylinder scene) from the keyboard in Debian's chromium,
with the tests' closed-loop key-press pilot (tests/ui/fly_helpers.py), and captures the page
at 640x480 in each state the HUD words: ``hud_watching.png`` (how far round the orbit),
``hud_offer.png`` (the offer and its confidence), ``hud_autopilot.png`` (the completion being
flown) and ``hud_notice.png`` (the notice after the completion). Needs playwright and
/usr/bin/chromium. Usage: ``python scripts/screenshots.py [--seed 11] [--out docs/img]``.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ui"))

from fly_helpers import FlyServer, KeyboardPilot, free_port  # noqa: E402

from autocomplete3d.sim.world import Scene  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--seed", type=int, default=11, help="scene seed (one primitive, a cylinder)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img", help="output directory")
    ap.add_argument("--chromium", default="/usr/bin/chromium", help="chromium executable")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    prim = Scene.random(args.seed, n=1).primitives[0]
    if prim.kind.value != "cylinder":
        raise SystemExit(f"--seed {args.seed}: the scene's object is a {prim.kind.value}, "
                         "not a cylinder")
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        srv = FlyServer(free_port(), args.seed, Path(tmp), "--primitives", "1",
                        "--input-timeout-s", "3.0").start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
                page = browser.new_page(viewport={"width": 640, "height": 480})
                page.goto(srv.url + "/?keyspeed=6&keyyaw=30")
                page.wait_for_function("window.__ac3d && window.__ac3d.state && "
                                       "window.__ac3d.world.frames > 2", timeout=30_000)
                pilot = KeyboardPilot(page, srv, prim.base_center[:2], max(5.0, prim.radius + 3))

                def shot(name: str) -> None:
                    page.screenshot(path=str(args.out / name))
                    print(f"wrote {args.out / name}: {pilot.hud['headline']}", flush=True)

                watched = {"shot": False}

                def offered(h, s) -> bool:
                    # the watching shot: once round far enough, best with a refusal's reason
                    far = re.search(r"Watching: (\d+)°", h["headline"])
                    if not watched["shot"] and far and int(far.group(1)) >= 90 and (
                            h["detail"] or int(far.group(1)) >= 150):
                        shot("hud_watching.png")
                        watched["shot"] = True
                    late = pilot.orbit_start_s is not None and \
                        s["flight_time_s"] - pilot.orbit_start_s > 40.0
                    return h["state"] == "suggesting" or late

                for _attempt in range(3):  # an orbit the assistant refuses: again from the start
                    if pilot.fly(offered, 120)["state"] == "suggesting":
                        break
                    pilot.release()
                    pilot.press("KeyX")
                    pilot.watch(lambda h, s: h["notice_kind"] == "reset", 20)
                    pilot.orbit_start_s = None
                else:
                    raise SystemExit("no suggestion in three orbits")
                shot("hud_offer.png")
                pilot.release()
                pilot.press("Enter")
                t0 = pilot.watch(lambda h, s: h["state"] == "autopilot", 20)
                assert t0
                start = pilot.state["flight_time_s"]
                pilot.watch(lambda h, s: s["flight_time_s"] > start + 3.0, 30)
                shot("hud_autopilot.png")
                pilot.watch(lambda h, s: h["notice_kind"] == "completed", 90)
                shot("hud_notice.png")
                browser.close()
        finally:
            srv.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
