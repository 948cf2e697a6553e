"""Geometric evidence for whole-motion classification: how well each helix fits the path.

The network reads the stick commands; a weaving pilot's corrections drown the shape in them
(a cone's radius shrinking with height, a box's straight sides). Fitting each of the three
placed helices (:func:`~autocomplete3d.geometry.fit.fit_helix`) to the path integrated from
the commands measures the shape directly: the rms residual of each over its size, the box's
corner rounding (1 is a circle) and aspect, the cone's radius slope. A multinomial logistic
regression (:class:`EvidenceCombiner`) trained on pilots held out from the network's training
combines those features with the network's log probabilities. It costs three fits (tens of
ms), so it serves whole motions (``predict --whole``), not the streaming decisions.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autocomplete3d.types import SHAPES

#: Names of :func:`geometric_features`' entries.
FEATURE_NAMES: tuple[str, ...] = (
    "rmse_rel_cylinder", "rmse_rel_cone", "rmse_rel_box", "log_rmse_cone_over_cylinder",
    "log_rmse_box_over_cylinder", "cone_abs_radius_slope", "box_corner_fraction", "box_aspect")
#: File of a model directory holding the combiner.
EVIDENCE_FILE = "evidence.json"
_FLOOR = 1e-4


def path_from_velocity(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Positions (n, 3) m, from 0, of velocity commands ``v`` (n, 3) m/s integrated over ``t`` s."""
    from scipy.integrate import cumulative_trapezoid

    return cumulative_trapezoid(np.asarray(v, float), np.asarray(t, float), axis=0, initial=0.0)


def geometric_features(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The (8,) features of :data:`FEATURE_NAMES` for a motion (``t`` (n,) s, ``v`` (n, 3) m/s).

    A model that cannot be fitted (too few samples, a straight line) counts as a residual as
    large as the size. Raises ``ValueError`` for input :func:`fit_helix` refuses outright.
    """
    from autocomplete3d.geometry.fit import check_motion, fit_helix

    t = np.asarray(t, dtype=float)
    p = path_from_velocity(t, v)
    check_motion(t, p)
    fits = {}
    for shape in SHAPES:
        try:
            # The cone's slope is a test against the cylinder: held at 0 when unseen.
            fits[shape] = fit_helix(t, p, shape, cone_slope_prior=0.0)
        except ValueError:
            fits[shape] = None

    def rel(shape) -> float:
        f = fits[shape]
        return 1.0 if f is None else min(f.rmse / max(f.params.size_m, 1e-6), 1.0)

    rc = max(rel(SHAPES[0]), _FLOOR)
    cone, box = fits[SHAPES[1]], fits[SHAPES[2]]
    slope = abs(cone.params.radius_slope) if cone is not None and cone.params.radius_slope else 0.0
    corner, aspect = 1.0, 0.0
    if box is not None:
        a, b = box.params.half_sizes_m
        corner = box.params.corner_radius_m / max(min(a, b), 1e-9)
        aspect = abs(a - b) / max(a + b, 1e-9)
    return np.array([rel(s) for s in SHAPES] + [
        math.log(max(rel(SHAPES[1]), _FLOOR) / rc), math.log(max(rel(SHAPES[2]), _FLOOR) / rc),
        min(slope, 10.0), corner, aspect])


def _design(net_probs: np.ndarray, feats: np.ndarray) -> np.ndarray:
    return np.hstack([np.log(np.clip(np.asarray(net_probs, float), _FLOOR, 1.0)),
                      np.asarray(feats, float)])


@dataclass(frozen=True, eq=False)
class EvidenceCombiner:
    """Multinomial logistic regression over the network's log probabilities (3) and the
    geometric features (8), standardised: ``softmax(W ((x - mean) / scale) + b)``.

    ``provenance`` says what it was trained and evaluated on.
    """

    mean: np.ndarray
    scale: np.ndarray
    weight: np.ndarray  # (3, 11)
    bias: np.ndarray  # (3,)
    provenance: dict = field(default_factory=dict)

    def probabilities(self, net_probs: np.ndarray, feats: np.ndarray) -> np.ndarray:
        """Class probabilities (n, 3) from network probabilities (n, 3) and features (n, 8)."""
        x = (_design(np.atleast_2d(net_probs), np.atleast_2d(feats)) - self.mean) / self.scale
        z = x @ self.weight.T + self.bias
        z -= z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)

    def to_dict(self) -> dict:
        return {"format": "autocomplete3d.evidence_combiner", "format_version": 1,
                "features": ["log_p_" + s.value for s in SHAPES] + list(FEATURE_NAMES),
                "mean": self.mean.tolist(), "scale": self.scale.tolist(),
                "weight": self.weight.tolist(), "bias": self.bias.tolist(),
                "provenance": self.provenance}

    @classmethod
    def from_dict(cls, d: dict) -> EvidenceCombiner:
        if d.get("format") != "autocomplete3d.evidence_combiner":
            raise ValueError("not an evidence combiner file")
        out = cls(np.asarray(d["mean"], float), np.asarray(d["scale"], float),
                  np.asarray(d["weight"], float), np.asarray(d["bias"], float),
                  dict(d.get("provenance", {})))
        k = len(SHAPES) + len(FEATURE_NAMES)
        if out.mean.shape != (k,) or out.scale.shape != (k,) or out.weight.shape != (3, k) \
                or out.bias.shape != (3,):
            raise ValueError("evidence combiner file has the wrong shapes")
        return out

    def save(self, model_dir: str | Path) -> Path:
        path = Path(model_dir) / EVIDENCE_FILE
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, model_dir: str | Path) -> EvidenceCombiner | None:
        """The combiner saved in ``model_dir``, or ``None`` if there is none."""
        path = Path(model_dir) / EVIDENCE_FILE
        if not path.is_file():
            return None
        return cls.from_dict(json.loads(path.read_text()))


def fit_combiner(net_probs: np.ndarray, feats: np.ndarray, labels: np.ndarray,
                 l2: float = 1e-2, provenance: dict | None = None) -> EvidenceCombiner:
    """Fit :class:`EvidenceCombiner` by L-BFGS on the mean cross-entropy plus ``l2 |W|^2``.

    Deterministic (convex, zero start). ``labels`` (n,) are class indices.
    """
    from scipy.optimize import minimize

    x = _design(net_probs, feats)
    y = np.asarray(labels, dtype=int)
    if len(x) != len(y) or len(y) < 2 * len(SHAPES):
        raise ValueError(f"need matching features and labels, at least {2 * len(SHAPES)}")
    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-9
    xs = (x - mean) / scale
    n, k = xs.shape
    onehot = np.eye(len(SHAPES))[y]

    def loss(theta):
        w, b = theta[: 3 * k].reshape(3, k), theta[3 * k:]
        z = xs @ w.T + b
        z -= z.max(axis=1, keepdims=True)
        logp = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
        g = (np.exp(logp) - onehot) / n
        val = -float(np.sum(onehot * logp)) / n + l2 * float(np.sum(w * w))
        return val, np.concatenate([(g.T @ xs + 2 * l2 * w).ravel(), g.sum(axis=0)])

    r = minimize(loss, np.zeros(3 * k + 3), jac=True, method="L-BFGS-B")
    return EvidenceCombiner(mean, scale, r.x[: 3 * k].reshape(3, k), r.x[3 * k:],
                            dict(provenance or {}))
