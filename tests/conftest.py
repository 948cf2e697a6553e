"""Shared fixtures: a few real simulated flights and a small classifier trained on them."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from autocomplete3d.sim.orbits import random_task
from autocomplete3d.sim.pilots import PilotParams, Skill
from autocomplete3d.sim.runner import fly
from autocomplete3d.sim.world import Box, Cone, Cylinder, Pose

# CI runs property tests on a fixed set of examples (reproducible runs); locally they explore.
# Known gap: box fits are not fully rotation-equivariant (local minima), see test_fit.py.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

PRIMITIVES = {
    "cylinder": Cylinder(2.0, 6.0, Pose.identity()),
    "cone": Cone(3.0, 8.0, Pose.identity()),
    "box": Box(3.0, 4.0, 6.0, Pose.identity()),
}


def simulated_flight(kind: str, seed: int, revolutions: float = 1.0):
    """One seeded flight of a skilled simulated pilot round an upright primitive."""
    task = random_task(np.random.default_rng(seed), PRIMITIVES[kind], revolutions=revolutions)
    return fly(task, PilotParams.preset(Skill.SKILLED), seed=seed)


@pytest.fixture(scope="session")
def sim_flights():
    """Six one-revolution flights: two per class."""
    return [simulated_flight(k, s) for s in range(2) for k in ("cylinder", "cone", "box")]


@pytest.fixture(scope="session")
def tiny_classifier(sim_flights):
    """A small real classifier trained for two epochs on :func:`sim_flights` (not accurate:
    it exercises the plumbing, not the recognition quality)."""
    from autocomplete3d.classify.classifier import MotionClassifier

    X = [f.command_world for f in sim_flights]
    y = [f.task.primitive.kind for f in sim_flights]
    clf = MotionClassifier(conv_channels=8, hidden_size=8, epochs=2, batch_size=8, seed=0, patience=3)
    return clf.fit(X, y, X, y)


@pytest.fixture(scope="session")
def tiny_model_dir(tiny_classifier, tmp_path_factory):
    """:func:`tiny_classifier` saved as a model directory (for ``--model``)."""
    return tiny_classifier.save(tmp_path_factory.mktemp("model") / "tiny")


def pytest_sessionfinish(session, exitstatus):
    """With ``AUTOCOMPLETE3D_FORBID_SKIPS=1`` (set by the test command, so in CI) a skipped
    test fails the run: every test's requirements are installed there, so a skip would hide
    a test that silently did not run."""
    if os.environ.get("AUTOCOMPLETE3D_FORBID_SKIPS") != "1":
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter else []
    if skipped:
        names = ", ".join(sorted({r.nodeid for r in skipped})[:10])
        reporter.write_line(f"error: {len(skipped)} test(s) skipped in CI: {names}", red=True)
        session.exitstatus = 1
