"""Success rates over simulated reproductions: the protocol of the paper's section V.

For a scenario, a method and a seed:

* one pool of demonstrations is drawn (``scenario.demonstration_pool``);
* ``trials`` test cases are drawn, the same for every demo count and method
  (so that methods are compared on identical start states);
* for each demo count ``n``, trial ``t`` learns from subset ``t mod S`` of the
  pool, where the ``S`` subsets (``subsets``, default 10) are random ``n``-subsets
  of the pool, each fitted once;
* a trial succeeds if the scenario's success rule accepts the decision's goal on
  the true state; a method that cannot decide (no candidate explains the scene)
  fails that trial, recorded as the template ``(none)``.

Every random draw comes from a generator seeded by ``(seed, purpose, ...)``, so a
result depends on the seed only -- not on the number of worker processes.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import InputError
from .scene import DemonstrationSet

NO_DECISION = "(none)"
DEFAULT_SUBSETS = 10


@dataclass
class CountResult:
    """The trials of one demo count."""

    demos: int
    trials: int
    successes: int
    templates: dict[str, int]
    seconds: float
    physical_successes: int | None = None

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def to_dict(self) -> dict[str, Any]:
        out = {
            "demos": self.demos,
            "trials": self.trials,
            "success_rate": self.success_rate,
            "templates": dict(self.templates),
            "seconds": round(self.seconds, 3),
        }
        if self.physical_successes is not None:
            out["physical_success_rate"] = self.physical_successes / self.trials
        return out


@dataclass
class Evaluation:
    """All demo counts of one scenario and method."""

    scenario: str
    method: str
    seed: int
    params: dict[str, Any]
    results: list[CountResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "method": self.method,
            "seed": self.seed,
            "params": dict(self.params),
            "results": [r.to_dict() for r in self.results],
        }


def subset(pool: DemonstrationSet, indices) -> DemonstrationSet:
    """The demonstrations of ``pool`` at ``indices`` (in pool order)."""
    chosen = [pool.demonstrations[i] for i in sorted(indices)]
    return DemonstrationSet(pool.action, pool.frame, pool.entities, chosen, pool.source)


def subset_indices(seed: int, pool_size: int, n: int, j: int) -> np.ndarray:
    """The ``j``-th random ``n``-subset of a pool, determined by the seed alone."""
    rng = np.random.default_rng([seed, 2, n, j])
    return np.sort(rng.choice(pool_size, size=n, replace=False))


def make_estimator(method: str, scenario, params: dict[str, Any]):
    """The estimator of ``method`` (``oracle`` gets the scenario's true candidate)."""
    from .methods import make_method

    if method == "oracle":
        from .baselines.oracle import Oracle

        template, binding = scenario.oracle
        accepted = {"alpha", "bin_length", "bin_angle", "library"}
        return Oracle(template, binding, **{k: v for k, v in params.items() if k in accepted})
    return make_method(method, **params)


def run_chunk(
    scenario_name: str,
    method: str,
    params: dict[str, Any],
    pool: DemonstrationSet,
    indices: np.ndarray,
    cases: list,
    physics: bool = False,
) -> list[tuple[bool, str, bool | None]]:
    """Fit once on ``pool[indices]`` and decide every case: ``(success, template, physical)``."""
    from .sim import get_scenario

    scenario = get_scenario(scenario_name)
    estimator = make_estimator(method, scenario, params).fit(subset(pool, indices))
    out = []
    for case in cases:
        try:
            decision = estimator.reproduce(case.scene)
        except InputError:
            out.append((False, NO_DECISION, False if physics else None))
            continue
        ok = bool(scenario.success(case, decision.goal))
        physical = None
        if physics:
            from .physics import physical_success

            physical = bool(physical_success(scenario, case, decision))
        out.append((ok, decision.template, physical))
    return out


def evaluate(
    scenario_name: str,
    method: str,
    demo_counts: list[int] | None = None,
    trials: int = 500,
    seed: int = 0,
    params: dict[str, Any] | None = None,
    subsets: int = DEFAULT_SUBSETS,
    n_jobs: int = 1,
    physics: bool = False,
    progress: Callable[[int], None] | None = None,
) -> Evaluation:
    """Evaluate ``method`` on ``scenario_name`` (see the module docstring).

    Parameters
    ----------
    demo_counts : list of int, optional
        Numbers of demonstrations; the scenario's own counts if omitted.
    n_jobs : int
        Worker processes (joblib); the result does not depend on it.
    progress : callable, optional
        Called with the number of trials just finished.
    """
    from .sim import get_scenario

    scenario = get_scenario(scenario_name)
    params = dict(params or {})
    counts = list(demo_counts or scenario.demo_counts)
    for n in counts:
        if not 2 <= n <= scenario.pool_size:
            raise InputError(
                "--demos", "", f"{n} demonstrations: {scenario_name} has 2 to {scenario.pool_size}"
            )
    if trials < 1:
        raise InputError("--trials", "", f"must be at least 1, got {trials}")
    pool = scenario.demonstration_pool(np.random.default_rng([seed, 0]))
    cases = [scenario.test_case(np.random.default_rng([seed, 1, t])) for t in range(trials)]
    n_subsets = min(subsets, trials)
    jobs = []
    for n in counts:
        for j in range(n_subsets):
            members = [cases[t] for t in range(j, trials, n_subsets)]
            jobs.append((n, j, subset_indices(seed, scenario.pool_size, n, j), members))

    def call(job):
        n, j, indices, members = job
        return run_chunk(scenario_name, method, params, pool, indices, members, physics)

    started = time.perf_counter()
    outputs: list = [None] * len(jobs)
    if n_jobs == 1:
        for i, job in enumerate(jobs):
            outputs[i] = call(job)
            if progress:
                progress(len(job[3]))
    else:
        from joblib import Parallel, delayed

        runner = Parallel(n_jobs=n_jobs, return_as="generator")
        tasks = (
            delayed(run_chunk)(scenario_name, method, params, pool, job[2], job[3], physics)
            for job in jobs
        )
        for i, result in enumerate(runner(tasks)):
            outputs[i] = result
            if progress:
                progress(len(jobs[i][3]))
    elapsed = time.perf_counter() - started

    evaluation = Evaluation(scenario_name, method, seed, _public(params))
    for n in counts:
        rows = [r for job, out in zip(jobs, outputs, strict=True) if job[0] == n for r in out]
        templates = Counter(template for _, template, _ in rows)
        physical = [p for _, _, p in rows]
        evaluation.results.append(
            CountResult(
                demos=n,
                trials=len(rows),
                successes=sum(ok for ok, _, _ in rows),
                templates=dict(sorted(templates.items(), key=lambda kv: (-kv[1], kv[0]))),
                seconds=elapsed * len(rows) / max(1, trials * len(counts)),
                physical_successes=sum(bool(p) for p in physical) if physics else None,
            )
        )
    return evaluation


def _public(params: dict[str, Any]) -> dict[str, Any]:
    """Parameters as they go into a report (the library by its template/expert names)."""
    out = {}
    for key, value in params.items():
        if key == "library" and value is not None:
            out[key] = {
                "templates": [t.name for t in value.templates],
                "experts": [e.name for e in value.experts],
            }
        else:
            out[key] = value
    return out
