"""``imitrec paper``: the paper's evaluation (section V) as a report with figures.

Every scenario is evaluated with every method on the same seed, the same pools of
demonstrations and the same test cases (:mod:`imitrec.evaluation.trials`).  The report
``DIR/report.md`` holds, per scenario, the success rate against the number of
demonstrations for each method beside the paper's figure, and which templates the
recommender methods chose; ``DIR/results.json`` holds every number and the
configuration that made it.  Figures (PNG): success against demonstrations
(the paper's Fig. 5-7 right), template choices per demo count (Fig. 5-7 left) and
a Fig. 2-like view of two features' histograms and conditional end distributions
for one start state.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from ..files import save_figure, write_atomic
from .trials import Evaluation, Spec, evaluate_many

PAPER_SCENARIOS = ("place_on_coaster", "reach_red_cup", "set_table", "set_table_no_fork")
BASE_METHODS = ("paper", "robust", "all-features", "nearest", "tpgmm", "oracle")
RECOMMENDERS = ("paper", "robust", "oracle")


def default_methods() -> list[str]:
    from ..methods import method_names

    known = set(method_names()) | {"oracle"}
    return [m for m in BASE_METHODS if m in known]


def _savefig(figure, path: Path) -> None:
    save_figure(figure, path, dpi=110, bbox_inches="tight")


def plot_success(scenario, evaluations: list[Evaluation], path: Path) -> None:
    """Success rate against the number of demonstrations, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(5.5, 3.6))
    for evaluation in evaluations:
        x = [r.demos for r in evaluation.results]
        y = [100 * r.success_rate for r in evaluation.results]
        style = "--" if evaluation.method == "oracle" else "-"
        axis.plot(x, y, style, marker="o", ms=3, label=evaluation.method)
    if scenario.paper_success:
        counts = sorted(scenario.paper_success)
        axis.plot(
            counts,
            [100 * scenario.paper_success[n] for n in counts],
            "k*",
            ms=10,
            label="paper (reported)",
        )
    axis.set_xlabel("demonstrations")
    axis.set_ylabel("success rate (%)")
    axis.set_ylim(-2, 102)
    axis.set_title(scenario.name)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, loc="lower right")
    _savefig(figure, path)
    plt.close(figure)


def plot_templates(evaluation: Evaluation, path: Path) -> None:
    """How often each template was chosen, per demo count (stacked bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted({t for r in evaluation.results for t in r.templates})
    figure, axis = plt.subplots(figsize=(5.5, 3.6))
    x = np.arange(len(evaluation.results))
    bottom = np.zeros(len(x))
    for name in names:
        share = np.array([100 * r.templates.get(name, 0) / r.trials for r in evaluation.results])
        axis.bar(x, share, bottom=bottom, label=name)
        bottom += share
    axis.set_xticks(x, [str(r.demos) for r in evaluation.results])
    axis.set_xlabel("demonstrations")
    axis.set_ylabel("chosen (% of trials)")
    axis.set_title(f"{evaluation.scenario}: templates chosen by {evaluation.method}")
    axis.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _savefig(figure, path)
    plt.close(figure)


def plot_feature_distributions(path: Path, seed: int = 0) -> str:
    """A Fig. 2-like plot: two features of ``place_on_coaster`` for one new start.

    Left of each pair: the 2-D histogram ``I_i`` of (start bin, end bin) over ten
    demonstrations, the new start's bin marked; right: the conditional end
    distribution used for the entropy (Eq. 6-7).  Returns a caption.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..method.histograms import conditional_column
    from ..method.what_to_imitate import WhatToImitate
    from ..sim import get_scenario

    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng([seed, 0]))
    case = scenario.test_case(np.random.default_rng([seed, 1, 0]))
    model = WhatToImitate().fit(pool)
    scored = model.score(case.scene)
    wanted = ["rel_x(cup|coaster)", "pos_x(gripper)"]
    figure, axes = plt.subplots(1, 4, figsize=(12, 3.0))
    captions = []
    for f, name in enumerate(wanted):
        i = model.feature_names_.index(name)
        start, end = model.start_bins_[:, i], model.end_bins_[:, i]
        query = model.quantisation_.bins(scored["query"][None, :], model.kinds_)[0, i]
        members, fallback = conditional_column(
            model.start_bins_[:, [i]], model.end_bins_[:, [i]], np.array([query])
        )
        low = int(min(start.min(), end.min(), query)) - 1
        high = int(max(start.max(), end.max(), query)) + 1
        grid = np.zeros((high - low + 1, high - low + 1))
        for s, e in zip(start, end, strict=True):
            grid[int(e) - low, int(s) - low] += 1
        width = model.quantisation_.widths(model.kinds_)[i]
        extent = [(low - 0.5) * width, (high + 0.5) * width] * 2
        ax = axes[2 * f]
        ax.imshow(grid, origin="lower", extent=extent, cmap="Blues", aspect="auto")
        ax.axvline(query * width, color="red", lw=1, label="new start s*")
        ax.set_xlabel(f"start {name} (m)")
        ax.set_ylabel(f"end {name} (m)")
        ax.set_title(f"I for {name}", fontsize=9)
        ax.legend(fontsize=7)
        ax = axes[2 * f + 1]
        chosen = end[members[:, 0]]
        values, counts = np.unique(chosen, return_counts=True)
        ax.bar(values * width, counts / counts.sum(), width=width * 0.9, color="tab:orange")
        entropy = scored["entropy"][i]
        ax.set_title(
            f"end | s*{' (fallback: all demos)' if fallback[0] else ''}: H = {entropy:.2f}",
            fontsize=9,
        )
        ax.set_xlabel(f"end {name} (m)")
        ax.set_ylabel("probability")
        captions.append(f"{name}: H = {entropy:.2f}" + (" (fallback)" if fallback[0] else ""))
    figure.tight_layout()
    _savefig(figure, path)
    plt.close(figure)
    return "; ".join(captions)


def _percent(value: float | None) -> str:
    return "" if value is None else f"{100 * value:.1f}"


def scenario_table(scenario, evaluations: list[Evaluation]) -> list[str]:
    """Markdown rows: demo count x method success rates, the paper's figure last."""
    methods = [e.method for e in evaluations]
    executed = [e for e in evaluations if any(r.physical_successes is not None for r in e.results)]
    physical = bool(executed)
    header = ["demos", *methods]
    if physical:
        header += [f"{e.method} (physics)" for e in executed]
    header.append("paper (reported)")
    lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
    for k, n in enumerate(evaluations[0].results):
        row = [str(n.demos)]
        row += [_percent(e.results[k].success_rate) for e in evaluations]
        if physical:
            row += [
                _percent(e.results[k].physical_successes / e.results[k].physical_trials)
                if e.results[k].physical_successes is not None
                else ""
                for e in executed
            ]
        row.append(_percent(scenario.paper_success.get(n.demos)))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def template_table(evaluation: Evaluation) -> list[str]:
    names = sorted({t for r in evaluation.results for t in r.templates})
    lines = ["| template | " + " | ".join(str(r.demos) for r in evaluation.results) + " |"]
    lines.append("|---|" + "---:|" * len(evaluation.results))
    for name in names:
        cells = [f"{100 * r.templates.get(name, 0) / r.trials:.0f}" for r in evaluation.results]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def write_report(
    output: str | Path,
    trials: int = 500,
    seed: int = 0,
    methods: list[str] | None = None,
    scenarios: list[str] | None = None,
    n_jobs: int = 1,
    physics: bool = False,
    pbdlib: str | Path | None = None,
    physics_trials: int = 100,
    physics_methods: tuple[str, ...] = ("paper", "robust"),
    ablation: bool = False,
    task_trials: int = 100,
    task_physics_trials: int = 20,
) -> Path:
    """Run the evaluation and write ``output/report.md``, ``results.json`` and figures.

    With ``physics``, the first ``physics_trials`` trials of ``physics_methods`` at the
    smallest and the largest demo count of every scenario are also executed in MuJoCo
    (:mod:`imitrec.physics`): a physical success rate beside the geometric one.

    With ``pbdlib`` (a pbdlib-python ``.npy`` file of real human demonstrations),
    the report also holds a leave-one-out comparison on them
    (:mod:`imitrec.evaluation.leave_one_out`).

    With ``ablation``, ``robust`` is also run with each of its options switched
    back to the paper's value alone (:mod:`imitrec.evaluation.ablation`), on the smallest and
    the largest demo count of every scenario (and leave-one-out on ``pbdlib``).

    The whole-task scenarios (:data:`imitrec.sim.TASK_SCENARIOS`, or those named in
    ``scenarios``) get their own section (:mod:`imitrec.evaluation.task_report`):
    ``task_trials`` trials per demo count (5 and 10), and with ``physics`` the first
    ``task_physics_trials`` of ``physics_methods`` also run in MuJoCo.
    """
    from ..errors import InputError
    from ..progress import progress_bar
    from ..sim import SCENARIOS, TASK_SCENARIOS, get_scenario

    methods = methods or default_methods()
    names = scenarios or list(SCENARIOS)
    task_names = [n for n in (scenarios or TASK_SCENARIOS) if n in TASK_SCENARIOS]
    names = [n for n in names if n not in TASK_SCENARIOS]
    known = set(default_methods()) | {"oracle"}
    for method in methods:
        if method not in known:
            raise InputError(
                "--methods", "", f"unknown method {method!r} (known: {', '.join(sorted(known))})"
            )
    chosen = [get_scenario(name) for name in names]
    specs = []
    for s in chosen:
        for m in methods:
            spec = Spec(s.name, m)
            if physics:
                spec.physics_trials = physics_trials if m in physics_methods else 0
                spec.physics_counts = sorted({s.demo_counts[0], s.demo_counts[-1]})
            specs.append(spec)
    total = sum(trials * len(s.demo_counts) for s in chosen) * len(methods)
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with progress_bar(total, "section V") as advance:
        evaluations = evaluate_many(
            specs, trials, seed, n_jobs=n_jobs, physics=physics, progress=advance
        )
    elapsed = time.perf_counter() - started

    by_scenario: dict[str, list[Evaluation]] = {}
    for evaluation in evaluations:
        by_scenario.setdefault(evaluation.scenario, []).append(evaluation)

    command = " ".join(
        [f"imitrec paper --trials {trials} --seed {seed}"]
        + ([f"--methods {','.join(methods)}"] if methods != default_methods() else [])
        + ([f"--scenarios {','.join(names)}"] if scenarios else [])
        + (
            ["--physics"]
            + ([f"--physics-trials {physics_trials}"] if physics_trials != 100 else [])
            if physics
            else []
        )
        + ([f"--pbdlib {Path(pbdlib).name}"] if pbdlib is not None else [])
        + (["--ablation"] if ablation else [])
        + ([f"--task-trials {task_trials}"] if task_names and task_trials != 100 else [])
        + (
            [f"--task-physics-trials {task_physics_trials}"]
            if task_names and physics and task_physics_trials != 20
            else []
        )
    )
    lines = [
        "# imitrec: the paper's evaluation (section V) on the built-in simulator",
        "",
        f"Generated by `{command}`: {trials} test start states "
        f"per demo count, seed {seed}, methods {', '.join(methods)}; {total} reproductions in "
        f"{elapsed:.0f} s on {n_jobs} worker(s), {platform.machine()} {platform.python_version()}.",
        "Success rates in percent; every method sees the same demonstrations and test cases.",
        "The paper's figures are those it reports for its own simulator (section V).",
        "",
    ]
    for scenario in chosen:
        group = by_scenario[scenario.name]
        lines += [f"## {scenario.name}", "", scenario.description, ""]
        lines += scenario_table(scenario, group)
        lines.append("")
        success_png = f"success_{scenario.name}.png"
        plot_success(scenario, group, output / success_png)
        lines += [f"![success rate: {scenario.name}]({success_png})", ""]
        for evaluation in group:
            if evaluation.method in RECOMMENDERS and evaluation.method != "oracle":
                png = f"templates_{scenario.name}_{evaluation.method}.png"
                plot_templates(evaluation, output / png)
                lines += [f"Templates chosen by `{evaluation.method}` (% of trials):", ""]
                lines += template_table(evaluation)
                lines += ["", f"![templates: {scenario.name}, {evaluation.method}]({png})", ""]
    if "place_on_coaster" in names:
        caption = plot_feature_distributions(output / "fig2_feature_distributions.png", seed)
        lines += [
            "## Two features for one new start (after the paper's Fig. 2)",
            "",
            "place_on_coaster, ten demonstrations, the first test start state: the histogram "
            f"I of each feature and its conditional end distribution ({caption}).",
            "",
            "![feature distributions](fig2_feature_distributions.png)",
            "",
        ]
    if physics:
        from ..physics import render_trials

        shown = "paper" if "paper" in methods else methods[0]
        lines += [
            "## Physics: start and settled states",
            "",
            f"The first trials of each scenario executed in MuJoCo by `{shown}` with the most "
            "demonstrations: the planned gripper path in yellow and the goal of the held cup "
            "translucent at the start; what physics left after the release and settling.",
            "",
        ]
        for scenario in chosen:
            lines += [f"### {scenario.name}", ""]
            try:
                pictures = render_trials(scenario.name, output, seed, n=3, method=shown)
            except Exception as error:  # no offscreen OpenGL here (OSMesa or EGL)
                lines += [
                    f"(No pictures: MuJoCo could not render offscreen here -- {error}. "
                    "Install Debian's `libosmesa6`; the physical success rates above do "
                    "not need it.)",
                    "",
                ]
                break
            for start, settled in pictures:
                lines.append(f"![start]({start.name}) ![settled]({settled.name})")
            lines.append("")
    task_document = None
    if task_names:
        from .task_report import task_section

        section, task_document = task_section(
            task_names,
            methods,
            task_trials,
            seed,
            n_jobs,
            output,
            task_physics_trials if physics else 0,
            physics_methods,
        )
        lines += section
    loo_document = None
    drawings = None
    if pbdlib is not None:
        from ..recordings.pbdlib import import_pbdlib

        drawings = import_pbdlib(pbdlib)  # read once, for both sections
        section, loo_document = pbdlib_section(pbdlib, drawings)
        lines += section
    ablation_document = None
    if ablation:
        section, ablation_document = ablation_section(
            chosen, trials, seed, n_jobs, pbdlib, drawings
        )
        lines += section
    write_atomic(output / "report.md", "\n".join(lines) + "\n")
    document = {
        "trials": trials,
        "seed": seed,
        "seconds": elapsed,
        "evaluations": [e.to_dict() for e in evaluations],
    }
    if task_document is not None:
        document["tasks"] = task_document
    if loo_document is not None:
        document["pbdlib_leave_one_out"] = loo_document
    if ablation_document is not None:
        document["ablation"] = ablation_document
    write_atomic(output / "results.json", json.dumps(document, indent=1) + "\n")
    return output / "report.md"


PBDLIB_METHODS = ("paper", "robust", "tpgmm", "nearest")
PBDLIB_TOLERANCE = 4.0  # the drawing's units; its positions span about +-50


def pbdlib_section(path: str | Path, demos) -> tuple[list[str], dict]:
    """Leave-one-out on pbdlib's real drawings (``demos``, imported from ``path``): a
    Markdown section and its numbers."""
    from .leave_one_out import leave_one_out

    results = [leave_one_out(demos, method) for method in PBDLIB_METHODS]
    lines = [
        "## Real human demonstrations: pbdlib's `reach_target`, leave-one-out",
        "",
        f"Nine 2-D movements drawn by a person ({Path(path).name}, from pbdlib-python); for "
        "each, the methods learn from the other eight and reproduce from its start. Error: "
        "distance from the reproduced goal to where the person ended, in the drawing's units "
        f"(positions span about ±50); 'within' counts errors ≤ {PBDLIB_TOLERANCE:g}.",
        "",
        "| demonstration | " + " | ".join(r.method for r in results) + " |",
        "|---|" + "---:|" * len(results),
    ]
    for k, name in enumerate(results[0].demonstrations):
        lines.append(f"| {name} | " + " | ".join(f"{r.errors[k]:.2f}" for r in results) + " |")
    lines.append(
        "| median | " + " | ".join(f"{float(np.median(r.errors)):.2f}" for r in results) + " |"
    )
    lines.append(
        f"| within {PBDLIB_TOLERANCE:g} | "
        + " | ".join(f"{r.within(PBDLIB_TOLERANCE)}/{len(r.errors)}" for r in results)
        + " |"
    )
    lines.append("")
    document = {
        "file": str(path),
        "tolerance": PBDLIB_TOLERANCE,
        "results": [r.to_dict() | {"within": r.within(PBDLIB_TOLERANCE)} for r in results],
    }
    return lines, document


def ablation_section(
    scenarios: list, trials: int, seed: int, n_jobs: int, pbdlib: str | Path | None, drawings
) -> tuple[list[str], dict]:
    """``robust`` with each option off alone: a Markdown section and its numbers
    (with ``drawings``, pbdlib's demonstrations imported from ``pbdlib``, their
    leave-one-out too)."""
    from ..progress import progress_bar
    from .ablation import (
        ablation_document,
        ablation_leave_one_out,
        ablation_table,
        ablation_trials,
        run_ablation,
    )

    with progress_bar(ablation_trials(scenarios, trials), "ablation") as advance:
        results = run_ablation(scenarios, trials, seed, n_jobs, progress=advance)
    loo = None if drawings is None else ablation_leave_one_out(drawings)
    lines = [
        "## Ablation: what each option of `robust` is worth",
        "",
        f"`robust`, then `robust` with one option set back to the paper's value; {trials} "
        f"trials per cell, seed {seed}, the smallest and the largest demo count (success in "
        "percent)."
        + (
            f" Last rows: leave-one-out on {Path(pbdlib).name}, goals within "
            f"{PBDLIB_TOLERANCE:g} units."
            if pbdlib is not None
            else ""
        ),
        "",
        *ablation_table(results, loo, PBDLIB_TOLERANCE),
        "",
    ]
    return lines, ablation_document(results, loo)
