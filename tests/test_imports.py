"""The import rule: no module of the online pipeline imports the simulator.

The pipeline stands on ``vehicle.py`` and ``geometry/primitives.py``; ``sim/`` is one backend
of them and, with the other consumers below, may import the pipeline but not the other way
round. Every module of the package that is not a consumer counts as the pipeline, so a new
stage (a planning module, a fit worker, a split of the assistant) is checked without being
listed here. Imports are read with ``ast`` (top level, inside functions and under
``TYPE_CHECKING`` alike), so nothing is imported to check them.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import autocomplete3d

PACKAGE_DIR = Path(autocomplete3d.__file__).resolve().parent
FORBIDDEN = "autocomplete3d.sim"

#: Consumers of the pipeline (ARCHITECTURE.md): backends, front ends, offline tools.
CONSUMER_PACKAGES = ("sim", "ros", "ui", "study", "training", "dataset")
CONSUMER_MODULES = ("cli.py", "__main__.py", "demo.py", "logs.py", "metrics.py",
                    "flightlog.py", "workers.py")

#: Stages that must be found by the pattern (so that it cannot silently match nothing).
STAGES = ("changepoints.py", "recognise.py", "classify/classifier.py", "suggest.py",
          "geometry/fit.py", "geometry/primitives.py", "complete.py", "safety.py",
          "autopilot.py", "assistant.py", "vehicle.py", "loop.py", "resample.py", "types.py")

#: Known breaches, each with its reason; strict, so the test fails once one is fixed.
KNOWN: dict[str, str] = {}


def pipeline_modules() -> list[str]:
    """Paths (relative to the package, POSIX) of every module of the online pipeline."""
    out = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        rel = path.relative_to(PACKAGE_DIR)
        if rel.parts[0] in CONSUMER_PACKAGES or rel.as_posix() in CONSUMER_MODULES:
            continue
        out.append(rel.as_posix())
    return out


def _module_name(rel: str) -> str:
    parts = rel[:-3].split("/")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["autocomplete3d", *parts])


def sim_imports(source: str, rel: str) -> list[str]:
    """``"line: statement"`` of every import of ``autocomplete3d.sim`` in ``source``."""
    package = _module_name(rel) if rel.endswith("__init__.py") else _module_name(rel).rsplit(
        ".", 1)[0]
    hits = []

    def forbidden(name: str) -> bool:
        return name == FORBIDDEN or name.startswith(FORBIDDEN + ".")

    for node in ast.walk(ast.parse(source, filename=rel)):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[:len(up) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                  "import_module", "__import__")):
            names = [node.args[0].value]
        if any(forbidden(n) for n in names):
            hits.append(f"{node.lineno}: {ast.get_source_segment(source, node)}")
    return hits


def _params():
    return [pytest.param(rel, marks=pytest.mark.xfail(strict=True, reason=KNOWN[rel]))
            if rel in KNOWN else rel for rel in pipeline_modules()]


@pytest.mark.parametrize("rel", _params())
def test_no_pipeline_module_imports_the_simulator(rel):
    source = (PACKAGE_DIR / rel).read_text(encoding="utf-8")
    hits = sim_imports(source, rel)
    assert not hits, f"{rel} imports {FORBIDDEN}:\n" + "\n".join(hits)


def test_the_pattern_finds_every_stage_and_no_consumer():
    found = set(pipeline_modules())
    assert set(STAGES) <= found, sorted(set(STAGES) - found)
    assert not any(rel.split("/")[0] in CONSUMER_PACKAGES for rel in found)
    assert set(KNOWN) <= found


@pytest.mark.parametrize("source, rel, expected", [
    ("import autocomplete3d.sim.vehicle\n", "x.py", 1),
    ("from autocomplete3d import sim\n", "x.py", 1),
    ("from autocomplete3d import types, sim as s\n", "x.py", 1),
    ("from autocomplete3d.sim.world import Scene\n", "x.py", 1),
    ("def f():\n    from autocomplete3d.sim import runner\n", "x.py", 1),
    ("from .sim.world import Scene\n", "x.py", 1),
    ("from ..sim import vehicle\n", "geometry/x.py", 1),
    ("from . import sim\n", "x.py", 1),
    ("import importlib\nimportlib.import_module('autocomplete3d.sim.world')\n", "x.py", 1),
    ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
     "    from autocomplete3d.sim.world import Scene\n", "x.py", 1),
    ("from autocomplete3d.vehicle import VehicleState\n", "x.py", 0),
    ("from autocomplete3d.simulation_free import x\nimport autocomplete3d.simx\n", "x.py", 0),
    ("from . import types\nfrom .geometry import primitives\n", "x.py", 0),
    ("from .sim import x\n", "geometry/x.py", 0),  # autocomplete3d.geometry.sim, not ours
    ('"""see autocomplete3d.sim.world.Scene"""\n', "x.py", 0),
])
def test_the_check_reads_every_form_of_import(source, rel, expected):
    assert len(sim_imports(source, rel)) == expected
