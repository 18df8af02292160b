"""``imitrec robosuite collect`` and ``imitrec robosuite run`` (the robosuite extra)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from imitrec.cli import app
from imitrec.errors import InputError

robosuite_app = typer.Typer(
    name="robosuite",
    help="Record, plan and execute in robosuite 1.5.2, judged by its own success check "
    "(pip install 'imitrec[robosuite]').",
    no_args_is_help=True,
)
app.add_typer(robosuite_app, name="robosuite")

ENV = typer.Argument(
    metavar="ENV",
    help="Lift, Stack, PickPlaceCan, PickPlaceBread, NutAssemblySquare or NutAssemblyRound.",
    show_default=False,
)
ROBOT = typer.Option("--robot", help="Panda or Sawyer.")


def _check_environment(environment: str, command: str) -> None:
    from ..recordings.robosuite_files import ENVIRONMENTS

    if environment not in ENVIRONMENTS:
        known = ", ".join(ENVIRONMENTS)
        raise InputError(command, "ENV", f"unknown environment {environment!r} (known: {known})")


def _say(line: str) -> None:
    print(f"imitrec: {line}", file=sys.stderr, flush=True)


def _output_dir(path: Path, option: str) -> None:
    parent = path.parent if path.parent != Path("") else Path(".")
    if not parent.is_dir():
        raise InputError(str(path), option, f"no directory {parent}")


@robosuite_app.command("collect")
def collect_command(
    environment: Annotated[str, ENV],
    demos: Annotated[int, typer.Option("--demos", help="Successful demonstrations to keep.")] = 5,
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="robosuite's demo.hdf5 to write.", show_default=False),
    ] = None,
    robot: Annotated[str, ROBOT] = "Panda",
    seed: Annotated[int, typer.Option(help="robosuite's seed (start states, the teacher).")] = 0,
) -> None:
    """Demonstrations by a scripted, person-like teacher, recorded through robosuite's own
    DataCollectionWrapper and gathered by robosuite's gather_demonstrations_as_hdf5 into its
    demo.hdf5; only those robosuite judges successful are kept, each ending once success has
    held for 10 steps (as robosuite's collect script ends). Import them with
    `imitrec import-hdf5 demo.hdf5 -o demos.json` (no map needed)."""
    from ..robosuite.collect import collect

    _check_environment(environment, "imitrec robosuite collect")
    if not 1 <= demos <= 500:
        raise InputError("imitrec robosuite collect", "--demos", f"must be 1 to 500, got {demos}")
    if output is None:
        raise InputError("imitrec robosuite collect", "", "give -o demo.hdf5")
    _output_dir(output, "-o")
    done = collect(
        environment,
        demos,
        output,
        robot=robot,
        seed=seed,
        progress=lambda kept, attempts: _say(
            f"{environment}: {kept} of {demos} ({attempts} tried)"
        ),
    )
    dropped = done.attempts - done.demonstrations
    _say(
        f"wrote {done.demonstrations} demonstrations of {environment} ({robot}; "
        f"{done.steps} steps; {dropped} unsuccessful attempt{'s' * (dropped != 1)} left out) "
        f"to {done.path}"
    )


def _counts(text: str | None, available: int, source: str) -> list[int]:
    from ..robosuite.episodes import check_counts

    if text is None:
        return [available]
    try:
        counts = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise InputError(source, "--demos", f"expected counts such as 5,10, got {text!r}") from None
    return check_counts(counts, available, source)


def _load(path: Path):
    from ..files import load_demonstrations

    if path.suffix in (".hdf5", ".h5"):
        from ..recordings.hdf5 import import_hdf5, robosuite_map

        return import_hdf5([path], robosuite_map([path]))
    return load_demonstrations(path)


@robosuite_app.command("run")
def run_command(
    environment: Annotated[str, ENV],
    demonstrations: Annotated[
        Path,
        typer.Argument(
            metavar="DEMOS",
            help="Demonstrations of ENV: imitrec's JSON (import-hdf5) or robosuite's demo.hdf5.",
            show_default=False,
        ),
    ],
    episodes: Annotated[int, typer.Option("--episodes", help="Episodes per cell.")] = 20,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="Methods, comma-separated: robust, paper, tpgmm, nearest, all-features.",
        ),
    ] = "robust",
    demos: Annotated[
        str | None,
        typer.Option(
            "--demos",
            metavar="N,...",
            help="Fit on the first N demonstrations, for each N given (default: all).",
        ),
    ] = None,
    robot: Annotated[str, ROBOT] = "Panda",
    seed: Annotated[
        int, typer.Option(help="robosuite's seed of the episodes' start states.")
    ] = 1000,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output",
            "-o",
            help="A folder for results.json, the table, pictures and a video.",
            show_default=False,
        ),
    ] = None,
    pictures: Annotated[
        int, typer.Option(help="Episodes drawn (start and end of every step), with -o.")
    ] = 2,
) -> None:
    """New episodes from the state env.reset() leaves (poses in the robot's base frame and
    the opening), each planned by the method with imitrec's whole-task plan, executed
    through robosuite's OSC_POSE controller step by step (the trajectory followed, the
    goal converged on, then the grip), the scene read again before each step, and judged
    by robosuite's own _check_success(). Prints one line per episode and a table of
    success with its 95 % interval per method and demonstration count."""
    from ..methods import method_names
    from ..robosuite.episodes import MAX_EPISODES, table_lines, write_results

    _check_environment(environment, "imitrec robosuite run")
    source = str(demonstrations)
    if not 1 <= episodes <= MAX_EPISODES:
        raise InputError(source, "--episodes", f"must be 1 to {MAX_EPISODES}, got {episodes}")
    methods = [m.strip() for m in method.split(",") if m.strip()]
    unknown = [m for m in methods if m not in method_names()]
    if unknown or not methods:
        known = ", ".join(method_names())
        raise InputError("--method", "", f"unknown method {unknown[0]!r} (known: {known})")
    if output is not None:
        if output.exists() and not output.is_dir():
            raise InputError(str(output), "-o", "exists and is not a folder")
        _output_dir(output, "-o")
    from ..robosuite import require

    require("imitrec robosuite run")
    demos_set = _load(demonstrations)
    if demos_set.action and demos_set.action != environment:
        raise InputError(
            source, "action", f"demonstrations of {demos_set.action}, not of {environment}"
        )
    counts = _counts(demos, len(demos_set.demonstrations), source)
    if output is not None:
        output.mkdir(exist_ok=True)
    drawn = pictures if output is not None else 0
    cells = [
        _run_cell(environment, demos_set, name, count, episodes, robot, seed, output, drawn)
        for count in counts
        for name in methods
    ]
    lines = table_lines(cells)
    print("\n".join(lines))
    if output is not None:
        write_results(cells, output / "results.json")
        (output / "table.txt").write_text("\n".join(lines) + "\n")


def _run_cell(environment, demos_set, name, count, episodes, robot, seed, output, pictures):
    """``imitrec robosuite run``'s cell of method ``name`` fitted on ``count``
    demonstrations: its episodes run and said, the first ``pictures`` drawn in ``output``."""
    from ..robosuite.episodes import run_cell
    from ..robosuite.pictures import Recorder

    recorders: dict[int, Recorder] = {}

    def frames(i: int):
        if output is None or i >= pictures:
            return None
        recorders[i] = Recorder(video=i == 0)
        return recorders[i]

    def say(i, episode):
        verdict = "success" if episode.success else f"failed at step {episode.failed_step}"
        why = f" ({episode.reason})" if episode.reason else ""
        _say(
            f"{environment} {name} n={count} episode {i}: {verdict}{why}, "
            f"{episode.control_steps} steps, {episode.seconds:.1f} s"
        )

    cell = run_cell(
        environment,
        demos_set,
        name,
        count,
        episodes,
        robot=robot,
        seed=seed,
        on_episode=say,
        on_frame_for=frames if output is not None and pictures > 0 else None,
    )
    for i, recorder in recorders.items():
        stem = output / f"{environment}-{name}-{count}-episode{i}"
        verdict = "success" if cell.episodes[i].success else "failed"
        recorder.save_panels(
            stem.with_suffix(".png"), f"{environment}, {name}, {count} demos: {verdict}"
        )
        if recorder.video and recorder.save_video(stem.with_suffix(".mp4")) is None:
            _say("no video: OpenCV could not open an MP4 encoder")
    return cell


@robosuite_app.command("report")
def report_command(
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Folder of robosuite.md and robosuite/.")
    ] = Path("report-robosuite"),
    episodes: Annotated[
        int, typer.Option("--episodes", help="Episodes per cell of the first method.")
    ] = 10,
    baseline_episodes: Annotated[
        int | None,
        typer.Option(
            "--baseline-episodes",
            help="Episodes per cell of the other methods (default: half of --episodes).",
        ),
    ] = None,
    environments: Annotated[
        str | None, typer.Option("--environments", help="Comma-separated (default: all six).")
    ] = None,
    methods: Annotated[
        str, typer.Option("--methods", help="Comma-separated methods.")
    ] = "robust,paper,tpgmm,nearest",
    jobs: Annotated[int, typer.Option("--jobs", help="Worker processes.")] = 2,
) -> None:
    """The robosuite section alone (make robosuite): every environment collected (10
    demonstrations), imported with no map, and run by every method from 5 and 10
    demonstrations (--episodes for the first method, --baseline-episodes for the
    others), judged by robosuite; DIR/robosuite.md, figures and results.json."""
    import time

    from ..recordings.robosuite_files import ENVIRONMENTS
    from ..robosuite import require
    from ..robosuite.episodes import MAX_EPISODES
    from ..robosuite.report import robosuite_section

    names = [e.strip() for e in (environments or ",".join(ENVIRONMENTS)).split(",") if e.strip()]
    for name in names:
        _check_environment(name, "imitrec robosuite report")
    if not 1 <= episodes <= MAX_EPISODES:
        raise InputError("--episodes", "", f"must be 1 to {MAX_EPISODES}, got {episodes}")
    if baseline_episodes is not None and not 1 <= baseline_episodes <= MAX_EPISODES:
        raise InputError(
            "--baseline-episodes", "", f"must be 1 to {MAX_EPISODES}, got {baseline_episodes}"
        )
    from ..methods import method_names

    chosen = [m.strip() for m in methods.split(",") if m.strip()]
    for m in chosen:
        if m not in method_names():
            raise InputError("--methods", "", f"unknown method {m!r}")
    require("imitrec robosuite report")
    output.mkdir(parents=True, exist_ok=True)
    began = time.time()
    lines, _ = robosuite_section(
        output,
        environments=names,
        methods=chosen,
        episodes=episodes,
        baseline_episodes=baseline_episodes,
        jobs=max(1, jobs),
        say=lambda line: _say(f"{line} ({time.time() - began:.0f} s)"),
    )
    (output / "robosuite.md").write_text("# imitrec in robosuite\n\n" + "\n".join(lines) + "\n")
    _say(f"wrote {output / 'robosuite.md'} in {time.time() - began:.0f} s")
