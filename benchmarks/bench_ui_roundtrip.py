"""Round trips of ``autocomplete3d fly`` on loopback, and the jitter of its fixed-rate loop.

Starts the real server (``python -m autocomplete3d fly --no-browser``), connects one
WebSocket client and measures, over N probes each:

* input -> state: an ``input`` with sequence number k is sent at a random phase to the
  state broadcasts; the clock stops at the first ``state`` whose ``ack_seq`` >= k (the state
  now reflects that input). This includes waiting for the next broadcast (30 Hz), so about
  half a state period (17 ms) is expected on top of the transport.
* ping -> pong: the transport and message handling alone.
* the server loop's wake-up lateness (jitter) and step time, from its own counters.

Usage: ``python benchmarks/bench_ui_roundtrip.py [--n 300] [--sim-rate-hz 60]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
from websockets.sync.client import connect

from autocomplete3d.ui import messages as m


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(port: int, seed: int, sim_rate: float, model: str | None) -> subprocess.Popen:
    extra = ["--model", model] if model else []
    proc = subprocess.Popen(
        [sys.executable, "-m", "autocomplete3d", "fly", "--no-browser", "--port", str(port),
         "--seed", str(seed), "--sim-rate-hz", str(sim_rate), "--record-dir", "/tmp/ac3d_bench",
         *extra],
        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    for _ in range(300):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/protocol.json", timeout=1).read()
            return proc
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


def _row(name: str, ms: np.ndarray) -> str:
    p50, p99 = np.percentile(ms, [50, 99])
    return f"| {name:<22} | {len(ms):>5} | {p50:>8.2f} | {p99:>8.2f} | {ms.max():>8.2f} |"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300, help="probes per measurement")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--sim-rate-hz", type=float, default=60.0)
    ap.add_argument("--model", default=None, help="classifier for the assistant (fly --model)")
    args = ap.parse_args()
    port = _free_port()
    proc = _start(port, args.seed, args.sim_rate_hz, args.model)
    try:
        with connect(f"ws://127.0.0.1:{port}/ws") as ws:
            hello = m.parse_server(ws.recv(timeout=10))
            time.sleep(1.0)  # let the loop settle
            input_ms, ping_ms = [], []
            rng = np.random.default_rng(args.seed)
            for k in range(1, args.n + 1):
                axes = 0.3 if k % 2 else -0.3
                time.sleep(rng.uniform(0.0, 1.0 / 30.0))  # random phase to the broadcasts
                t0 = time.perf_counter()
                ws.send(m.dumps(m.Input(seq=k, forward=axes, left=0, up=0, yaw=0)))
                while True:
                    d = json.loads(ws.recv(timeout=10))
                    if d["type"] == "state" and d["ack_seq"] >= k:
                        break
                input_ms.append((time.perf_counter() - t0) * 1e3)
            for k in range(args.n):
                t0 = time.perf_counter()
                ws.send(m.dumps(m.Ping(nonce=k)))
                while True:
                    d = json.loads(ws.recv(timeout=10))
                    if d["type"] == "pong" and d["nonce"] == k:
                        break
                ping_ms.append((time.perf_counter() - t0) * 1e3)
            while True:
                d = json.loads(ws.recv(timeout=10))
                if d["type"] == "state":
                    counters = d["counters"]
                    break
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    print(f"autocomplete3d fly round trips on loopback: python {platform.python_version()}, "
          f"{os.cpu_count()} cores, sim {args.sim_rate_hz:g} Hz, state 30 Hz, seed {args.seed}; "
          f"{hello.assistant}")
    print()
    print("| measurement            |     n |  p50 ms  |  p99 ms  |  max ms  |")
    print("|------------------------|-------|----------|----------|----------|")
    print(_row("input -> state", np.array(input_ms)))
    print(_row("ping -> pong", np.array(ping_ms)))
    print()
    print(f"server loop over its last {min(600, int(counters['ticks']))} ticks: wake-up lateness "
          f"p50 {counters['jitter_p50_ms']:.2f} ms, p99 {counters['jitter_p99_ms']:.2f} ms, "
          f"max {counters['jitter_max_ms']:.2f} ms; step p99 {counters['step_p99_ms']:.2f} ms; "
          f"overruns {int(counters['overruns'])}; dropped messages {int(counters['dropped'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
