"""robosuite, the benchmark the field uses: record, plan and execute there, judged by its check.

``imitrec robosuite collect`` records demonstrations of a robosuite task by a scripted,
person-like teacher through robosuite's own ``DataCollectionWrapper`` into robosuite's
own ``demo.hdf5`` (:mod:`.collect`, :mod:`.teacher`); ``imitrec import-hdf5`` reads
such files with no map (:mod:`imitrec.recordings.robosuite_files`);
``imitrec robosuite run`` plans new episodes from the state ``env.reset()`` leaves,
executes the plans through robosuite's ``OSC_POSE`` controller and judges them by the
environment's own ``_check_success()`` (:mod:`.execute`, :mod:`.episodes`).

Only this package imports robosuite (the ``robosuite`` extra,
``pip install 'imitrec[robosuite]'``); :func:`require` says in one line how to get it.
"""

from __future__ import annotations

from ..errors import InputError

#: the robosuite release imitrec is written and tested against.
ROBOSUITE_VERSION = "1.5.2"

INSTALL = "pip install 'imitrec[robosuite]'"


def require(command: str = "imitrec robosuite"):
    """The imported ``robosuite`` module, quiet; :class:`InputError` in one line if missing.

    robosuite's console logger is set to errors only (its warnings about controller
    parts a robot does not have would otherwise fill the terminal).
    """
    import contextlib
    import io
    import logging
    import sys
    import warnings

    from ..physics._backend import configure_gl

    configure_gl()
    quiet = io.StringIO()
    try:
        # robosuite logs and prints while it is imported (no private macro file, no gym)
        with (
            warnings.catch_warnings(),
            contextlib.redirect_stderr(quiet),
            contextlib.redirect_stdout(quiet),
        ):
            warnings.simplefilter("ignore")
            import robosuite
            import robosuite.wrappers  # noqa: F401
            from robosuite.utils.log_utils import ROBOSUITE_DEFAULT_LOGGER
    except ImportError as error:
        raise InputError(
            command, "", f"needs robosuite {ROBOSUITE_VERSION} ({INSTALL}): {error}"
        ) from None
    ROBOSUITE_DEFAULT_LOGGER.setLevel(logging.ERROR)
    for handler in ROBOSUITE_DEFAULT_LOGGER.handlers:
        handler.setLevel(logging.ERROR)
        if isinstance(handler, logging.StreamHandler) and handler.stream is quiet:
            handler.setStream(sys.stderr)
    version = getattr(robosuite, "__version__", "")
    if version != ROBOSUITE_VERSION:
        raise InputError(
            command, "", f"needs robosuite {ROBOSUITE_VERSION}, found {version} ({INSTALL})"
        )
    return robosuite
