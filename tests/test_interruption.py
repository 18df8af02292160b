"""SIGINT, SIGTERM and SIGKILL on the long commands with worker processes (``--jobs 2``):
what is left on disk and in the process table."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

IMITREC = str(Path(sys.executable).with_name("imitrec"))
EXAMPLES = Path(__file__).parents[1] / "examples"
#: Seconds the processes of an ended command may take to leave the process table
#: (the resource trackers notice their closed pipe; the machine may be busy).
GRACE = 30.0


def _children(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return {int(p) for p in out.stdout.split()}


def _is_worker(pid: int) -> bool:
    try:
        return b"loky" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie has ended: only its exit status is left)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _start_and_signal(argv: list[str], signum: int, cwd: Path):
    """Start ``imitrec argv``, wait until its workers run, send ``signum``; the status, the
    stderr and every child process seen."""
    process = subprocess.Popen(
        [IMITREC, *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    seen: set[int] = set()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        seen |= _children(process.pid)
        if sum(map(_is_worker, seen)) >= 2:
            break
        time.sleep(0.2)
    assert process.poll() is None, "the command ended before its workers started"
    assert sum(map(_is_worker, seen)) >= 2, f"no workers after 120 s: {seen}"
    time.sleep(1.0)  # the workers are busy now
    seen |= _children(process.pid)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=120)
    return process.returncode, stderr.decode(errors="replace"), seen


def _left_running(pids: set[int]) -> list[int]:
    deadline = time.monotonic() + GRACE
    while time.monotonic() < deadline:
        alive = sorted(pid for pid in pids if _running(pid))
        if not alive:
            return []
        time.sleep(0.2)
    for pid in alive:  # clean up what the command left (the assertion reports it)
        os.kill(pid, signal.SIGKILL)
    return alive


def _check_unwound(code: int, stderr: str, signum: int) -> None:
    assert code == 128 + signum, stderr[-500:]
    assert "Traceback" not in stderr, stderr[-2000:]


@pytest.fixture(scope="module")
def many_scenes(tmp_path_factory) -> Path:
    """A JSON Lines file of 20,000 scenes: minutes of work for two workers."""
    scene = json.loads((EXAMPLES / "scene.json").read_text(encoding="utf-8"))
    lines = []
    for k in range(20_000):
        moved = json.loads(json.dumps(scene))
        moved["poses"]["coaster"]["position"][0] += 1e-5 * (k % 1000)
        lines.append(json.dumps(moved))
    path = tmp_path_factory.mktemp("scenes") / "scenes.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


SIGNALS = [signal.SIGINT, signal.SIGTERM]
pytestmark = pytest.mark.fuzz("9 processes left behind")


@pytest.mark.slow
@pytest.mark.parametrize("signum", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_paper_interrupted_leaves_no_folder_no_temporary_files_no_process(tmp_path, signum):
    argv = ["paper", "--trials", "40", "--scenarios", "place_on_coaster", "--jobs", "2"]
    code, stderr, seen = _start_and_signal([*argv, "-o", "report"], signum, tmp_path)
    _check_unwound(code, stderr, signum)
    assert list(tmp_path.iterdir()) == []  # neither the folder nor a hidden temporary one
    assert _left_running(seen) == []


@pytest.mark.slow
@pytest.mark.parametrize("signum", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_reproduce_jobs_interrupted_leaves_no_file_and_no_process(tmp_path, many_scenes, signum):
    argv = ["reproduce", str(EXAMPLES / "place_cup_on_coaster.json"), str(many_scenes)]
    code, stderr, seen = _start_and_signal(
        [*argv, "--jobs", "2", "-o", "out.jsonl"], signum, tmp_path
    )
    _check_unwound(code, stderr, signum)
    assert list(tmp_path.iterdir()) == []  # no out.jsonl, no temporary file beside it
    assert _left_running(seen) == []


@pytest.mark.slow
@pytest.mark.parametrize("signum", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_sweep_interrupted_leaves_no_table_and_no_process(tmp_path, signum):
    argv = ["sweep", "--alpha", "0.25,0.5,1", "--trials", "40", "--jobs", "2", "-o", "s.csv"]
    code, stderr, seen = _start_and_signal(argv, signum, tmp_path)
    _check_unwound(code, stderr, signum)
    assert list(tmp_path.iterdir()) == []  # neither the table nor its figure
    assert _left_running(seen) == []


@pytest.mark.slow
def test_workers_end_when_their_parent_is_killed(tmp_path):
    """SIGKILL leaves no chance to clean up: the workers end by themselves (PR_SET_PDEATHSIG)."""
    argv = ["paper", "--trials", "40", "--scenarios", "place_on_coaster", "--jobs", "2"]
    code, _, seen = _start_and_signal([*argv, "-o", "report"], signal.SIGKILL, tmp_path)
    assert code == -signal.SIGKILL
    assert _left_running(seen) == []
