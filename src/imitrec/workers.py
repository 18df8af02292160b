"""Worker processes that end with the process that started them.

Every ``--jobs`` command runs its work through :func:`parallel` (joblib on local loky
processes, or on whatever backend ``joblib.parallel_config`` selects, e.g. Dask).
Local workers end with their parent however it ends:

- SIGINT and SIGTERM unwind the parent, which ends the workers it keeps for reuse
  (:func:`stop_workers`, called by :func:`imitrec.cli.main`);
- if the parent dies without unwinding (SIGKILL, a crash), Linux sends each worker
  SIGKILL (``prctl(PR_SET_PDEATHSIG)``, set by :func:`end_with_parent` as the workers
  start); a worker started after its parent already died ends at once.
"""

from __future__ import annotations

import os
import signal
import sys
import warnings
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

#: ``PR_SET_PDEATHSIG`` of ``<linux/prctl.h>``: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1

# loky replaces a worker whose memory grew by more than 300 MB since it started (matplotlib's
# figures and MuJoCo's offscreen rendering of the report's pictures do) and says so; the
# jobs it was given run on the new worker, so nothing is lost and nothing is to be done
warnings.filterwarnings(
    "ignore", message="A worker stopped while some jobs were given", category=UserWarning
)


def parallel(n_jobs: int):
    """A ``joblib.Parallel`` over ``n_jobs`` workers yielding results in order, as they come.

    Parameters
    ----------
    n_jobs : int
        Worker processes (``-1``: one per core, or whatever the active backend offers).

    Returns
    -------
    joblib.Parallel
        Called on ``delayed`` jobs, a generator of their results in the order given.
    """
    from joblib import Parallel

    return Parallel(
        n_jobs=n_jobs,
        return_as="generator",
        initializer=end_with_parent,  # ignored by backends without local processes
        initargs=(os.getpid(),),
    )


@contextmanager
def ordered_results(n_jobs: int, tasks: Iterable) -> Iterator[Iterator]:
    """The results of ``tasks`` (joblib ``delayed`` calls) in order, as they come.

    Leaving the ``with`` block early (an error, an interruption, a consumer that stops)
    cancels the tasks not yet done, at once and in this thread: never later, when the
    garbage collector happens to run in another thread while the next ``parallel`` call
    uses the same workers.  Stopping early is intended, so joblib's warning about the
    cancelled tasks is not shown.

    Parameters
    ----------
    n_jobs : int
        Worker processes, as for :func:`parallel`.
    tasks : iterable of joblib delayed calls
        Read lazily, as workers become free.

    Yields
    ------
    iterator
        The tasks' results in the order of ``tasks``.
    """
    results = parallel(n_jobs)(tasks)
    try:
        yield results
    finally:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "N tasks ... have been cancelled"
            results.close()


def end_with_parent(parent: int) -> None:
    """In a new worker: ask for SIGKILL when the parent dies; end now if it already has.

    Parameters
    ----------
    parent : int
        The process id of the process that started the worker.
    """
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the parent's clean-up still ends us
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def stop_workers() -> None:
    """End the worker processes joblib keeps for reuse (loky), if any were started."""
    executor_module = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(executor_module, "_executor", None)
    if executor is not None:
        try:
            executor.shutdown(wait=True, kill_workers=True)
        except Exception:  # noqa: BLE001 - already broken: nothing left to end
            pass
