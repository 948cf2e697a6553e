"""Recognise the motion type of velocity logs (``t,vx,vy,vz``): what ``predict`` prints.

Each log is streamed through the recogniser as if live (:func:`~autocomplete3d.recognise.
recognise_many`, decisions batched across logs), or with ``whole`` classified at once
(:func:`~autocomplete3d.recognise.classify_whole`, with the model's geometric evidence).
A result is ``{"file", "label", "probabilities", "decided_at", "change_points",
"abstention"}`` or ``{"file", "error"}`` (:mod:`autocomplete3d.per_file`). ``abstention``
(:class:`Abstention`, ``None`` with a label) says why a streamed log has none; it is not part
of the JSON line (:func:`~autocomplete3d.per_file.json_fields`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

#: Fewest files a worker process is given: a pool costs about 30 ms to start, and chunks of
#: fewer files about 10 % more CPU per file (smaller batches of decisions).
PREDICT_LEAST = 8
#: Detectors ``predict_files`` accepts (:class:`~autocomplete3d.recognise.RecogniserConfig`).
DETECTORS = ("turn", "thesis")


class Abstention(Enum):
    """Why a streamed log has no label."""

    #: The motion never reached the change point of the first decision: its probabilities
    #: are only the samples seen so far classified at once, no decision of the recogniser.
    NO_DECISION = "no decision: too few change points"
    #: The recogniser decided, but no decision reached its confidence threshold.
    UNSURE = "no decision reached the threshold"


def _as_dict(probs: np.ndarray) -> dict[str, float]:
    from autocomplete3d.types import SHAPES

    return {s.value: round(float(p), 6) for s, p in zip(SHAPES, probs, strict=True)}


def _whole(log, classifier, config) -> dict:
    from autocomplete3d.recognise import change_points_of, classify_whole
    from autocomplete3d.types import SHAPES

    probs = classify_whole(log.values, classifier, t=log.t, config=config)
    return {
        "label": SHAPES[int(probs.argmax())].value,
        "probabilities": _as_dict(probs),
        "decided_at": len(log) - 1,
        "change_points": list(change_points_of(log.t, log.values, config)),
        "abstention": None,
    }


def _streamed(logs: list, classifier, config) -> list[dict]:
    from autocomplete3d.recognise import classify_whole, recognise_many

    results = recognise_many([(log.t, log.values) for log in logs], classifier, config)
    out = []
    for log, result in zip(logs, results, strict=True):
        probs = result.probabilities
        if probs is None:
            probs = classify_whole(log.values, classifier)
        out.append({
            "label": None if result.label is None else result.label.value,
            "probabilities": _as_dict(probs),
            "decided_at": result.decided_at,
            "change_points": list(result.change_points),
            "abstention": abstention(result),
        })
    return out


def abstention(result) -> Abstention | None:
    """Why a :class:`~autocomplete3d.recognise.RecognitionResult` has no label (``None`` if
    it has one)."""
    if result.label is not None:
        return None
    return Abstention.NO_DECISION if result.probabilities is None else Abstention.UNSURE


def predict_files(
    paths: Sequence[str],
    *,
    whole: bool = False,
    model: str | Path | None = None,
    detector: str = "turn",
    workers: int | None = None,
    topic: str | None = None,
) -> Iterator[dict]:
    """The result of every velocity log in ``paths``, in input order, each chunk as soon as
    it is done.

    ``label`` is what the recogniser committed to (``None`` if it never did);
    ``probabilities`` are those of the committing decision, else of the last decision, else
    of the samples seen so far classified at once. With ``whole``, each entire motion is
    classified at once. ``model`` is a classifier directory (default: the shipped model),
    loaded here, once, before any worker forks; ``workers`` processes share the files
    (default: one per usable CPU, at least :data:`PREDICT_LEAST` files each); ``topic`` picks
    the topic of ULog, bag and MCAP files that hold several (:mod:`logformats`). The model and
    settings are checked before this returns; the files as they are read.
    """
    from functools import partial

    from autocomplete3d.logs import read_velocity_log
    from autocomplete3d.per_file import results_per_chunk
    from autocomplete3d.recognise import RecogniserConfig, default_classifier
    from autocomplete3d.workers import keep_heap, usable_cpus

    if detector not in DETECTORS:
        raise ValueError(f"detector must be one of {', '.join(DETECTORS)}; got {detector!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer; got {workers!r}")
    keep_heap()  # fewer page faults from NumPy's temporaries (0.2-0.7 ms per file)
    if model:
        from autocomplete3d.classify.classifier import MotionClassifier

        classifier = MotionClassifier.load(model)
    else:
        classifier = default_classifier()  # loaded once per process, not per file
    config = RecogniserConfig(detector=detector)

    def handle_many(logs: list) -> list[dict]:
        if whole:
            return [_whole(log, classifier, config) for log in logs]
        return _streamed(logs, classifier, config)

    return results_per_chunk(paths, partial(read_velocity_log, topic=topic), handle_many,
                             workers=workers or usable_cpus(), least=PREDICT_LEAST)
