"""``imitrec show DEMOS SCENE -o PICTURE``: a decision drawn from above and from the side
(matplotlib; PNG, PDF or SVG; the drawing is :mod:`imitrec.drawing`, loaded only when a
picture is drawn, so that ``imitrec --help`` stays quick)."""

from __future__ import annotations

from pathlib import Path

import typer

from ..cli import app
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS, METHOD, STEP, check_step, decide, fit_estimator


@app.command("show")
def show(
    demos: Path = typer.Argument(..., help="Demonstrations file (imitrec/demonstrations@1)."),
    scene: str = typer.Argument(..., help="Scene file, or JSON Lines file of scenes (.jsonl)."),
    output: Path = typer.Option(
        ..., "-o", "--output", help="The picture to write (.png, .pdf or .svg)."
    ),
    scene_index: int = typer.Option(
        0, "--scene-index", help="Which scene of a JSON Lines file (0 = the first line)."
    ),
    method: str = METHOD,
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
    step: int = STEP,
) -> None:
    """Draw a decision from above and from the side: the objects, every demonstration's
    goal mapped into the scene for the chosen candidate, the chosen goal and the
    trajectory.

    For demonstrations with openings (a whole task), one panel per step of the plan."""
    from ..drawing import check_output, check_sizes, draw_decision, draw_plan
    from ..errors import InputError
    from ..files import check_output as check_writable
    from ..files import iter_scenes, load_demonstrations

    if scene_index < 0:
        raise InputError("--scene-index", "", f"must be at least 0, got {scene_index}")
    if step < 1:
        raise InputError("--step", "", f"must be at least 1, got {step}")
    check_output(output)
    check_writable(output)  # before any input is read
    demonstrations = load_demonstrations(demos)
    estimator = fit_estimator(demonstrations, method, alpha, bin_length, bin_angle, experts)
    check_step(estimator, step)
    chosen = None
    count = 0
    for item in iter_scenes(scene):
        if count == scene_index:
            chosen = item
            break
        count += 1
    if chosen is None:
        raise InputError(scene, "", f"no scene at --scene-index {scene_index} ({count} scenes)")
    check_sizes(demonstrations, chosen)
    from ..task import Plan

    decision = decide(estimator, chosen, step)
    if isinstance(decision, Plan):
        draw_plan(estimator, decision, output, method)
    else:
        draw_decision(estimator, chosen, decision, output, method)
    typer.echo(f"wrote {output}")
