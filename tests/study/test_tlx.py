"""NASA-TLX raw and weighted scoring and form validation."""

from __future__ import annotations

import pytest

from autocomplete3d.study.tlx import PAIRS, SUBSCALES, TLXRatings, TLXResponse, TLXWeights, score

RATINGS = {"mental_demand": 70, "physical_demand": 20, "temporal_demand": 50,
           "performance": 30, "effort": 60, "frustration": 10}


def test_fifteen_pairs_each_subscale_in_five():
    assert len(PAIRS) == 15 and len(set(map(frozenset, PAIRS))) == 15
    for s in SUBSCALES:
        assert sum(s in p for p in PAIRS) == 5


def test_raw_is_the_mean():
    assert TLXRatings.from_dict(RATINGS).raw == pytest.approx(240 / 6)


def test_weighted_with_known_choices():
    # Mental demand wins all its 5 pairs, effort 4, temporal 3, performance 2, physical 1,
    # frustration 0: an order of importance decides every pair.
    rank = ["mental_demand", "effort", "temporal_demand", "performance", "physical_demand",
            "frustration"]
    winners = [min(p, key=rank.index) for p in PAIRS]
    w = TLXWeights.from_choices(winners)
    assert w.to_dict() == {"mental_demand": 5, "physical_demand": 1, "temporal_demand": 3,
                           "performance": 2, "effort": 4, "frustration": 0}
    expected = (5 * 70 + 1 * 20 + 3 * 50 + 2 * 30 + 4 * 60 + 0 * 10) / 15
    assert TLXResponse(TLXRatings.from_dict(RATINGS), w).weighted == pytest.approx(expected)
    # the same choices as a mapping with string keys, pairs in reverse order
    mapping = {f"{b}|{a}": win for (a, b), win in zip(PAIRS, winners, strict=True)}
    assert score(RATINGS, mapping)["weighted"] == pytest.approx(expected)


def test_without_weights_weighted_is_none():
    d = score(RATINGS)
    assert d["weighted"] is None and d["raw"] == pytest.approx(40.0)
    assert TLXResponse.from_dict(d).raw == pytest.approx(40.0)


@pytest.mark.parametrize("bad", [{"effort": 101}, {"effort": -1}, {"effort": float("nan")},
                                 {"effort": "a lot"}])
def test_ratings_out_of_range_are_refused(bad):
    with pytest.raises(ValueError, match="effort"):
        TLXRatings.from_dict({**RATINGS, **bad})


def test_missing_or_unknown_subscale_is_refused():
    with pytest.raises(ValueError, match="missing"):
        TLXRatings.from_dict({k: v for k, v in RATINGS.items() if k != "effort"})
    with pytest.raises(ValueError, match="unknown"):
        TLXRatings.from_dict({**RATINGS, "boredom": 3})


def test_bad_choices_are_refused():
    winners = [p[0] for p in PAIRS]
    with pytest.raises(ValueError, match="15"):
        TLXWeights.from_choices(winners[:14])
    with pytest.raises(ValueError, match="must be one of them"):
        TLXWeights.from_choices(["frustration"] + winners[1:])  # pair 0 is mental/physical
    mapping = {p: p[0] for p in PAIRS[1:]}
    with pytest.raises(ValueError, match="not answered"):
        TLXWeights.from_choices(mapping)
    mapping[(PAIRS[1][1], PAIRS[1][0])] = PAIRS[1][0]
    with pytest.raises(ValueError, match="twice"):
        TLXWeights.from_choices(mapping)
    with pytest.raises(ValueError, match="sum to 15"):
        TLXWeights((5, 5, 5, 1, 0, 0))
