"""What one trial of the report costs, part by part: draw, fit, decide, judge.

For every built-in single-motion scenario (or those named), CPU time
(``time.process_time``) of drawing its pool and a test case, and per method of the
report: one fit on the first subset at the largest demo count, ``reproduce_many`` on
``N`` test cases (per scene) and judging their goals (``success_many``, per goal).
Then the sums at 500 trials, 10 subsets and every demo count -- what ``imitrec paper``
spends on each part.

    python benchmarks/evaluation_costs.py [N] [scenario,scenario,...]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from imitrec.errors import InputError
from imitrec.evaluation.report import default_methods
from imitrec.evaluation.trials import make_estimator, subset, subset_indices
from imitrec.sim import SCENARIOS

TRIALS, SUBSETS = 500, 10


def main(n: int = 20, names: list[str] | None = None) -> None:
    cpu = time.process_time
    totals: dict[str, list[float]] = {}
    for name in names or list(SCENARIOS):
        scenario = SCENARIOS[name]
        started = cpu()
        pool = scenario.demonstration_pool(np.random.default_rng([0, 0]))
        pool_s = cpu() - started
        started = cpu()
        cases = [scenario.test_case(np.random.default_rng([0, 1, t])) for t in range(n)]
        case_s = (cpu() - started) / n
        count = scenario.demo_counts[-1]
        part = subset(pool, subset_indices(0, scenario.pool_size, count, 0))
        row = [f"{name:22s} pool {1e3 * pool_s:6.0f} ms, case {1e3 * case_s:5.1f} ms"]
        for method in default_methods():
            try:
                started = cpu()
                estimator = make_estimator(method, scenario, {}).fit(part)
                fit_s = cpu() - started
            except InputError:  # the oracle's candidate is not in this subset
                row.append(f"{method}: -")
                continue
            started = cpu()
            decisions = estimator.reproduce_many([c.scene for c in cases], errors="return")
            decide_s = (cpu() - started) / n
            started = cpu()
            decided = [i for i, d in enumerate(decisions) if not isinstance(d, InputError)]
            scenario.success_many([cases[i] for i in decided], [decisions[i].goal for i in decided])
            judge_s = (cpu() - started) / n
            row.append(f"{method}: fit {1e3 * fit_s:.0f}, decide {1e3 * decide_s:.2f}, "
                       f"judge {1e3 * judge_s:.2f}")  # fmt: skip
            counts = len(scenario.demo_counts)
            sums = totals.setdefault(method, [0.0, 0.0, 0.0])
            sums[0] += fit_s * counts * SUBSETS
            sums[1] += decide_s * counts * TRIALS
            sums[2] += judge_s * counts * TRIALS
        print(" | ".join(row), flush=True)
    print(f"CPU s at {TRIALS} trials, {SUBSETS} subsets, every demo count: fit, decide, judge")
    for method, (fit_s, decide_s, judge_s) in totals.items():
        print(f"  {method:13s} {fit_s:8.1f} {decide_s:8.1f} {judge_s:8.1f}")


if __name__ == "__main__":
    main(
        int(sys.argv[1]) if len(sys.argv) > 1 else 20,
        sys.argv[2].split(",") if len(sys.argv) > 2 else None,
    )
