"""``imitrec evaluate`` and ``imitrec paper``: success rates on the built-in simulator."""

from __future__ import annotations

import json
import os
from pathlib import Path

import typer

from ..cli import app
from ..evaluation import sizes
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS, unused_options, warn

JOBS = typer.Option(
    None,
    "--jobs",
    "-j",
    help="Worker processes [default: every core]. Results do not depend on it.",
)


def parse_counts(text: str | None) -> list[int] | None:
    """``"5,6,7"`` or ``"5-10"`` -> a list of ints (None: the scenario's own counts)."""
    from ..errors import InputError

    if text is None:
        return None
    counts: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                low, high = (int(v) for v in part.split("-", 1))
                counts += list(range(low, high + 1))
            elif part.strip():
                counts.append(int(part))
    except ValueError:
        raise InputError("--demos", "", f"cannot read {text!r} (write 5,6,7 or 5-10)") from None
    if not counts:
        raise InputError("--demos", "", "no demo count given")
    return counts


def shared_params(alpha, bin_length, bin_angle, experts, methods=()) -> dict:
    """The shared options as hyper-parameters; warns of those ``methods`` do not use."""
    from ..method.library import Library
    from ..methods import make_method, method_names

    params = {"alpha": alpha, "bin_length": bin_length, "bin_angle": bin_angle}
    params = {k: v for k, v in params.items() if v is not None}
    if experts is not None:
        params["library"] = Library.default().extended(experts)
    for method in methods:
        name = "paper" if method == "oracle" else method  # the oracle is the paper's method
        if name in method_names():
            for line in unused_options(method, make_method(name), params):
                warn(line)
    return params


def n_workers(jobs: int | None) -> int:
    return jobs if jobs else max(1, os.cpu_count() or 1)


@app.command("evaluate")
def evaluate_command(
    scenario: str = typer.Argument(..., help="A built-in scenario (imitrec simulate --list)."),
    demos: str = typer.Option(
        None, "--demos", help="Demo counts, e.g. 5,6,7 or 5-10 [default: the scenario's]."
    ),
    trials: int = typer.Option(500, "--trials", help="Test start states per demo count."),
    method: str = typer.Option(
        "robust",
        "--method",
        metavar="NAME",
        help="robust (the default) | paper | all-features | nearest | tpgmm | oracle (the "
        "scenario's true candidate forced: the paper's method with the right relation).",
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the pool, the subsets and the test cases."),
    subsets: int = typer.Option(10, "--subsets", help="Random demo subsets per demo count."),
    physics: bool = typer.Option(
        False, "--physics", help="Also execute every reproduction in MuJoCo (imitrec[sim])."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print exactly one JSON object."),
    stop_early: float = typer.Option(
        0.0,
        "--stop-early",
        metavar="SHARE",
        help="Whole tasks: this share (0 to 1) of the recordings stop early, between their "
        "first grasp and their last release (as recordings stopped when the task succeeded).",
    ),
    jobs: int = JOBS,
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
) -> None:
    """Success rate per demo count, how often each template was chosen, wall time."""
    from ..errors import InputError
    from ..evaluation.trials import evaluate
    from ..methods import method_names
    from ..progress import progress_bar
    from ..sim import get_scenario
    from ..sim.registry import stop_early_name

    sc = get_scenario(scenario)
    if stop_early:
        if not getattr(sc, "whole_task", False):
            raise InputError("--stop-early", "", f"{scenario} is not a whole task")
        if not 0 <= stop_early <= 1:
            raise InputError("--stop-early", "", f"must be 0 to 1, got {stop_early:g}")
        sc = get_scenario(stop_early_name(scenario, stop_early))
    if method not in [*method_names(), "oracle"]:
        known = ", ".join([*method_names(), "oracle"])
        raise InputError("--method", "", f"unknown method {method!r} (known: {known})")
    counts = parse_counts(demos) or list(sc.demo_counts)
    low, high = min(sc.demo_counts), max(sc.demo_counts)
    outside = [n for n in counts if not low <= n <= high and 2 <= n <= sc.pool_size]
    if outside:
        span = f"{low}-{high}" if low < high else str(low)
        warn(
            f"--demos: {', '.join(map(str, outside))} outside {scenario}'s range ({span}, "
            f"the counts it is evaluated at); run on subsets of its pool of {sc.pool_size}, "
            "with no figure of the paper to compare"
        )
    params = shared_params(alpha, bin_length, bin_angle, experts, [method])
    if getattr(sc, "whole_task", False):
        if method == "oracle":
            raise InputError("--method", "", f"{scenario} is a whole task: oracle has no plan")
        _evaluate_task(sc, method, counts, trials, seed, params, subsets, jobs, physics, as_json)
        return
    with progress_bar(trials * len(counts), f"{scenario} / {method}") as advance:
        result = evaluate(
            scenario,
            method,
            counts,
            trials,
            seed,
            params,
            subsets,
            n_workers(jobs),
            physics,
            advance,
        )
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    _print_table(sc, scenario, method, seed, trials, physics, result)


def _print_table(sc, scenario: str, method, seed, trials, physics: bool, result) -> None:
    """The evaluation's table of ``scenario`` (``sc``): per demo count the success, the
    physical success, the paper's figure, the templates chosen and the seconds."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{scenario}: {method} (seed {seed}, {trials} trials per count)")
    table.add_column("demos", justify="right")
    table.add_column("success", justify="right")
    if physics:
        table.add_column("physical", justify="right")
    table.add_column("paper", justify="right")
    table.add_column("templates chosen")
    table.add_column("s", justify="right")
    for r in result.results:
        paper = sc.paper_success.get(r.demos)
        row = [str(r.demos), f"{100 * r.success_rate:.1f} %"]
        if physics:
            row.append(f"{100 * r.physical_successes / r.physical_trials:.1f} %")
        row += [
            f"{100 * paper:.1f} %" if paper is not None else "",
            ", ".join(f"{k} {v}" for k, v in r.templates.items()),
            f"{r.seconds:.1f}",
        ]
        table.add_row(*row)
    Console().print(table)


def _evaluate_task(sc, method, counts, trials, seed, params, subsets, jobs, physics, as_json):
    """``imitrec evaluate`` on a whole task: per-step and whole-task success."""
    from ..evaluation.tasks import TaskSpec, evaluate_tasks
    from ..progress import progress_bar

    spec = TaskSpec(sc.name, method, params, counts, trials if physics else 0)
    with progress_bar(trials * len(counts), f"{sc.name} / {method}") as advance:
        result = evaluate_tasks([spec], trials, seed, subsets, n_workers(jobs), advance)[0]
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"{sc.name}: {method} step by step, closed loop (seed {seed}, {trials} trials "
        "per count; a step counts the trials that reached it)"
    )
    table.add_column("demos", justify="right")
    for k, step in enumerate(sc.steps):
        table.add_column(f"{k + 1}. {step.label}", justify="right")
    table.add_column("whole task", justify="right")
    table.add_column("open loop", justify="right")
    if physics:
        table.add_column("physical", justify="right")
    table.add_column("s", justify="right")
    for r in result.results:
        row = [str(r.demos)]
        row += [f"{s}/{a}" for s, a in r.step_counts()]
        row += [f"{100 * r.success_rate:.1f} %", f"{100 * r.open_loop_rate:.1f} %"]
        if physics:
            row.append(f"{100 * r.physical_rate:.1f} %")
        row.append(f"{r.seconds:.1f}")
        table.add_row(*row)
    Console().print(table)


@app.command("paper")
def paper_command(
    output: Path = typer.Option(Path("report"), "-o", "--output", help="Directory of the report."),
    trials: int = typer.Option(sizes.TRIALS, "--trials", help="Test start states per demo count."),
    seed: int = typer.Option(0, "--seed", help="Seed of every pool, subset and test case."),
    methods: str = typer.Option(
        None, "--methods", help="Comma-separated methods [default: every method and the oracle]."
    ),
    scenarios: str = typer.Option(
        None, "--scenarios", help="Comma-separated scenarios [default: every built-in scenario]."
    ),
    physics: bool = typer.Option(
        False, "--physics", help="Add physical success from MuJoCo (imitrec[sim])."
    ),
    physics_trials: int = typer.Option(
        sizes.PHYSICS_TRIALS,
        "--physics-trials",
        help="With --physics: how many trials of paper and robust, at the smallest and "
        "largest demo count, are executed in MuJoCo.",
    ),
    pbdlib: Path = typer.Option(
        None,
        "--pbdlib",
        metavar="FILE",
        help="Also compare methods leave-one-out on a pbdlib-python .npy file of real drawings.",
    ),
    ablation: bool = typer.Option(
        False,
        "--ablation",
        help="Also run robust with each of its options switched off alone (smallest and "
        "largest demo count; and leave-one-out with --pbdlib).",
    ),
    ablation_trials: int = typer.Option(
        sizes.ABLATION_TRIALS,
        "--ablation-trials",
        help="With --ablation: test start states per demo count of each variant "
        "(at most --trials).",
    ),
    task_trials: int = typer.Option(
        sizes.TASK_TRIALS,
        "--task-trials",
        help="Test start states per demo count of each whole task.",
    ),
    task_physics_trials: int = typer.Option(
        sizes.TASK_PHYSICS_TRIALS,
        "--task-physics-trials",
        help="With --physics: how many whole-task trials of paper and robust run in MuJoCo.",
    ),
    robosuite: bool = typer.Option(
        False,
        "--robosuite",
        help="Add the robosuite section (imitrec[robosuite]): every environment recorded, "
        "imported and run by every method in robosuite, judged by its own check.",
    ),
    robosuite_episodes: int = typer.Option(
        10, "--robosuite-episodes", help="With --robosuite: episodes per cell."
    ),
    jobs: int = JOBS,
) -> None:
    """Reproduce the paper's whole evaluation (section V): tables and figures in DIR."""
    if robosuite:
        from ..robosuite import require

        require("imitrec paper --robosuite")  # before the long run, not after it
    from ..evaluation.report import write_report

    method_list = [m.strip() for m in methods.split(",")] if methods else None
    scenario_list = [s.strip() for s in scenarios.split(",")] if scenarios else None
    path = write_report(
        output,
        trials=trials,
        seed=seed,
        methods=method_list,
        scenarios=scenario_list,
        n_jobs=n_workers(jobs),
        physics=physics,
        pbdlib=pbdlib,
        physics_trials=physics_trials,
        ablation=ablation,
        task_trials=task_trials,
        task_physics_trials=task_physics_trials,
        ablation_trials=ablation_trials,
    )
    if robosuite:
        from ..robosuite.report import append_section

        append_section(path, episodes=robosuite_episodes, jobs=n_workers(jobs))
    typer.echo(f"wrote {path}")
