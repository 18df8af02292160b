"""Every speed target of issue 16 measured in one run, printed as a Markdown table.

    python benchmarks/targets.py                 # everything but section V (about 3 min)
    python benchmarks/targets.py --section-v     # section V at 500 trials too (+1-2 min)
    python benchmarks/targets.py --scenes 3000   # a smaller JSON Lines file
    python benchmarks/targets.py --demo          # what `make demo` runs too (+8-9 min of CPU)

The same workloads as ``make bench`` (``test_latency.py``, ``test_command_line.py``),
timed here with the wall clock *and* this process's CPU time (its children's for the
commands), so that a run on a shared machine can be read: where the two differ much,
the machine was busy.  The last column judges each target by its CPU time (``make
demo``'s by half of it: two cores), "met" or by how much it misses.  Medians of many
rounds in process; the commands once each (start-up: the best of three runs on one
scene).
"""

from __future__ import annotations

import argparse
import itertools
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from workloads import paper_task, synthetic_task  # noqa: E402

from imitrec.methods import make_method  # noqa: E402

SCRIPT = Path(sys.executable).parent / "imitrec"
METHODS = ("paper", "robust")
SECTION_V = "place_on_coaster,reach_red_cup,set_table,set_table_no_fork"


def median_time(run, rounds: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``run()`` over ``rounds`` calls."""
    walls, cpus = [], []
    for _ in range(rounds):
        wall, cpu = time.perf_counter(), time.process_time()
        run()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus)


def read_whole(decision):
    dict(decision.trajectory)
    list(decision.candidates)
    return decision


def command(*argv) -> tuple[float, float]:
    """Wall and CPU seconds (the child's user + system) of ``imitrec ARGV``; it must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter()
    subprocess.run([str(SCRIPT), *map(str, argv)], check=True, capture_output=True)
    wall = time.perf_counter() - wall
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return wall, cpu


def in_process(rows: list) -> None:
    paper_sized = paper_task(demos=10, scenes=200)
    fifty = synthetic_task(objects=50, demos=50, scenes=20)
    for method in METHODS:
        rows += in_process_of(method, paper_sized, fifty)


def in_process_of(method: str, paper_sized, fifty) -> list:
    """The in-process rows of one method."""
    (demos, scenes), (big_demos, big_scenes) = paper_sized, fifty
    estimator = make_method(method).fit(demos)
    cycle = itertools.cycle(scenes)
    for _ in range(20):
        read_whole(estimator.reproduce(next(cycle)))
    whole = median_time(lambda: read_whole(estimator.reproduce(next(cycle))), 400)
    goal = median_time(lambda: estimator.reproduce(next(cycle)).goal, 400)
    batch = (scenes * 5)[:1000]
    wall, cpu = median_time(lambda: [d.goal for d in estimator.reproduce_many(batch)], 5)
    big = make_method(method).fit(big_demos)
    cycle_big = itertools.cycle(big_scenes)
    big_whole = median_time(lambda: read_whole(big.reproduce(next(cycle_big))), 30)
    big_fit = median_time(lambda: make_method(method).fit(big_demos), 5)
    return [
        (f"`reproduce`, read whole, {method}", "<= 1 ms", whole, 1e3, "ms"),
        (f"`reproduce`, goal only, {method}", "<= 1 ms", goal, 1e3, "ms"),
        (
            f"`reproduce_many`, 1,000 scenes, a scene, {method}",
            "<= 100 us",
            (wall / len(batch), cpu / len(batch)),
            1e6,
            "us",
        ),  # fmt: skip
        (f"50 x 50 `reproduce`, read whole, {method}", "<= 10 ms", big_whole, 1e3, "ms"),
        (f"50 x 50 `fit`, {method}", "<= 150 ms", big_fit, 1e3, "ms"),
    ]


def commands(rows: list, scenes: int, section_v: bool) -> None:
    with tempfile.TemporaryDirectory() as where:
        where = Path(where)
        demos, every, one = where / "demos.json", where / "all.jsonl", where / "one.jsonl"
        command("simulate", "place_on_coaster", "--demos", "10", "--seed", "0", "-o", demos)
        command("simulate", "place_on_coaster", "--scenes", scenes, "--seed", "1", "-o", every)
        with every.open(encoding="utf-8") as lines:
            one.write_text(next(lines), encoding="utf-8")
        for method, jobs in [("paper", 1), ("paper", 2), ("robust", 1), ("robust", 2)]:
            options = ("--method", method, "--jobs", jobs)
            start = min((command("reproduce", demos, one, *options, "-o", where / "1.out")
                         for _ in range(3)), key=lambda t: t[0])  # fmt: skip
            wall, cpu = command("reproduce", demos, every, *options, "-o", where / "n.out")
            rate, rate_cpu = (
                per_second(scenes - 1, wall - start[0]),
                per_second(scenes - 1, cpu - start[1]),
            )
            rows.append((f"JSON Lines, {scenes:,} scenes, after start-up, {method}, --jobs {jobs}",
                         ">= 5,000 /s", (rate, rate_cpu), 1.0, "/s"))  # fmt: skip
            rows.append((f"  its start-up (one scene), {method}, --jobs {jobs}", "",
                         start, 1.0, "s"))  # fmt: skip
        crowded(rows, where, max(scenes // 5, 200))
        best_help = min((command("--help") for _ in range(5)), key=lambda t: t[0])
        rows.append(("`imitrec --help`", "< 0.5 s", best_help, 1.0, "s"))
        if section_v:
            out = where / "report"
            rows.append(("section V, 500 trials, every method", "<= 20 s",
                         command("paper", "-o", out, "--trials", 500, "--scenarios", SECTION_V),
                         1.0, "s"))  # fmt: skip


def crowded(rows: list, where: Path, scenes: int) -> None:
    """JSON Lines of scenes with 21 objects (``distractors``): ms a decision after start-up."""
    demos, every, one = where / "d21.json", where / "d21.jsonl", where / "d21-one.jsonl"
    command("simulate", "distractors", "--demos", "10", "--seed", "0", "-o", demos)
    command("simulate", "distractors", "--scenes", scenes, "--seed", "1", "-o", every)
    with every.open(encoding="utf-8") as lines:
        one.write_text(next(lines), encoding="utf-8")
    for method in METHODS:
        options = ("--method", method)
        start = min((command("reproduce", demos, one, *options, "-o", where / "1.out")
                     for _ in range(3)), key=lambda t: t[0])  # fmt: skip
        wall, cpu = command("reproduce", demos, every, *options, "-o", where / "n.out")
        each = ((wall - start[0]) / (scenes - 1), (cpu - start[1]) / (scenes - 1))
        rows.append((f"JSON Lines, 21 objects, a decision after start-up, {method}", "<= 5 ms",
                     each, 1e3, "ms"))  # fmt: skip


def demo(rows: list) -> None:
    """What ``make demo`` runs; the CPU time of the command and its workers."""
    pbdlib = Path(__file__).parents[1] / "examples" / "pbdlib" / "reach_target.npy"
    with tempfile.TemporaryDirectory() as where:
        argv = (
            "paper",
            "-o",
            Path(where) / "report",
            "--physics",
            "--ablation",
            "--pbdlib",
            pbdlib,
        )
        wall, cpu = command(*argv)
    rows.append(("`make demo` (CPU: on two idle cores about half)", "<= 4 min", (wall, cpu),
                 1 / 60, "min"))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=10_000, help="JSON Lines scenes")
    parser.add_argument("--section-v", action="store_true", help="also section V, 500 trials")
    parser.add_argument("--demo", action="store_true", help="also what make demo runs")
    args = parser.parse_args()
    rows: list = []
    load = os.getloadavg()[0]
    in_process(rows)
    commands(rows, args.scenes, args.section_v)
    if args.demo:
        demo(rows)
    print(f"load average at the start {load:.1f}, at the end {os.getloadavg()[0]:.1f}\n")
    print("| target | wanted | wall | CPU | by CPU time |")
    print("|---|---|---:|---:|---|")
    for name, wanted, (wall, cpu), scale, unit in rows:
        # make demo's target is on two cores: its workers keep both busy, about half its CPU
        judged = cpu * scale / (2 if name.startswith("`make demo`") else 1)
        print(
            f"| {name} | {wanted} | {number(wall * scale)} {unit} | {number(cpu * scale)} {unit} "
            f"| {verdict(wanted, judged)} |"
        )


def verdict(wanted: str, value: float) -> str:
    """ "met", or by how much ``value`` misses ``wanted`` (``"<= 1 ms"``, ``">= 5,000 /s"``):
    ``"misses: 1.5x"``; empty where nothing is wanted."""
    parts = wanted.replace(",", "").split()
    if len(parts) < 2 or value != value:
        return "" if len(parts) < 2 else "n/a"
    bound = float(parts[1])
    if parts[0].startswith("<"):
        return "met" if value <= bound else f"misses: {value / bound:.2g}x"
    return "met" if value >= bound else f"misses: {bound / value:.2g}x"


def per_second(count: int, seconds: float) -> float:
    """``count`` per second; NaN when ``seconds`` is not positive (start-up was slower)."""
    return count / seconds if seconds > 0 else float("nan")


def number(value: float) -> str:
    """Three significant digits, thousands separated; "n/a" for NaN."""
    if value != value:
        return "n/a"
    return f"{value:,.0f}" if value >= 100 else f"{value:.3g}"


if __name__ == "__main__":
    main()
