"""What each unit of ``make demo``'s work costs on this machine, in CPU seconds.

``imitrec paper`` estimates its own run time from the work it plans
(:mod:`imitrec.evaluation.costs`) with the unit costs of
``src/imitrec/data/report_costs.json``; this script measures them again (CPU time,
``time.process_time``, so a busy machine changes them little) and writes that file:

    python benchmarks/demo_costs.py            # print the costs
    python benchmarks/demo_costs.py --write    # and write report_costs.json

Units, per single-motion scenario: drawing its pool and a test case; per method a fit
on one subset (the mean of the smallest and the largest demo count; ``oracle``
derived from ``robust``'s fit, as the report does) and one decision judged (per trial,
from a batch); an ablation variant's fit, as the ablation fits the variants of one
subset (sharing what they can); one trial of ``paper`` or ``robust`` executed in MuJoCo;
the physics pictures of one method (three trials rendered).  Per whole task and method:
a fit and one closed-loop trial (with its open loop); one trial in MuJoCo.  Then the
serial parts: starting a worker, the leave-one-out sections, Fig. 2, one figure.
About 10 minutes of CPU.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from imitrec.errors import InputError
from imitrec.evaluation.report import default_methods
from imitrec.evaluation.trials import DEFAULT_SUBSETS, make_estimator, subset, subset_indices
from imitrec.sim import SCENARIOS, TASK_SCENARIOS

COSTS = Path(__file__).parents[1] / "src" / "imitrec" / "data" / "report_costs.json"
PBDLIB = Path(__file__).parents[1] / "examples" / "pbdlib" / "reach_target.npy"
cpu = time.process_time


def cases_of(scenario, start: int, stop: int, seed: int = 0) -> list:
    return [scenario.test_case(np.random.default_rng([seed, 1, t])) for t in range(start, stop)]


def pool_and_cases(scenario, trials: int) -> tuple:
    """A scenario's (or whole task's) pool, its first ``trials`` test cases, and their
    costs: ``{"pool": s, "case": s a case}``."""
    started = cpu()
    pool = scenario.demonstration_pool(np.random.default_rng([0, 0]))
    out: dict = {"pool": cpu() - started}
    started = cpu()
    cases = cases_of(scenario, 0, trials)
    out["case"] = (cpu() - started) / trials
    return pool, cases, out


def scenario_costs(scenario, trials: int, physics_trials: int) -> dict:
    """One scenario's unit costs (see the module)."""
    pool, cases, out = pool_and_cases(scenario, trials)
    counts = sorted({scenario.demo_counts[0], scenario.demo_counts[-1]})
    fit: dict[str, list[float]] = {}
    decide: dict[str, list[float]] = {}
    physics: list[float] = []
    ablation: list[float] = []
    for n in counts:
        demos = subset(pool, subset_indices(0, scenario.pool_size, n, 0))
        fitted = {}
        for method in default_methods():
            started = cpu()
            try:
                if method == "oracle" and "robust" in fitted:
                    from imitrec.baselines.oracle import Oracle

                    estimator = Oracle.from_fitted(fitted["robust"], *scenario.oracle)
                else:
                    estimator = make_estimator(method, scenario, {}).fit(demos)
            except InputError:
                continue
            fit.setdefault(method, []).append(cpu() - started)
            fitted[method] = estimator
            started = cpu()
            decisions = estimator.reproduce_many([c.scene for c in cases], errors="return")
            ok = [i for i, d in enumerate(decisions) if not isinstance(d, InputError)]
            scenario.success_many([cases[i] for i in ok], [decisions[i].goal for i in ok])
            decide.setdefault(method, []).append((cpu() - started) / trials)
            if method in ("paper", "robust"):
                from imitrec.physics import physical_success

                for i in ok[:physics_trials]:
                    started = cpu()
                    physical_success(scenario, cases[i], decisions[i])
                    physics.append(cpu() - started)
        ablation.append(ablation_fit(scenario, demos))
    out["fit"] = {m: statistics.mean(v) for m, v in fit.items()}
    out["decide"] = {m: statistics.mean(v) for m, v in decide.items()}
    out["physics"] = statistics.mean(physics) if physics else 0.0
    out["ablation_fit"] = statistics.mean(ablation)
    return out


def ablation_fit(scenario, demos) -> float:
    """A variant's fit in the ablation, one of a subset: the variants but ``robust`` (section
    V's) fitted one after another in one block, as a worker fits them (sharing the
    preprocessing and the stages fitted from the same results); the mean per variant."""
    from imitrec.baselines.common import one_detection
    from imitrec.evaluation.ablation import ablation_variants
    from imitrec.method.stages.preprocessing import shared_preprocessing

    variants = ablation_variants()[1:]
    started = cpu()
    with one_detection(), shared_preprocessing():
        for _, params in variants:
            try:
                make_estimator("robust", scenario, params).fit(demos)
            except InputError:
                continue
    return (cpu() - started) / len(variants)


def pictures_cost(name: str, method: str) -> float:
    """The physics pictures of one scenario and method (three trials rendered)."""
    from imitrec.evaluation.report import _pictures

    with tempfile.TemporaryDirectory() as where:
        started = cpu()
        _pictures(name, Path(where), 0, method)
        return cpu() - started


def task_costs(scenario, trials: int, physics_trials: int) -> dict:
    """One whole task's unit costs: per method a fit and a closed-loop trial; a trial in
    MuJoCo (``paper`` and ``robust``)."""
    from imitrec.evaluation.tasks import TASK_METHODS, closed_loop_many, make_task, open_loop

    pool, cases, out = pool_and_cases(scenario, trials)
    fit: dict[str, list[float]] = {}
    trial: dict[str, list[float]] = {}
    physics: list[float] = []
    for n in (5, 10):
        demos = subset(pool, subset_indices(0, scenario.pool_size, n, 0))
        for method in TASK_METHODS:
            started = cpu()
            task = make_task(method, {}).fit(demos)
            fit.setdefault(method, []).append(cpu() - started)
            started = cpu()
            looped = closed_loop_many(
                scenario, task, cases, lambda i, k: np.random.default_rng([0, 3, i, k])
            )
            for case, (_, plan) in zip(cases, looped, strict=True):
                open_loop(scenario, case, plan)
            trial.setdefault(method, []).append((cpu() - started) / trials)
            if method in ("paper", "robust"):
                from imitrec.physics import run_task

                for t, case in enumerate(cases[:physics_trials]):
                    started = cpu()
                    run_task(
                        scenario, case, task, lambda k, t=t: np.random.default_rng([0, 4, t, k])
                    )
                    physics.append(cpu() - started)
    out["fit"] = {m: statistics.mean(v) for m, v in fit.items()}
    out["trial"] = {m: statistics.mean(v) for m, v in trial.items()}
    out["physics"] = statistics.mean(physics)
    from imitrec.evaluation.task_report import physics_pictures, plot_task_steps

    with tempfile.TemporaryDirectory() as where:
        where = Path(where)
        started = cpu()
        task = make_task("robust", {}).fit(
            subset(pool, subset_indices(0, scenario.pool_size, 5, 0))
        )
        plot_task_steps(scenario, cases[0], task, where / "task.png")
        out["figure"] = cpu() - started
        started = cpu()
        physics_pictures(scenario, cases[0], task, where, 0, "robust", 5)
        out["pictures"] = cpu() - started
    return out


def serial_costs() -> dict:
    """What the report does in its own process (or once per worker)."""
    from imitrec.evaluation.ablation import ablation_leave_one_out
    from imitrec.evaluation.report import (
        pbdlib_section,
        plot_feature_distributions,
        plot_success,
        plot_templates,
    )
    from imitrec.evaluation.trials import evaluate
    from imitrec.recordings.pbdlib import import_pbdlib

    out: dict = {}
    # a worker's start: a new interpreter importing what a worker imports
    probe = (
        "import time, imitrec.evaluation.trials, imitrec.methods, imitrec.physics, imitrec.sim;"
        "import scipy.spatial.transform, scipy.interpolate, mujoco;"
        "print(time.process_time())"
    )
    runs = [float(subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                                 text=True).stdout) for _ in range(3)]  # fmt: skip
    out["worker_start"] = min(runs)
    drawings = import_pbdlib(PBDLIB)
    started = cpu()
    pbdlib_section(PBDLIB, drawings)
    out["pbdlib_leave_one_out"] = cpu() - started
    started = cpu()
    ablation_leave_one_out(drawings)
    out["ablation_leave_one_out"] = cpu() - started
    with tempfile.TemporaryDirectory() as where:
        where = Path(where)
        started = cpu()
        plot_feature_distributions(where / "fig2.png")
        out["fig2"] = cpu() - started
        evaluation = evaluate("place_on_coaster", "paper", trials=10)
        started = cpu()
        plot_success(SCENARIOS["place_on_coaster"], [evaluation] * 6, where / "s.png")
        plot_templates(evaluation, where / "t.png")
        out["figure"] = (cpu() - started) / 2
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40, help="test cases decided per count")
    parser.add_argument("--physics", type=int, default=3, help="MuJoCo trials per count, method")
    parser.add_argument("--write", action="store_true", help=f"write {COSTS.name}")
    parser.add_argument("--only", help="comma-separated scenarios (a partial run; no --write)")
    args = parser.parse_args()
    only = set(args.only.split(",")) if args.only else None
    costs: dict = {"measured": time.strftime("%Y-%m-%d"), "scenarios": {}, "tasks": {}}
    for name, scenario in SCENARIOS.items():
        if only is not None and name not in only:
            continue
        costs["scenarios"][name] = scenario_costs(scenario, args.trials, args.physics)
        costs["scenarios"][name]["pictures"] = statistics.mean(
            pictures_cost(name, m) for m in ("paper", "robust")
        )
        print(name, json.dumps(costs["scenarios"][name]), flush=True)
    for name in TASK_SCENARIOS:
        if only is not None and name not in only:
            continue
        costs["tasks"][name] = task_costs(TASK_SCENARIOS[name], 10, 2)
        print(name, json.dumps(costs["tasks"][name]), flush=True)
    costs["serial"] = serial_costs()
    costs["subsets"] = DEFAULT_SUBSETS
    print(json.dumps(costs["serial"]))
    if args.write and only is None:
        COSTS.write_text(json.dumps(costs, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        print(f"wrote {COSTS}")


if __name__ == "__main__":
    main()
