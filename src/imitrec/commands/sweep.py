"""``imitrec sweep``: success rates over a grid of methods, parameters and scenarios."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from ..cli import app
from .evaluate import JOBS, n_workers


@app.command("sweep")
def sweep_command(
    methods: str = typer.Option(
        "paper,robust", "--methods", help="Comma-separated methods (as --method, or oracle)."
    ),
    alpha: str = typer.Option(
        None, "--alpha", help="Values of alpha, e.g. 0.25,0.5,1 (default 0.5)."
    ),
    bin_length: str = typer.Option(
        None,
        "--bin-length",
        metavar="METRES",
        help="Bin widths of lengths, e.g. 0.01,0.02 (default 0.02).",
    ),
    bin_angle: str = typer.Option(
        None, "--bin-angle", metavar="DEGREES", help="Bin widths of angles, e.g. 5,10 (default 10)."
    ),
    scenarios: str = typer.Option(
        "place_on_coaster", "--scenarios", help="Comma-separated built-in scenarios."
    ),
    demos: str = typer.Option(
        None, "--demos", help="Demo counts, e.g. 5,10 (default: each scenario's own)."
    ),
    trials: int = typer.Option(100, "--trials", help="Test start states per grid point."),
    seed: int = typer.Option(0, "--seed", help="Seed of every pool, subset and test case."),
    subsets: int = typer.Option(10, "--subsets", help="Random demo subsets per demo count."),
    output: Path = typer.Option(
        Path("sweep.csv"),
        "-o",
        "--output",
        help="The table (.csv, or .parquet if pyarrow is installed); the figure goes beside "
        "it as .png.",
    ),
    scheduler: str = typer.Option(
        None,
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="Run on this Dask cluster instead of local processes (needs dask.distributed, "
        "the dask extra; its workers need imitrec). The results are the same.",
    ),
    jobs: int = JOBS,
) -> None:
    """Success rate at every point of METHODS x ALPHA x BIN-LENGTH x BIN-ANGLE x SCENARIOS x
    DEMOS: a table with one row per point and a figure of success against the swept
    parameter.

    Every point is evaluated as `imitrec evaluate` does, on the same seed: the same
    demonstrations and test start states for every method and parameter.
    """
    from ..evaluation.sweep import (
        Grid,
        check_output,
        parse_names,
        parse_values,
        run_sweep,
        write_sweep,
    )
    from ..method.parameters import DEFAULT_ALPHA, DEFAULT_BIN_ANGLE, DEFAULT_BIN_LENGTH
    from ..progress import progress_bar

    grid = Grid(
        methods=parse_names(methods, "--methods", ()),
        alphas=parse_values(alpha, "--alpha", float, (DEFAULT_ALPHA,)),
        bin_lengths=parse_values(bin_length, "--bin-length", float, (DEFAULT_BIN_LENGTH,)),
        bin_angles=parse_values(bin_angle, "--bin-angle", float, (DEFAULT_BIN_ANGLE,)),
        scenarios=parse_names(scenarios, "--scenarios", ()),
        demos=parse_values(demos, "--demos", int, ()),
        trials=trials,
        seed=seed,
        subsets=subsets,
    )
    grid.check()
    check_output(output)
    from ..methods import make_method
    from . import unused_options, warn

    given = {"alpha": alpha, "bin_length": bin_length, "bin_angle": bin_angle}
    for method in grid.methods:
        estimator = make_method("paper" if method == "oracle" else method)
        for line in unused_options(method, estimator, given):
            warn(line)
    from ..sim import get_scenario

    counts = {s: len(grid.demos) or len(get_scenario(s).demo_counts) for s in grid.scenarios}
    total = grid.trials * sum(counts[spec.scenario] for spec in grid.specs())
    started = time.perf_counter()
    with progress_bar(total, "sweep") as advance:
        rows = run_sweep(grid, n_workers(jobs), scheduler, advance)
    table, figure = write_sweep(rows, grid, output)
    elapsed = time.perf_counter() - started
    typer.echo(f"wrote {table} and {figure}: {len(rows)} points in {elapsed:.1f} s")
