"""Flight log: JSON Lines round trip, flushed per record, NaN as null, MCAP twin."""

from __future__ import annotations

import json

import numpy as np
import pytest

from autocomplete3d.assistant import AssistantState
from autocomplete3d.flightlog import (
    LOG_FORMAT,
    FlightLogWriter,
    have_mcap,
    read_flightlog,
    to_json_value,
)


def test_round_trip_and_flush(tmp_path):
    path = tmp_path / "sub" / "log.jsonl"
    w = FlightLogWriter(path, {"seed": 3})
    w.write("sample", {"t": 0.5, "position": np.array([1.0, 2.0, 3.123456789]),
                       "state": AssistantState.AUTOPILOT, "pilot": None})
    # Flushed: readable before close.
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[1])["position"] == [1.0, 2.0, 3.1235]
    w.write("event", {"t": 1.0, "value": float("nan"), "inf": np.inf})
    w.close()
    w.close()  # idempotent
    recs = read_flightlog(path)
    assert recs[0] == {"type": "header", "format": LOG_FORMAT, "version": 1, "seed": 3}
    assert recs[1]["state"] == "autopilot" and recs[1]["pilot"] is None
    assert recs[2]["value"] is None and recs[2]["inf"] is None
    with pytest.raises(ValueError, match="closed"):
        w.write("x", {})


def test_bad_values_and_files(tmp_path):
    with pytest.raises(ValueError, match="cannot write"):
        to_json_value(object())
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "sample"}\n')
    with pytest.raises(ValueError, match="header"):
        read_flightlog(bad)
    bad.write_text('{"type": "header", "format": "other", "version": 1}\n')
    with pytest.raises(ValueError, match="format"):
        read_flightlog(bad)
    bad.write_text('{"type": "header", "format": "autocomplete3d.flightlog", "version": 1}\n{oops\n')
    with pytest.raises(ValueError, match="line 2"):
        read_flightlog(bad)


def test_mcap_twin_has_the_same_messages(tmp_path):
    assert have_mcap()  # a dependency: the twin is always written
    from mcap.reader import make_reader

    with FlightLogWriter(tmp_path / "a.jsonl", {"seed": 1}, mcap_path=tmp_path / "a.mcap") as w:
        for k in range(5):
            w.write("sample", {"t": 0.1 * k, "x": k})
        w.write("event", {"t": 0.3, "kind": "accepted"})
    with open(tmp_path / "a.mcap", "rb") as f:
        msgs = [(c.topic, json.loads(m.data), m.log_time)
                for _, c, m in make_reader(f).iter_messages()]
    topics = [m[0] for m in msgs]
    assert topics.count("/sample") == 5 and topics.count("/event") == 1
    assert topics.count("/header") == 1
    sample3 = [m for m in msgs if m[0] == "/sample"][3]
    assert sample3[1]["x"] == 3 and sample3[2] == 300_000_000
