"""``imitrec reproduce DEMOS SCENE``: the decision for each new start state."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..cli import app
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS, METHOD, build_method


@app.command("reproduce")
def reproduce(
    demos: Path = typer.Argument(
        ..., help="Demonstrations file (imitrec/demonstrations@1, JSON or YAML)."
    ),
    scene: str = typer.Argument(
        ...,
        help="Scene file, JSON Lines file of scenes (.jsonl), or - for scenes on standard input.",
    ),
    output: Path = typer.Option(
        None,
        "-o",
        "--output",
        help="Write the decisions here (one JSON per line) instead of stdout.",
    ),
    explain: bool = typer.Option(
        False, "--explain", help="Print a readable explanation instead of JSON."
    ),
    method: str = METHOD,
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
) -> None:
    """The decision for a scene: which relations define the goal, the goal and a trajectory.

    One decision (imitrec/decision@1) per scene, in order, one JSON document per line.
    With SCENE = -, each decision is written and flushed as soon as its line arrives,
    so one process can serve a robot's requests.
    """
    import json

    from ..explain import explain_decision
    from ..files import iter_scenes, load_demonstrations, write_atomic

    demonstrations = load_demonstrations(demos)
    estimator = build_method(method, alpha, bin_length, bin_angle, experts).fit(demonstrations)
    if output is None:
        for item in iter_scenes(scene):
            decision = estimator.reproduce(item)
            if explain:
                explain_decision(estimator, decision, item)
            else:
                sys.stdout.write(json.dumps(decision.to_dict(), allow_nan=False) + "\n")
                sys.stdout.flush()
        return
    lines = []
    for item in iter_scenes(scene):
        decision = estimator.reproduce(item)
        if explain:
            explain_decision(estimator, decision, item)
        lines.append(json.dumps(decision.to_dict(), allow_nan=False))
    write_atomic(output, "\n".join(lines) + "\n")
