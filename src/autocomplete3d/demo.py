"""The demo: one headless assisted flight round a primitive, its timeline, metrics, plot and log.

:func:`run_demo` flies a simulated pilot round a box, cone or cylinder with the assistant in
the loop (:func:`~autocomplete3d.sim.assisted.fly_assisted`): the pilot starts the orbit, the
assistant suggests, the pilot accepts (or rejects a wrong suggestion and flies on), the
autopilot completes the orbit and the vehicle hovers. The same task is also flown by hand
(:func:`~autocomplete3d.sim.runner.fly`, same pilot and seed) for the metrics table. It
writes ``flight.png`` (3D plot), ``flight.jsonl`` (JSON Lines log) and, when the ``mcap``
package is installed, ``flight.mcap`` (opens in Foxglove) to ``out``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autocomplete3d.assistant import AssistantConfig, AssistantState, EventKind
from autocomplete3d.flightlog import FlightLogWriter, have_mcap
from autocomplete3d.metrics import FlightMetrics, flight_metrics
from autocomplete3d.sim.assisted import STATE_CODES, AssistedFlight, PilotBehaviour, fly_assisted
from autocomplete3d.sim.orbits import OrbitTask, random_task
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.vehicle import PRESETS, TUM_SIMULATOR, VehicleParams
from autocomplete3d.sim.world import Box, Cone, Cylinder, Scene, random_primitive
from autocomplete3d.types import SHAPES, parse_shape

__all__ = ["DEFAULT_OUT", "DemoResult", "run_demo", "serve_demo", "demo_task", "format_timeline",
           "format_metrics", "plot_flight", "write_flight_log"]

#: Where the demo writes when no ``out`` is given.
DEFAULT_OUT = Path("out") / "demo"


@dataclass(frozen=True, eq=False)
class DemoResult:
    """What :func:`run_demo` produced.

    Parameters
    ----------
    flight : the assisted flight.  manual : metrics of the same task flown by hand (or None).
    metrics : metrics of the assisted flight.  timeline : printable lines.
    png, log, mcap : the files written (None where not written).
    """

    flight: AssistedFlight
    metrics: FlightMetrics
    manual: FlightMetrics | None
    timeline: tuple[str, ...]
    png: Path | None
    log: Path | None
    mcap: Path | None

    @property
    def completed(self) -> bool:
        """Whether a completion was flown to its end without a collision."""
        return (EventKind.COMPLETED.value in self.flight.event_kinds()
                and not self.flight.collided)

    def report(self) -> str:
        """The timeline, the metrics table and the output paths, as printed by the CLI."""
        lines = [*self.timeline, "", format_metrics(self.metrics, self.manual), ""]
        outs = [p for p in (self.png, self.log, self.mcap) if p is not None]
        if outs:
            lines.append("Wrote " + ", ".join(str(p) for p in outs))
        return "\n".join(lines)


def demo_task(seed: int, shape: str):
    """The demo's primitive (at the origin, upright) and a level-or-climbing task round it."""
    sh = parse_shape(shape)
    rng = np.random.default_rng([int(seed), SHAPES.index(sh)])
    prim = random_primitive(rng, sh, [0.0, 0.0, 0.0])
    return random_task(rng, prim, revolutions=1.0)


def _describe(prim: Any) -> str:
    if isinstance(prim, Cylinder):
        return f"cylinder r={prim.radius:.1f} m h={prim.height:.1f} m"
    if isinstance(prim, Cone):
        return f"cone r={prim.base_radius:.1f} m h={prim.height:.1f} m"
    return f"box {prim.size_x:.1f} x {prim.size_y:.1f} x {prim.size_z:.1f} m"


def _xyz(p: np.ndarray) -> str:
    return f"({p[0]:+.1f}, {p[1]:+.1f}, {p[2]:.1f}) m"


def format_timeline(flight: AssistedFlight) -> tuple[str, ...]:
    """Readable timeline lines: change points, suggestions with probabilities, events."""
    t0 = float(flight.t[0])
    rows: list[tuple[float, int, str]] = [(t0, 0, f"manual flight starts at "
                                                f"{_xyz(flight.position[0])}")]
    for i, (t, p) in enumerate(flight.change_points, start=1):
        rows.append((t, 1, f"change point {i} at {_xyz(p)}"))
    for t, s in flight.suggestions:
        probs = ", ".join(f"{k} {v:.2f}" for k, v in s.probabilities.items())
        rows.append((t, 2, f"suggestion: {s.shape.value} ({probs}), shown at "
                           f"{s.display_angle_deg} deg"))
    for e in flight.events:
        if e.kind == EventKind.SUGGESTED:
            continue  # shown as the suggestion line above
        rows.append((e.t, 3, f"{e.kind}: {e.state_from} -> {e.state_to}: {e.reason}"))
    hover = flight.in_state(AssistantState.MANUAL) & (np.linalg.norm(flight.velocity, axis=1)
                                                        < 0.1)
    done = [e.t for e in flight.events if e.kind == EventKind.COMPLETED]
    if done:
        after = np.flatnonzero(hover & (flight.t >= done[-1]))
        if after.size:
            k = int(after[0])
            rows.append((float(flight.t[k]), 4,
                         f"hovering at {_xyz(flight.position[k])}, "
                         f"{np.linalg.norm(flight.velocity[k]):.2f} m/s"))
    if flight.collided:
        rows.append((float(flight.t[-1]), 5, "COLLISION"))
    rows.sort(key=lambda r: (r[0], r[1]))
    return tuple(["Timeline", "   t [s]  what"]
                 + [f"{t - t0:8.2f}  {text}" for t, _, text in rows])


def format_metrics(assisted: FlightMetrics, manual: FlightMetrics | None = None) -> str:
    """A metrics table: assisted (and manual) time, distance, smoothness, minimum clearance."""
    def fmt(m: FlightMetrics | None, name: str) -> str:
        if m is None:
            return "-"
        v = getattr(m, name)
        return "-" if v is None else f"{v:.2f}"

    def change(name: str) -> str:
        a = getattr(assisted, name)
        m = None if manual is None else getattr(manual, name)
        if a is None or m is None or m == 0 or name == "min_clearance_m":
            return ""
        return f"{100.0 * (a - m) / m:+.0f} %"

    names = [("time [s]", "duration_s"), ("distance [m]", "distance_m"),
             ("smoothness [rad]", "smoothness_rad"), ("min clearance [m]", "min_clearance_m")]
    head = f"{'Metrics':<20}{'manual':>10}{'assisted':>10}{'change':>10}"
    lines = [head]
    for label, name in names:
        lines.append(f"{label:<20}{fmt(manual, name):>10}{fmt(assisted, name):>10}"
                     f"{change(name):>10}".rstrip())
    lines.append(f"(smoothness: total turning of the path resampled every "
                 f"{assisted.spacing_m:g} m; clearance: airframe to obstacle; assisted: the "
                 "completion is flown at cruise speed)")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- plot
def _primitive_mesh(prim: Any, n: int = 40) -> list[np.ndarray]:
    """World polylines (k, 3) outlining a primitive: rings and generators (or box edges)."""
    lines = []
    if isinstance(prim, Box):
        hx, hy, hz = 0.5 * prim.size_x, 0.5 * prim.size_y, prim.size_z
        c = np.array([[x, y] for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))])
        for z in (0.0, hz):
            lines.append(np.column_stack([c, np.full(len(c), z)]))
        for x, y in c[:4]:
            lines.append(np.array([[x, y, 0.0], [x, y, hz]]))
    else:
        r0 = prim.radius if isinstance(prim, Cylinder) else prim.base_radius
        h = prim.height
        th = np.linspace(0, 2 * math.pi, n)
        for z in np.linspace(0.0, h, 6):
            r = r0 if isinstance(prim, Cylinder) else r0 * (1.0 - z / h)
            lines.append(np.column_stack([r * np.cos(th), r * np.sin(th), np.full(n, z)]))
        for a in np.linspace(0, 2 * math.pi, 12, endpoint=False):
            r1 = r0 if isinstance(prim, Cylinder) else 0.0
            lines.append(np.array([[r0 * math.cos(a), r0 * math.sin(a), 0.0],
                                   [r1 * math.cos(a), r1 * math.sin(a), h]]))
    return [prim.pose.world_from_local(q) for q in lines]


def plot_flight(flight: AssistedFlight, path: str | Path) -> Path:
    """Write a 3D PNG of ``flight``: obstacles, manual part, suggestions, autopilot part."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    for prim in flight.scene.primitives:
        for k, q in enumerate(_primitive_mesh(prim)):
            ax.plot(q[:, 0], q[:, 1], q[:, 2], color="0.55", lw=0.7,
                    label=f"obstacle ({prim.kind.value})" if k == 0 else None)
    p = flight.position
    auto = flight.state == STATE_CODES[AssistantState.AUTOPILOT]
    manual = ~auto
    for mask, color, name in ((manual, "tab:blue", "pilot (manual)"),
                              (auto, "tab:green", "autopilot")):
        shown = False
        # Draw each run of samples in this mode as its own line (joined to the next sample).
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            continue
        breaks = np.flatnonzero(np.diff(idx) > 1)
        for run in np.split(idx, breaks + 1):
            stop = min(run[-1] + 2, len(p))
            q = p[run[0]:stop]
            ax.plot(q[:, 0], q[:, 1], q[:, 2], color=color, lw=2.0,
                    label=None if shown else name)
            shown = True
    for i, (_, s) in enumerate(flight.suggestions):
        q = s.preview
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color="tab:orange", lw=1.2, ls="--",
                label=f"suggestion ({s.shape.value})" if i == 0 else None)
    if flight.change_points:
        c = np.array([cp for _, cp in flight.change_points])
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], marker="x", s=60, color="tab:red",
                   label="change points")
    ax.scatter(*p[0], marker="o", s=40, color="k", label="start")
    ax.scatter(*p[-1], marker="s", s=40, color="tab:green", label="hover")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    lo, hi = p.min(axis=0), p.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float((hi - lo).max()) + 1.0
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(0.0, max(hi[2] + 1.0, 2.0 * half))
    ax.set_title(f"{flight.task.shape.value} orbit, seed {flight.seed}: pilot, suggestion, "
                 "autopilot")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------ log
def write_flight_log(flight: AssistedFlight, path: str | Path, mcap_path: str | Path | None = None,
                     metrics: FlightMetrics | None = None) -> Path:
    """Write ``flight`` as a JSON Lines log (and MCAP if ``mcap_path``); returns the path."""
    import json

    names = {v: k.value for k, v in STATE_CODES.items()}
    header = {"seed": flight.seed, "vehicle": flight.vehicle, "shape": flight.task.shape.value,
              "scene": json.loads(flight.scene.to_json()), "pilot": flight.pilot.to_dict(),
              "state_codes": {k.value: v for k, v in STATE_CODES.items()}}
    with FlightLogWriter(path, header, mcap_path=mcap_path) as log:
        items: list[tuple[float, int, str, dict]] = []
        for i in range(len(flight)):
            pc = flight.pilot_command[i]
            items.append((float(flight.t[i]), 0, "sample", {
                "t": flight.t[i], "position": flight.position[i], "velocity": flight.velocity[i],
                "yaw": flight.yaw[i], "command": flight.command[i],
                "pilot": None if np.isnan(pc).any() else pc,
                "state": names[int(flight.state[i])]}))
        for t, cp in flight.change_points:
            items.append((t, 1, "change_point", {"t": t, "position": cp}))
        for t, s in flight.suggestions:
            items.append((t, 2, "suggestion", {
                "t": t, "shape": s.shape.value, "probabilities": s.probabilities,
                "preview": s.preview, "display_angle_deg": s.display_angle_deg,
                "display_axis": s.display_axis, "reliable": s.reliable, "reason": s.reason}))
        for e in flight.events:
            items.append((e.t, 3, "event", {"t": e.t, "kind": str(e.kind),
                                            "from": str(e.state_from), "to": str(e.state_to),
                                            "reason": e.reason}))
        for t, c in flight.completions:
            items.append((t, 4, "completion", {"t": t, "path": c}))
        for _, _, kind, rec in sorted(items, key=lambda r: (r[0], r[1])):
            log.write(kind, rec)
        if metrics is not None:
            log.write("metrics", {"t": float(flight.t[-1]), **metrics.to_dict(),
                                  "collided": flight.collided})
    return Path(path)


# ----------------------------------------------------------------------------- demo
#: The demo's default seed: a typical box flight. Over box seeds 1-8 the assisted flight took
#: 0.79-0.99 of the manual time (median 0.91; seed 1: 0.91). Seed 0's box is offered only
#: 0.2 rev before the end, once its fourth side is flown (too late to be worth it), so that
#: flight is all by hand.
DEMO_SEED = 1


def run_demo(
    seed: int = DEMO_SEED,
    shape: str = "box",
    out: str | Path | None = DEFAULT_OUT,
    *,
    vehicle: VehicleParams | str = TUM_SIMULATOR,
    skill: Skill | str = Skill.INTERMEDIATE,
    recogniser: Any = None,
    config: AssistantConfig | None = None,
    behaviour: PilotBehaviour | None = None,
    compare_manual: bool = True,
    mcap: bool | None = None,
) -> DemoResult:
    """Fly the demo and write its outputs to ``out`` (``None``: write nothing).

    Parameters
    ----------
    seed : seeds the primitive, the task, the pilot and the vehicle.
    shape : ``"cylinder"``, ``"cone"`` or ``"box"`` (default: the box, which the shipped
        classifier recognises surely; cylinders and cones often stay below the recogniser's
        threshold 0.9, or their fit is not reliable before the end, and are flown by hand).
    out : output directory (created).
    vehicle : a :class:`VehicleParams` or a preset name.
    skill : the simulated pilot's skill.
    recogniser : the assistant's recogniser (default: the shipped model).
    config, behaviour : assistant settings; how the pilot answers.
    compare_manual : also fly the task by hand for the metrics table.
    mcap : write ``flight.mcap`` (default: when the ``mcap`` package is installed).
    """
    task, pilot, scene, vehicle = _setup(seed, shape, vehicle, skill)
    flight = fly_assisted(task, pilot, scene=scene, vehicle_params=vehicle, seed=int(seed),
                          config=config, recogniser=recogniser, behaviour=behaviour)
    manual = _manual_metrics(task, pilot, scene, vehicle, int(seed)) if compare_manual else None
    return _result(flight, manual, out, mcap)


def _setup(seed: int, shape: str, vehicle: VehicleParams | str, skill: Skill | str
           ) -> tuple[OrbitTask, PilotParams, Scene, VehicleParams]:
    """The demo's task, pilot, scene (its primitive alone) and vehicle; ValueError if bad."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(vehicle, str):
        if vehicle not in PRESETS:
            raise ValueError(f"unknown vehicle {vehicle!r}; expected one of {sorted(PRESETS)}")
        vehicle = PRESETS[vehicle]
    task = demo_task(int(seed), shape)
    return task, PilotParams.preset(skill), Scene((task.primitive,)), vehicle


def _manual_metrics(task: OrbitTask, pilot: PilotParams, scene: Scene, vehicle: VehicleParams,
                    seed: int) -> FlightMetrics:
    """Metrics of the same task flown by hand (same pilot and seed)."""
    mf = fly(task, pilot, vehicle_params=vehicle, scene=scene, seed=seed)
    return flight_metrics(mf.t, mf.position, scene, vehicle.radius_m)


def _result(flight: AssistedFlight, manual: FlightMetrics | None, out: str | Path | None,
            mcap: bool | None) -> DemoResult:
    """Timeline and metrics of ``flight``, and its files written to ``out`` (unless None)."""
    metrics = flight.metrics()
    pilot = flight.pilot
    head = (f"autocomplete3d demo: seed {flight.seed}, {_describe(flight.task.primitive)}, "
            f"{pilot.skill.value} pilot at {pilot.sample_rate_hz:g} Hz, {flight.vehicle}")
    timeline = (head, "", *format_timeline(flight))
    png = log = mcap_path = None
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        png = plot_flight(flight, out / "flight.png")
        want_mcap = have_mcap() if mcap is None else bool(mcap)
        mcap_path = out / "flight.mcap" if want_mcap else None
        log = write_flight_log(flight, out / "flight.jsonl", mcap_path, metrics)
    return DemoResult(flight=flight, metrics=metrics, manual=manual, timeline=timeline,
                      png=png, log=log, mcap=mcap_path)


def serve_demo(
    seed: int = DEMO_SEED,
    shape: str = "box",
    out: str | Path | None = DEFAULT_OUT,
    *,
    vehicle: VehicleParams | str = TUM_SIMULATOR,
    skill: Skill | str = Skill.INTERMEDIATE,
    recogniser: Any = None,
    config: AssistantConfig | None = None,
    behaviour: PilotBehaviour | None = None,
    compare_manual: bool = True,
    mcap: bool | None = None,
    port: int = 8765,
    open_browser: bool = True,
    on_finish: Callable[[DemoResult], Any] | None = None,
) -> None:
    """The demo in the browser: ``autocomplete3d fly``'s server on 127.0.0.1:``port`` flying
    the demo's scene, with the demo's simulated pilot at the sticks (server-side).

    The parameters are those of :func:`run_demo`; the assistant, the pilot, its answers, the
    seeds and the integration rate are the headless demo's, and the assistant is stepped
    synchronously, so the run is the headless one (until someone at the page presses keys:
    a non-centred stick takes over, as a pilot would). When the run ends (hovering), a
    thread writes the files to ``out`` and calls ``on_finish`` with the :class:`DemoResult`
    (default: print its report); the server serves until interrupted (blocking).
    """
    from autocomplete3d.assistant import Assistant
    from autocomplete3d.ui.scripted import ScriptedPilot
    from autocomplete3d.ui.server import serve
    from autocomplete3d.ui.session import FlySession, SessionConfig

    if not 0 < int(port) < 65536:
        raise ValueError(f"port must be in 1..65535; got {port!r}")
    task, pilot, scene, vehicle = _setup(seed, shape, vehicle, skill)
    manual = _manual_metrics(task, pilot, scene, vehicle, int(seed)) if compare_manual else None
    assistant = Assistant(vehicle, scene=scene, config=config, seed=int(seed),
                          recogniser=recogniser)
    report = on_finish or (lambda res: print(res.report(), flush=True))

    def finished(flight: AssistedFlight) -> None:  # on the server's loop: hand off, return
        import threading

        threading.Thread(target=lambda: report(_result(flight, manual, out, mcap)),
                         name="demo-report", daemon=True).start()

    scripted = ScriptedPilot(task, pilot, scene=scene, vehicle_params=vehicle, seed=int(seed),
                             behaviour=behaviour, on_finish=finished)
    record_dir = Path(out) / "recordings" if out is not None else Path("recordings")
    session_config = SessionConfig(
        seed=int(seed), scene=scene, vehicle=vehicle, sim_rate_hz=100.0, state_rate_hz=25.0,
        record_dir=str(record_dir), pilot_id="demo-pilot", threaded_assistant=False)
    session = FlySession(session_config, pipeline=assistant, scripted=scripted)
    model = "the shipped model" if recogniser is None else "the given recogniser"
    session.assistant_info = f"assistant with {model}; the demo's simulated pilot flies"
    print(f"autocomplete3d demo: seed {seed}, {_describe(task.primitive)}; the simulated pilot "
          "flies, keys take over; Ctrl-C ends", flush=True)
    serve(session, port=int(port), open_browser=open_browser)
