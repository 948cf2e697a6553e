"""Only the server's own page may drive the drone: foreign origins and hosts are refused."""

from __future__ import annotations

import http.client

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from autocomplete3d.ui import messages as m
from autocomplete3d.ui.server import LocalOnly, _host_name, _origin


def _http_status(port: int, path: str, host: str) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers={"Host": host})
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


def _ws(port: int, **kw):
    return connect(f"ws://127.0.0.1:{port}/ws", open_timeout=10, **kw)


def test_the_page_itself_connects(fly_server):
    srv = fly_server(3)
    with _ws(srv.port, origin=f"http://127.0.0.1:{srv.port}") as ws:
        assert m.parse_server(ws.recv(timeout=10)).type == "hello"
    with _ws(srv.port, origin=f"http://localhost:{srv.port}") as ws:
        assert m.parse_server(ws.recv(timeout=10)).type == "hello"
    status, body = _http_status(srv.port, "/", f"localhost:{srv.port}")
    assert status == 200 and b"<html" in body.lower()


def test_a_foreign_origin_gets_nothing_and_is_logged_once(fly_server):
    srv = fly_server(3)
    for _ in range(2):
        with pytest.raises(InvalidStatus) as err:
            _ws(srv.port, origin="http://evil.example.com")
        assert err.value.response.status_code == 403
        # nothing of the session was sent: no hello, no scene
        assert b"hello" not in (err.value.response.body or b"")
    # another page on the same machine but another port is another origin
    with pytest.raises(InvalidStatus):
        _ws(srv.port, origin="http://127.0.0.1:1")
    proc = srv.proc
    srv.stop()
    out = proc.stdout.read().decode()
    assert out.count("refused a connection from origin 'http://evil.example.com'") == 1, out


def test_a_foreign_host_is_refused_over_http_and_websocket(fly_server):
    srv = fly_server(3)
    for path in ("/", "/api/state", "/protocol.json", "/static/js/app.js"):
        status, body = _http_status(srv.port, path, f"rebind.example.com:{srv.port}")
        assert status == 403, path
        assert b"scene" not in body and b"state" not in body
    with pytest.raises(InvalidStatus) as err:
        _ws(srv.port, additional_headers={"Host": "rebind.example.com"},
            origin="http://rebind.example.com")
    assert err.value.response.status_code == 403


def test_allow_origin_accepts_the_named_origin_only(fly_server):
    srv = fly_server(3, "--allow-origin", "http://10.0.0.5:8765")
    with _ws(srv.port, origin="http://10.0.0.5:8765") as ws:
        assert m.parse_server(ws.recv(timeout=10)).type == "hello"
    with pytest.raises(InvalidStatus):
        _ws(srv.port, origin="http://10.0.0.5:9999")
    status, _ = _http_status(srv.port, "/", "10.0.0.5:8765")
    assert status == 200


def test_origin_and_host_parsing():
    assert _host_name("127.0.0.1:8765") == "127.0.0.1"
    assert _host_name("[::1]:8765") == "::1"
    assert _host_name("LocalHost") == "localhost"
    assert _host_name("http://user@Evil.com:80") == "evil.com"
    assert _origin("HTTP://10.0.0.5:8765/") == "http://10.0.0.5:8765"
    with pytest.raises(ValueError, match="not an http"):
        _origin("file:///etc/passwd")
    mw = LocalOnly(app=None, port=8765, allowed_origins=("https://headset.local:8443",))
    ok = {"type": "websocket", "headers": [(b"host", b"127.0.0.1:8765"),
                                           (b"origin", b"http://127.0.0.1:8765")]}
    assert mw.why_refused(ok) is None
    bad = {"type": "websocket", "headers": [(b"host", b"127.0.0.1:8765"),
                                            (b"origin", b"null")]}
    assert mw.why_refused(bad) == "origin 'null'"
    assert mw.why_refused({"type": "http", "headers": [(b"host", b"headset.local")]}) is None
    assert mw.why_refused({"type": "http", "headers": []}) == "host ''"
