"""What each improvement of ``--method robust`` is worth: every option switched off alone.

The options are those whose value differs between the ``robust`` and the ``paper``
presets of the one estimator (:data:`~imitrec.method.parameters.PARAMETERS`), so that
a new option joins the ablation by being given a robust value.  Each variant is
``robust`` with one option set back to the paper's value; all see the same pools,
subsets and test cases (:func:`~imitrec.evaluation.trials.evaluate_many`), and the same
leave-one-out on real demonstrations.  Options that cannot change a goal
(:data:`GOAL_NEUTRAL`, such as the trajectory's smoothing) are left out: the
ablation judges goals only; so are those that change only whole tasks' steps
(``grasped_frame``, ``released_frame``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..method.parameters import PRESETS
from ..scene import DemonstrationSet
from .leave_one_out import LeaveOneOut, leave_one_out
from .trials import Evaluation, Spec, evaluate_many

#: Options of ``robust`` that never change a goal (so never a success rate), and those
#: that change only the steps of whole tasks (the ablation's scenarios are single motions).
GOAL_NEUTRAL = ("trajectory_smoothing", "grasped_frame", "released_frame")


def ablation_variants() -> list[tuple[str, dict[str, Any]]]:
    """``[("robust", {}), ("smoothing=0.0", {"smoothing": 0.0}), ...]``: robust, then
    robust with each improvement set back to the paper's value.

    ``make_method`` reads ``None`` as "not given", so an option that is ``None`` in
    the paper is passed as ``0`` (``bin_scale=0`` is off too).
    """
    paper, robust = PRESETS["paper"], PRESETS["robust"]
    variants: list[tuple[str, dict[str, Any]]] = [("robust", {})]
    for option, value in paper.items():
        if option in robust and robust[option] != value and option not in GOAL_NEUTRAL:
            off = 0 if value is None else value
            variants.append((f"{option}={value}", {option: off}))
    return variants


def run_ablation(
    scenarios: list,
    trials: int,
    seed: int,
    n_jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    finished: Callable[[str], None] | None = None,
    decided: dict | None = None,
) -> list[tuple[str, list[Evaluation]]]:
    """Every variant on the smallest and the largest demo count of every scenario
    (``progress``, ``finished`` and ``decided`` -- what an earlier evaluation of the
    report already ran -- as for :func:`~imitrec.evaluation.trials.evaluate_many`).

    Returns
    -------
    list of (variant label, evaluations in the order of ``scenarios``)
    """
    variants = ablation_variants()
    specs = [
        Spec(s.name, "robust", dict(params), sorted({s.demo_counts[0], s.demo_counts[-1]}))
        for _, params in variants
        for s in scenarios
    ]
    evaluations = evaluate_many(
        specs,
        trials,
        seed,
        n_jobs=n_jobs,
        progress=progress,
        finished=finished,
        decided=decided,
    )
    n = len(scenarios)
    return [(label, evaluations[i * n : (i + 1) * n]) for i, (label, _) in enumerate(variants)]


def ablation_trials(scenarios: list, trials: int) -> int:
    """How many reproductions :func:`run_ablation` makes (for a progress bar)."""
    counts = sum(len({s.demo_counts[0], s.demo_counts[-1]}) for s in scenarios)
    return len(ablation_variants()) * counts * trials


def ablation_leave_one_out(demos: DemonstrationSet) -> list[tuple[str, LeaveOneOut]]:
    """Leave-one-out on real demonstrations for every variant."""
    variants = ablation_variants()
    return [(label, leave_one_out(demos, "robust", params)) for label, params in variants]


def ablation_table(
    results: list[tuple[str, list[Evaluation]]],
    loo: list[tuple[str, LeaveOneOut]] | None = None,
    tolerance: float = 4.0,
) -> list[str]:
    """A Markdown table: one row per scenario and demo count, one column per variant;
    with ``loo``, a last row of leave-one-out goals within ``tolerance``."""
    labels = [label for label, _ in results]
    lines = [
        "| scenario | demos | " + " | ".join(f"`{label}`" for label in labels) + " |",
        "|---|---:|" + "---:|" * len(labels),
    ]
    for s, evaluation in enumerate(results[0][1]):
        for r, row in enumerate(evaluation.results):
            cells = [f"{100 * ev[s].results[r].success_rate:.1f}" for _, ev in results]
            lines.append(f"| {evaluation.scenario} | {row.demos} | " + " | ".join(cells) + " |")
    if loo:
        cells = [f"{result.within(tolerance)}/{len(result.errors)}" for _, result in loo]
        per_fit = len(loo[0][1].errors) - 1
        lines.append(
            f"| pbdlib, within {tolerance:g} | {per_fit} per fit | " + " | ".join(cells) + " |"
        )
        medians = [f"{float(np.median(result.errors)):.2f}" for _, result in loo]
        lines.append("| pbdlib, median error | | " + " | ".join(medians) + " |")
    return lines


def ablation_document(
    results: list[tuple[str, list[Evaluation]]], loo: list[tuple[str, LeaveOneOut]] | None
) -> dict[str, Any]:
    """The ablation's numbers for ``results.json``."""
    variants = dict(ablation_variants())
    out: dict[str, Any] = {
        "variants": [
            {"label": label, "params": variants[label], "evaluations": [e.to_dict() for e in ev]}
            for label, ev in results
        ]
    }
    if loo:
        out["leave_one_out"] = [{"label": label} | result.to_dict() for label, result in loo]
    return out
