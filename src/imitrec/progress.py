"""Progress of long work on stderr: a bar on a terminal, plain lines in a log.

On a terminal, :func:`progress_bar` draws a rich progress bar that disappears when
done.  When stderr is not a terminal (a log file, CI, ``make demo > log``), a bar
would be noise; with ``lines=True`` it writes one line when the work starts, one
whenever another tenth is done or half a minute has passed, and one at the end,
each with the elapsed time and an estimate of the time left.  :func:`announce`
writes a line only when stderr is not a terminal (a terminal has the bar).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: Seconds between two progress lines at most (when stderr is not a terminal).
LINE_INTERVAL = 30.0


def announce(text: str) -> None:
    """Write ``text`` as one line on stderr when stderr is not a terminal."""
    if not sys.stderr.isatty():
        print(text, file=sys.stderr, flush=True)


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min"


@contextmanager
def _progress_lines(total: int, description: str) -> Iterator[Callable[[int], None]]:
    started = time.perf_counter()
    state = {"done": 0, "said": 0, "when": started}
    print(f"{description}: 0/{total}", file=sys.stderr, flush=True)

    def advance(n: int = 1) -> None:
        state["done"] += n
        now = time.perf_counter()
        done = state["done"]
        tenth = max(1, total // 10)
        if done < total and done - state["said"] < tenth and now - state["when"] < LINE_INTERVAL:
            return
        if done >= total:
            return  # the closing line says it
        elapsed = now - started
        left = elapsed * (total - done) / done
        print(
            f"{description}: {done}/{total} ({100 * done / max(total, 1):.0f} %), "
            f"{_duration(elapsed)} elapsed, about {_duration(left)} left",
            file=sys.stderr,
            flush=True,
        )
        state["said"], state["when"] = done, now

    yield advance
    elapsed = time.perf_counter() - started
    print(
        f"{description}: {state['done']}/{total} done in {_duration(elapsed)}",
        file=sys.stderr,
        flush=True,
    )


@contextmanager
def progress_bar(total: int, description: str, lines: bool = False):
    """Yield ``advance(n)``: a rich progress bar if stderr is a terminal.

    Parameters
    ----------
    total : int
        Units of work (reproductions, trials).
    description : str
        What is being done, the start of every line.
    lines : bool
        When stderr is not a terminal, write progress lines (see the module);
        otherwise stay silent there.
    """
    if not sys.stderr.isatty():
        if lines:
            with _progress_lines(total, description) as advance:
                yield advance
        else:
            yield lambda n=1: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    columns = (
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)
