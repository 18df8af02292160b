"""CPU time and peak memory of every hostile recording of the fuzz suite (issue 26).

    python benchmarks/hostile_costs.py [--only NAME,...]

Builds each case of ``tests/test_hostile_recordings.py`` (classes 11-17) in a
scratch folder and runs its ``imitrec`` command in a process of its own; prints a
Markdown table: the case, the inputs' size, the exit status, CPU seconds (user +
system, of the process and its children) and peak resident memory (``ru_maxrss``),
and the largest of each.  Target: no command on inputs under 10 MB takes more than
10 s or 1 GB before its answer.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

import test_hostile_recordings as corpus  # noqa: E402

IMITREC = Path(sys.executable).with_name("imitrec")
SCRIPT = (
    "import resource, subprocess, sys; "
    "done = subprocess.run(sys.argv[1:], capture_output=True); "
    "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
    "print(done.returncode, u.ru_utime + u.ru_stime, u.ru_maxrss)"
)


def size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="")
    args = parser.parse_args()
    only = {n for n in args.only.split(",") if n}
    print("| class | case | inputs | exit | CPU s | peak MB |")
    print("|---|---|---|---|---|---|")
    worst_cpu = worst_mb = 0.0
    environment = dict(os.environ)
    for klass, cases in corpus.CASES.items():
        for name, build in cases.items():
            if only and name not in only:
                continue
            with tempfile.TemporaryDirectory() as scratch:
                os.environ.clear()
                os.environ.update(environment)
                argv = build(Path(scratch))  # a case may set a limit in the environment
                inputs = size(Path(scratch))
                probe = [sys.executable, "-c", SCRIPT, str(IMITREC), *argv]
                done = subprocess.run(probe, capture_output=True, text=True, env=dict(os.environ))
                code, cpu, rss = done.stdout.split()
                cpu, mb = float(cpu), int(rss) / 1024
                worst_cpu, worst_mb = max(worst_cpu, cpu), max(worst_mb, mb)
                row = f"| {klass} | {name} | {inputs / 1e6:.2f} MB | {code} | {cpu:.2f} |"
                row += f" {mb:.0f} |"
                print(row, flush=True)
    os.environ.clear()
    os.environ.update(environment)
    print(f"\nlargest: {worst_cpu:.2f} s of CPU, {worst_mb:.0f} MB")


if __name__ == "__main__":
    main()
