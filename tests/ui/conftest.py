"""Fixtures of the UI tests: real ``autocomplete3d fly`` server processes on free ports."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fly_helpers import FlyServer, free_port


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
