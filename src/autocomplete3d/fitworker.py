"""The assistant's helix fits of a partial motion, and the worker that runs them off the step.

A fit (nonlinear least squares, up to two fits per round orbit and a second one on the tail
of the motion) is the expensive part of planning, so :class:`~autocomplete3d.assistant.Assistant`
either runs it inside its step (synchronous: deterministic, for simulation, replay and tests)
or hands it to a :class:`FitWorker`, which runs one fit at a time on a background thread and
gives the result back to a later step (for live flight and the UI). The fit functions are
pure and thread-safe: they read only their arguments.
"""

from __future__ import annotations

import logging
import math
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import replace
from typing import TypeAlias, Unpack

import numpy as np

from autocomplete3d.planning import FitOptions, Fitted, arc_about, round_choice, wandering
from autocomplete3d.types import Shape

__all__ = ["FitTarget", "fit_shape", "fit_round", "fit_motion", "FitWorker"]

logger = logging.getLogger(__name__)

#: What to fit: a shape, or the round shapes weighed for a round-orbit offer.
FitTarget: TypeAlias = Shape | tuple[Shape, ...]


def fit_shape(shape: Shape, gen: int, tt: np.ndarray, pp: np.ndarray,
              t_tail: float | None = None, **fit_kw: Unpack[FitOptions]) -> Fitted:
    """Fit ``shape`` to a motion of generation ``gen`` (``tt`` (n,) s, ``pp`` (n, 3) m).

    If the whole motion does not fit reliably and ``t_tail`` is given, the part from
    ``t_tail`` on is fitted too, and used if it does: a motion that began with a transition
    (climbing from the previous orbit to this one, consecutive motions) is not a helix from
    its first sample. ``covered_rad`` is the angle of the whole motion round the fit's axis
    either way. ``fit_kw`` go to :func:`~autocomplete3d.geometry.fit.fit_helix`.
    """
    from autocomplete3d.geometry.fit import fit_helix
    from autocomplete3d.suggest import display_orientation

    t_last = float(tt[-1]) if len(tt) else -math.inf
    try:
        fit = fit_helix(tt, pp, shape, **fit_kw)
        disp = display_orientation(pp)
    except ValueError as exc:
        fit, err = None, str(exc)
    if (fit is None or not fit.reliable) and t_tail is not None:
        tail = tt >= t_tail
        if np.count_nonzero(tail) >= 10 and np.count_nonzero(~tail) > 0:
            try:
                f2 = fit_helix(tt[tail], pp[tail], shape, **fit_kw)
                if f2.reliable:
                    fit = f2
                    disp = display_orientation(pp[tail])
            except ValueError:
                pass
    if fit is None:
        return Fitted(shape=shape, gen=gen, t=t_last, fit=None, error=err,
                      display_angle_deg=0, display_axis=np.array([1.0, 0.0, 0.0]))
    return Fitted(shape=shape, gen=gen, t=t_last, fit=fit, error="",
                  display_angle_deg=int(disp.nearest_deg),
                  display_axis=np.asarray(disp.major_axis),
                  covered_rad=arc_about(fit.params, pp))


def fit_round(shapes: tuple[Shape, ...], gen: int, tt: np.ndarray, pp: np.ndarray,
              t_tail: float | None = None, **fit_kw: Unpack[FitOptions]) -> Fitted:
    """Fit each of the round ``shapes`` and keep the label and fit
    :func:`~autocomplete3d.planning.round_choice` picks. The cone's slope, where the data do
    not show one, is held at 0 (not a cone's typical slope): that is the nested test of cone
    against cylinder ``round_choice`` reads."""
    fitted: dict[Shape, Fitted] = {}
    for s in shapes:
        kw: FitOptions = {**fit_kw, "cone_slope_prior": 0.0} if s is Shape.CONE else fit_kw
        fitted[s] = fit_shape(s, gen, tt, pp, t_tail, **kw)
        if wandering(fitted[s].fit, fit_kw.get("config")):
            break  # the path strays far from the round orbit: no other model pins it
    shape, fit = round_choice({s: f.fit for s, f in fitted.items()})
    best = fitted[shape] if shape in fitted else None
    if best is None or best.fit is not fit:  # the cylinder flown as the untapered cone
        best = fitted[Shape.CONE]
    return replace(best, shape=shape, round_of=tuple(shapes))


def fit_motion(what: FitTarget, gen: int, tt: np.ndarray, pp: np.ndarray,
               t_tail: float | None = None, **fit_kw: Unpack[FitOptions]) -> Fitted:
    """Fit ``what``: a shape (:func:`fit_shape`), or the round shapes of a round-orbit offer
    (:func:`fit_round`)."""
    if isinstance(what, tuple):
        return fit_round(what, gen, tt, pp, t_tail, **fit_kw)
    return fit_shape(what, gen, tt, pp, t_tail, **fit_kw)


class FitWorker:
    """One :func:`fit_motion` at a time on a background thread (started on first use).

    :meth:`submit` starts a fit, :meth:`take` hands its result back once it has finished, so
    the caller never waits for one. A fit that raises is logged and dropped (a failed fit is
    a plan not made, not a crash).
    """

    def __init__(self) -> None:
        self._executor: ThreadPoolExecutor | None = None
        self._future: Future[Fitted] | None = None

    @property
    def busy(self) -> bool:
        """Whether a fit was submitted and its result not yet taken (or discarded)."""
        return self._future is not None

    def submit(self, what: FitTarget, gen: int, tt: np.ndarray, pp: np.ndarray,
               t_tail: float | None, fit_kw: FitOptions) -> None:
        """Start fitting ``what`` to the motion ``tt`` (n,) s, ``pp`` (n, 3) m (the arrays are
        the worker's from now on: pass copies)."""
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1,
                                                thread_name_prefix="autocomplete3d-fit")
        self._future = self._executor.submit(fit_motion, what, gen, tt, pp, t_tail, **fit_kw)

    def take(self) -> Fitted | None:
        """The submitted fit's result if it has finished (then the worker is free), else
        ``None``."""
        fut = self._future
        if fut is None or not fut.done():
            return None
        self._future = None
        try:
            return fut.result()
        except Exception as exc:  # noqa: BLE001 - a failed fit is a refusal, not a crash
            logger.warning("background fit failed: %s", exc)
            return None

    def wait(self, timeout_s: float | None = None) -> None:
        """Block until the submitted fit (if any) has finished, at most ``timeout_s`` s."""
        if self._future is not None:
            wait_futures([self._future], timeout=timeout_s)

    def discard(self) -> None:
        """Forget the submitted fit: its result is never taken (it still runs to its end)."""
        self._future = None

    def close(self) -> None:
        """Stop the thread (a fit queued but not started is cancelled); :meth:`submit`
        starts a new one."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._future = None
