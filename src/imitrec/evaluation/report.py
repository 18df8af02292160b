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
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import atomic_directory, save_figure, write_atomic
from .sizes import ABLATION_TRIALS, PHYSICS_TRIALS, TASK_PHYSICS_TRIALS, TASK_TRIALS, TRIALS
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


MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")
NO_TEMPLATE_COLOUR = "0.6"


def template_colours() -> dict[str, tuple]:
    """One colour per template of the default library, the same in every figure.

    Colours follow the library's order (``tab10``, then ``tab20``'s lighter shades);
    ``(none)`` -- no decision -- is grey.
    """
    import matplotlib

    from ..method.library import Library
    from .trials import NO_DECISION

    names = [t.name for t in Library.default().templates]
    tab10 = matplotlib.colormaps["tab10"].colors
    light = matplotlib.colormaps["tab20"].colors[1::2]
    palette = list(tab10) + list(light)
    colours = {name: palette[k % len(palette)] for k, name in enumerate(names)}
    colours[NO_DECISION] = matplotlib.colors.to_rgb(NO_TEMPLATE_COLOUR)
    return colours


def plot_success(scenario, evaluations: list[Evaluation], path: Path) -> None:
    """Success rate against the number of demonstrations, one line per method.

    Methods are told apart by marker and nudged sideways (a few hundredths of a
    demonstration) so that lines on one value -- several at 100 % -- stay visible;
    the paper's own figures are black stars.  With a single demo count the
    figure is a bar per method.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6.4, 3.6))
    counts = sorted({r.demos for e in evaluations for r in e.results})
    reported = scenario.paper_success or {}
    if len(counts) == 1:
        names = [e.method for e in evaluations]
        rates = [100 * e.results[0].success_rate for e in evaluations]
        bars = axis.bar(range(len(names)), rates, color="tab:blue", alpha=0.8)
        for bar, rate in zip(bars, rates, strict=True):
            axis.annotate(
                f"{rate:.0f}",
                (bar.get_x() + bar.get_width() / 2, rate),
                ha="center",
                va="bottom",
                fontsize=7,
            )
        labels = list(names)
        if counts[0] in reported:
            labels.append("reported by\nAbdo et al.")
            paper_rate = 100 * reported[counts[0]]
            axis.bar(len(names), paper_rate, color="black", alpha=0.8)
            axis.annotate(
                f"{paper_rate:.0f}", (len(names), paper_rate), ha="center", va="bottom", fontsize=7
            )
        axis.set_xticks(range(len(labels)), labels, fontsize=7, rotation=20)
        axis.set_xlabel(f"method ({counts[0]} demonstrations)")
    else:
        spread = 0.06 * (counts[-1] - counts[0]) / max(len(counts) - 1, 1)
        for m, evaluation in enumerate(evaluations):
            x = np.array([r.demos for r in evaluation.results], dtype=float)
            x += (m - (len(evaluations) - 1) / 2) * spread
            y = [100 * r.success_rate for r in evaluation.results]
            axis.plot(
                x,
                y,
                "--" if evaluation.method == "oracle" else "-",
                marker=MARKERS[m % len(MARKERS)],
                ms=4,
                lw=1.2,
                alpha=0.85,
                label=evaluation.method,
            )
        if reported:
            shown = sorted(reported)
            axis.plot(
                shown,
                [100 * reported[n] for n in shown],
                "k*",
                ms=10,
                label="reported by Abdo et al.",
            )
        axis.set_xticks(counts)
        axis.set_xlabel("demonstrations")
    axis.set_ylabel("success rate (%)")
    axis.set_ylim(-2, 105)
    axis.set_title(scenario.name)
    axis.grid(alpha=0.3)
    if len(counts) > 1:
        axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    _savefig(figure, path)
    plt.close(figure)


def template_label(name: str, bindings: dict[str, int]) -> str:
    """``name (X=coaster)``, or with shares when one template had several bindings."""
    if not bindings:
        return name
    total = sum(bindings.values())
    if len(bindings) == 1:
        return f"{name} ({next(iter(bindings))})"
    parts = sorted(bindings.items(), key=lambda kv: (-kv[1], kv[0]))
    return f"{name} (" + ", ".join(f"{b} {100 * n / total:.0f} %" for b, n in parts) + ")"


def plot_templates(evaluation: Evaluation, path: Path) -> None:
    """How often each template was chosen, per demo count (stacked bars).

    Each template has its colour of :func:`template_colours` in every figure; the
    legend gives the objects its roles were bound to.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = template_colours()
    names = sorted({t for r in evaluation.results for t in r.templates}, key=_library_order)
    bindings: dict[str, dict[str, int]] = {}
    for r in evaluation.results:
        for name, counts in r.bindings.items():
            for binding, n in counts.items():
                bindings.setdefault(name, {}).setdefault(binding, 0)
                bindings[name][binding] += n
    figure, axis = plt.subplots(figsize=(5.5, 3.6))
    x = np.arange(len(evaluation.results))
    bottom = np.zeros(len(x))
    for name in names:
        share = np.array([100 * r.templates.get(name, 0) / r.trials for r in evaluation.results])
        axis.bar(
            x,
            share,
            bottom=bottom,
            color=colours.get(name, NO_TEMPLATE_COLOUR),
            label=template_label(name, bindings.get(name, {})),
            width=0.7 if len(x) > 1 else 0.4,
        )
        bottom += share
    axis.set_xticks(x, [str(r.demos) for r in evaluation.results])
    if len(x) == 1:
        axis.set_xlim(-1, 1)
    axis.set_ylim(0, 100)
    axis.set_xlabel("demonstrations")
    axis.set_ylabel("chosen (% of trials)")
    axis.set_title(f"{evaluation.scenario}: templates chosen by {evaluation.method}", fontsize=9)
    axis.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    _savefig(figure, path)
    plt.close(figure)


def _library_order(name: str) -> tuple[int, str]:
    order = list(template_colours())
    return (order.index(name) if name in order else len(order), name)


FIG2_POOL = 60
FIG2_BIN = 0.04  # m
FIG2_FEATURES = ("rel_x(cup|coaster)", "pos_x(gripper)")  # relevant, irrelevant
FIG2_SEARCH = 200  # test starts searched


def fig2_start(model, scenario, seed: int) -> tuple[int, object, dict]:
    """The test start that shows the paper's Fig. 2 best, and its scores.

    Among the first :data:`FIG2_SEARCH` test cases: those where neither feature's
    column is empty (no fallback) and both hold at least two demonstrations; of
    those, the one where the relevant feature's conditional is the most
    concentrated against the irrelevant one's (the largest
    ``H(irrelevant) - H(relevant)``).
    """
    from ..errors import InputError
    from ..method.histograms import conditional_column

    columns = [model.fitted_.features.names.index(name) for name in FIG2_FEATURES]
    best = None
    # scored at once (a case's score is the same alone or in a batch)
    cases = [scenario.test_case(np.random.default_rng([seed, 1, t])) for t in range(FIG2_SEARCH)]
    batch, rows = model.score_many([case.scene for case in cases])
    for t, (case, row) in enumerate(zip(cases, rows, strict=True)):
        if isinstance(row, InputError):
            raise row
        scored = batch.row(row)
        query = model.fitted_.features.quantisation.bins(
            scored.query[None, :], model.fitted_.features.kinds
        )[0, columns]
        members, fallback = conditional_column(
            model.fitted_.features.start_bins[:, columns],
            model.fitted_.features.end_bins[:, columns],
            query,
        )
        if fallback.any() or (members.sum(axis=0) < 2).any():
            continue
        entropy = scored.entropy[columns]
        gap = float(entropy[1] - entropy[0])
        if best is None or gap > best[0]:
            best = (gap, t, case, scored)
    if best is None:  # every start falls back: show the first
        case = scenario.test_case(np.random.default_rng([seed, 1, 0]))
        return 0, case, model.score(case.scene)
    return best[1], best[2], best[3]


def plot_feature_distributions(path: Path, seed: int = 0) -> str:
    """A Fig. 2-like plot: a relevant and an irrelevant feature of ``place_on_coaster``.

    The paper's method on a pool of :data:`FIG2_POOL` demonstrations with
    :data:`FIG2_BIN` bins (denser than the evaluation's, so that the histograms
    can be read), at the start :func:`fig2_start` picks.  Left of each pair: the 2-D
    histogram ``I_i`` of (start bin, end bin), the new start's column outlined;
    right: the conditional end distribution of that column, whose entropy enters
    Eq. (7)-(8).  Returns a caption.
    """
    import dataclasses

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from ..method.histograms import conditional_column
    from ..method.what_to_imitate import WhatToImitate
    from ..sim import get_scenario

    scenario = dataclasses.replace(get_scenario("place_on_coaster"), pool_size=FIG2_POOL)
    pool = scenario.demonstration_pool(np.random.default_rng([seed, 0]))
    model = WhatToImitate(bin_length=FIG2_BIN).fit(pool)
    t, case, scored = fig2_start(model, scenario, seed)
    figure, axes = plt.subplots(
        1, 4, figsize=(14, 3.4), gridspec_kw={"width_ratios": [1.25, 1, 1.25, 1]}
    )
    captions = []
    for f, name in enumerate(FIG2_FEATURES):
        i = model.fitted_.features.names.index(name)
        start, end = model.fitted_.features.start_bins[:, i], model.fitted_.features.end_bins[:, i]
        query = model.fitted_.features.quantisation.bins(
            scored.query[None, :], model.fitted_.features.kinds
        )[0, i]
        members, fallback = conditional_column(
            model.fitted_.features.start_bins[:, [i]],
            model.fitted_.features.end_bins[:, [i]],
            np.array([query]),
        )
        low = int(min(start.min(), end.min(), query)) - 1
        high = int(max(start.max(), end.max(), query)) + 1
        grid = np.zeros((high - low + 1, high - low + 1))
        for s_, e_ in zip(start, end, strict=True):
            grid[int(e_) - low, int(s_) - low] += 1
        width = model.fitted_.features.quantisation.widths(model.fitted_.features.kinds)[i]
        extent = [(low - 0.5) * width, (high + 0.5) * width] * 2
        ax = axes[2 * f]
        shown = np.ma.masked_equal(grid, 0)  # empty cells white
        image = ax.imshow(
            shown, origin="lower", extent=extent, cmap="viridis", aspect="equal", vmin=0.5
        )
        figure.colorbar(image, ax=ax, label="demonstrations", fraction=0.046, pad=0.03)
        ax.add_patch(
            Rectangle(
                ((query - 0.5) * width, extent[2]),
                width,
                extent[3] - extent[2],
                fill=False,
                edgecolor="red",
                lw=1.5,
                label="column of the new start s*",
            )
        )
        ax.set_xlabel(f"start {name} (m)")
        ax.set_ylabel(f"end {name} (m)")
        ax.set_title(f"I for {name}", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
        ax = axes[2 * f + 1]
        chosen = end[members[:, 0]]
        values, counts = np.unique(chosen, return_counts=True)
        ax.bar(values * width, counts / counts.sum(), width=width * 0.9, color="tab:orange")
        ax.set_xlim(extent[2], extent[3])
        ax.set_ylim(0, 1.05)
        entropy = scored.entropy[i]
        ax.set_title(
            f"end | s* ({int(members[:, 0].sum())} demos"
            f"{', fallback: all' if fallback[0] else ''}): H = {entropy:.2f}",
            fontsize=9,
        )
        ax.set_xlabel(f"end {name} (m)")
        ax.set_ylabel("probability")
        captions.append(
            f"{name}: H = {entropy:.2f} over {int(members[:, 0].sum())} demonstrations"
            + (" (fallback)" if fallback[0] else "")
        )
    figure.tight_layout()
    _savefig(figure, path)
    plt.close(figure)
    return f"test start {t + 1}; " + "; ".join(captions)


def _percent(value: float | None) -> str:
    return "" if value is None else f"{100 * value:.1f}"


def scenario_table(scenario, evaluations: list[Evaluation]) -> list[str]:
    """Markdown rows: demo count x method success rates, the paper's figure last."""
    methods = [e.method for e in evaluations]
    executed = [e for e in evaluations if any(r.physical_successes is not None for r in e.results)]
    physical = bool(executed)
    header = ["demos", *[f"`{m}`" for m in methods]]
    if physical:
        header += [f"`{e.method}` (physics)" for e in executed]
    header.append("reported by Abdo et al.")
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


METHOD_NOTES = {
    "paper": "the paper's method as published (Eq. 1-12), `--method paper`",
    "robust": "the paper's method with the project's improvements (`--method robust`, "
    "the default of every command; the ablation section prices each one)",
    "all-features": "every feature at once, no template choice (Abdo et al. 2013)",
    "nearest": "the nearest demonstration replayed in the robot frame",
    "tpgmm": "a task-parameterised Gaussian model of the goal (after Calinon 2016), "
    "every object a candidate frame",
    "oracle": "the upper bound of choosing a template: the scenario's true template and "
    "binding, forced, reproduced with `robust`'s reproduction (whose search for the nearest "
    "demonstration also weighs the arrangement of the candidate's own frames). Where "
    "`robust` chooses a true candidate of one frame, both decide the same; the gap "
    "between them is what the choice costs",
}


def how_to_read(plan: ReportPlan, by_scenario: dict[str, list[Evaluation]]) -> list[str]:
    """The report's "how to read this" section: the columns, the terms, how precise the
    rates are, the gaps from the paper's figures (measured in this run)."""
    chosen, physics = plan.scenarios, plan.physics
    methods = [e.method for e in next(iter(by_scenario.values()))] if by_scenario else []
    lines = [
        "## How to read this",
        "",
        "* **A trial** is one new start state (objects, gripper, table height) drawn by the "
        "scenario. A method learns from a subset of the demonstration pool, decides, and the "
        "trial succeeds when the scenario's success rule accepts the decision's *goal* on the "
        "true (noise-free) state -- the geometric rate. Every method sees the same "
        "demonstrations and start states, so compare methods along a row.",
        "* **Methods** (the columns named in code type):",
    ]
    lines += [f"  `{m}` -- {METHOD_NOTES[m]}." for m in methods if m in METHOD_NOTES]
    lines += [
        "* **reported by Abdo et al.** is the figure the paper gives for *its own* simulator, "
        "which its text describes only in part (object sizes, noise, start regions and "
        "tolerances are ours). It is a reference for the trend, not a number to match.",
    ]
    if physics:
        lines.append(
            f"* **(physics)** columns: the first {min(plan.physics_trials, plan.trials)} trials "
            "of `paper` and `robust` at the smallest "
            "and the largest demo count executed in MuJoCo -- the gripper follows the "
            "reproduced trajectory, releases, the scene settles, and the same rule judges "
            "where the objects came to rest. They differ from the geometric rate where "
            "contact matters: a cup shoved by the path, or one that still rests on the "
            "coaster though its goal was off."
        )
    lines += [
        "* **fallback** (Fig. 2's captions, `--explain`'s `*`): Eq. (6)-(7) condition a "
        "feature's end on the start bin of the new scene; when no demonstration started in "
        "that bin the column is empty and, as the paper says, every demonstration's end is "
        "used instead. The entropy is then that of the feature's whole end distribution: "
        "low only if the feature ends the same whatever the start.",
        "* **Templates chosen**: how often each template won (Eq. 10), in percent of the "
        "trials; each template keeps one colour in every figure, its binding in the legend.",
        *precision_lines(plan),
        "",
    ]
    gaps = []
    for scenario in chosen:
        group = {e.method: e for e in by_scenario.get(scenario.name, [])}
        if "paper" not in group or not scenario.paper_success:
            continue
        for result in group["paper"].results:
            reported = scenario.paper_success.get(result.demos)
            if reported is not None:
                gaps.append(
                    f"{scenario.name} with {result.demos}: {100 * result.success_rate:.1f} % "
                    f"here, {100 * reported:.1f} % reported"
                )
    if gaps:
        lines += [
            "**Where this run and the paper differ** (`paper` against the paper's figures: "
            + "; ".join(gaps)
            + "). Our simulator is rebuilt from the paper's text, so absolute rates are not "
            "comparable: on the coaster and the red cup our teacher and markers are likely "
            "cleaner than the paper's, and the template the paper's method often chose there "
            "with five demonstrations (its T1, the coaster relative to the robot) hardly "
            "ever wins in our scenes (see the template tables). On the table setting the goal "
            "is two-sided (the "
            "cup goes opposite the fork) and no template holds which side the fork is on, so "
            "Eq. (12) picks the nearest demonstration blind to it and maps a fork-on-the-right "
            "demonstration into a fork-on-the-left scene about half of the time; the paper "
            "does not say how it avoided this. `robust` adds the other objects' arrangement "
            "to the distance of Eq. (12) (`context_weight`), which is what closes that gap.",
            "",
        ]
    return lines


def estimate_line(plan: ReportPlan) -> str:
    """The first line of a report's run: how long it will take here, estimated from the
    work planned (:func:`~imitrec.evaluation.costs.estimate`)."""
    import os

    from .costs import duration, estimate

    work = estimate(plan)
    cores = os.cpu_count() or 1
    spread = max(1, min(plan.n_jobs, cores))
    parts = sorted(work.parallel.items(), key=lambda kv: -kv[1])
    shares = ", ".join(f"{name} {duration(seconds)}" for name, seconds in parts if seconds >= 5)
    return (
        f"imitrec paper: about {duration(work.wall(plan.n_jobs, cores))} on {spread} idle "
        f"core(s) ({duration(work.cpu)} of CPU: {shares}), estimated from the work planned"
        + ("" if work.measured else " (roughly: some of it was never measured)")
        + " and the costs measured on a 2-core AMD EPYC; more on a busy machine"
    )


def precision_lines(plan: ReportPlan) -> list[str]:
    """How precise each section's rates are, from its number of trials (exact 95 %
    intervals, :mod:`~imitrec.evaluation.intervals`)."""
    from .intervals import precision

    parts = [f"section V, {precision(plan.trials)}"]
    if plan.physics:
        parts.append(f"the (physics) columns, {precision(min(plan.physics_trials, plan.trials))}")
    if plan.task_names:
        parts.append(f"whole tasks, {precision(plan.task_trials)}")
        if plan.physics and plan.task_physics_trials:
            shown = min(plan.task_physics_trials, plan.task_trials)
            parts.append(f"whole tasks in MuJoCo, {precision(shown)}")
    if plan.ablation:
        parts.append(f"the ablation, {precision(plan.ablation_size)}")
    return [
        "* **How precise**: a rate is a share of trials, and the true rate lies within its "
        "exact (Clopper-Pearson) 95 % interval: " + "; ".join(parts) + ". Every method is judged "
        "on the same trials, so a difference between two columns is not chance of the draw."
    ]


def write_report(output: str | Path, *args, **kwargs) -> Path:
    """Run the evaluation and write ``output/report.md`` and the rest (see
    :func:`_write_report_in`, whose parameters it takes).

    The folder is built beside ``output`` and renamed into place
    (:func:`~imitrec.files.atomic_directory`): an error, SIGINT or SIGTERM leaves the old
    folder (or none) and no temporary files; the folder is checked before any input
    (``pbdlib``) is read.
    """
    final = Path(output)
    with atomic_directory(final, marker="report.md") as folder:
        _write_report_in(folder, *args, **kwargs)
    return final / "report.md"


@dataclass
class ReportPlan:
    """What one run of the report does: its sections and their sizes (the parameters of
    :func:`_write_report_in`, checked by :func:`plan_report`)."""

    output: Path
    trials: int
    seed: int
    methods: list[str]
    #: The single-motion scenarios of section V (objects of :mod:`imitrec.sim`).
    scenarios: list
    #: The whole-task scenarios' names.
    task_names: list[str]
    #: Whether the scenarios were named (``--scenarios``), for the report's command line.
    named: bool
    n_jobs: int
    physics: bool
    pbdlib: Path | None
    physics_trials: int
    physics_methods: tuple[str, ...]
    ablation: bool
    ablation_trials: int
    task_trials: int
    task_physics_trials: int
    started: float = field(default_factory=time.perf_counter)

    @property
    def ablation_size(self) -> int:
        """The ablation's trials per cell: ``ablation_trials``, at most section V's."""
        return min(self.ablation_trials, self.trials)

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.scenarios]

    def say(self, text: str) -> None:
        """A line in a log, with the time since the start."""
        from ..progress import announce

        announce(f"imitrec paper: {text} [{time.perf_counter() - self.started:.0f} s]")

    def expected(self, *parts: str) -> float:
        """Seconds the ``parts`` of the estimate (:func:`~.costs.estimate`) should take here."""
        import os

        from .costs import estimate

        work = estimate(self)
        spread = max(1, min(self.n_jobs, os.cpu_count() or 1))
        return sum(work.parallel.get(part, 0.0) for part in parts) / spread

    def specs(self) -> list[Spec]:
        """Section V's evaluations: every scenario with every method."""
        specs = []
        for s in self.scenarios:
            for m in self.methods:
                spec = Spec(s.name, m)
                if self.physics:
                    spec.physics_trials = self.physics_trials if m in self.physics_methods else 0
                    spec.physics_counts = sorted({s.demo_counts[0], s.demo_counts[-1]})
                specs.append(spec)
        return specs

    def reproductions(self) -> int:
        """How many reproductions section V makes."""
        return sum(self.trials * len(s.demo_counts) for s in self.scenarios) * len(self.methods)


def plan_report(
    output: str | Path,
    trials: int = TRIALS,
    seed: int = 0,
    methods: list[str] | None = None,
    scenarios: list[str] | None = None,
    n_jobs: int = 1,
    physics: bool = False,
    pbdlib: str | Path | None = None,
    physics_trials: int = PHYSICS_TRIALS,
    physics_methods: tuple[str, ...] = ("paper", "robust"),
    ablation: bool = False,
    task_trials: int = TASK_TRIALS,
    task_physics_trials: int = TASK_PHYSICS_TRIALS,
    ablation_trials: int = ABLATION_TRIALS,
) -> ReportPlan:
    """The :class:`ReportPlan` of :func:`_write_report_in`'s parameters; an unknown
    method or scenario is an :class:`~imitrec.errors.InputError`."""
    from ..errors import InputError
    from ..sim import SCENARIOS, TASK_SCENARIOS, get_scenario

    methods = methods or default_methods()
    least = {"--trials": (trials, 1), "--task-trials": (task_trials, 1),
             "--ablation-trials": (ablation_trials, 1), "--physics-trials": (physics_trials, 0),
             "--task-physics-trials": (task_physics_trials, 0)}  # fmt: skip
    for option, (value, smallest) in least.items():
        if value < smallest:
            raise InputError(option, "", f"must be at least {smallest}, got {value}")
    names = scenarios or list(SCENARIOS)
    task_names = [n for n in (scenarios or TASK_SCENARIOS) if n in TASK_SCENARIOS]
    names = [n for n in names if n not in TASK_SCENARIOS]
    known = set(default_methods()) | {"oracle"}
    for method in methods:
        if method not in known:
            raise InputError(
                "--methods", "", f"unknown method {method!r} (known: {', '.join(sorted(known))})"
            )
    return ReportPlan(
        output=Path(output),
        trials=trials,
        seed=seed,
        methods=methods,
        scenarios=[get_scenario(name) for name in names],
        task_names=task_names,
        named=bool(scenarios),
        n_jobs=n_jobs,
        physics=physics,
        pbdlib=None if pbdlib is None else Path(pbdlib),
        physics_trials=physics_trials,
        physics_methods=physics_methods,
        ablation=ablation,
        ablation_trials=ablation_trials,
        task_trials=task_trials,
        task_physics_trials=task_physics_trials,
    )


def _write_report_in(output: str | Path, *args, **kwargs) -> Path:
    """Run the evaluation and write ``output/report.md``, ``results.json`` and figures.

    Takes the parameters of :func:`plan_report`.  With ``physics``, the first
    ``physics_trials`` trials of ``physics_methods`` at the smallest and the largest demo
    count of every scenario are also executed in MuJoCo (:mod:`imitrec.physics`): a
    physical success rate beside the geometric one.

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
    from ..progress import tell

    plan = plan_report(output, *args, **kwargs)
    tell(estimate_line(plan))
    figures = _Figures(plan)
    try:
        lines, document = _sections(plan, figures)
    except BaseException:
        figures.cancel()
        raise
    plan.say(f"writing {plan.output / 'report.md'}")
    write_atomic(plan.output / "report.md", "\n".join(lines) + "\n")
    write_atomic(plan.output / "results.json", json.dumps(document, indent=1) + "\n")
    return plan.output / "report.md"


def _sections(plan: ReportPlan, figures: _Figures) -> tuple[list[str], dict]:
    """Every section of the report in order: its Markdown lines and ``results.json``."""
    evaluations, elapsed, decided = section_v(plan, figures)
    by_scenario: dict[str, list[Evaluation]] = {}
    for evaluation in evaluations:
        by_scenario.setdefault(evaluation.scenario, []).append(evaluation)
    lines = _head(plan, elapsed, by_scenario)
    lines += _scenario_sections(plan, by_scenario)
    lines += figures.wait()
    document = {
        "trials": plan.trials,
        "seed": plan.seed,
        "seconds": elapsed,
        "evaluations": [e.to_dict() for e in evaluations],
    }
    if plan.physics:
        lines += physics_section(plan)
    if plan.task_names:
        from .task_report import task_section

        plan.say(f"whole tasks ({', '.join(plan.task_names)})")
        section, document["tasks"] = task_section(
            plan.task_names,
            plan.methods,
            plan.task_trials,
            plan.seed,
            plan.n_jobs,
            plan.output,
            plan.task_physics_trials if plan.physics else 0,
            plan.physics_methods,
            figures={name: future.result for name, future in figures.tasks.items()},
            expected=plan.expected("whole tasks", "MuJoCo, whole tasks"),
        )
        lines += section
    if plan.pbdlib is not None:
        plan.say(f"leave-one-out on {plan.pbdlib.name}")
        section, document["pbdlib_leave_one_out"] = pbdlib_section(
            plan.pbdlib, figures.drawings, figures.loo.result()
        )
        lines += section
    if plan.ablation:
        plan.say("ablation: robust with each option off alone")
        section, document["ablation"] = ablation_section(
            plan.scenarios,
            plan.ablation_size,
            plan.seed,
            plan.n_jobs,
            plan.pbdlib,
            figures.drawings,
            finished=lambda name: plan.say(f"ablation: {name} done"),
            decided=decided,
            expected=plan.expected("ablation"),
            loo=None if figures.ablation_loo is None else figures.ablation_loo.result(),
        )
        lines += section
    figures.finish()
    return lines, document


class _Figures:
    """What the report does in this process, in a thread, while the workers evaluate
    (none of it waits for them): Fig. 2, each whole task's figure and the leave-one-out
    on pbdlib's drawings (and the ablation's) at once; a scenario's figures as soon as
    its evaluations are done.  Nothing is left for the end but what needs it.

    pbdlib's drawings are read at once (:attr:`drawings`): a file that cannot be read ends
    the run before any work."""

    def __init__(self, plan: ReportPlan):
        self.plan = plan
        self.drawer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="figures")
        self.futures: list[Future] = []
        self.fig2: Future | None = None
        self.drawings = None
        self.loo: Future | None = None
        self.ablation_loo: Future | None = None
        self.tasks: dict[str, Future] = {}
        if plan.pbdlib is not None:
            from ..recordings.pbdlib import import_pbdlib

            self.drawings = import_pbdlib(plan.pbdlib)  # read once, for both sections
        if "place_on_coaster" in plan.names:
            self.fig2 = self.drawer.submit(
                plot_feature_distributions, plan.output / FIG2_PNG, plan.seed
            )
        if plan.task_names:
            from .task_report import task_figure

            physics = plan.physics and plan.task_physics_trials > 0
            for name in plan.task_names:
                self.tasks[name] = self.drawer.submit(
                    task_figure, name, plan.methods, plan.seed, plan.output, physics
                )
        if self.drawings is not None:
            self.loo = self.drawer.submit(pbdlib_results, self.drawings)
            if plan.ablation:
                from .ablation import ablation_leave_one_out

                self.ablation_loo = self.drawer.submit(ablation_leave_one_out, self.drawings)

    def evaluated(self, group: list[Evaluation]) -> None:
        """Draw the figures of one scenario's evaluations ``group``."""
        futures = (
            self.drawer.submit(*figure) for figure in scenario_figures(group, self.plan.output)
        )
        self.futures.extend(futures)

    def cancel(self) -> None:
        self.drawer.shutdown(wait=True, cancel_futures=True)

    def wait(self) -> list[str]:
        """Wait for section V's figures; the lines of the Fig. 2 section (if drawn)."""
        if self.fig2 is not None:
            self.plan.say("Fig. 2, two features for one new start")
        self.plan.say(f"drawing {len(self.futures) + (self.fig2 is not None)} figure(s)")
        for future in self.futures:
            future.result()
        return [] if self.fig2 is None else fig2_section(self.fig2.result())

    def finish(self) -> None:
        """Wait for everything (each result was read where it is used)."""
        self.drawer.shutdown(wait=True)


def section_v(plan: ReportPlan, figures: _Figures) -> tuple[list[Evaluation], float, dict]:
    """Run section V (every scenario with every method), its figures drawn by ``figures``
    as scenarios finish: the evaluations, the seconds they took and every job's rows
    (``decided``, which the ablation reads)."""
    from ..progress import progress_bar

    chosen = plan.scenarios
    plan.say(
        f"section V: {len(chosen)} scenario(s) x {len(plan.methods)} method(s), "
        f"{plan.trials} trials per demo count"
    )
    done: list[str] = []
    decided: dict = {}  # every job's rows: the ablation's robust is section V's

    def finished(name: str) -> None:
        done.append(name)
        plan.say(f"section V: {name} done ({len(done)}/{len(chosen)})")

    total = plan.reproductions()
    description = "imitrec paper: section V, reproductions"
    with progress_bar(
        total, description, lines=True, expected=plan.expected("section V", "MuJoCo, section V")
    ) as advance:
        evaluations = evaluate_many(
            plan.specs(),
            plan.trials,
            plan.seed,
            n_jobs=plan.n_jobs,
            physics=plan.physics,
            progress=advance,
            finished=finished,
            decided=decided,
            evaluated=figures.evaluated,
        )
    return evaluations, time.perf_counter() - plan.started, decided


def command_line(plan: ReportPlan) -> str:
    """The ``imitrec paper`` command that makes this report (its options that are not
    the defaults)."""
    methods, physics = plan.methods, plan.physics
    tasks = bool(plan.task_names)
    return " ".join(
        [f"imitrec paper --trials {plan.trials} --seed {plan.seed}"]
        + ([f"--methods {','.join(methods)}"] if methods != default_methods() else [])
        + ([f"--scenarios {','.join(plan.names + plan.task_names)}"] if plan.named else [])
        + (
            ["--physics"]
            + (
                [f"--physics-trials {plan.physics_trials}"]
                if plan.physics_trials != PHYSICS_TRIALS
                else []
            )
            if physics
            else []
        )
        + ([f"--pbdlib {_as_given(plan.pbdlib)}"] if plan.pbdlib is not None else [])
        + (["--ablation"] if plan.ablation else [])
        + (
            [f"--ablation-trials {plan.ablation_trials}"]
            if plan.ablation and plan.ablation_trials != ABLATION_TRIALS
            else []
        )
        + (
            [f"--task-trials {plan.task_trials}"]
            if tasks and plan.task_trials != TASK_TRIALS
            else []
        )
        + (
            [f"--task-physics-trials {plan.task_physics_trials}"]
            if tasks and physics and plan.task_physics_trials != TASK_PHYSICS_TRIALS
            else []
        )
    )


def _head(plan: ReportPlan, elapsed: float, by_scenario: dict[str, list[Evaluation]]) -> list[str]:
    """The report's title, how it was made and how to read it."""
    return [
        "# imitrec: the paper's evaluation (section V) on the built-in simulator",
        "",
        f"Generated by `{command_line(plan)}`: {plan.trials} test start states "
        f"per demo count, seed {plan.seed}, methods {', '.join(plan.methods)}; "
        f"{plan.reproductions()} reproductions in {elapsed:.0f} s on {plan.n_jobs} worker(s), "
        f"{platform.machine()} {platform.python_version()}.",
        "Success rates in percent; every method sees the same demonstrations and test cases.",
        "The paper's figures are those it reports for its own simulator (section V).",
        "",
        *how_to_read(plan, by_scenario),
    ]


def _scenario_sections(plan: ReportPlan, by_scenario: dict[str, list[Evaluation]]) -> list[str]:
    """Per scenario: its success table, its figure, the templates each recommender chose."""
    lines: list[str] = []
    for scenario in plan.scenarios:
        group = by_scenario[scenario.name]
        plan.say(f"{scenario.name}: tables and figures")
        lines += [f"## {scenario.name}", "", scenario.description, ""]
        lines += scenario_table(scenario, group)
        lines.append("")
        success_png = f"success_{scenario.name}.png"
        lines += [f"![success rate: {scenario.name}]({success_png})", ""]
        for evaluation in group:
            if evaluation.method in RECOMMENDERS and evaluation.method != "oracle":
                png = f"templates_{scenario.name}_{evaluation.method}.png"
                lines += [f"Templates chosen by `{evaluation.method}` (% of trials):", ""]
                lines += template_table(evaluation)
                lines += ["", f"![templates: {scenario.name}, {evaluation.method}]({png})", ""]
    return lines


FIG2_PNG = "fig2_feature_distributions.png"


def fig2_section(caption: str) -> list[str]:
    """The lines of the Fig. 2 section (``caption``: :func:`plot_feature_distributions`')."""
    return [
        "## Two features for one new start (after the paper's Fig. 2)",
        "",
        f"place_on_coaster, the paper's method on {FIG2_POOL} demonstrations with "
        f"{100 * FIG2_BIN:.0f} cm bins (denser than the evaluation's, so that the "
        "histograms can be read), at the test start where the relevant feature's "
        "conditional is the most concentrated against the irrelevant one's: the "
        f"histogram I of each feature and its conditional end distribution ({caption}). "
        "The cup always ends on the coaster whatever the start (one end bin: H near 0); "
        "the gripper's forward position ends wherever the coaster was (spread: H large). "
        "Eq. (8) weighs each feature by exp(-H).",
        "",
        f"![feature distributions]({FIG2_PNG})",
        "",
    ]


def physics_section(plan: ReportPlan) -> list[str]:
    """The MuJoCo pictures of every scenario (:func:`physics_pictures`) as Markdown."""
    from ..progress import progress_bar

    shown = [m for m in plan.physics_methods if m in plan.methods] or plan.methods[:1]
    lines = [
        "## Physics: start and settled states",
        "",
        "The first trials of each scenario executed in MuJoCo by "
        + " and ".join(f"`{m}`" for m in shown)
        + " with the most demonstrations, one method per row: at the start, the "
        "planned gripper path in yellow and the goal of the held cup translucent magenta; "
        "then what physics left after the release and settling (judged as in the "
        "(physics) columns).",
        "",
    ]
    plan.say(f"physics pictures: {len(plan.scenarios)} scenario(s) x {len(shown)} method(s)")
    jobs = [(scenario.name, method) for scenario in plan.scenarios for method in shown]
    with progress_bar(len(jobs), "imitrec paper: physics pictures", lines=True) as advance:
        pictures = physics_pictures(jobs, plan.output, plan.seed, plan.n_jobs, advance)
    for scenario in plan.scenarios:
        lines += [f"### {scenario.name}", ""]
        for method in shown:
            shots = pictures[(scenario.name, method)]
            if isinstance(shots, str):  # no offscreen OpenGL here (OSMesa or EGL)
                return lines + [
                    f"(No pictures: MuJoCo could not render offscreen here -- {shots}. "
                    "Install Debian's `libosmesa6`; the physical success rates above do "
                    "not need it.)",
                    "",
                ]
            lines.append(f"`{method}`:")
            lines.append("")
            for start, settled in shots:
                lines.append(f"![start]({start}) ![settled]({settled})")
            lines.append("")
    return lines


def _pictures(scenario: str, output: Path, seed: int, method: str) -> list[tuple[str, str]] | str:
    """The file names of :func:`imitrec.evaluation.trial_pictures.render_trials`' pictures,
    or why there are none (the error's message)."""
    from .trial_pictures import render_trials

    try:
        shots = render_trials(scenario, output, seed, n=3, method=method)
    except Exception as error:  # noqa: BLE001 - no offscreen OpenGL here (OSMesa or EGL)
        return str(error)
    return [(start.name, settled.name) for start, settled in shots]


def scenario_figures(group: list[Evaluation], output: Path) -> list[tuple]:
    """The figures of one scenario's evaluations ``group`` as ``(function, *arguments)``:
    its success rates, and the templates each recommender (but the oracle) chose."""
    from ..sim import get_scenario

    name = group[0].scenario
    figures = [(plot_success, get_scenario(name), group, output / f"success_{name}.png")]
    for evaluation in group:
        if evaluation.method in RECOMMENDERS and evaluation.method != "oracle":
            png = output / f"templates_{name}_{evaluation.method}.png"
            figures.append((plot_templates, evaluation, png))
    return figures


def physics_pictures(
    jobs: list[tuple[str, str]], output: Path, seed: int, n_jobs: int = 1, progress=None
) -> dict[tuple[str, str], list[tuple[str, str]] | str]:
    """MuJoCo pictures of the first three trials of each ``(scenario, method)`` in ``jobs``,
    written to ``output`` on ``n_jobs`` workers: ``{job: [(start, settled) file names]}``,
    or the error's message where MuJoCo could not render; ``progress(1)`` after each job."""
    if n_jobs == 1 or len(jobs) < 2:
        results = (_pictures(name, output, seed, method) for name, method in jobs)
    else:
        from joblib import delayed

        from ..workers import parallel

        runner = parallel(n_jobs)
        results = runner(delayed(_pictures)(name, output, seed, m) for name, m in jobs)
    out = {}
    for job, result in zip(jobs, results, strict=True):
        out[job] = result
        if progress:
            progress(1)
    return out


PBDLIB_METHODS = ("paper", "robust", "tpgmm", "nearest")
PBDLIB_TOLERANCE = 4.0  # the drawing's units; its positions span about +-50


def _as_given(path: str | Path) -> str:
    """``path`` as a command can be copied and run: relative to the working directory if inside."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def pbdlib_results(demos) -> list:
    """Leave-one-out of every method of :data:`PBDLIB_METHODS` on ``demos``."""
    from .leave_one_out import leave_one_out

    return [leave_one_out(demos, method) for method in PBDLIB_METHODS]


def pbdlib_section(path: str | Path, demos, results: list | None = None) -> tuple[list[str], dict]:
    """Leave-one-out on pbdlib's real drawings (``demos``, imported from ``path``; ``results``,
    :func:`pbdlib_results` if already computed): a Markdown section and its numbers."""
    results = pbdlib_results(demos) if results is None else results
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
    scenarios: list,
    trials: int,
    seed: int,
    n_jobs: int,
    pbdlib: str | Path | None,
    drawings,
    finished=None,
    decided: dict | None = None,
    expected: float | None = None,
    loo: list | None = None,
) -> tuple[list[str], dict]:
    """``robust`` with each option off alone: a Markdown section and its numbers
    (with ``drawings``, pbdlib's demonstrations imported from ``pbdlib``, their
    leave-one-out too); ``finished(scenario)`` and ``decided`` (the jobs section V
    already ran) as for :func:`~imitrec.evaluation.trials.evaluate_many`; ``expected``, the
    seconds it should take (for the progress lines); ``loo``, the leave-one-out on
    ``drawings`` if already computed (:func:`~.ablation.ablation_leave_one_out`)."""
    from ..progress import progress_bar
    from .ablation import (
        ablation_document,
        ablation_leave_one_out,
        ablation_table,
        ablation_trials,
        run_ablation,
    )
    from .intervals import precision

    total = ablation_trials(scenarios, trials)
    description = "imitrec paper: ablation, reproductions"
    with progress_bar(total, description, lines=True, expected=expected) as advance:
        results = run_ablation(scenarios, trials, seed, n_jobs, advance, finished, decided)
    if loo is None and drawings is not None:
        loo = ablation_leave_one_out(drawings)
    lines = [
        "## Ablation: what each option of `robust` is worth",
        "",
        f"`robust`, then `robust` with one option set back to the paper's value; {trials} "
        f"trials per cell ({precision(trials)}), seed {seed}, the smallest and the largest "
        "demo count (success in percent)."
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
