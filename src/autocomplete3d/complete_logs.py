"""Fit partial motions of position logs (``t,x,y,z``) and complete their orbits: what
``complete`` prints.

Without a shape, the shape is picked from the positions themselves (:func:`pick_shape`): the
streaming recogniser's label if it committed, else the whole partial motion classified at
once with the geometric evidence of the three helix fits
(:func:`~autocomplete3d.recognise.classify_whole`); a box whose fit is a circle
(:func:`is_round_box`) is never picked, and never called reliable.

A result is ``{"file", "shape", ["shape_probabilities",] "params", "rotation",
"translation", "rmse", "reliable", "completion", "reason"}`` (``shape_probabilities`` only
when the shape was picked; ``reason``: why the fit is not reliable, ``""`` if it is; not part
of the JSON line, :func:`~autocomplete3d.per_file.json_fields`) or ``{"file", "error"}``
(:mod:`autocomplete3d.per_file`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from autocomplete3d.types import SHAPES, Shape

if TYPE_CHECKING:
    import numpy as np

    from autocomplete3d.complete import Completion
    from autocomplete3d.geometry.helices import HelixParams

#: A box fit is a circle when its corner radius is at least this fraction of its smaller
#: half size and its half sizes differ by at most :data:`ROUND_BOX_ASPECT` of their sum. The
#: box fit of a round orbit runs its corners up to the half size with a = b within the noise;
#: on `dataset generate --n 200 --seed 2` cut after 200-300 deg, 1 of 66 box orbits' fits is
#: that round (benchmarks/bench_complete_shape.py).
ROUND_BOX_CORNER_FRACTION = 0.95
ROUND_BOX_ASPECT = 0.1


def is_round_box(params: HelixParams) -> bool:
    """Whether a fitted box helix is a circle rather than a box (see
    :data:`ROUND_BOX_CORNER_FRACTION`)."""
    if params.shape is not Shape.BOX:
        return False
    a, b = params.half_sizes_m
    return (params.corner_radius_m >= ROUND_BOX_CORNER_FRACTION * min(a, b)
            and abs(a - b) <= ROUND_BOX_ASPECT * (a + b))


@dataclass(frozen=True, eq=False)
class ShapePick:
    """The shape of a partial motion picked from its positions.

    ``probabilities`` (3,) in :data:`~autocomplete3d.types.SHAPES` order are those of the
    streaming recogniser's committing decision when ``committed``, else of the whole
    partial motion classified at once with its geometric evidence.
    """

    shape: Shape
    probabilities: np.ndarray
    committed: bool

    def as_dict(self) -> dict[str, float]:
        """Probabilities by shape name, rounded to 6 decimals (the JSON line's)."""
        return {s.value: round(float(p), 6) for s, p in zip(SHAPES, self.probabilities,
                                                            strict=True)}


def pick_shape(t, positions, classifier=None) -> ShapePick:
    """The shape of the partial motion ``t`` (n,) s, ``positions`` (n, 3) m: the streaming
    recogniser's label if it commits on the velocities of the positions (as it would have
    live), else the arg max of :func:`~autocomplete3d.recognise.classify_whole` with the
    sample times (the network combined with how well each helix fits the path).
    ``classifier`` defaults to the shipped one."""
    import numpy as np

    from autocomplete3d.recognise import (
        classify_whole,
        default_classifier,
        recognise,
        velocities_from_positions,
    )

    clf = classifier if classifier is not None else default_classifier()
    v = velocities_from_positions(t, positions)
    streamed = recognise(t, v, clf)
    if streamed.label is not None:
        return ShapePick(streamed.label, np.asarray(streamed.probabilities, float), True)
    probs = np.asarray(classify_whole(v, clf, t=t), float)
    return ShapePick(SHAPES[int(np.argmax(probs))], probs, False)


def complete_positions(
    t, positions, shape: Shape | str | None = None, *, revolutions: float = 1.0,
    axis: np.ndarray | None = None, classifier=None,
) -> tuple[Completion, ShapePick | None]:
    """Fit and complete a partial motion (``t`` (n,) s, ``positions`` (n, 3) m) as ``shape``,
    or, without one, as :func:`pick_shape` picks it (the pick returned beside the
    completion): a picked box whose fit is a circle (:func:`is_round_box`) is completed as
    the round shape of the higher probability instead. ``axis`` as :func:`complete_file`."""
    from autocomplete3d.complete import complete_motion
    from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD
    from autocomplete3d.types import parse_shape

    opts = None if axis is None else dict(up=axis, tilt_prior_rad=KNOWN_AXIS_PRIOR_RAD)
    pick = None
    if shape is None:
        pick = pick_shape(t, positions, classifier)
        shape = pick.shape
    shape = parse_shape(shape)
    c = complete_motion(t, positions, shape, revolutions=revolutions, fit_options=opts)
    if pick is not None and is_round_box(c.fit.params):
        cyl, cone = pick.probabilities[0], pick.probabilities[1]
        c = complete_motion(t, positions, Shape.CYLINDER if cyl >= cone else Shape.CONE,
                            revolutions=revolutions, fit_options=opts)
    return c, pick


def complete_file(
    path: str | Path,
    shape: str | None = None,
    *,
    revolutions: float = 1.0,
    axis: np.ndarray | None = None,
    topic: str | None = None,
) -> dict:
    """Fit the partial motion of the position log ``path`` to ``shape`` and complete
    ``revolutions`` of its orbit; ``shape`` ``None``: picked from the positions
    (:func:`complete_positions`).

    ``axis`` (3,) is the circled object's axis, if known: the fit's tilt prior is then
    centred on it, tightly, instead of loosely on the vertical; ``topic`` picks the topic of
    ULog, bag and MCAP files that hold several. Raises ``ValueError`` (one
    line) for any file that cannot be completed, including what the fitter raises.
    """
    try:
        return _complete(path, shape, revolutions, axis, topic)
    except ValueError:
        raise
    except Exception as exc:  # one line per file, never a traceback
        raise ValueError(f"{exc.__class__.__name__}: {exc}") from None


def _complete(path, shape, revolutions, axis, topic=None) -> dict:
    from autocomplete3d.logs import read_position_log

    log = read_position_log(path, topic=topic)
    c, pick = complete_positions(log.t, log.values, shape, revolutions=revolutions, axis=axis)
    p = c.fit.params
    reliable, reason = c.fit.reliable, c.fit.reason
    if is_round_box(p):
        a, b = p.half_sizes_m
        reliable = False
        reason = "; ".join(filter(None, [reason, (
            f"the fitted box is a circle (corner radius {p.corner_radius_m:.2f} m, half sizes "
            f"{a:.2f} and {b:.2f} m): not a box")]))
    return {
        "shape": p.shape.value,
        **({} if pick is None else {"shape_probabilities": pick.as_dict()}),
        "params": {k: round(v, 6) if isinstance(v, float) else v
                   for k, v in p.shape_dict().items()},
        "rotation": [[round(float(v), 9) for v in row] for row in p.rotation],
        "translation": [round(float(v), 6) for v in p.translation],
        "rmse": round(c.fit.rmse, 6),
        "reliable": reliable,
        "completion": [[round(float(v), 4) for v in row] for row in c.positions],
        "reason": reason,
        "orbit_from": int(c.orbit_from),
    }


def complete_files(
    paths: Sequence[str],
    shape: str | None = None,
    *,
    revolutions: float = 1.0,
    axis: np.ndarray | None = None,
    topic: str | None = None,
) -> Iterator[dict]:
    """:func:`complete_file` of every path, in input order, each as soon as it is done."""
    from autocomplete3d.per_file import results_per_file

    def handle(path: str) -> dict:
        return complete_file(path, shape, revolutions=revolutions, axis=axis, topic=topic)

    return results_per_file(paths, handle)

