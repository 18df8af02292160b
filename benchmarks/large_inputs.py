"""Memory and CPU time of deciding with many demonstrations or many entities (issue 26).

    python benchmarks/large_inputs.py [--demos 1000,5000] [--objects 50,500] [--methods paper]

For each size, :func:`workloads.synthetic_task` (place the held cup on the coaster
among still distractors, 10 samples per demonstration) is written as a demonstrations
file and a scene, and ``imitrec reproduce`` (and, for the demonstrations, ``imitrec
leave-one-out``) runs on them in a process of its own: its CPU time (user + system)
and its peak resident memory (``ru_maxrss``) are printed as a Markdown table, with
its exit status and the first line it printed on stderr (a refusal names its limit).
Targets: 5,000 demonstrations or 500 entities, a decision within 1 GB or a refusal
within a second.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from workloads import synthetic_task  # noqa: E402

from imitrec.files import save_demonstrations, scene_to_dict  # noqa: E402

IMITREC = Path(sys.executable).with_name("imitrec")


def run(argv: list[str]) -> dict:
    """CPU seconds, peak memory (MB), exit status and first stderr line of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([str(IMITREC), *argv], capture_output=True, text=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    first = (done.stderr.strip().splitlines() or [""])[0]
    # ru_maxrss of the children is the largest child so far: each size runs after the
    # smaller ones, so it is this command's unless an earlier one was larger
    return {"cpu": cpu, "mb": after.ru_maxrss / 1024, "code": done.returncode, "line": first}


def files(folder: Path, objects: int, demos: int) -> tuple[Path, Path]:
    demo_set, scenes = synthetic_task(objects=objects, demos=demos, scenes=1, samples=10)
    demos_path, scene_path = folder / f"d{demos}-o{objects}.json", folder / "scene.json"
    save_demonstrations(demo_set, demos_path)
    scene = scenes[0]
    scene.entities = demo_set.entities
    scene_path.write_text(json.dumps(scene_to_dict(scene)), encoding="utf-8")
    return demos_path, scene_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default="1000,5000")
    parser.add_argument("--objects", default="50,500")
    parser.add_argument("--methods", default="paper,robust")
    parser.add_argument("--loo", action="store_true", help="leave-one-out too (slow)")
    parser.add_argument("--with-demos", type=int, default=10, help="demonstrations with --objects")
    args = parser.parse_args()
    sizes = [(3, int(n)) for n in args.demos.split(",") if n]
    sizes += [(int(n), args.with_demos) for n in args.objects.split(",") if n]
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores")
    print("| objects | demonstrations | command | method | CPU s | peak MB | exit | stderr |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as scratch:
        for objects, demos in sizes:
            demos_path, scene_path = files(Path(scratch), objects, demos)
            for method in args.methods.split(","):
                out = f"{scratch}/out.json"
                commands = [
                    ("reproduce", [str(demos_path), str(scene_path), "--method", method, "-o", out])
                ]
                if args.loo and objects == 3:
                    commands.append(("leave-one-out", [str(demos_path), "--methods", method]))
                for name, argv in commands:
                    r = run([name, *argv])
                    print(
                        f"| {objects} | {demos} | {name} | {method} | {r['cpu']:.1f} | "
                        f"{r['mb']:.0f} | {r['code']} | {r['line'][:100]} |",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
