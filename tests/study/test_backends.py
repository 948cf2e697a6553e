"""The same plan gives the same trials in this process, in local processes and on Ray."""

from __future__ import annotations

import numpy as np
import pytest

from autocomplete3d.study.backends import run_study
from autocomplete3d.study.plan import StudyConfig, make_plan

SMALL = dict(radius_range_m=(1.4, 1.6), cone_radius_range_m=(2.0, 2.4),
             half_size_range_m=(1.1, 1.3), height_range_m=(3.5, 4.0),
             standoff_range_m=(1.8, 2.0))


@pytest.fixture(scope="module")
def plan():
    return make_plan(StudyConfig(n_pilots=2, n_trials=1, seed=11, **SMALL))


@pytest.fixture(scope="module")
def in_process(plan, tiny_model_dir):
    return run_study(plan, workers=1, model=str(tiny_model_dir), progress=False)


def _same(a, b):
    assert [r.spec.key for r in a] == [r.spec.key for r in b]
    for x, y in zip(a, b, strict=True):
        assert [r.to_row() for r in x.records] == [r.to_row() for r in y.records]
        for cond in ("manual", "assisted"):
            np.testing.assert_array_equal(x.paths[cond].position, y.paths[cond].position)


def test_results_in_plan_order_with_both_conditions(plan, in_process):
    assert [r.spec.key for r in in_process] == [t.key for t in plan.trials]
    assert all(len(r.records) == 2 for r in in_process)


@pytest.mark.slow
def test_local_processes_agree_with_in_process(plan, in_process, tiny_model_dir):
    _same(in_process, run_study(plan, workers=2, model=str(tiny_model_dir), progress=False))


@pytest.mark.slow
def test_ray_agrees_with_local(plan, in_process, tiny_model_dir):
    pytest.importorskip("ray")
    _same(in_process, run_study(plan, workers=2, backend="ray", model=str(tiny_model_dir),
                                progress=False))


def test_bad_arguments_are_refused(plan):
    with pytest.raises(ValueError, match="backend"):
        run_study(plan, backend="spark")
    with pytest.raises(ValueError, match="workers"):
        run_study(plan, workers=0)
    with pytest.raises(ValueError, match="not a directory"):
        run_study(plan, model="/nonexistent/model")
    with pytest.raises(ValueError, match="outside"):
        run_study(plan, indices=[5])
