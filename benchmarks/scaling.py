"""How the cost grows with objects, demonstrations and templates: a figure and a table.

    python benchmarks/scaling.py -o docs/performance-scaling.png

For each size, on :func:`workloads.synthetic_task` (place the held cup on the
coaster among still distractors): the median latency of ``reproduce(scene)`` with
the decision read whole (trajectory and every candidate's scores) and the time of
``fit``, for the paper's method and the robust one.  Three sweeps, the others held
at 3 objects (10 for the templates), 10 demonstrations and the 9 default templates.
Prints a Markdown table of the numbers beside the figure.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from workloads import library_with, synthetic_task  # noqa: E402

from imitrec.methods import make_method  # noqa: E402

OBJECTS = (2, 3, 5, 10, 20, 35, 50)
DEMOS = (3, 5, 10, 20, 50, 100)
TEMPLATES = (2, 3, 5, 7, 9)  # the first template alone (reaching) explains no placing
METHODS = ("paper", "robust")
HELD = {
    "objects": "10 demonstrations, 9 templates",
    "demonstrations": "3 objects, 9 templates",
    "templates": "10 objects, 10 demonstrations",
}


def measure(method: str, objects: int, demos: int, templates: int, scenes: int) -> dict:
    demo_set, test = synthetic_task(objects=objects, demos=demos, scenes=scenes, seed=1)
    library = library_with(templates)
    started = time.perf_counter()
    estimator = make_method(method, library=library).fit(demo_set)
    fit = time.perf_counter() - started
    latencies = []
    for scene in test:
        started = time.perf_counter()
        decision = estimator.reproduce(scene)
        dict(decision.trajectory)
        list(decision.candidates)
        latencies.append(time.perf_counter() - started)
    return {
        "fit_ms": 1e3 * fit,
        "reproduce_ms": 1e3 * statistics.median(latencies),
        "candidates": len(estimator.fitted_.theta),
        "features": len(estimator.fitted_.features.features),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=Path("docs/performance-scaling.png"))
    parser.add_argument("--scenes", type=int, default=60, help="scenes per size")
    args = parser.parse_args(argv)

    sweeps = {
        "objects": [dict(objects=n, demos=10, templates=9) for n in OBJECTS],
        "demonstrations": [dict(objects=3, demos=n, templates=9) for n in DEMOS],
        "templates": [dict(objects=10, demos=10, templates=n) for n in TEMPLATES],
    }
    measure("paper", objects=3, demos=5, templates=9, scenes=2)  # warm up: libraries, imports
    key = {"objects": "objects", "demonstrations": "demos", "templates": "templates"}
    results: dict = {}
    print("| sweep | size | method | candidates | features | reproduce (ms, median) | fit (ms) |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for sweep, points in sweeps.items():
        for point in points:
            for method in METHODS:
                r = measure(method, scenes=args.scenes, **point)
                results[(sweep, method, point[key[sweep]])] = r
                print(
                    f"| {sweep} | {point[key[sweep]]} | {method} | {r['candidates']} | "
                    f"{r['features']} | {r['reproduce_ms']:.2f} | {r['fit_ms']:.0f} |",
                    flush=True,
                )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, NullLocator

    figure, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharey="row")
    for column, (sweep, points) in enumerate(sweeps.items()):
        sizes = [p[key[sweep]] for p in points]
        for method, style in zip(METHODS, ("o-", "s--"), strict=True):
            for row, what in enumerate(("reproduce_ms", "fit_ms")):
                values = [results[(sweep, method, n)][what] for n in sizes]
                axes[row, column].plot(sizes, values, style, ms=4, label=method)
        for row in range(2):
            axis = axes[row, column]
            axis.set_xscale("log" if sweep != "templates" else "linear")
            axis.set_yscale("log")
            axis.set_xticks(sizes, [str(n) for n in sizes])
            axis.xaxis.set_minor_locator(NullLocator())
            axis.yaxis.set_major_formatter(FormatStrFormatter("%g"))
            axis.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
            axis.grid(alpha=0.3, which="both")
        axes[1, column].set_xlabel(f"{sweep} ({HELD[sweep]})")
        axes[0, column].set_title(f"cost against {sweep}")
    axes[0, 0].set_ylabel("reproduce(scene), median ms")
    axes[1, 0].set_ylabel("fit, ms")
    axes[0, 0].legend()
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    figure.suptitle(f"imitrec: cost against the size of the problem ({machine})", fontsize=10)
    figure.tight_layout()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.output.with_name(f".{args.output.name}.tmp.png")
    figure.savefig(tmp, dpi=110)
    os.replace(tmp, args.output)
    print(f"\nwrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
