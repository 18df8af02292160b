"""``imitrec reproduce DEMOS SCENE``: the decision for each new start state."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import closing
from pathlib import Path

import typer

from ..cli import app
from ..encoding import DECISION_FIELDS, decision_json, plan_json
from ..errors import InputError
from . import (
    ALPHA,
    BIN_ANGLE,
    BIN_LENGTH,
    EXPERTS,
    METHOD,
    STEP,
    check_step,
    decide,
    fit_estimator,
    is_task,
    warn_after,
)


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
    fields: str = typer.Option(
        None,
        "--fields",
        metavar="F,F,...",
        help="A compact decision: only these fields of each decision, e.g. "
        "goal,template,binding,score (of: " + ", ".join(DECISION_FIELDS) + "); a whole "
        "task's plan keeps its steps, each with step, held, grip and these fields. "
        "[default: all]",
    ),
) -> None:
    """The decision for a scene: which relations define the goal, the goal and a trajectory.

    One decision (imitrec/decision@1) per scene, in order, one JSON document per line.
    With SCENE = -, each decision is written and flushed as soon as its line arrives,
    so one process can serve a robot's requests.

    Demonstrations with openings (whole tasks) are cut into steps at their grasps and
    releases; each scene then gets one plan: the decision document of the whole task
    with "steps", one decision per step with "held" and "grip".

    --fields goal keeps the goal alone (the trajectory and the candidates are then not
    even computed): the smallest answer for a robot that plans its own motion.
    """
    from ..files import check_output, is_scene_stream, load_demonstrations, write_atomic_chunks
    from ..limits import check_document_size

    if jobs < 1:
        raise InputError("--jobs", "", f"must be at least 1, got {jobs}")
    if step < 1:
        raise InputError("--step", "", f"must be at least 1, got {step}")
    chosen = parse_fields(fields)
    if chosen is not None and explain:
        raise InputError(
            "--fields", "", "chooses fields of the JSON decisions; --explain prints none"
        )
    if output is not None:
        check_output(output)  # before any input is read
    demonstrations = load_demonstrations(demos, check=check_document_size)
    estimator = fit_estimator(demonstrations, method, alpha, bin_length, bin_angle, experts)
    check_step(estimator, step)
    if explain:
        _explained(estimator, scene, step, demonstrations, output)
        return
    if jobs > 1 and scene != "-" and is_scene_stream(scene):
        setup = (demos, method, alpha, bin_length, bin_angle, experts, step, chosen)
        texts = _decide_in_parallel(setup, scene, jobs)
    else:
        texts = decision_texts(estimator, scene, step, chosen, demonstrations)
    with closing(texts):  # a pool's chunks after the first bad line are cancelled at once
        if output is None:
            for text in texts:
                sys.stdout.write(text.decode("utf-8"))
                sys.stdout.flush()
        else:
            write_atomic_chunks(output, texts)  # "\n" for no scene: an empty document
    warn_after(demonstrations, estimator)


def _explained(estimator, scene: str, step: int, demonstrations, output: Path | None) -> None:
    """``--explain``: scene by scene, each decision explained (and written with ``-o``)."""
    from ..explain import explain_result
    from ..files import iter_scenes, write_atomic

    lines = []
    for item in iter_scenes(scene):
        result = decide(estimator, item, step, demonstrations)
        explain_result(estimator, result, item)
        lines.append(decision_line(result))
    if output is not None:
        write_atomic(output, b"".join(lines) or b"\n")
    warn_after(demonstrations, estimator)


def parse_fields(text: str | None) -> tuple[str, ...] | None:
    """The fields ``--fields`` names (None: all), checked against :data:`DECISION_FIELDS`."""
    if text is None:
        return None
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in DECISION_FIELDS]
    if unknown or not names:
        what = f"unknown field {unknown[0]!r}" if unknown else "no field named"
        raise InputError("--fields", "", f"{what} (fields: {', '.join(DECISION_FIELDS)})")
    return tuple(dict.fromkeys(names))


def decision_line(result, fields: tuple[str, ...] | None = None) -> bytes:
    """One decision (or plan) as its line of JSON Lines in UTF-8, line break included."""
    from ..task.plan import Plan

    write = plan_json if isinstance(result, Plan) else decision_json
    return write(result, fields) + b"\n"


#: Scenes decided at once (``reproduce_many``) and handed to a worker per job: large
#: enough to amortise the batch's and the hand-over's cost.
CHUNK = 250


def decision_texts(
    estimator, scene: str, step: int, fields=None, demonstrations=None
) -> Iterator[bytes]:
    """The decisions' lines for ``scene`` (a scene file, a JSON Lines file or ``-``), in order.

    Yields text (UTF-8) as it is decided: a JSON Lines file in chunks of :data:`CHUNK` lines
    decided at once by ``reproduce_many``; standard input line by line (a robot waits
    for each answer).  Raises the :class:`InputError` of the first bad line after
    the lines before it, exactly where deciding line by line stops.
    """
    from itertools import islice

    from ..files import is_scene_stream, load_scene, scene_lines

    if not is_scene_stream(scene):
        yield decision_line(decide(estimator, load_scene(scene), step, demonstrations), fields)
        return
    source, lines = scene_lines(scene)
    if scene == "-":
        for text, error in (
            _decide_lines(estimator, source, [line], step, fields) for line in lines
        ):
            yield text
            if error is not None:
                raise error
        return
    lines = iter(lines)
    for chunk in iter(lambda: list(islice(lines, CHUNK)), []):
        text, error = _decide_lines(estimator, source, chunk, step, fields)
        yield text
        if error is not None:
            raise error


def _decide_lines(estimator, source: str, chunk: list[tuple[int, str]], step: int, fields):
    """The lines of the decisions of ``chunk`` (numbered lines of ``source``) as one text,
    and the error that ends them (None if none): the text holds every decision before it.

    The scenes read before the first unreadable line are decided at once
    (``reproduce_many``); should that fail otherwise than by bad input, they are decided
    again one by one, so that the text stops where a scene-by-scene run stops, and the
    error is that run's.
    """
    from ..files import scene_from_line

    scenes, error = [], None
    for number, line in chunk:
        try:
            scenes.append(scene_from_line(line, source, number))
        except InputError as bad:
            error = bad
            break
    try:
        results = reproduce_many(estimator, scenes, step)
    except Exception:  # not bad input: scene by scene, up to where it fails again
        results = []
        for item in scenes:
            try:
                results.append(decide(estimator, item, step))
            except Exception as failure:
                results.append(failure)
                break
    out = []
    for result in results:
        if isinstance(result, Exception):
            if isinstance(result, InputError):
                result.index = None  # a place in the batch, not in the file
            return b"".join(out), result
        out.append(decision_line(result, fields))
    return b"".join(out), error


def reproduce_many(estimator, scenes: list, step: int = 1) -> list:
    """Every scene's decision (for a :class:`~imitrec.task.Task` its plan from ``step``) or
    its :class:`InputError`, in order."""
    if not scenes:
        return []
    if is_task(estimator):
        return estimator.reproduce_many(scenes, step, errors="return")
    return estimator.reproduce_many(scenes, errors="return")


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
            if isinstance(error, tuple):
                raise InputError(*error)
            if error is not None:
                raise error


_FITTED: dict = {}


def _decide_chunk(setup: tuple, source: str, chunk: list[tuple[int, str]]):
    """In a worker: the decisions of ``chunk`` (numbered lines) as text, and the first error
    as ``(source, where, what)`` (the decisions before it are kept)."""
    from ..files import load_demonstrations

    demos, method, alpha, bin_length, bin_angle, experts, step, fields = setup
    key = setup[:-1]
    if key not in _FITTED:
        _FITTED.clear()
        demonstrations = load_demonstrations(demos)
        _FITTED[key] = fit_estimator(  # quiet: the parent process warned already
            demonstrations, method, alpha, bin_length, bin_angle, experts, quiet=True
        )
    text, error = _decide_lines(_FITTED[key], source, chunk, step, fields)
    if isinstance(error, InputError):  # as its parts: its own pickling loses them
        error = (error.source, error.where, error.what)
    return text, error
