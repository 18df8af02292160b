"""``imitrec import-bag``, ``import-hdf5``, ``import-pbdlib`` and ``join``: demonstrations from
recordings, and demonstrations files put together.

Heavy imports (numpy, rosbags) happen inside the commands so ``imitrec --help``
stays fast.  Bad input raises :class:`~imitrec.errors.InputError`, which
:func:`imitrec.cli.main` prints as one line before exiting with status 2; nothing
is written then.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from ..cli import app
from ..errors import InputError


def _warn(quiet: bool):
    def warn(message: str) -> None:
        if not quiet:
            print(f"imitrec: warning: {message}", file=sys.stderr)

    return warn


def _check_output(output: Path) -> None:
    from ..files import check_output

    check_output(output)


def _positive(name: str, value: float, zero_ok: bool = False) -> None:
    import math

    if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
        need = "zero or more" if zero_ok else "positive"
        raise InputError(name, "", f"must be {need} (got {value:g})")


@contextmanager
def _progress_bar(enabled: bool):
    """A ``progress(source, done, total)`` callback drawing a rich bar on stderr, or None."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    tasks: dict[str, int] = {}
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:

        def progress(source: str, done: int, total: int) -> None:
            if source not in tasks:
                tasks[source] = bar.add_task(f"reading {Path(source).name}", total=total or None)
            bar.update(tasks[source], completed=done, total=total or None)

        yield progress


def _apply_split(options, split: str) -> None:
    """Set ``options.split`` (and its ranges) from the ``--split`` option's value."""
    from ..recordings.mapping import load_ranges

    if split in ("none", "standstill"):
        options.split = split
    else:
        options.split = "ranges"
        options.ranges = load_ranges(split)
        options.ranges_source = split


def _summary(demos, output: Path) -> None:
    samples = sum(len(d.times) for d in demos.demonstrations)
    openings = " with openings" if demos.has_openings else ""
    print(
        f"imitrec: wrote {len(demos.demonstrations)} demonstrations ({samples} samples; "
        f"{', '.join(demos.entities)} in {demos.frame}{openings}) to {output}",
        file=sys.stderr,
    )


def _standstill_options(speed: float, duration: float, min_motion: float) -> None:
    """Check the ``--standstill-*`` and ``--min-motion`` options of an importer."""
    _positive("--standstill-speed", speed)
    _positive("--standstill-duration", duration, zero_ok=True)
    _positive("--min-motion", min_motion, zero_ok=True)


def _import_and_save(read, output: Path, quiet: bool) -> None:
    """Run ``read(warn=..., progress=...)``, write its demonstrations, then warn and sum up.

    The warnings are printed only once the import succeeded (an error is one line),
    and the progress bar is drawn only on a terminal.
    """
    from ..files import save_demonstrations

    warnings: list[str] = []
    with _progress_bar(sys.stderr.isatty()) as progress:
        demos = read(warn=warnings.append, progress=progress)
    save_demonstrations(demos, output)
    for message in warnings:
        _warn(quiet)(message)
    if not quiet:
        _summary(demos, output)


# options the importers share (typer copies each before use)
_OUTPUT = typer.Option(
    "--output", "-o", help="Demonstrations file to write (JSON).", show_default=False
)
_STANDSTILL_SPEED = typer.Option(help="--split standstill: still below this speed, m/s.")
_STANDSTILL_DURATION = typer.Option(help="--split standstill: a standstill lasts at least this, s.")
_MIN_MOTION = typer.Option(help="--split standstill: drop motions shorter than this, s.")
_MAP_ACTION = typer.Option(help="Name of the action (default: the map's 'action', else empty).")
_QUIET_WARNINGS = typer.Option("--quiet", "-q", help="No warnings.")


@app.command("import-bag")
def import_bag(
    bags: Annotated[
        list[Path],
        typer.Argument(
            help="ROS 1 .bag files and/or ROS 2 bag directories (sqlite3 or mcap); each is "
            "one demonstration named after it unless --split cuts it.",
            show_default=False,
        ),
    ],
    map_file: Annotated[
        Path,
        typer.Option(
            "--map",
            "-m",
            help="Map file (YAML or JSON): the reference frame and, per entity, its kind and "
            "the tf frame, marker id or PoseStamped topic it is tracked by.",
            show_default=False,
        ),
    ],
    output: Annotated[Path, _OUTPUT],
    rate: Annotated[float, typer.Option(help="Resampling rate, Hz.")] = 10.0,
    max_gap: Annotated[
        float,
        typer.Option(
            help="Longest time (s) an entity may go unseen and be bridged by interpolation; "
            "in longer gaps its poses are left out (with a warning)."
        ),
    ] = 1.0,
    split: Annotated[
        str,
        typer.Option(
            help="'none': one demonstration per bag; 'standstill': one per motion of the "
            "end effector between standstills; or a ranges file (YAML/JSON list of "
            "{name, start, end[, bag]}, seconds from the bag's start).",
        ),
    ] = "none",
    standstill_speed: Annotated[float, _STANDSTILL_SPEED] = 0.01,
    standstill_duration: Annotated[float, _STANDSTILL_DURATION] = 1.0,
    min_motion: Annotated[float, _MIN_MOTION] = 0.5,
    tf_topic: Annotated[str, typer.Option(help="tf topic (tf2_msgs/TFMessage).")] = "/tf",
    tf_static_topic: Annotated[str, typer.Option(help="Static tf topic.")] = "/tf_static",
    marker_topic: Annotated[
        str, typer.Option(help="ar_track_alvar_msgs/AlvarMarkers topic.")
    ] = "/ar_pose_marker",
    action: Annotated[str | None, _MAP_ACTION] = None,
    quiet: Annotated[bool, _QUIET_WARNINGS] = False,
) -> None:
    """Demonstrations from ROS bags (no ROS needed): tf, AlvarMarkers and PoseStamped."""
    from ..recordings.bags import BagOptions, import_bags
    from ..recordings.mapping import load_map

    _positive("--rate", rate)
    _positive("--max-gap", max_gap, zero_ok=True)
    _standstill_options(standstill_speed, standstill_duration, min_motion)
    _check_output(output)
    mapping = load_map(map_file)
    options = BagOptions(
        rate=rate,
        max_gap=max_gap,
        tf_topic=tf_topic,
        tf_static_topic=tf_static_topic,
        marker_topic=marker_topic,
        standstill_speed=standstill_speed,
        standstill_duration=standstill_duration,
        min_motion_duration=min_motion,
    )
    _apply_split(options, split)
    _import_and_save(
        lambda **report: import_bags(bags, mapping, options, action=action, **report),
        output,
        quiet,
    )


_SPLIT_HELP = (
    "'none': one demonstration per data/demo_N; 'standstill': one per motion of the end "
    "effector between standstills; or a ranges file (YAML/JSON list of {name, start, end[, "
    "bag]}: seconds from the demonstration's start, bag naming the demonstration, else every "
    "one)."
)


@app.command("import-hdf5")
def import_hdf5_command(
    files: Annotated[
        list[Path],
        typer.Argument(
            help="HDF5 files in robomimic's layout (robomimic, MimicGen, LIBERO, RoboCasa) or "
            "robosuite recordings (demo.hdf5); each data/demo_N is one demonstration.",
            show_default=False,
        ),
    ],
    map_file: Annotated[
        list[Path] | None,
        typer.Option(
            "--map",
            "-m",
            help="Map file (YAML or JSON): the reference frame and, per entity, its kind and "
            "where its pose is (obs keys, slices such as object[3:7], a MuJoCo body or site), "
            "the quaternion order (xyzw or wxyz) and the end effector's opening. Not needed "
            "for robosuite's recordings of Lift, Stack, PickPlaceCan, PickPlaceBread, "
            "NutAssemblySquare and NutAssemblyRound (any robosuite version, Panda or Sawyer). "
            "Give it once for every file, or once per file, in the files' order (recordings "
            "of different robots: the maps name the same entities).",
            show_default=False,
        ),
    ] = None,
    output: Annotated[Path | None, _OUTPUT] = None,
    list_keys: Annotated[
        bool,
        typer.Option(
            "--list-keys",
            help="Print what the file holds (demonstrations, masks, the keys of the first "
            "demonstration with their shapes, the MuJoCo model's bodies, sites and joints) "
            "and stop: for writing a map.",
        ),
    ] = False,
    rate: Annotated[
        float | None,
        typer.Option(help="Resampling rate, Hz (default: the file's own, every step kept)."),
    ] = None,
    dt: Annotated[
        float | None,
        typer.Option(
            help="Seconds per step, for files that hold no control_freq (robosuite's "
            "default: 0.05).",
            show_default=False,
        ),
    ] = None,
    mask: Annotated[
        str | None,
        typer.Option(
            help="Only the demonstrations of this mask (robomimic's filter keys, e.g. train).",
            show_default=False,
        ),
    ] = None,
    demos: Annotated[
        str | None,
        typer.Option(
            "--demos",
            help="Only these demonstrations, comma-separated: names (demo_7), numbers (7) or "
            "ranges of numbers (0-49).",
            show_default=False,
        ),
    ] = None,
    model: Annotated[
        Path | None,
        typer.Option(
            help="MuJoCo XML for every demonstration, instead of each one's model_file "
            "(meshes need not exist).",
            show_default=False,
        ),
    ] = None,
    split: Annotated[str, typer.Option(help=_SPLIT_HELP)] = "none",
    standstill_speed: Annotated[float, _STANDSTILL_SPEED] = 0.01,
    standstill_duration: Annotated[float, _STANDSTILL_DURATION] = 1.0,
    min_motion: Annotated[float, _MIN_MOTION] = 0.5,
    action: Annotated[str | None, _MAP_ACTION] = None,
    allow_external: Annotated[
        bool,
        typer.Option(
            "--allow-external",
            help="Follow external links and read external and virtual datasets (data in "
            "other files), refused by default: only for files you trust.",
        ),
    ] = False,
    quiet: Annotated[bool, _QUIET_WARNINGS] = False,
) -> None:
    """Demonstrations from robomimic-style HDF5 files and robosuite recordings (no robosuite
    needed): observation keys, or MuJoCo bodies and sites posed from the recorded states."""
    options = _hdf5_options(
        rate, dt, mask, demos, model, standstill_speed, standstill_duration, min_motion
    )
    options.allow_external = allow_external
    _import_hdf5_files(files, map_file, output, list_keys, options, split, action, quiet)


def _hdf5_options(rate, dt, mask, demos, model, speed, duration, motion):
    """``import-hdf5``'s reading options (:class:`~imitrec.recordings.hdf5.Hdf5Options`),
    checked."""
    from ..recordings.hdf5 import Hdf5Options

    if rate is not None:
        _positive("--rate", rate)
    if dt is not None:
        _positive("--dt", dt)
    _standstill_options(speed, duration, motion)
    return Hdf5Options(
        rate=rate,
        dt=dt,
        mask=mask,
        demos=[d for d in (demos or "").split(",") if d.strip()],
        model=model,
        standstill_speed=speed,
        standstill_duration=duration,
        min_motion_duration=motion,
    )


def _import_hdf5_files(files, map_file, output, list_keys, options, split, action, quiet):
    """``import-hdf5`` once its options are read: the keys (``--list-keys``), or the
    demonstrations imported with their maps and written to ``output``."""
    from ..recordings.hdf5 import import_hdf5, robosuite_maps
    from ..recordings.hdf5 import list_keys as describe
    from ..recordings.hdf5_mapping import load_hdf5_map

    if list_keys:
        for file in files:
            print(describe(file, options))
        return
    if output is None:
        raise InputError(
            "import-hdf5",
            "",
            "give -o DEMOS, and --map MAP unless the files are robosuite recordings "
            "(or --list-keys to see the keys)",
        )
    if map_file and len(map_file) not in (1, len(files)):
        raise InputError(
            "--map", "", f"{len(map_file)} maps for {len(files)} files: give one, or one per file"
        )
    _check_output(output)
    # a robosuite recording needs no map (its environment's is built in, one per file:
    # two robots' recordings in one command); --map overrides
    if map_file:
        maps = [load_hdf5_map(path) for path in map_file]
        names = [str(path) for path in map_file]
    else:
        maps, names = robosuite_maps(files, options)
    _apply_split(options, split)
    _import_and_save(
        lambda **report: import_hdf5(
            files, maps, options, action=action, map_names=names, **report
        ),
        output,
        quiet,
    )


@app.command("join")
def join_command(
    files: Annotated[
        list[Path],
        typer.Argument(
            help="Demonstrations files (imitrec/demonstrations@1) with the same frame and "
            "entities, e.g. one per robot or per recording session.",
            show_default=False,
        ),
    ],
    output: Annotated[Path, _OUTPUT],
    action: Annotated[
        str | None,
        typer.Option(help="Name of the action (default: the first file's)."),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary line.")] = False,
) -> None:
    """Demonstrations files put into one: the same frame and entities (kinds, properties);
    names that repeat are prefixed with their file's stem (or folder)."""
    from ..files import load_demonstrations, save_demonstrations
    from ..recordings.join import join_demonstrations

    _check_output(output)
    demos = join_demonstrations([load_demonstrations(f) for f in files], action)
    save_demonstrations(demos, output)
    if not quiet:
        _summary(demos, output)


@app.command("import-pbdlib")
def import_pbdlib_command(
    file: Annotated[
        Path,
        typer.Argument(help="pbdlib-python demonstration file (.npy pickle).", show_default=False),
    ],
    output: Annotated[Path, _OUTPUT],
    rate: Annotated[
        float, typer.Option(help="Samples per second (sample k is at k / rate s).")
    ] = 20.0,
    scale: Annotated[
        float, typer.Option(help="Multiply positions by this (1: the drawing's own units).")
    ] = 1.0,
    action: Annotated[
        str | None, typer.Option(help="Name of the action (default: the file's stem).")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary line.")] = False,
) -> None:
    """Demonstrations from a pbdlib-python .npy file: the point and its task frames, in 'canvas'."""
    from ..files import save_demonstrations
    from ..recordings.pbdlib import import_pbdlib

    _positive("--rate", rate)
    _positive("--scale", scale)
    _check_output(output)
    demos = import_pbdlib(file, rate=rate, scale=scale, action=action)
    save_demonstrations(demos, output)
    if not quiet:
        print(
            f"imitrec: wrote {len(demos.demonstrations)} demonstrations "
            f"({', '.join(demos.entities)} in {demos.frame}) to {output}",
            file=sys.stderr,
        )
