"""``imitrec simulate``: demonstrations and test scenes from the built-in simulator."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from imitrec.cli import app
from imitrec.errors import InputError

_HELP = (
    "Demonstrations or test scenes of a built-in SCENARIO.\n\n"
    "--demos N writes the first N demonstrations of the seed's pool as a demonstrations "
    "file; --scenes K writes K test start states as JSON Lines, one scene a line. "
    "Without -o the document goes to standard output.\n\n"
    "The same --seed always gives the same files: the demonstrations are "
    "scenario.demonstration_pool(numpy.random.default_rng(S)), the scenes "
    "scenario.test_case(numpy.random.default_rng(S)) called K times; the two are "
    "independent streams.\n\n"
    "imitrec simulate --list shows every scenario."
)


def _whole(value: str, option: str, low: int, high: int | None = None, why: str = "") -> int:
    """``value`` as an integer in ``[low, high]``, else :class:`InputError` naming ``option``."""
    try:
        number = int(value)
    except ValueError:
        raise InputError(option, "", f"expected a whole number, got {value!r}") from None
    if number < low or (high is not None and number > high):
        bound = f"at least {low}" if high is None else f"between {low} and {high}"
        because = f" ({why} {high})" if why else ""
        raise InputError(option, "", f"must be {bound}{because}, got {number}")
    return number


@app.command("simulate", help=_HELP)
def simulate(
    scenario: Annotated[
        str | None,
        typer.Argument(metavar="SCENARIO", help="Scenario name (see --list).", show_default=False),
    ] = None,
    demos: Annotated[
        str | None,
        typer.Option("--demos", metavar="N", help="Write N demonstrations (2 to the pool size)."),
    ] = None,
    scenes: Annotated[
        str | None, typer.Option("--scenes", metavar="K", help="Write K test scenes (JSON Lines).")
    ] = None,
    seed: Annotated[
        str, typer.Option("--seed", metavar="S", help="Random seed, a whole number >= 0.")
    ] = "0",
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", metavar="FILE", help="Output file (default: stdout)."),
    ] = None,
    list_scenarios: Annotated[
        bool, typer.Option("--list", help="List the scenarios with their descriptions and exit.")
    ] = False,
) -> None:
    import json

    import numpy as np

    from imitrec import files
    from imitrec.sim import SCENARIOS, TASK_SCENARIOS, get_scenario

    if list_scenarios:
        every = {**SCENARIOS, **TASK_SCENARIOS}
        width = max(len(name) for name in every)
        for name, sc in every.items():
            counts = (
                f"{sc.demo_counts[0]}-{sc.demo_counts[-1]}"
                if len(sc.demo_counts) > 1
                else (str(sc.demo_counts[0]))
            )
            typer.echo(f"{name:<{width}}  {sc.description} (pool {sc.pool_size}, demos {counts})")
        return
    if scenario is None:
        raise InputError("simulate", "", "missing SCENARIO (see imitrec simulate --list)")
    sc = get_scenario(scenario)
    if (demos is None) == (scenes is None):
        raise InputError("simulate", "", "give exactly one of --demos N and --scenes K")
    rng = np.random.default_rng(_whole(seed, "--seed", 0))
    if demos is not None:
        count = _whole(demos, "--demos", 2, sc.pool_size, f"the pool of {sc.name} holds")
        pool = sc.demonstration_pool(rng)
        pool.demonstrations = pool.demonstrations[:count]
        if output is None:
            typer.echo(files.dumps(files.demonstrations_to_dict(pool)))
            return
        _write(output, lambda: files.save_demonstrations(pool, output))
    else:
        cases = sc.test_cases(rng, _whole(scenes, "--scenes", 1))
        if output is None:
            for case in cases:
                typer.echo(json.dumps(files.scene_to_dict(case.scene), allow_nan=False))
            return
        _write(output, lambda: files.save_scenes([case.scene for case in cases], output))


def _write(path: Path, save) -> None:
    try:
        save()
    except OSError as error:
        raise InputError(str(path), "", f"cannot write ({error.strerror or error})") from None
