"""NASA Task Load Index (NASA-TLX; Hart & Staveland 1988), the thesis's subjective measure.

Six subscales, each rated 0-100 (the paper form has 21 marks, 0, 5, ..., 100; any value in
[0, 100] is accepted here): mental demand, physical demand, temporal demand, performance,
effort and frustration. Low is good on all six; for *performance* the form runs from
"perfect" (0) to "failure" (100), so it is not reversed.

* **raw TLX** (RTLX): the mean of the six ratings.
* **weighted TLX**: the participant is shown the 15 pairs of subscales (:data:`PAIRS`) and
  picks the one that contributed more to the workload of the task; a subscale's weight is the
  number of times it was picked (0-5, the weights sum to 15); the score is
  ``sum(weight_i * rating_i) / 15``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import combinations
from typing import Any

__all__ = ["SUBSCALES", "PAIRS", "TLXRatings", "TLXWeights", "TLXResponse", "score"]

#: The six subscales, in the form's order.
SUBSCALES: tuple[str, ...] = ("mental_demand", "physical_demand", "temporal_demand",
                              "performance", "effort", "frustration")
#: The 15 pairwise comparisons, in a fixed order.
PAIRS: tuple[tuple[str, str], ...] = tuple(combinations(SUBSCALES, 2))


@dataclass(frozen=True)
class TLXRatings:
    """The six ratings, each in [0, 100]."""

    mental_demand: float
    physical_demand: float
    temporal_demand: float
    performance: float
    effort: float
    frustration: float

    def __post_init__(self) -> None:
        for name in SUBSCALES:
            v = getattr(self, name)
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"TLX {name} must be a number in [0, 100], got {v!r}") from None
            if isinstance(v, bool) or not (math.isfinite(f) and 0.0 <= f <= 100.0):
                raise ValueError(f"TLX {name} must be in [0, 100], got {v!r}")
            object.__setattr__(self, name, f)

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> TLXRatings:
        """From ``{subscale: rating}`` with exactly the six subscales."""
        _exact_keys(d, SUBSCALES, "TLX ratings")
        return TLXRatings(**{k: d[k] for k in SUBSCALES})

    def to_dict(self) -> dict[str, float]:
        """``{subscale: rating}``."""
        return {k: getattr(self, k) for k in SUBSCALES}

    @property
    def raw(self) -> float:
        """Raw TLX: the mean of the six ratings."""
        return sum(getattr(self, k) for k in SUBSCALES) / len(SUBSCALES)


def _exact_keys(d: Any, keys: tuple[str, ...], what: str) -> None:
    if not isinstance(d, Mapping):
        raise ValueError(f"{what} must be a mapping, got {type(d).__name__}")
    missing = [k for k in keys if k not in d]
    extra = sorted(set(d) - set(keys))
    if missing or extra:
        raise ValueError(f"{what}: missing {missing or 'none'}, unknown {extra or 'none'}")


@dataclass(frozen=True)
class TLXWeights:
    """Tallies of the pairwise comparisons: each subscale 0-5, summing to 15."""

    counts: tuple[int, int, int, int, int, int]

    def __post_init__(self) -> None:
        c = tuple(self.counts)
        if len(c) != len(SUBSCALES) or any(
                isinstance(v, bool) or int(v) != v or not 0 <= v <= 5 for v in c):
            raise ValueError(f"TLX weights must be six integers in 0..5, got {self.counts!r}")
        if sum(c) != len(PAIRS):
            raise ValueError(f"TLX weights must sum to {len(PAIRS)}, got {sum(c)}")
        object.__setattr__(self, "counts", tuple(int(v) for v in c))

    @staticmethod
    def from_choices(choices: Mapping[Any, str] | list) -> TLXWeights:
        """Weights from the 15 choices.

        ``choices`` is either a list of the 15 winners in :data:`PAIRS` order, or a mapping
        from a pair (a tuple, or ``"a|b"``/``"a vs b"``, either order) to the winner. Every
        pair must be answered exactly once, with one of its two subscales.
        """
        if isinstance(choices, Mapping):
            seen: dict[frozenset, str] = {}
            for key, winner in choices.items():
                pair = _pair(key)
                if pair in seen:
                    raise ValueError(f"TLX pair {sorted(pair)} answered twice")
                seen[pair] = winner
            winners = []
            for a, b in PAIRS:
                pair = frozenset((a, b))
                if pair not in seen:
                    raise ValueError(f"TLX pair {a} vs {b} is not answered")
                winners.append(seen.pop(pair))
        else:
            winners = list(choices)
            if len(winners) != len(PAIRS):
                raise ValueError(f"TLX needs {len(PAIRS)} pairwise choices, got {len(winners)}")
        counts = dict.fromkeys(SUBSCALES, 0)
        for (a, b), w in zip(PAIRS, winners, strict=True):
            if w not in (a, b):
                raise ValueError(f"TLX choice for {a} vs {b} must be one of them, got {w!r}")
            counts[w] += 1
        return TLXWeights(tuple(counts[k] for k in SUBSCALES))

    def to_dict(self) -> dict[str, int]:
        """``{subscale: weight}``."""
        return dict(zip(SUBSCALES, self.counts, strict=True))


def _pair(key: Any) -> frozenset:
    if isinstance(key, str):
        for sep in ("|", " vs ", ","):
            if sep in key:
                key = tuple(s.strip() for s in key.split(sep))
                break
    try:
        a, b = key
    except (TypeError, ValueError):
        raise ValueError(f"TLX pair must name two subscales, got {key!r}") from None
    if a not in SUBSCALES or b not in SUBSCALES or a == b:
        raise ValueError(f"TLX pair must name two different subscales, got {key!r}")
    return frozenset((a, b))


@dataclass(frozen=True)
class TLXResponse:
    """One completed form: ratings and, optionally, the pairwise weights."""

    ratings: TLXRatings
    weights: TLXWeights | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.ratings, TLXRatings):
            raise ValueError("ratings must be TLXRatings")
        if self.weights is not None and not isinstance(self.weights, TLXWeights):
            raise ValueError("weights must be TLXWeights or None")

    @property
    def raw(self) -> float:
        """Raw TLX, 0-100."""
        return self.ratings.raw

    @property
    def weighted(self) -> float | None:
        """Weighted TLX, 0-100 (``None`` without weights)."""
        if self.weights is None:
            return None
        r = self.ratings.to_dict()
        return sum(w * r[k] for k, w in self.weights.to_dict().items()) / len(PAIRS)

    def to_dict(self) -> dict:
        """JSON-ready dict with the scores."""
        return {"ratings": self.ratings.to_dict(),
                "weights": None if self.weights is None else self.weights.to_dict(),
                "raw": self.raw, "weighted": self.weighted}

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> TLXResponse:
        """From ``{"ratings": {...}, "weights": {...} | None}`` or with ``"choices"`` (the 15
        pairwise answers, see :meth:`TLXWeights.from_choices`) instead of ``"weights"``."""
        if not isinstance(d, Mapping) or "ratings" not in d:
            raise ValueError("a TLX response needs 'ratings'")
        ratings = TLXRatings.from_dict(d["ratings"])
        weights = None
        if d.get("choices") is not None:
            weights = TLXWeights.from_choices(d["choices"])
        elif d.get("weights") is not None:
            w = d["weights"]
            _exact_keys(w, SUBSCALES, "TLX weights")
            weights = TLXWeights(tuple(w[k] for k in SUBSCALES))
        return TLXResponse(ratings, weights)


def score(ratings: Mapping[str, Any], choices: Mapping[Any, str] | list | None = None) -> dict:
    """Validate and score one form: ``{"raw": ..., "weighted": ... | None, ...}``."""
    weights = None if choices is None else TLXWeights.from_choices(choices)
    return TLXResponse(TLXRatings.from_dict(ratings), weights).to_dict()
