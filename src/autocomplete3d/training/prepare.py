"""Dataset motions -> training examples for the classifier.

The classifier is used on *partial* motions: streaming, the recogniser predicts after the
2nd change point and again at later ones. So each motion gives several examples, all
prefixes of its velocity commands (views, not copies):

* ``"changepoint"`` -- the prefix up to each change point from the 2nd on, for each detector
  of :data:`autocomplete3d.changepoints.DETECTORS` named in the config (what the recogniser
  will see);
* ``"random"`` -- prefixes ending at a random orbit angle in ``[min_orbit_rad, max_orbit_rad]``
  (from the motion's ``orbit_angle`` truth; from the time fraction when it has none);
* ``"whole"`` -- the whole motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from autocomplete3d.types import SHAPES, parse_shape

PREFIX_KINDS: tuple[str, ...] = ("changepoint", "random", "whole")


@dataclass(frozen=True)
class PrefixConfig:
    """Which prefixes of a motion become training examples.

    Parameters
    ----------
    detectors : tuple of str
        Names in :data:`autocomplete3d.changepoints.DETECTORS` ("thesis", "turn"); empty for
        no change-point prefixes.
    max_changepoints : int
        At most this many change-point prefixes per detector (the 2nd, 3rd, ... change point).
    n_random : int
        Random-angle prefixes per motion.
    min_orbit_rad, max_orbit_rad : float
        Range of the orbit angle at which random prefixes end, rad.
    whole : bool
        Include the whole motion.
    min_samples : int
        Shorter prefixes are skipped.
    """

    detectors: tuple[str, ...] = ("thesis", "turn")
    max_changepoints: int = 4
    n_random: int = 2
    min_orbit_rad: float = math.radians(120.0)
    max_orbit_rad: float = math.radians(360.0)
    whole: bool = True
    min_samples: int = 10

    def __post_init__(self) -> None:
        from autocomplete3d.changepoints import DETECTORS

        dets = tuple(self.detectors)
        for name in dets:
            if name not in DETECTORS:
                raise ValueError(
                    f"unknown detector {name!r}; expected one of {', '.join(DETECTORS)}"
                )
        object.__setattr__(self, "detectors", dets)
        for name in ("max_changepoints", "n_random", "min_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        if not (
            0.0 < self.min_orbit_rad <= self.max_orbit_rad and math.isfinite(self.max_orbit_rad)
        ):
            raise ValueError(
                "need 0 < min_orbit_rad <= max_orbit_rad, got "
                f"{self.min_orbit_rad!r}, {self.max_orbit_rad!r}"
            )
        if not (dets and self.max_changepoints) and not self.n_random and not self.whole:
            raise ValueError("this PrefixConfig selects no prefixes at all")


@dataclass(frozen=True, eq=False)
class Examples:
    """Training examples: prefixes of motions with their labels and provenance.

    Attributes
    ----------
    sequences : tuple of np.ndarray
        ``(m_i, 3)`` velocity commands, world m/s (read-only views into the motions).
    labels : np.ndarray
        ``(k,)`` class indices in :data:`types.SHAPES` order.
    motion_ids, pilot_ids, kinds : tuple of str
        Source motion, its pilot, and the prefix kind (:data:`PREFIX_KINDS`).
    changepoint_rank : np.ndarray
        ``(k,)`` int: for change-point prefixes the rank of the change point (2 = 2nd) and
        ``detectors`` index in ``detector``; 0 otherwise.
    detector : tuple of str
        Detector name for change-point prefixes, "" otherwise.
    orbit_rad : np.ndarray
        ``(k,)`` orbit angle travelled at the end of the prefix, rad (NaN when unknown).
    """

    sequences: tuple[np.ndarray, ...]
    labels: np.ndarray
    motion_ids: tuple[str, ...]
    pilot_ids: tuple[str, ...]
    kinds: tuple[str, ...]
    changepoint_rank: np.ndarray
    detector: tuple[str, ...]
    orbit_rad: np.ndarray

    def __post_init__(self) -> None:
        k = len(self.sequences)
        for name in ("labels", "changepoint_rank", "orbit_rad"):
            if len(getattr(self, name)) != k:
                raise ValueError(f"{name} has {len(getattr(self, name))} entries, expected {k}")
        for name in ("motion_ids", "pilot_ids", "kinds", "detector"):
            if len(getattr(self, name)) != k:
                raise ValueError(f"{name} has {len(getattr(self, name))} entries, expected {k}")
        bad = set(self.kinds) - set(PREFIX_KINDS)
        if bad:
            raise ValueError(f"unknown prefix kinds {sorted(bad)}")

    def __len__(self) -> int:
        return len(self.sequences)

    def subset(self, mask) -> Examples:
        """The examples where boolean ``mask`` (k,) is true."""
        idx = np.flatnonzero(np.asarray(mask, dtype=bool))
        return Examples(
            sequences=tuple(self.sequences[i] for i in idx),
            labels=self.labels[idx],
            motion_ids=tuple(self.motion_ids[i] for i in idx),
            pilot_ids=tuple(self.pilot_ids[i] for i in idx),
            kinds=tuple(self.kinds[i] for i in idx),
            changepoint_rank=self.changepoint_rank[idx],
            detector=tuple(self.detector[i] for i in idx),
            orbit_rad=self.orbit_rad[idx],
        )

    def motion_weights(self) -> np.ndarray:
        """``(k,)`` weights so that every motion weighs 1 in total whatever its prefix count."""
        ids, inverse, counts = np.unique(
            np.asarray(self.motion_ids), return_inverse=True, return_counts=True
        )
        return 1.0 / counts[inverse]


def _detect_indices(detector_names: tuple[str, ...], t: np.ndarray, v: np.ndarray):
    """The change points a streaming recogniser with each detector finds (stream indices;
    the turn detector in its array form, 20x faster than stepping it)."""
    from autocomplete3d.recognise import RecogniserConfig, change_points_of

    return [list(change_points_of(t, v, RecogniserConfig(detector=name)))
            for name in detector_names]


def _detect_job(args):
    return _detect_indices(*args)


def changepoint_indices(
    motions: Sequence,
    detectors: tuple[str, ...],
    *,
    stop_rad: float | None = None,
    workers: int = 1,
) -> list[list[list[int]]]:
    """Change-point sample indices of each motion for each named detector.

    ``stop_rad`` truncates each motion where its orbit angle first exceeds it (later change
    points are not needed; detection costs per sample). ``workers > 1`` uses processes.
    """
    jobs = []
    for m in motions:
        t, v = np.asarray(m.t, float), np.asarray(m.velocity, float)
        end = len(t)
        if stop_rad is not None and getattr(m, "orbit_angle", None) is not None:
            over = np.flatnonzero(np.abs(np.asarray(m.orbit_angle)) > stop_rad)
            if len(over):
                end = int(over[0]) + 1
        jobs.append((detectors, t[:end], v[:end]))
    if not detectors:
        return [[] for _ in motions]
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(_detect_job, jobs, chunksize=max(1, len(jobs) // (8 * workers))))
    return [_detect_job(j) for j in jobs]


def _end_at_angle(orbit: np.ndarray | None, n: int, angle: float, total_rad: float) -> int:
    """Exclusive end index of the prefix whose orbit angle first reaches ``angle``."""
    if orbit is not None:
        reached = np.flatnonzero(np.abs(orbit) >= angle)
        return int(reached[0]) + 1 if len(reached) else n
    return max(1, int(round(n * min(1.0, angle / total_rad))))


def examples_from_motions(
    motions: Sequence,
    config: PrefixConfig | None = None,
    *,
    seed: int = 0,
    workers: int = 1,
) -> Examples:
    """Training examples from dataset motions.

    Parameters
    ----------
    motions : sequence of Motion
        Each with ``id, shape, t (n,), velocity (n, 3), orbit_angle (n,) or None, pilot_id``.
    config : PrefixConfig, optional
        Which prefixes (defaults when omitted).
    seed : int
        Seeds the random-angle prefixes.
    workers : int
        Processes for change-point detection.

    Returns
    -------
    Examples
    """
    cfg = config or PrefixConfig()
    if len(motions) == 0:
        raise ValueError("no motions to build examples from")
    rng = np.random.default_rng(seed)
    cps = changepoint_indices(
        motions, cfg.detectors if cfg.max_changepoints else (), stop_rad=1.25 * cfg.max_orbit_rad,
        workers=workers,
    )  # fmt: skip
    seqs, labels, mids, pids, kinds, ranks, dets, angles = [], [], [], [], [], [], [], []

    def add(m, v, label, kind, end, orbit, rank=0, det=""):
        if end < cfg.min_samples:
            return
        view = v[:end]
        view.flags.writeable = False
        seqs.append(view)
        labels.append(label)
        mids.append(str(m.id))
        pids.append(str(m.pilot_id))
        kinds.append(kind)
        ranks.append(rank)
        dets.append(det)
        angles.append(float(abs(orbit[end - 1])) if orbit is not None else math.nan)

    for m, motion_cps in zip(motions, cps, strict=True):
        v = np.array(m.velocity, dtype=float)  # one private copy; prefixes are views of it
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"motion {m.id!r}: velocity must be (n, 3), got {v.shape}")
        n = len(v)
        label = SHAPES.index(parse_shape(m.shape))
        orbit = getattr(m, "orbit_angle", None)
        orbit = None if orbit is None else np.asarray(orbit, dtype=float)
        total = float(abs(orbit[-1])) if orbit is not None else 2.0 * math.pi
        for name, idx in zip(cfg.detectors, motion_cps, strict=True):
            for rank, i in enumerate(idx[1 : 1 + cfg.max_changepoints], start=2):
                add(m, v, label, "changepoint", i + 1, orbit, rank, name)
        for _ in range(cfg.n_random):
            angle = rng.uniform(cfg.min_orbit_rad, cfg.max_orbit_rad)
            end = _end_at_angle(orbit, n, angle, total)
            add(m, v, label, "random", end, orbit)
        if cfg.whole:
            add(m, v, label, "whole", n, orbit)
    if not seqs:
        raise ValueError(
            f"no prefix of at least {cfg.min_samples} samples in {len(motions)} motions"
        )
    return Examples(
        sequences=tuple(seqs),
        labels=np.asarray(labels, dtype=np.int64),
        motion_ids=tuple(mids),
        pilot_ids=tuple(pids),
        kinds=tuple(kinds),
        changepoint_rank=np.asarray(ranks, dtype=np.int64),
        detector=tuple(dets),
        orbit_rad=np.asarray(angles, dtype=float),
    )
