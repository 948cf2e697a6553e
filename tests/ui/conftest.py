"""Fixtures of the UI tests: a real ``autocomplete3d fly`` server process on a free port."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest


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

    def start(self, timeout_s: float = 30.0) -> FlyServer:
        cmd = [sys.executable, "-m", "autocomplete3d", "fly", "--no-browser",
               "--port", str(self.port), "--seed", str(self.seed),
               "--record-dir", str(self.record_dir), *self.extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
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


@pytest.fixture
def fly_server(tmp_path: Path) -> Iterator:
    """Factory ``fly_server(seed=3, *extra_args) -> FlyServer`` (stopped after the test)."""
    servers: list[FlyServer] = []

    def make(seed: int = 3, *extra: str) -> FlyServer:
        s = FlyServer(free_port(), seed, tmp_path / "recordings", *extra).start()
        servers.append(s)
        return s

    yield make
    for s in servers:
        s.stop()


@pytest.fixture(scope="module")
def shared_fly_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FlyServer]:
    """One server (seed 3) shared by the tests of a module."""
    s = FlyServer(free_port(), 3, tmp_path_factory.mktemp("recordings")).start()
    yield s
    s.stop()
