"""The command line: start-up, JSON Lines throughput, the paper's evaluation, make demo.

Each runs the installed ``imitrec`` in a subprocess, as a user does.  The targets of
issue 16 that are not in-process latency (``test_latency.py``): JSON Lines over
10,000 paper-sized scenes, section V at 500 trials, what ``make demo`` runs; the plain
reference (``nearest``) and the ``tpgmm`` baseline are timed in the same run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).parent / "imitrec"
SECTION_V = "place_on_coaster,reach_red_cup,set_table,set_table_no_fork"
PBDLIB = Path(__file__).parents[1] / "examples" / "pbdlib" / "reach_target.npy"


def run(*argv) -> float:
    """Seconds the command took; it must succeed."""
    started = time.perf_counter()
    subprocess.run([str(SCRIPT), *map(str, argv)], check=True, capture_output=True)
    return time.perf_counter() - started


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """Ten paper-sized demonstrations and 10,000 scenes (JSON Lines), and a one-scene file."""
    where = tmp_path_factory.mktemp("jsonl")
    run("simulate", "place_on_coaster", "--demos", "10", "--seed", "0", "-o", where / "demos.json")
    run(
        "simulate",
        "place_on_coaster",
        "--scenes",
        "10000",
        "--seed",
        "1",
        "-o",
        where / "all.jsonl",
    )
    lines = (where / "all.jsonl").read_text(encoding="utf-8").splitlines(keepends=True)
    (where / "one.jsonl").write_text(lines[0], encoding="utf-8")
    return where


def test_help_starts_fast(benchmark):
    """``imitrec --help``; target: under 0.5 s."""
    benchmark.extra_info["target"] = "< 0.5 s"
    benchmark.pedantic(run, args=("--help",), rounds=5, warmup_rounds=1)


@pytest.mark.parametrize(
    ("method", "jobs"),
    [("paper", 1), ("paper", 2), ("robust", 1), ("robust", 2), ("nearest", 1), ("tpgmm", 1)],
)
def test_jsonl_throughput(benchmark, scenes, method, jobs):
    """``imitrec reproduce`` over 10,000 scenes; target: >= 5,000 decisions/s after start-up.

    Start-up is the time of the same command on one scene.
    """
    demos = scenes / "demos.json"
    options = ("--method", method, "--jobs", jobs)
    startup = min(
        run("reproduce", demos, scenes / "one.jsonl", *options, "-o", scenes / "one.out")
        for _ in range(3)
    )
    every = ("reproduce", demos, scenes / "all.jsonl", *options, "-o", scenes / "all.out")
    elapsed = benchmark.pedantic(run, args=every, rounds=1, iterations=1)
    rate = 9999 / max(elapsed - startup, 1e-9)
    benchmark.extra_info.update(startup_s=round(startup, 3), decisions_per_s=round(rate))
    benchmark.extra_info["target"] = ">= 5000 decisions/s"
    print(f"\n{method}, {jobs} job(s): start-up {startup:.2f} s, {rate:.0f} decisions/s after it")


@pytest.mark.parametrize("methods", [None, "nearest", "tpgmm"])
def test_paper_section_v(benchmark, tmp_path, methods):
    """``imitrec paper --trials 500`` on section V's four scenarios (every method, then
    ``nearest`` alone and ``tpgmm`` alone); target: <= 20 s on 2 cores (every method)."""
    benchmark.extra_info["target"] = "<= 20 s on 2 cores" if methods is None else "(reference)"
    chosen = ("--methods", methods) if methods else ()
    benchmark.pedantic(
        run,
        args=("paper", "-o", tmp_path / "report", "--trials", "500", "--scenarios", SECTION_V)
        + chosen,
        rounds=1,
        iterations=1,
    )


def test_make_demo(benchmark, tmp_path):
    """What ``make demo`` runs (every scenario, the whole tasks, MuJoCo, the ablation,
    pbdlib); target: <= 4 minutes on 2 cores."""
    benchmark.extra_info["target"] = "<= 240 s on 2 cores"
    benchmark.pedantic(
        run,
        args=("paper", "-o", tmp_path / "report", "--physics", "--ablation", "--pbdlib", PBDLIB),
        rounds=1,
        iterations=1,
    )
