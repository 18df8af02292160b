"""``imitrec make-scene DEMOS --demo NAME -o SCENE``: a scene from a demonstration's start."""

from __future__ import annotations

from pathlib import Path

import typer

from ..cli import app


@app.command("make-scene")
def make_scene_command(
    demos: Path = typer.Argument(..., help="Demonstrations file (imitrec/demonstrations@1)."),
    demo: str = typer.Option(
        None, "--demo", metavar="NAME", help="The demonstration [default: the first]."
    ),
    output: Path = typer.Option(
        None, "-o", "--output", metavar="SCENE", help="The scene file [default: stdout]."
    ),
    rest: Path = typer.Option(
        None,
        "--rest",
        metavar="FILE",
        help="Also write the other demonstrations here: leave-one-out by hand "
        "(imitrec reproduce FILE SCENE, then compare with the demonstration's end).",
    ),
) -> None:
    """A scene (imitrec/scene@1) from the start of one demonstration: its first sample's poses.

    For trying a method on a start state it knows, and for leave-one-out by hand with
    --rest. The scene holds every entity seen at the start (static ones included) and
    the end effectors' openings there, if recorded. In a whole task, objects that
    settle at the start (fall onto the table before the gripper moves) are taken once
    they rest, and a note says so.
    """
    import sys

    from ..files import load_demonstrations, save_demonstrations, scene_to_dict, write_atomic
    from ..scene import demonstration_index, start_scene, without_demonstration
    from ..task.steps import settled_start

    data = load_demonstrations(demos)
    name = demo if demo is not None else data.demonstrations[0].name
    d = demonstration_index(data, name)
    sample, settled = settled_start(data, d)
    scene = start_scene(data, name, sample)
    if settled:
        time = data.demonstrations[d].times[sample] - data.demonstrations[d].times[0]
        print(
            f"imitrec: note: {demos}: {name!r}: {', '.join(map(repr, settled))} "
            f"{'settles' if len(settled) == 1 else 'settle'} before the gripper moves: the "
            f"scene is taken once {'it rests' if len(settled) == 1 else 'they rest'}, at "
            f"{time:.2f} s (sample {sample})",
            file=sys.stderr,
        )
    others = without_demonstration(data, name) if rest is not None else None
    text = readable(scene_to_dict(scene))
    if output is None:
        typer.echo(text, nl=False)
    else:
        write_atomic(output, text)
    if others is not None:
        save_demonstrations(others, rest)


def readable(document: dict) -> str:
    """A scene document as JSON with one entry (a pose, an opening) per line."""
    import json

    lines = []
    for key, value in document.items():
        if isinstance(value, dict) and value:
            inner = [f"   {json.dumps(k)}: {json.dumps(v)}" for k, v in value.items()]
            lines.append(f"{json.dumps(key)}: {{\n" + ",\n".join(inner) + "\n }")
        else:
            lines.append(f"{json.dumps(key)}: {json.dumps(value)}")
    return "{" + ",\n ".join(lines) + "}\n"
