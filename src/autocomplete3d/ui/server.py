"""HTTP + WebSocket server of ``autocomplete3d fly``: translates messages, holds no logic.

One asyncio task runs the :class:`~autocomplete3d.ui.session.FlySession` at its fixed rate
(whatever the browsers do) and broadcasts ``state`` at the state rate; each WebSocket gets
``hello`` on connect and sends client messages, which are validated and handed to the
session. A bad message is dropped, counted and answered with an ``error`` message; a slow
client loses old ``state`` messages rather than stalling the loop.

Routes: ``/`` the page, ``/static/*`` its files, ``/protocol.json`` the message schema,
``/api/state`` the latest state as JSON, ``/api/study`` where a study is (``fly --study``;
404 otherwise), ``/ws`` the WebSocket. The session is a
:class:`~autocomplete3d.ui.session.FlySession` or, in study mode, a
:class:`~autocomplete3d.ui.study.StudySession` (the same interface).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from autocomplete3d.ui import messages as m
from autocomplete3d.ui.session import FlySession

STATIC_DIR = Path(__file__).parent / "static"

#: Queued outgoing messages per client before old states are dropped.
CLIENT_QUEUE = 64

#: Wake-up lateness samples kept for the jitter statistics.
JITTER_WINDOW = 600


class LoopStats:
    """Wake-up lateness of the fixed-rate loop (ms): p50 / p99 / max over a window."""

    def __init__(self) -> None:
        self.late_ms: deque[float] = deque(maxlen=JITTER_WINDOW)
        self.overruns = 0
        self.step_ms: deque[float] = deque(maxlen=JITTER_WINDOW)

    def as_dict(self) -> dict[str, float]:
        late = np.asarray(self.late_ms or [0.0])
        step = np.asarray(self.step_ms or [0.0])
        return {
            "jitter_p50_ms": round(float(np.percentile(late, 50)), 3),
            "jitter_p99_ms": round(float(np.percentile(late, 99)), 3),
            "jitter_max_ms": round(float(late.max()), 3),
            "step_p99_ms": round(float(np.percentile(step, 99)), 3),
            "overruns": float(self.overruns),
        }


class _Client:
    def __init__(self, ws: WebSocket) -> None:
        self.ws = ws
        self.queue: asyncio.Queue[str] = asyncio.Queue(maxsize=CLIENT_QUEUE)
        self.dropped = 0

    def put(self, text: str, droppable: bool = False) -> None:
        if self.queue.full():
            if droppable:
                return
            with contextlib.suppress(asyncio.QueueEmpty):
                self.queue.get_nowait()
        self.queue.put_nowait(text)


class Hub:
    """The running session, its fixed-rate loop and the connected clients."""

    def __init__(self, session: FlySession) -> None:
        self.session = session
        self.clients: set[_Client] = set()
        self.stats = LoopStats()
        self.last_state: dict[str, Any] | None = None
        self.dropped = 0
        self._task: asyncio.Task | None = None

    # ----------------------------------------------------------------------- loop
    async def run(self) -> None:
        """Step the session at ``sim_rate_hz`` and broadcast; never returns."""
        loop = asyncio.get_running_loop()
        cfg = self.session.config
        period = 1.0 / cfg.sim_rate_hz
        every = max(1, round(cfg.sim_rate_hz / cfg.state_rate_hz))
        deadline = loop.time()
        tick = 0
        while True:
            delay = deadline - loop.time()
            if delay > 0:
                await asyncio.sleep(delay)
            now = loop.time()
            late = now - deadline
            self.stats.late_ms.append(late * 1e3)
            if late > 5 * period:  # far behind (suspended?): skip, do not burst
                self.stats.overruns += 1
                deadline = now
            t0 = time.perf_counter()
            try:
                for msg in self.session.step():
                    self.broadcast(m.dumps(msg))
                if tick % every == 0:
                    self._send_state()
            except Exception as exc:  # noqa: BLE001 - the loop must outlive one bad tick
                self.session.counters["loop_errors"] = (
                    self.session.counters.get("loop_errors", 0) + 1)
                print(f"autocomplete3d fly: tick failed: {exc!r}", flush=True)
            self.stats.step_ms.append((time.perf_counter() - t0) * 1e3)
            tick += 1
            deadline += period

    def _send_state(self) -> None:
        extra = self.stats.as_dict()
        extra["clients"] = float(len(self.clients))
        extra["dropped"] = float(self.dropped)
        msg = self.session.state_message(extra)
        d = msg.to_dict()
        self.last_state = d
        text = m.dumps(msg)
        for c in list(self.clients):
            c.put(text, droppable=True)

    def broadcast(self, text: str) -> None:
        for c in list(self.clients):
            c.put(text)

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self.run())

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        self.session.close()

    # ----------------------------------------------------------------- connections
    async def serve(self, ws: WebSocket) -> None:
        """One WebSocket connection: hello, then receive until it closes."""
        await ws.accept()
        client = _Client(ws)
        client.put(m.dumps(self.session.hello()))
        for overlay in self.session.current_overlays():
            client.put(m.dumps(overlay))
        self.clients.add(client)
        sender = asyncio.get_running_loop().create_task(self._sender(client))
        try:
            while True:
                raw = await ws.receive()
                if raw["type"] == "websocket.disconnect":
                    break
                text = raw.get("text")
                if text is None:
                    self._drop(client, "binary messages are not part of the protocol")
                    continue
                try:
                    msg = m.parse_client(text)
                    replies = self.session.handle(msg)
                except ValueError as exc:
                    self._drop(client, str(exc))
                    continue
                for r in replies:
                    client.put(m.dumps(r))
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            self.clients.discard(client)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    def _drop(self, client: _Client, reason: str) -> None:
        client.dropped += 1
        self.dropped += 1
        client.put(m.dumps(m.ErrorMsg(message=reason[:300], dropped=client.dropped)))

    async def _sender(self, client: _Client) -> None:
        try:
            while True:
                text = await client.queue.get()
                await client.ws.send_text(text)
        except (WebSocketDisconnect, RuntimeError, OSError):
            self.clients.discard(client)


def create_app(session: FlySession) -> FastAPI:
    """The FastAPI app serving ``session``; its loop runs while the app is up."""
    hub = Hub(session)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        hub.start()
        try:
            yield
        finally:
            await hub.stop()

    app = FastAPI(title="autocomplete3d fly", lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.hub = hub

    @app.get("/")
    async def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/protocol.json")
    async def protocol() -> JSONResponse:
        return JSONResponse(m.schema())

    @app.get("/api/state")
    async def state() -> JSONResponse:
        return JSONResponse(hub.last_state or session.state_message().to_dict())

    @app.get("/api/study")
    async def study() -> JSONResponse:
        if not hasattr(session, "message"):
            return JSONResponse({"error": "this server runs no study"}, status_code=404)
        return JSONResponse(session.message().to_dict())

    @app.websocket("/ws")
    async def ws_endpoint(ws: WebSocket) -> None:
        await hub.serve(ws)

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    return app


def serve(session: FlySession, host: str = "127.0.0.1", port: int = 8765,
          open_browser: bool = True) -> None:
    """Run the server until interrupted (blocking)."""
    import threading
    import webbrowser

    import uvicorn

    url = f"http://{host}:{port}/"
    config = uvicorn.Config(create_app(session), host=host, port=port, log_level="warning",
                            ws_max_size=m.MAX_CLIENT_MESSAGE_BYTES * 4)
    server = uvicorn.Server(config)
    print(f"autocomplete3d fly: serving {url} (scene seed {session.config.seed}; "
          f"{session.assistant_info})", flush=True)
    if open_browser:
        threading.Timer(1.0, lambda: webbrowser.open(url)).start()
    server.run()
