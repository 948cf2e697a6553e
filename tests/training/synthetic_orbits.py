"""Small synthetic orbit datasets written through the real dataset writer (for fast tests).

Noisy constant-speed flights round a circle (cylinder), a shrinking climbing circle (cone)
or a square (box), with their true orbit angle; several pilots with different speeds and
sample rates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from autocomplete3d.dataset.io import MotionWriter, init_dataset
from autocomplete3d.geometry.arc import cumulative_arc_length
from autocomplete3d.training.prepare import PrefixConfig
from autocomplete3d.types import SHAPES

#: ``TrainConfig`` settings of a seconds-long training run on these datasets.
TINY_TRAIN = dict(
    epochs=3, patience=3, length=64, conv_channels=8, hidden_size=8, batch_size=32, lr=1e-2,
    prefixes=PrefixConfig(detectors=("thesis",), max_changepoints=2, n_random=1),
    workers=1, progress=False, seed=3,
)  # fmt: skip


def orbit_flight(kind: int, rng: np.random.Generator, rate_hz: float, speed: float):
    """(t, velocity, position, orbit_angle) of one noisy orbit of class ``kind``."""
    turns = rng.uniform(1.0, 1.25)
    phi = np.linspace(0.0, turns * 2 * np.pi, 4000)
    size = rng.uniform(2.0, 5.0)
    if kind == 2:
        r = size / np.maximum(np.abs(np.cos(phi)), np.abs(np.sin(phi)))
        z = np.zeros_like(phi)
    elif kind == 1:
        r = size * (1.0 - 0.5 * phi / phi[-1])
        z = 0.6 * size * phi / phi[-1]
    else:
        r = np.full_like(phi, size)
        z = rng.choice([-0.3, 0.0, 0.3]) * phi
    direction = rng.choice([-1.0, 1.0])
    p = np.column_stack([r * np.cos(phi), direction * r * np.sin(phi), z])
    s = cumulative_arc_length(p)
    t = np.arange(0.0, s[-1] / speed, 1.0 / rate_hz)
    pos = np.column_stack([np.interp(t * speed, s, p[:, k]) for k in range(3)])
    vel = np.gradient(pos, t, axis=0) + rng.normal(0.0, 0.05 * speed, pos.shape)
    angle = np.interp(t * speed, s, phi)
    return t, vel, pos, angle


def write_dataset(root: Path, n_pilots: int = 6, per_pilot: int = 6, seed: int = 0) -> Path:
    """A dataset directory of ``n_pilots * per_pilot`` motions, classes balanced per pilot."""
    rng = np.random.default_rng(seed)
    init_dataset(root, seed=seed, n=n_pilots * per_pilot, source="sim")
    k = 0
    for p in range(n_pilots):
        rate, speed = rng.uniform(10.0, 30.0), rng.uniform(0.8, 2.0)
        for j in range(per_pilot):
            kind = j % 3
            t, v, pos, angle = orbit_flight(kind, rng, rate, speed)
            with MotionWriter(
                root, f"m{k:04d}", SHAPES[kind], source="sim", pilot_id=f"pilot{p}",
                sample_rate_hz=rate,
            ) as w:  # fmt: skip
                w.write_flight(t, v, pos, angle)
            k += 1
    return root
