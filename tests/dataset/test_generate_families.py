"""Datasets flown by other operator families and with approaches: truth, manifest, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autocomplete3d.dataset.generate import (
    FAMILIES,
    GenerationConfig,
    generate_dataset,
    make_operator_cohort,
    motion_family,
    orbit_span,
)
from autocomplete3d.dataset.io import load_dataset
from autocomplete3d.sim.operators import AutopilotParams, HumanParams, operator_from_dict
from autocomplete3d.sim.pilots import PilotParams

SHORT = (0.3, 0.35)


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    out = tmp_path_factory.mktemp("fam") / "mix"
    cfg = GenerationConfig(revolutions=SHORT, family="mix", approach_share=1.0)
    generate_dataset(6, seed=4, out=out, pilots=6, config=cfg, progress=False)
    return out


def test_mixed_dataset_carries_family_operator_and_orbit_span(mixed):
    ds = load_dataset(mixed)
    assert len(ds) == 6 and ds.manifest["complete"]
    assert ds.manifest["config"]["family"] == "mix"
    assert ds.manifest["config"]["approach_share"] == 1.0
    families = {motion_family(m) for m in ds}
    assert families <= {"project", "human", "autopilot"} and len(families) >= 2
    for m in ds:
        tr = m.truth
        assert tr["family"] == motion_family(m) == tr["operator"]["family"]
        assert m.pilot_id.split("-")[0] == {"project": "sim", "human": "human",
                                            "autopilot": "ap"}[tr["family"]]
        params = operator_from_dict(tr["operator"])
        assert isinstance(params, {"project": PilotParams, "human": HumanParams,
                                   "autopilot": AutopilotParams}[tr["family"]])
        cohort_member = dict(ds.manifest["pilots"][m.pilot_id])
        if tr["family"] == "project":  # each flight draws the joystick's rate
            cohort_member["sample_rate_hz"] = tr["operator"]["sample_rate_hz"]
        assert cohort_member == tr["operator"]
        start, end = orbit_span(m)
        assert tr["approach"]["kind"] != "none"
        assert 0 < start < end == len(m) - 1 == tr["orbit_end_index"]
        task = m.task()
        # The orbit's first sample is near the task's start, and the orbit covers it.
        assert np.linalg.norm(m.position[start] - task.intended_point(0.0)) < 1.0
        assert m.orbit_angle[end] - m.orbit_angle[start] >= 0.97 * task.total_angle_rad
        if tr["family"] == "project":
            assert PilotParams.from_dict(tr["pilot"]) == params
            assert tr["skill"] == params.skill.value
        assert np.all(np.diff(m.t) > 0)


def test_same_seed_same_bytes_other_seed_differs(mixed, tmp_path):
    cfg = GenerationConfig(revolutions=SHORT, family="mix", approach_share=1.0)
    again = tmp_path / "again"
    generate_dataset(6, seed=4, out=again, pilots=6, config=cfg, workers=2, progress=False)
    a, b = _files(mixed), _files(again)
    man_a = json.loads(a.pop("manifest.json"))
    man_b = json.loads(b.pop("manifest.json"))
    assert a == b
    man_a.pop("created_by_command"), man_b.pop("created_by_command")
    assert man_a == man_b
    other = tmp_path / "other"
    generate_dataset(2, seed=5, out=other, pilots=6, config=cfg, progress=False)
    assert load_dataset(other)[0].velocity.tolist() != load_dataset(mixed)[0].velocity.tolist()


def test_approach_share_zero_starts_on_the_orbit(tmp_path):
    out = tmp_path / "h"
    cfg = GenerationConfig(revolutions=SHORT, family="autopilot", approach_share=0.0)
    generate_dataset(3, seed=1, out=out, pilots=2, config=cfg, progress=False)
    for m in load_dataset(out):
        assert m.truth["approach"]["kind"] == "none"
        assert orbit_span(m) == (0, len(m) - 1)
        assert np.linalg.norm(m.position[0] - m.task().intended_point(0.0)) < 1e-9


def test_the_default_recipe_writes_no_new_fields(tmp_path):
    cfg = GenerationConfig(revolutions=SHORT)
    assert cfg.as_before and "family" not in cfg.manifest_dict()
    out = tmp_path / "p"
    generate_dataset(1, seed=2, out=out, pilots=2, config=cfg, progress=False)
    m = load_dataset(out)[0]
    assert "family" not in m.truth and "orbit_start_index" not in m.truth
    assert motion_family(m) == "project" and orbit_span(m) == (0, len(m) - 1)
    assert m.pilot_id.startswith("sim-")


def test_cohorts_of_every_family():
    assert set(FAMILIES) == {"project", "human", "autopilot", "mix"}
    mix = make_operator_cohort("mix", 6, 0)
    assert [type(p) for p in mix] == [PilotParams, HumanParams, AutopilotParams] * 2
    humans = make_operator_cohort("human", 4, 0)
    assert [p.strategy.value for p in humans] == ["continuous", "intermittent"] * 2
    aps = make_operator_cohort("autopilot", 2, 0)
    assert [p.style.value for p in aps] == ["px4_orbit", "ardupilot_circle"]
    assert make_operator_cohort("human", 4, 0) == humans != make_operator_cohort("human", 4, 1)
    with pytest.raises(ValueError, match="family"):
        make_operator_cohort("robots", 3, 0)
    with pytest.raises(ValueError, match="approach_share"):
        GenerationConfig(approach_share=1.5)
    with pytest.raises(ValueError, match="family"):
        GenerationConfig(family="robots")


def test_cli_family_and_approach_share(tmp_path, capsys):
    from autocomplete3d.cli import main

    out = tmp_path / "cli"
    assert main(["dataset", "generate", "--n", "1", "--seed", "3", "--out", str(out),
                 "--family", "human", "--approach-share", "1", "--revolutions", "0.3",
                 "0.3"]) == 0
    ds = load_dataset(out)
    cmd = ds.manifest["created_by_command"]
    assert cmd.endswith("--revolutions 0.3 0.3 --family human --approach-share 1")
    m = ds[0]
    assert m.truth["family"] == "human" and orbit_span(m)[0] > 0
    assert not math.isnan(m.sample_rate_hz)
    with pytest.raises(SystemExit) as exit_:  # a usage error: argparse exits 2
        main(["dataset", "generate", "--n", "1", "--out", str(tmp_path / "bad"),
              "--approach-share", "2"])
    assert exit_.value.code == 2
    assert "--approach-share: must be a number >= 0 and <= 1, got '2'" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse refuses an unknown choice
        main(["dataset", "generate", "--n", "1", "--out", str(tmp_path / "bad2"),
              "--family", "robots"])
    assert "invalid choice: 'robots'" in capsys.readouterr().err
