"""Helpers of the ROS tests: a free port, waiting for a master, stopping process groups,
and helper processes whose JSON lines can be awaited (no sleeps as synchronisation)."""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import xmlrpc.client
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).parent
SRC = HERE.parents[1] / "src"

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_master(uri: str, proc: subprocess.Popen, timeout_s: float) -> None:
    """Until the master at ``uri`` answers (or ``proc`` died, or ``timeout_s`` passed)."""
    deadline = time.monotonic() + timeout_s
    proxy = xmlrpc.client.ServerProxy(uri)
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"roscore exited with {proc.returncode} before its master answered")
        try:
            code, _, _ = proxy.getSystemState("/pytest")
            if code == 1:
                return
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"no ROS master at {uri} after {timeout_s:.0f} s")
        time.sleep(0.05)  # polling a server that cannot notify us


def stop_group(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """SIGINT the process group, then SIGKILL it if it is still there after ``timeout_s``."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout_s)


class Proc:
    """A helper subprocess whose stdout JSON lines are queued as they arrive."""

    def __init__(self, args: list[str], env: dict, *, stderr_path: Path,
                 stdin: bool = True) -> None:
        self.stderr_path = stderr_path
        self._err = open(stderr_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=self._err,
                                     stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                                     text=True, bufsize=1, start_new_session=True)
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                self.lines.put(json.loads(line))
            except json.JSONDecodeError:
                self.lines.put({"ev": "text", "text": line.rstrip()})
        self.lines.put(None)

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def mark(self) -> int:
        """A position in the lines seen so far, for :meth:`wait_for`'s ``since``."""
        return len(self.seen)

    def wait_for(self, pred: Callable[[dict], bool], timeout_s: float, what: str,
                 since: int | None = None) -> dict:
        """The first line from now on (or from the :meth:`mark` ``since``: lines on different
        topics arrive in no fixed order) for which ``pred`` holds; fails after ``timeout_s``."""
        if since is not None:
            for d in self.seen[since:]:
                if pred(d):
                    return d
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}; "
                                     f"stderr: {self.stderr_tail()}")
            try:
                d = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            if d is None:
                self.lines.put(None)
                raise AssertionError(f"the process ended while waiting for {what}; "
                                     f"stderr: {self.stderr_tail()}")
            self.seen.append(d)
            if pred(d):
                return d

    def stderr_tail(self, n: int = 2000) -> str:
        self._err.flush()
        return self.stderr_path.read_text()[-n:]

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("quit")
            except (BrokenPipeError, OSError):
                pass
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                stop_group(self.proc)
        self._err.close()


def python() -> str:
    return sys.executable
