"""``imitrec reproduce DEMOS SCENE``: the decision for each new start state."""

from __future__ import annotations

import sys
from contextlib import closing
from pathlib import Path

import typer

from ..cli import app
from ..errors import InputError
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS, METHOD, STEP, check_step, decide, fit_estimator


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
        False,
        "--explain",
        help="Print a readable explanation instead of JSON (step by step for a whole task).",
    ),
    method: str = METHOD,
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
    jobs: int = typer.Option(
        1,
        "--jobs",
        "-j",
        help="Worker processes for a JSON Lines file (not for -); the output does not depend "
        "on it.",
    ),
    step: int = STEP,
) -> None:
    """The decision for a scene: which relations define the goal, the goal and a trajectory.

    One decision (imitrec/decision@1) per scene, in order, one JSON document per line.
    With SCENE = -, each decision is written and flushed as soon as its line arrives,
    so one process can serve a robot's requests.

    Demonstrations with openings (whole tasks) are cut into steps at their grasps and
    releases; each scene then gets one plan: the decision document of the whole task
    with "steps", one decision per step with "held" and "grip".
    """
    import json

    from ..explain import explain_result
    from ..files import (
        check_output,
        is_scene_stream,
        iter_scenes,
        load_demonstrations,
        write_atomic,
    )

    if jobs < 1:
        raise InputError("--jobs", "", f"must be at least 1, got {jobs}")
    if step < 1:
        raise InputError("--step", "", f"must be at least 1, got {step}")
    if output is not None:
        check_output(output)  # before any input is read
    demonstrations = load_demonstrations(demos)
    estimator = fit_estimator(demonstrations, method, alpha, bin_length, bin_angle, experts)
    check_step(estimator, step)
    if jobs > 1 and not explain and scene != "-" and is_scene_stream(scene):
        setup = (demos, method, alpha, bin_length, bin_angle, experts, step)
        with closing(_decide_in_parallel(setup, scene, jobs)) as chunks:
            if output is None:
                for text in chunks:
                    sys.stdout.write(text)
                    sys.stdout.flush()
            else:
                write_atomic(output, "".join(chunks) or "\n")  # as below: "\n" for no scene
        return
    if output is None:
        for item in iter_scenes(scene):
            decision = decide(estimator, item, step)
            if explain:
                explain_result(estimator, decision, item)
            else:
                sys.stdout.write(json.dumps(decision.to_dict(), allow_nan=False) + "\n")
                sys.stdout.flush()
        return
    lines = []
    for item in iter_scenes(scene):
        decision = decide(estimator, item, step)
        if explain:
            explain_result(estimator, decision, item)
        lines.append(json.dumps(decision.to_dict(), allow_nan=False))
    write_atomic(output, "\n".join(lines) + "\n")


#: Scenes a worker decides per job: large enough to amortise the hand-over.
CHUNK = 250


def _decide_in_parallel(setup: tuple, path: str, jobs: int):
    """The decisions' lines for the JSON Lines file ``path``, in order, from ``jobs`` processes.

    Yields the text of one chunk of lines at a time; each worker fits the estimator
    once (``setup`` holds the command's options).  After the chunk holding the first
    bad line (up to that line), raises its :class:`InputError`.
    """
    from itertools import islice

    from joblib import delayed

    from ..files import scene_lines
    from ..workers import ordered_results

    source, lines = scene_lines(path)
    lines = iter(lines)
    chunks = iter(lambda: list(islice(lines, CHUNK)), [])
    tasks = (delayed(_decide_chunk)(setup, source, chunk) for chunk in chunks)
    with ordered_results(jobs, tasks) as results:  # the first bad line cancels the rest now
        for text, error in results:
            yield text
            if error is not None:
                raise InputError(*error)


_FITTED: dict = {}


def _decide_chunk(setup: tuple, source: str, chunk: list[tuple[int, str]]):
    """In a worker: the decisions of ``chunk`` (numbered lines) as text, and the first error
    as ``(source, where, what)`` (the decisions before it are kept)."""
    import json

    from ..files import load_demonstrations, scene_from_line

    demos, method, alpha, bin_length, bin_angle, experts, step = setup
    if setup not in _FITTED:
        _FITTED.clear()
        demonstrations = load_demonstrations(demos)
        _FITTED[setup] = fit_estimator(  # quiet: the parent process warned already
            demonstrations, method, alpha, bin_length, bin_angle, experts, quiet=True
        )
    estimator = _FITTED[setup]
    out = []
    try:
        for number, line in chunk:
            decision = decide(estimator, scene_from_line(line, source, number), step)
            out.append(json.dumps(decision.to_dict(), allow_nan=False) + "\n")
    except InputError as error:
        return "".join(out), (error.source, error.where, error.what)
    return "".join(out), None
