"""Run the trials of a study plan: in this process, in local processes, or on a Ray cluster.

Every trial is independent and fully determined by its :class:`TrialSpec` (shape, task and
flight seeds), its pilot and the study settings, so the backends give identical results for
the same plan; they differ only in where the trials run. Each worker loads the classifier once
(``model``: a model directory, or ``None`` for the shipped model) and keeps it for every
trial it runs. Results come back in plan order whatever order they finish in; a progress bar
(tqdm, on stderr) counts finished trials.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from autocomplete3d.study.plan import StudyConfig, StudyPlan, TrialSpec
from autocomplete3d.study.trials import TrialResult, run_trial

__all__ = ["BACKENDS", "run_study", "simulate_study", "load_classifier"]

#: The backends :func:`run_study` knows.
BACKENDS: tuple[str, ...] = ("local", "ray")

_CLASSIFIERS: dict[str | None, Any] = {}


def load_classifier(model: str | None) -> Any:
    """The classifier in ``model`` (a directory) or the shipped one, loaded once per process."""
    key = None if model is None else os.fspath(model)
    if key not in _CLASSIFIERS:
        if key is None:
            from autocomplete3d.recognise import default_classifier

            _CLASSIFIERS[key] = default_classifier()
        else:
            from autocomplete3d.classify.classifier import MotionClassifier

            _CLASSIFIERS[key] = MotionClassifier.load(key)
    return _CLASSIFIERS[key]


def _run_one(spec: TrialSpec, pilot: Any, config: StudyConfig, model: str | None) -> TrialResult:
    return run_trial(spec, pilot, config, load_classifier(model))


def _bar(total: int, progress: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not progress, desc=desc, unit="trial", leave=True)


def run_study(
    plan: StudyPlan,
    *,
    workers: int = 1,
    backend: str = "local",
    model: str | None = None,
    progress: bool = True,
    ray_address: str | None = None,
    indices: Sequence[int] | None = None,
) -> list[TrialResult]:
    """Run the trials of ``plan`` (all, or those at ``indices``) and return their results in
    plan order.

    Parameters
    ----------
    plan : what to fly.  workers : parallel workers (local processes, or Ray CPUs for a local
        Ray started here).  backend : ``"local"`` or ``"ray"``.
    model : classifier directory; ``None`` for the shipped model.
    progress : show a progress bar.  ray_address : an existing Ray cluster to connect to
        (e.g. ``"auto"``); default starts a local Ray with ``workers`` CPUs (or uses the one
        already started in this process).
    indices : which trials of the plan to run.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if model is not None and not os.path.isdir(model):
        raise ValueError(f"model {model!r} is not a directory")
    idx = list(range(len(plan.trials))) if indices is None else [int(i) for i in indices]
    for i in idx:
        if not 0 <= i < len(plan.trials):
            raise ValueError(f"trial index {i} is outside the plan (0..{len(plan.trials) - 1})")
    jobs = [(plan.trials[i], plan.pilot(plan.trials[i])) for i in idx]
    if backend == "ray":
        return _run_ray(jobs, plan.config, model, workers, progress, ray_address)
    if workers == 1 or len(jobs) <= 1:
        load_classifier(model)  # fail before the bar if there is no model
        out = []
        with _bar(len(jobs), progress, "study (1 process)") as bar:
            for spec, pilot in jobs:
                out.append(_run_one(spec, pilot, plan.config, model))
                bar.update()
        return out
    return _run_processes(jobs, plan.config, model, workers, progress)


def _run_processes(jobs, config, model, workers, progress) -> list[TrialResult]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    load_classifier(model)  # fail early here rather than in every worker
    ctx = mp.get_context("spawn")  # no forked torch/BLAS thread state in the workers
    out: list[TrialResult | None] = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool, \
            _bar(len(jobs), progress, f"study ({workers} processes)") as bar:
        futures = {pool.submit(_run_one, spec, pilot, config, model): k
                   for k, (spec, pilot) in enumerate(jobs)}
        for fut in as_completed(futures):
            out[futures[fut]] = fut.result()
            bar.update()
    return out  # type: ignore[return-value]


def _run_ray(jobs, config, model, workers, progress, address) -> list[TrialResult]:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install ray") from None
    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=2)(_run_one)
        config_ref = ray.put(config)
        refs = [remote.remote(spec, pilot, config_ref, model) for spec, pilot in jobs]
        pending = list(refs)
        with _bar(len(refs), progress, "study (ray)") as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                bar.update(len(done))
        return list(ray.get(refs))
    finally:
        if started:
            ray.shutdown()


def simulate_study(
    config: StudyConfig,
    out: str | os.PathLike,
    *,
    workers: int = 1,
    backend: str = "local",
    model: str | None = None,
    progress: bool = True,
    ray_address: str | None = None,
    command: str | None = None,
) -> dict:
    """Plan, fly and report a simulated study into ``out``: ``plan.json``, ``trials.csv``,
    ``summary.json``, ``report.md``, ``bars.png``, ``trajectories.png``; returns the summary.
    """
    import json
    import time
    from pathlib import Path

    from autocomplete3d.study.plan import make_plan
    from autocomplete3d.study.report import write_report

    out = Path(out)
    plan = make_plan(config)
    t0 = time.perf_counter()
    results = run_study(plan, workers=workers, backend=backend, model=model,
                        progress=progress, ray_address=ray_address)
    elapsed = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "plan.json").write_text(json.dumps(plan.to_dict(), indent=1) + "\n")
    records = [r for res in results for r in res.records]
    meta = {"kind": "simulated", "seed": config.seed, "model": model or "shipped default",
            "backend": backend, "workers": workers, "elapsed_s": round(elapsed, 1),
            "trial_cpu_s": round(sum(r.cpu_s for r in results), 1),
            "command": command, "config": config.to_dict()}
    return write_report(out, records, tasks={r.spec.key: r.spec.task for r in results},
                        paths={r.spec.key: r.paths for r in results}, meta=meta)
