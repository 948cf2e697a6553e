"""The demo command: finishes by itself, prints a timeline and metrics, writes PNG and logs."""

from __future__ import annotations

import pytest

from autocomplete3d.cli import main
from autocomplete3d.demo import format_metrics
from autocomplete3d.flightlog import have_mcap, read_flightlog
from autocomplete3d.metrics import FlightMetrics


def test_metrics_table_has_both_columns():
    a = FlightMetrics(20.0, 15.0, 7.0, 1.2)
    m = FlightMetrics(30.0, 20.0, 9.5, None)
    text = format_metrics(a, m)
    assert "manual" in text and "assisted" in text
    assert "20.00" in text and "30.00" in text and "9.50" in text
    assert text.splitlines()[1].split()[-2:] == ["-33", "%"]  # time: 20 s vs 30 s
    assert text.splitlines()[4].split()[-2:] == ["-", "1.20"]  # no change for clearance


@pytest.mark.slow
def test_demo_runs_headless_and_writes_outputs(tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--out", str(out)])  # the README's first command (box, DEMO_SEED)
    text = capsys.readouterr().out
    assert code == 0, text
    for word in ("Timeline", "change point 1", "suggestion: box", "accepted", "completed",
                 "hovering", "Metrics", "smoothness [rad]", "min clearance [m]", "Wrote"):
        assert word in text, word
    png = out / "flight.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    recs = read_flightlog(out / "flight.jsonl")
    kinds = {r["type"] for r in recs}
    assert {"header", "sample", "event", "suggestion", "completion", "metrics"} <= kinds
    events = [r["kind"] for r in recs if r["type"] == "event"]
    assert "accepted" in events and "completed" in events
    assert recs[-1]["type"] == "metrics" and recs[-1]["collided"] is False
    assert (out / "flight.mcap").exists() == have_mcap()
