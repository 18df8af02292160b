"""How long ``imitrec paper`` will take: the work it plans, priced by measured unit costs.

The unit costs (CPU seconds on the project's reference machine: 2 cores of an AMD EPYC,
AVX2) are in ``imitrec/data/report_costs.json``, measured by
``benchmarks/demo_costs.py``: per single-motion scenario, drawing its pool and a test
case, each method's fit on one subset and its decision per trial, an ablation variant's
fit (the variants of a subset share their preprocessing and what is fitted from it), a
trial executed in MuJoCo, the physics pictures of one method; per whole task, each
method's fit and closed-loop trial, a trial in MuJoCo; the work done once (a worker's start, the
leave-one-out sections, Fig. 2, one figure).  :func:`estimate` multiplies them by the
counts a :class:`~imitrec.evaluation.report.ReportPlan` asks for and spreads the work
over the workers (:meth:`Estimate.wall`).  A scenario or method without a measured cost
is priced as the mean of those measured (and the estimate says it is rough).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from statistics import mean

#: The parent's share of a worker's start (imports) and of the other work it does alone,
#: and what is lost at the end of each parallel section (one worker finishing alone).
SECTION_TAIL = 2.0  # s of wall time per parallel section


@cache
def unit_costs() -> dict:
    """The measured unit costs (``imitrec/data/report_costs.json``)."""
    text = resources.files("imitrec").joinpath("data/report_costs.json").read_text("utf-8")
    return json.loads(text)


@dataclass
class Estimate:
    """CPU seconds per part of the report: ``parallel`` on the workers and in the parent's
    thread beside them, ``serial`` in the parent alone (its start)."""

    parallel: dict[str, float] = field(default_factory=dict)
    serial: dict[str, float] = field(default_factory=dict)
    sections: int = 0
    #: Whether every unit was measured (False: some were priced as a mean).
    measured: bool = True

    @property
    def cpu(self) -> float:
        return sum(self.parallel.values()) + sum(self.serial.values())

    def wall(self, workers: int, cores: int | None = None) -> float:
        """Seconds on ``cores`` idle cores (this machine's, if None) with ``workers``."""
        cores = cores or os.cpu_count() or 1
        spread = max(1, min(workers, cores))
        return (
            sum(self.parallel.values()) / spread
            + sum(self.serial.values())
            + SECTION_TAIL * self.sections * (spread > 1)
        )


class _Prices:
    """The unit costs with a mean for what was not measured."""

    def __init__(self, costs: dict, estimate: Estimate):
        self.costs, self.estimate = costs, estimate

    def of(self, group: str, name: str) -> dict:
        table = self.costs[group]
        if name in table:
            return table[name]
        self.estimate.measured = False
        return _mean_entry(list(table.values()))

    def method(self, entry: dict, key: str, method: str) -> float:
        if method in entry[key]:
            return entry[key][method]
        self.estimate.measured = False
        return mean(entry[key].values())


def _mean_entry(entries: list[dict]) -> dict:
    out: dict = {}
    for key, value in entries[0].items():
        if isinstance(value, dict):
            methods = {m for e in entries for m in e[key]}
            out[key] = {m: mean(e[key][m] for e in entries if m in e[key]) for m in methods}
        else:
            out[key] = mean(e[key] for e in entries)
    return out


def estimate(plan) -> Estimate:
    """The CPU seconds of every part of ``plan`` (a
    :class:`~imitrec.evaluation.report.ReportPlan`), priced by :func:`unit_costs`."""
    from .ablation import ablation_variants
    from .tasks import TASK_METHODS

    costs = unit_costs()
    out = Estimate()
    prices = _Prices(costs, out)
    subsets = costs["subsets"]
    serial = costs["serial"]
    workers = max(1, plan.n_jobs)
    out.serial["start"] = serial["worker_start"]  # the parent's imports
    if workers > 1:
        out.parallel["start"] = serial["worker_start"] * workers
    v = physics = pictures = ablation = figures = 0.0
    shown = [m for m in plan.physics_methods if m in plan.methods] or plan.methods[:1]
    for scenario in plan.scenarios:
        entry = prices.of("scenarios", scenario.name)
        counts = len(scenario.demo_counts)
        ends = len({scenario.demo_counts[0], scenario.demo_counts[-1]})
        v += entry["pool"] + plan.trials * entry["case"]
        fit = {m: prices.method(entry, "fit", m) for m in (*plan.methods, "robust")}
        decide = {m: prices.method(entry, "decide", m) for m in (*plan.methods, "robust")}
        for method in plan.methods:
            # the oracle is derived from robust's fit when robust runs too, else fitted as it
            alone = method == "oracle" and "robust" not in plan.methods
            fitted = fit["robust"] if alone else fit[method]
            v += counts * (subsets * fitted + plan.trials * decide[method])
        figures += 1 + sum(m in ("paper", "robust") for m in plan.methods)
        if plan.physics:
            executed = [m for m in plan.methods if m in plan.physics_methods]
            physics += (
                len(executed) * ends * min(plan.physics_trials, plan.trials) * entry["physics"]
            )
            pictures += len(shown) * entry["pictures"]
        if plan.ablation:
            # a variant's fit as the ablation fits the variants of a subset, sharing what
            # they can (measured so), else a whole fit of robust
            shared = entry.get("ablation_fit", fit["robust"])
            per_variant = ends * (subsets * shared + plan.ablation_size * decide["robust"])
            # robust itself is section V's when that ran it on as many trials
            reused = "robust" in plan.methods
            ablation += (len(ablation_variants()) - reused) * per_variant
    out.parallel["section V"] = v
    out.sections = 1
    if plan.physics:
        out.parallel["MuJoCo, section V"] = physics
        out.parallel["physics pictures"] = pictures
        out.sections += 1
    tasks = task_physics = 0.0
    chosen = [m for m in TASK_METHODS if m in plan.methods] or list(TASK_METHODS)
    for name in plan.task_names:
        entry = prices.of("tasks", name)
        tasks += entry["pool"] + plan.task_trials * entry["case"]
        for method in chosen:
            tasks += 2 * (subsets * prices.method(entry, "fit", method))
            tasks += 2 * plan.task_trials * prices.method(entry, "trial", method)
            if plan.physics and method in plan.physics_methods:
                task_physics += (
                    2 * min(plan.task_physics_trials, plan.task_trials) * entry["physics"]
                )
        # its figure (a fit and a plan, in MuJoCo too) in the parent's thread
        figures += (entry["figure"] + entry["pictures"] * plan.physics) / serial["figure"]
    if plan.task_names:
        out.parallel["whole tasks"] = tasks
        if plan.physics:
            out.parallel["MuJoCo, whole tasks"] = task_physics
        out.sections += 1
    # the parent's thread: the figures, the leave-one-out sections
    side = figures * serial["figure"] + serial["fig2"] * ("place_on_coaster" in plan.names)
    if plan.pbdlib is not None:
        side += serial["pbdlib_leave_one_out"]
        side += serial["ablation_leave_one_out"] * plan.ablation
    out.parallel["figures and leave-one-out"] = side
    if plan.ablation:
        out.parallel["ablation"] = ablation
        out.sections += 1
    return out


def duration(seconds: float) -> str:
    """``"3 min 40 s"``, ``"45 s"``."""
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes, rest = divmod(seconds, 60)
    return f"{minutes} min {rest:02d} s" if minutes < 60 else f"{minutes / 60:.1f} h"
