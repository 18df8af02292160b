"""The robosuite section of the report: collect, import, run every method, table and figure.

For every environment: :func:`~.collect.collect` records the largest demonstration
count asked for (robosuite's ``demo.hdf5``), ``import-hdf5``'s built-in map imports
it, and every method is run (:func:`~.episodes.run_cell`) on the first ``n``
demonstrations for each count ``n``, all on the same episodes.  The cells run in
``jobs`` worker processes; each returns its episodes, so the results do not depend
on ``jobs``.  ``imitrec robosuite report`` writes the section alone
(``make robosuite``); ``imitrec paper --robosuite`` appends it to the report.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..recordings.robosuite_files import ENVIRONMENTS
from .episodes import Cell, run_cell

METHODS = ("robust", "paper", "tpgmm", "nearest")
COUNTS = (5, 10)


def _collect_and_import(environment: str, count: int, folder: Path, robot: str, seed: int):
    from ..recordings.hdf5 import import_hdf5, robosuite_map
    from .collect import collect

    path = folder / f"{environment}.hdf5"
    began = time.process_time()
    done = collect(environment, count, path, robot=robot, seed=seed)
    demos = import_hdf5([path], robosuite_map([path]))
    return environment, demos, done.attempts, time.process_time() - began


def _cell(environment, demos, method, count, episodes, robot, seed, pictures: Path | None):
    from .pictures import Recorder

    began = time.process_time()
    recorder = Recorder(video=True) if pictures is not None else None
    cell = run_cell(
        environment,
        demos,
        method,
        count,
        episodes,
        robot=robot,
        seed=seed,
        on_frame_for=(lambda i: recorder if i == 0 else None) if recorder else None,
    )
    shown = []
    if recorder is not None:
        stem = pictures / f"{environment}-{method}-{count}"
        verdict = "success" if cell.episodes[0].success else "failed"
        recorder.save_panels(
            stem.with_suffix(".png"), f"{environment}, {method}, {count}: {verdict}"
        )
        shown.append(stem.with_suffix(".png").name)
        video = recorder.save_video(stem.with_suffix(".mp4"))
        if video is not None:
            shown.append(video.name)
    return cell, shown, time.process_time() - began


def robosuite_section(
    output: Path,
    *,
    environments: Sequence[str] = tuple(ENVIRONMENTS),
    methods: Sequence[str] = METHODS,
    counts: Sequence[int] = COUNTS,
    episodes: int = 10,
    baseline_episodes: int | None = None,
    robot: str = "Panda",
    collect_seed: int = 0,
    seed: int = 1000,
    jobs: int = 2,
    say: Callable[[str], None] = lambda line: None,
) -> tuple[list[str], dict]:
    """The section's Markdown lines and its JSON document; files go into ``output/robosuite``.

    Parameters
    ----------
    episodes : int
        Episodes per cell (environment x count) of the first method (the one compared).
    baseline_episodes : int, optional
        Episodes per cell of the other methods, the first of the same start states
        (default: half of ``episodes``, rounded up).
    jobs : int
        Worker processes.
    """
    from joblib import Parallel, delayed

    began = time.time()
    folder = Path(output) / "robosuite"
    folder.mkdir(parents=True, exist_ok=True)
    say(f"robosuite: collecting {max(counts)} demonstrations of {len(environments)} environments")
    collected = Parallel(n_jobs=jobs)(
        delayed(_collect_and_import)(e, max(counts), folder, robot, collect_seed)
        for e in environments
    )
    demos = {e: d for e, d, _, _ in collected}
    attempts = {e: a for e, _, a, _ in collected}
    collect_seconds = sum(s for _, _, _, s in collected)
    say(f"robosuite: running {len(environments) * len(methods) * len(counts)} cells")
    if baseline_episodes is None:
        baseline_episodes = (episodes + 1) // 2
    jobs_list = [
        (e, m, n, folder if (m == methods[0] and n == max(counts)) else None)
        for e in environments
        for n in counts
        for m in methods
    ]
    results = Parallel(n_jobs=jobs)(
        delayed(_cell)(
            e, demos[e], m, n, episodes if m == methods[0] else baseline_episodes, robot, seed, p
        )
        for e, m, n, p in jobs_list
    )
    cells = [cell for cell, _, _ in results]
    pictures = [name for _, names, _ in results for name in names]
    cpu = collect_seconds + sum(s for _, _, s in results)
    (folder / "cells.json").write_text(json.dumps([c.to_dict() for c in cells], indent=1) + "\n")
    figure = _plot(cells, folder / "robosuite-success.png")
    seconds = time.time() - began
    lines = _lines(
        cells,
        attempts,
        pictures,
        figure,
        (methods[0], episodes, baseline_episodes),
        robot,
        (seconds, collect_seconds, cpu),
    )
    document = {
        "episodes": episodes,
        "baseline_episodes": baseline_episodes,
        "robot": robot,
        "collect_seed": collect_seed,
        "seed": seed,
        "seconds": seconds,
        "collect_cpu_seconds": collect_seconds,
        "cpu_seconds": cpu,
        "attempts": attempts,
        "cells": [c.to_dict() for c in cells],
    }
    (folder / "results.json").write_text(json.dumps(document, indent=1) + "\n")
    return lines, document


def _plot(cells: Sequence[Cell], path: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    environments = list(dict.fromkeys(c.environment for c in cells))
    methods = list(dict.fromkeys(c.method for c in cells))
    figure, axes = plt.subplots(1, len(environments), figsize=(2.6 * len(environments), 2.6))
    axes = [axes] if len(environments) == 1 else list(axes)
    for axis, environment in zip(axes, environments, strict=True):
        for method in methods:
            mine = [c for c in cells if c.environment == environment and c.method == method]
            x = [c.demonstrations for c in mine]
            y = [c.rate for c in mine]
            low = [c.rate - c.interval[0] for c in mine]
            high = [c.interval[1] - c.rate for c in mine]
            axis.errorbar(x, y, yerr=[low, high], marker="o", capsize=3, label=method)
        axis.set_title(environment, fontsize=9)
        axis.set_ylim(-0.05, 1.05)
        axis.set_xlabel("demonstrations", fontsize=8)
    axes[0].set_ylabel("success (robosuite)", fontsize=8)
    axes[-1].legend(fontsize=7, loc="lower right")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path.name


def _lines(cells, attempts, pictures, figure, episodes, robot, seconds):
    (first, mine, others), (wall, collect_seconds, cpu) = episodes, seconds
    lines = [
        "## robosuite: recorded, planned and executed there, judged by its own check",
        "",
        f"For each environment, a scripted person-like teacher recorded demonstrations through "
        f"robosuite 1.5.2's own `DataCollectionWrapper` ({robot}); `import-hdf5` imported them "
        "with no map; each method learnt the whole task from the first 5 and 10 and ran new "
        f"episodes ({mine} for `{first}`, the first {others} of the same start states for the "
        "others), executed through `OSC_POSE` and judged by robosuite's `_check_success()` (an "
        "episode ends once it has held for 10 steps). Success with its 95 % Wilson interval; "
        "plan: the median CPU time of one `reproduce`; episode: mean CPU seconds.",
        "",
        "| environment | method | demos | success | 95 % interval | plan (ms) | episode (s) | "
        "failures |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in cells:
        low, high = c.interval
        mean = sum(e.seconds for e in c.episodes) / max(1, len(c.episodes))
        failures = "; ".join(f"{k} ({n})" for k, n in c.failures().items()) or "none"
        lines.append(
            f"| {c.environment} | `{c.method}` | {c.demonstrations} | {c.successes}/"
            f"{len(c.episodes)} | {low:.0%}-{high:.0%} | {c.plan_milliseconds():.1f} | "
            f"{mean:.1f} | {failures} |"
        )
    tries = ", ".join(f"{e} {n}" for e, n in attempts.items())
    lines += [
        "",
        f"Teacher attempts (unsuccessful ones left out by robosuite's check): {tries}. "
        f"The section took {wall:.0f} s ({cpu:.0f} s of CPU; collecting: "
        f"{collect_seconds:.0f} s of CPU).",
        "",
        f"![success against demonstrations](robosuite/{figure})",
        "",
    ]
    for name in pictures:
        if name.endswith(".png"):
            lines += [f"![{name}](robosuite/{name})", ""]
        else:
            lines += [f"Video: [robosuite/{name}](robosuite/{name})", ""]
    return lines


def append_section(
    report: Path, *, episodes: int, jobs: int, baseline_episodes: int | None = None
) -> None:
    """Run the section into ``report``'s folder and append it to ``report`` (``report.md``)
    and its document to ``results.json`` beside it (``imitrec paper --robosuite``)."""
    import sys

    report = Path(report)
    lines, document = robosuite_section(
        report.parent,
        episodes=episodes,
        baseline_episodes=baseline_episodes,
        jobs=jobs,
        say=lambda line: print(line, file=sys.stderr, flush=True),
    )
    with report.open("a", encoding="utf-8") as out:
        out.write("\n" + "\n".join(lines) + "\n")
    results = report.parent / "results.json"
    if results.exists():
        whole = json.loads(results.read_text())
        whole["robosuite"] = document
        results.write_text(json.dumps(whole, indent=1) + "\n")
