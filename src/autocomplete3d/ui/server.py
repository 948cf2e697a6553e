"""HTTP + WebSocket server of ``autocomplete3d fly``: translates messages, holds no logic.

One asyncio task runs the :class:`~autocomplete3d.ui.session.FlySession` at its fixed rate
(whatever the browsers do) and broadcasts ``state`` at the state rate; each WebSocket gets
``hello`` on connect and sends client messages, which are validated and handed to the
session. A bad message is dropped, counted and answered with an ``error`` message; a slow
client loses old ``state`` messages rather than stalling the loop.

Only the page itself may drive the drone: HTTP requests must name one of the server's own host
names (``127.0.0.1``, ``localhost``, ``[::1]``, or what ``--allow-origin`` names) in their
``Host`` header, which stops DNS rebinding, and a WebSocket is accepted only from the server's
own origin or one named by ``--allow-origin`` (e.g. a headset reaching it over port forwarding),
so a script on another site the pilot has open cannot connect. A refused request gets HTTP 403
(a WebSocket is refused in its handshake, or closed with 1008 once open) and is logged once per
origin or host.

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
from urllib.parse import urlsplit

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


#: Host names the server always answers to (a loopback server's own names).
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def _host_name(value: str) -> str:
    """The host name of a ``Host`` header or an origin, lower case, without port or brackets."""
    netloc = urlsplit(value).netloc if "://" in value else value
    host = netloc.rsplit("@", 1)[-1]
    if host.startswith("["):  # IPv6 literal
        return host[1:host.find("]")].lower() if "]" in host else ""
    return host.split(":", 1)[0].lower()


def _origin(value: str) -> str:
    """An origin in canonical form: ``scheme://host[:port]``, lower case, no trailing slash."""
    parts = urlsplit(value.strip().lower())
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise ValueError(f"not an http(s) origin: {value!r} (expected e.g. http://10.0.0.5:8765)")
    return f"{parts.scheme}://{parts.netloc}"


class LocalOnly:
    """ASGI middleware refusing requests from elsewhere (see the module docstring).

    ``port`` is the server's own port: its own origins are ``http://<local host>:<port>``;
    ``allowed_origins`` are further origins accepted deliberately, whose host names are then
    accepted in ``Host`` headers too.
    """

    def __init__(self, app, port: int, allowed_origins: tuple[str, ...] = ()) -> None:
        self.app = app
        self.allowed_origins = frozenset(_origin(o) for o in allowed_origins)
        self.hosts = frozenset(LOCAL_HOSTS) | {_host_name(o) for o in self.allowed_origins}
        own = {f"http://{h}:{port}" for h in ("127.0.0.1", "localhost", "[::1]")}
        self.origins = frozenset(own) | self.allowed_origins
        self.refused: set[str] = set()

    def _headers(self, scope) -> dict[str, str]:
        return {k.decode("latin-1").lower(): v.decode("latin-1")
                for k, v in scope.get("headers", [])}

    def why_refused(self, scope) -> str | None:
        """The reason ``scope`` is refused, or None when it may go on."""
        headers = self._headers(scope)
        host = headers.get("host", "")
        if _host_name(host) not in self.hosts:
            return f"host {host!r}"
        origin = headers.get("origin")
        if scope["type"] == "websocket" and origin is not None:
            try:
                if _origin(origin) not in self.origins:
                    return f"origin {origin!r}"
            except ValueError:
                return f"origin {origin!r}"
        return None

    def _log_once(self, what: str) -> None:
        if what not in self.refused:
            self.refused.add(what)
            print(f"autocomplete3d fly: refused a connection from {what} (not this server's "
                  "own page; `fly --allow-origin ORIGIN` accepts another deliberately)",
                  flush=True)

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        why = self.why_refused(scope)
        if why is None:
            await self.app(scope, receive, send)
            return
        self._log_once(why)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008})
            return
        body = b"refused: this server answers only its own page\n"
        await send({"type": "http.response.start", "status": 403,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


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


def create_app(session: FlySession, port: int = 8765,
               allowed_origins: tuple[str, ...] = ()) -> FastAPI:
    """The FastAPI app serving ``session`` on ``port``; its loop runs while the app is up.

    Requests from elsewhere than the server's own page (or ``allowed_origins``) are refused
    (:class:`LocalOnly`).
    """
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
    app.add_middleware(LocalOnly, port=port, allowed_origins=tuple(allowed_origins))
    return app


def serve(session: FlySession, host: str = "127.0.0.1", port: int = 8765,
          open_browser: bool = True, allowed_origins: tuple[str, ...] = ()) -> None:
    """Run the server until interrupted (blocking); ``allowed_origins`` as in create_app."""
    import threading
    import webbrowser

    import uvicorn

    url = f"http://{host}:{port}/"
    app = create_app(session, port=port, allowed_origins=allowed_origins)
    config = uvicorn.Config(app, host=host, port=port, log_level="warning",
                            ws_max_size=m.MAX_CLIENT_MESSAGE_BYTES * 4)
    server = uvicorn.Server(config)
    print(f"autocomplete3d fly: serving {url} (scene seed {session.config.seed}; "
          f"{session.assistant_info})", flush=True)
    if open_browser:
        threading.Timer(1.0, lambda: webbrowser.open(url)).start()
    server.run()
