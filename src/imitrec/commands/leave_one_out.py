"""``imitrec leave-one-out DEMOS``: check methods on your own demonstrations."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ..cli import app
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS


@app.command("leave-one-out")
def leave_one_out_command(
    demos: Path = typer.Argument(..., help="Demonstrations file (imitrec/demonstrations@1)."),
    methods: str = typer.Option(
        "paper,robust,tpgmm", "--methods", help="Comma-separated methods to compare."
    ),
    tolerance: float = typer.Option(
        None, "--tolerance", help="Count goals within this distance (the poses' unit)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print exactly one JSON object."),
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
) -> None:
    """Fit on all demonstrations but one, reproduce from its start, measure the goal error.

    For each demonstration in turn: the distance between the reproduced end-effector
    goal and where the teacher really ended, in the unit of the file's poses. On a
    whole task (openings with grasps and releases), per step: the planned gripper goal
    against the teacher's at the step's end (where the teacher grasped, where the
    object was put), and whether each step's object (grasped, carried) was the right one.
    """
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    from ..errors import InputError
    from ..evaluation.leave_one_out import leave_one_out
    from ..evaluation.task_leave_one_out import is_whole_task
    from ..files import load_demonstrations
    from ..limits import check_leave_one_out_document
    from ..methods import method_names
    from .evaluate import shared_params

    data = load_demonstrations(demos, check=check_leave_one_out_document)
    names = [m.strip() for m in methods.split(",") if m.strip()]
    for name in names:
        if name not in method_names():
            known = ", ".join(method_names())
            raise InputError("--methods", "", f"unknown method {name!r} (known: {known})")
    params = shared_params(alpha, bin_length, bin_angle, experts, names)
    if is_whole_task(data):
        _task_leave_one_out(data, demos, names, params, tolerance, as_json)
        return
    results = [leave_one_out(data, name, params) for name in names]
    if as_json:
        _echo_json({"demonstrations": str(demos)}, results, tolerance)
        return
    table = Table(title=f"Leave-one-out on {demos}: goal error per demonstration")
    table.add_column("demonstration")
    for r in results:
        table.add_column(r.method, justify="right")
    for k, name in enumerate(results[0].demonstrations):
        table.add_row(name, *[f"{r.errors[k]:.3g}" for r in results])
    table.add_row("median", *[f"{float(np.median(r.errors)):.3g}" for r in results])
    if tolerance is not None:
        within = [f"{r.within(tolerance)}/{len(r.errors)}" for r in results]
        table.add_row(f"within {tolerance:g}", *within)
    Console().print(table)


def _task_leave_one_out(data, demos: Path, names, params, tolerance, as_json: bool) -> None:
    """``leave-one-out`` on a whole task: a row per held-out demonstration and step."""
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    from ..evaluation.task_leave_one_out import task_leave_one_out

    results = [task_leave_one_out(data, name, params) for name in names]
    steps = results[0].steps
    if as_json:
        _echo_json({"demonstrations": str(demos), "task": True, "steps": steps}, results, tolerance)
        return
    table = Table(
        title=f"Leave-one-out on {demos}, a whole task: per step, the planned gripper goal's "
        "distance to the teacher's at the step's end, and the step's object",
        title_justify="left",
    )
    for column in ("demonstration", "step"):
        table.add_column(column)
    for r in results:
        table.add_column(r.method, justify="right")
    kinds = {
        s["step"]: f"{s['step']} {s['kind']}" + (f", {s['grip']}" if s["grip"] else "")
        for s in steps
    }
    for k, name in enumerate(results[0].demonstrations):
        trials = [r.trials[k] for r in results]
        for info in steps:
            cells = [_cell(t, info["step"]) for t in trials]
            if any(cells):
                table.add_row(name, kinds[info["step"]], *[c or "-" for c in cells])
        table.add_row(name, "whole task", *[_whole(t) for t in trials], end_section=True)
    for info in steps:
        medians = []
        for r in results:
            errors = r.step_errors(info["step"])
            medians.append(f"{float(np.median(errors)):.3g}" if errors else "-")
        table.add_row("median", kinds[info["step"]], *medians)
    rights = [
        f"{sum(s.object_right for t in r.trials for s in t.steps)}/{r.checked}" for r in results
    ]
    table.add_row("objects right", "", *rights)
    if tolerance is not None:
        within = [f"{r.within(tolerance)}/{r.checked}" for r in results]
        table.add_row(f"within {tolerance:g}", "and right", *within)
    Console(width=max(Console().width, 100)).print(table)
    if any(s.person_step for r in results for t in r.trials for s in t.steps):
        typer.echo(
            "(their k): compared with the person's step k, who took the objects in another "
            "order (each object's grasp and placement with theirs)"
        )
    problems = [(r.method, t) for r in results for t in r.trials if t.problem]
    for method, trial in problems:
        typer.echo(f"{method}, without {trial.demonstration}: no plan ({trial.problem})")


def _cell(trial, step: int) -> str:
    """A step's goal error, with ✓ for the right object or ✗ and the plan's object."""
    found = [s for s in trial.steps if s.step == step]
    if not found:
        return ""
    check = found[0]
    mark = (
        ""
        if check.expected is None and check.obj is None
        else (" ✓" if check.object_right else f" ✗ {check.obj or 'nothing'}")
    )
    swapped = f" (their {check.person_step})" if check.person_step else ""
    return f"{check.error:.3g}{mark}{swapped}"


def _whole(trial) -> str:
    if trial.problem:
        return "no plan"
    return f"{trial.error:.3g}" + (" ✓" if trial.objects_right else " ✗")


def _echo_json(document: dict, results: list, tolerance: float | None) -> None:
    """``--json``: ``document`` with every method's ``results`` (and, given a ``tolerance``,
    whether each is within it) on standard output."""
    document["results"] = [r.to_dict() for r in results]
    if tolerance is not None:
        document["tolerance"] = tolerance
        for r, d in zip(results, document["results"], strict=True):
            d["within_tolerance"] = r.within(tolerance)
    typer.echo(json.dumps(document))
