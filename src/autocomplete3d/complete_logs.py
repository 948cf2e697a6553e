"""Fit partial motions of position logs (``t,x,y,z``) and complete their orbits: what
``complete`` prints.

A result is ``{"file", "shape", "params", "rotation", "translation", "rmse", "reliable",
"completion", "reason"}`` (``reason``: why the fit is not reliable, ``""`` if it is; not part
of the JSON line, :func:`~autocomplete3d.per_file.json_fields`) or ``{"file", "error"}``
(:mod:`autocomplete3d.per_file`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


def complete_file(
    path: str | Path,
    shape: str | None = None,
    *,
    revolutions: float = 1.0,
    axis: np.ndarray | None = None,
) -> dict:
    """Fit the partial motion of the position log ``path`` to ``shape`` and complete
    ``revolutions`` of its orbit; ``shape`` ``None``: the recogniser's label of the motion.

    ``axis`` (3,) is the circled object's axis, if known: the fit's tilt prior is then
    centred on it, tightly, instead of loosely on the vertical. Raises ``ValueError`` (one
    line) for any file that cannot be completed, including what the fitter raises.
    """
    try:
        return _complete(path, shape, revolutions, axis)
    except ValueError:
        raise
    except Exception as exc:  # one line per file, never a traceback
        raise ValueError(f"{exc.__class__.__name__}: {exc}") from None


def _complete(path, shape, revolutions, axis) -> dict:
    from autocomplete3d.complete import complete_motion
    from autocomplete3d.geometry.fit import KNOWN_AXIS_PRIOR_RAD
    from autocomplete3d.logs import read_position_log
    from autocomplete3d.recognise import label_from_positions
    from autocomplete3d.types import parse_shape

    log = read_position_log(path)
    if shape is None:
        shape = label_from_positions(log.t, log.values)
        if shape is None:
            raise ValueError("the motion type could not be recognised; pass --shape "
                             "cylinder|cone|box")
    shape = parse_shape(shape)
    opts = None if axis is None else dict(up=axis, tilt_prior_rad=KNOWN_AXIS_PRIOR_RAD)
    c = complete_motion(log.t, log.values, shape, revolutions=revolutions, fit_options=opts)
    p = c.fit.params
    return {
        "shape": shape.value,
        "params": {k: round(v, 6) if isinstance(v, float) else v
                   for k, v in p.shape_dict().items()},
        "rotation": [[round(float(v), 9) for v in row] for row in p.rotation],
        "translation": [round(float(v), 6) for v in p.translation],
        "rmse": round(c.fit.rmse, 6),
        "reliable": c.fit.reliable,
        "completion": [[round(float(v), 4) for v in row] for row in c.positions],
        "reason": c.fit.reason,
    }


def complete_files(
    paths: Sequence[str],
    shape: str | None = None,
    *,
    revolutions: float = 1.0,
    axis: np.ndarray | None = None,
) -> Iterator[dict]:
    """:func:`complete_file` of every path, in input order, each as soon as it is done."""
    from autocomplete3d.per_file import results_per_file

    def handle(path: str) -> dict:
        return complete_file(path, shape, revolutions=revolutions, axis=axis)

    return results_per_file(paths, handle)

