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
    goal and where the teacher really ended, in the unit of the file's poses.
    """
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    from ..errors import InputError
    from ..evaluation.leave_one_out import leave_one_out
    from ..files import load_demonstrations
    from ..methods import method_names
    from .evaluate import shared_params

    data = load_demonstrations(demos)
    names = [m.strip() for m in methods.split(",") if m.strip()]
    for name in names:
        if name not in method_names():
            known = ", ".join(method_names())
            raise InputError("--methods", "", f"unknown method {name!r} (known: {known})")
    params = shared_params(alpha, bin_length, bin_angle, experts, names)
    results = [leave_one_out(data, name, params) for name in names]
    if as_json:
        document = {"demonstrations": str(demos), "results": [r.to_dict() for r in results]}
        if tolerance is not None:
            document["tolerance"] = tolerance
            for r, d in zip(results, document["results"], strict=True):
                d["within_tolerance"] = r.within(tolerance)
        typer.echo(json.dumps(document))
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
