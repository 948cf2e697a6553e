"""benchmarks/report.py: the results pages rendered from saved outputs say where every figure
comes from, carry no history, and render a cross-family result when one is saved."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
#: What the repository's hook refuses in README.md and docs/.
HISTORY = re.compile(r"this session|last session|previous session|regenerated this|"
                     r"before this change|worktree of [0-9a-f]{6,}", re.IGNORECASE)


@pytest.fixture(scope="module")
def report():
    name = "autocomplete3d_results_report"
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[name]


@pytest.fixture
def rendered(report, tmp_path):
    """The pages rendered from the committed raw outputs into a temporary directory."""
    out = tmp_path / "results"
    shutil.copytree(RESULTS / "raw", out / "raw")
    (out / "raw" / "cross_family.json").unlink(missing_ok=True)
    report.main(["--render-only", "--out", str(out)])
    return out


def test_every_run_is_on_its_page_with_command_and_seed_or_why_not(report, rendered):
    for page in report.PAGES:
        text = (rendered / f"{page}.md").read_text()
        for run in (r for r in report.RUNS if r.page == page):
            section = text.split(f"## {run.title}\n", 1)
            assert len(section) == 2, f"{run.name} missing from {page}.md"
            body = section[1].split("\n## ", 1)[0]
            assert "- Command: `python benchmarks/" in body, run.name
            meta = json.loads((rendered / "raw" / f"{run.name}.json").read_text())
            if meta["skipped"]:
                assert "- Not run here: " in body, run.name
            else:
                assert "- Seed: " in body and "- Size: " in body, run.name
                assert meta["returncode"] == 0, f"{run.name} failed: {meta.get('stderr_tail')}"


def test_pages_carry_no_history_and_no_machine_paths(rendered):
    for page in rendered.glob("*.md"):
        text = page.read_text()
        assert not HISTORY.search(text), page.name
        assert str(ROOT) not in text, page.name


def test_committed_pages_are_the_scripts_rendering(rendered):
    # cross_family.json may be added by its own benchmark: compare without its section.
    def without_cross(text: str) -> str:
        return text.split("## Trained on some families, measured on another", 1)[0]

    for page in rendered.glob("*.md"):
        assert without_cross(page.read_text()) == without_cross(
            (RESULTS / page.name).read_text()), f"{page.name}: run benchmarks/report.py " \
                                                "--render-only"


def test_a_saved_cross_family_result_is_rendered(report, rendered):
    text = (rendered / "recognition.md").read_text()
    assert "*Not present:*" in text.split("## Trained on some families", 1)[1]
    data = {"command": "python benchmarks/bench_cross_family.py --json out.json", "seed": 3,
            "held_out": {"human": {"right": 0.41, "wrong": 0.07, "whole": 0.9},
                         "autopilot": {"right": 0.8, "wrong": 0.02, "whole": 0.97}}}
    (rendered / "raw" / "cross_family.json").write_text(json.dumps(data))
    report.main(["--render-only", "--out", str(rendered)])
    section = (rendered / "recognition.md").read_text().split(
        "## Trained on some families, measured on another", 1)[1]
    assert "- seed: 3" in section and "bench_cross_family.py --json out.json" in section
    assert "| human | 0.41 | 0.07 | 0.9 |" in section
    assert "| autopilot | 0.8 | 0.02 | 0.97 |" in section


def test_dataset_recipes_match_their_manifests_only(report):
    ds = report.DATASETS["fam_human_a1"]
    manifest = {"complete": True, "n": 90, "seed": 11, "balance": "balanced",
                "config": {"family": "human", "approach_share": 1.0, "balance": "balanced"}}
    assert ds.matches(manifest, full=True)
    assert not ds.matches(manifest, full=False)  # the default size is 30
    assert not ds.matches({**manifest, "complete": False}, full=True)
    assert not ds.matches({**manifest, "config": {**manifest["config"], "family": "project"}},
                          full=True)
    assert ds.command(True) == ("autocomplete3d dataset generate --n 90 --seed 11 --balance "
                                "balanced --family human --approach-share 1")
