"""Progress of long work: a bar on a terminal, plain lines in a log.

On a terminal, :func:`progress_bar` draws a rich progress bar on stderr that
disappears when done.  In a log a bar would be noise: with ``lines=True`` it writes
one line when the work starts, one whenever another tenth is done or half a minute
has passed, and one at the end, each with the elapsed time and an estimate of the
time left.  :func:`announce` writes one line (a section begins, a scenario is done).

Where the lines go (:func:`log_stream`): to stderr when stderr is not a terminal
(CI, ``make demo > log 2>&1``); else to stdout when stdout is not a terminal
(``make demo > log``, ``make demo | tee log``: the bar stays on the terminal, the
lines go to the log); else nowhere (both are the terminal, which has the bar).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

#: Seconds between two progress lines at most (when stderr is not a terminal).
LINE_INTERVAL = 30.0


def log_stream() -> TextIO | None:
    """The stream progress lines go to: stderr if it is not a terminal, else stdout if
    it is not one, else None (a terminal shows the bar instead)."""
    if not sys.stderr.isatty():
        return sys.stderr
    if not sys.stdout.isatty():
        return sys.stdout
    return None


def announce(text: str) -> None:
    """Write ``text`` as one line to :func:`log_stream` (nothing on a terminal)."""
    stream = log_stream()
    if stream is not None:
        print(text, file=stream, flush=True)


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min"


def tell(text: str) -> None:
    """Write ``text`` as one line to stderr, terminal or not, and to the log if that is
    stdout (:func:`log_stream`): what everybody should see, such as how long a run takes."""
    print(text, file=sys.stderr, flush=True)
    if log_stream() is sys.stdout:
        print(text, file=sys.stdout, flush=True)


@contextmanager
def _progress_lines(
    total: int, description: str, stream: TextIO, expected: float | None = None
) -> Iterator[Callable[[int], None]]:
    started = time.perf_counter()
    state = {"done": 0, "said": 0, "when": started}
    print(f"{description}: 0/{total}", file=stream, flush=True)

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
        if expected is not None and done < total / 10:  # too early to extrapolate
            left = max(expected - elapsed, 0.0)
        print(
            f"{description}: {done}/{total} ({100 * done / max(total, 1):.0f} %), "
            f"{_duration(elapsed)} elapsed, about {_duration(left)} left",
            file=stream,
            flush=True,
        )
        state["said"], state["when"] = done, now

    yield advance
    elapsed = time.perf_counter() - started
    print(
        f"{description}: {state['done']}/{total} done in {_duration(elapsed)}",
        file=stream,
        flush=True,
    )


@contextmanager
def progress_bar(total: int, description: str, lines: bool = False, expected: float | None = None):
    """Yield ``advance(n)``: a rich progress bar if stderr is a terminal.

    Parameters
    ----------
    total : int
        Units of work (reproductions, trials).
    description : str
        What is being done, the start of every line.
    lines : bool
        Also write progress lines to :func:`log_stream` (see the module) when there
        is one; without, a log gets nothing.
    expected : float, optional
        Seconds the whole work is expected to take: the time left the lines give until a
        tenth is done (later, what the rate so far says).
    """
    stream = log_stream() if lines else None
    if not sys.stderr.isatty():
        if stream is not None:
            with _progress_lines(total, description, stream, expected) as advance:
                yield advance
        else:
            yield lambda n=1: None
        return
    if stream is not None:  # the bar on the terminal (stderr), the lines in the log (stdout)
        with (
            _progress_lines(total, description, stream, expected) as log,
            _rich_bar(total, description) as bar,
        ):

            def both(n: int = 1) -> None:
                log(n)
                bar(n)

            yield both
        return
    with _rich_bar(total, description) as bar:
        yield bar


@contextmanager
def _rich_bar(total: int, description: str) -> Iterator[Callable[[int], None]]:
    """A rich progress bar on stderr (a terminal), gone when done."""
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
