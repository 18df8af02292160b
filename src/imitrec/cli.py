"""The ``imitrec`` command line: one Typer app, one module per group of commands.

Command modules live in :mod:`imitrec.commands` and register themselves on
:data:`app` when imported; heavy libraries are imported inside the commands so that
``imitrec --help`` stays fast.  Bad input (:class:`~imitrec.errors.InputError`)
prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import sys

import typer

from .errors import InputError
from .options import harden

app = typer.Typer(
    name="imitrec",
    help="Infer what to imitate in manipulation actions (Abdo et al., ICRA 2014).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def fail(error: InputError | str) -> None:
    """Print one line on stderr and exit with status 2."""
    print(f"imitrec: {error}", file=sys.stderr)
    raise typer.Exit(2)


def _register() -> None:
    from .commands import (
        evaluate,  # noqa: F401
        leave_one_out,  # noqa: F401
        recordings,  # noqa: F401
        reproduce,  # noqa: F401
        robosuite,  # noqa: F401
        scenes,  # noqa: F401
        show,  # noqa: F401
        simulate,  # noqa: F401
        sweep,  # noqa: F401
    )


@app.callback()
def _root() -> None:
    """Infer what to imitate in manipulation actions (Abdo et al., ICRA 2014).

    Run `imitrec COMMAND --help` for a command's options.
    """


def command():
    """The click command the app builds, with its help tidied (see :func:`tidy_help`)."""
    _register()
    return tidy_help(typer.main.get_command(app))


def tidy_help(cmd):
    """Make ``--help`` say what the code means, whatever Typer's rendering does with it.

    Typer's rich help reads ``[...]`` as markup (``[default: 0.5]`` and ``imitrec[sim]``
    vanished), writes required arguments as ``{demos}``, gives flags a ``<bool>`` type
    and keeps a docstring's line breaks.  Here, for every command and parameter:
    brackets are escaped, arguments are named in capitals (``DEMOS``) and written
    plainly in the usage line, flags show no type, and the single line breaks of a
    docstring's prose paragraphs are joined (paragraphs of indented or bulleted lines
    keep theirs).  Returns ``cmd``, changed in place.
    """
    from typer.core import TyperArgument, TyperOption

    class Argument(TyperArgument):
        def _usage_display_name(self) -> str:
            name = self.display_name_raw if self.required else f"[{self.display_name_raw}]"
            return name + ("..." if self.nargs != 1 else "")

    class Option(TyperOption):
        def display_type_rich(self, ctx):
            return None if self.is_flag else super().display_type_rich(ctx)

    class Tidy(type(cmd)):
        def get_help_option(self, ctx):
            option = super().get_help_option(ctx)
            if isinstance(option, TyperOption):
                option.__class__ = Option
            return option

    cmd.__class__ = Tidy
    cmd.help = _prose(cmd.help)
    for param in cmd.params:
        param.help = _escape(param.help)
        if isinstance(param, TyperArgument):
            if param.metavar is None:
                param.metavar = param.name.upper()
            param.__class__ = Argument
        elif isinstance(param, TyperOption):
            param.__class__ = Option
    for sub in getattr(cmd, "commands", {}).values():
        tidy_help(sub)
    return cmd


def _escape(text: str | None) -> str | None:
    return None if text is None else text.replace("[", "\\[")


def _prose(text: str | None) -> str | None:
    """A docstring for rich help: dedented, prose paragraphs on one line, brackets escaped."""
    import inspect

    if text is None:
        return None
    paragraphs = inspect.cleandoc(text).split("\n\n")
    for i, paragraph in enumerate(paragraphs):
        lines = paragraph.split("\n")
        if not any(line[:1].isspace() or line.lstrip()[:2] in ("- ", "* ") for line in lines):
            paragraphs[i] = " ".join(line.strip() for line in lines)
    return _escape("\n\n".join(paragraphs))


class Interrupted(KeyboardInterrupt):
    """SIGTERM (or SIGINT) received: unwinds like Ctrl-C, so that every ``finally`` runs
    (temporary files removed, worker processes ended) before the exit."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_RECEIVED: list[int] = []  # the signals received (typer turns the interruption into exit 130)


def _interrupt(signum: int, frame) -> None:
    import signal

    _RECEIVED.append(int(signum))
    # a second signal while unwinding must not interrupt the clean-up
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise Interrupted(signum)


def _usage_line(error) -> str:
    """A click usage error as one line, ending with the command's ``--help``."""
    from .errors import one_line

    context = getattr(error, "ctx", None)
    command = context.command_path if context is not None else "imitrec"
    message = " ".join(error.format_message().split())
    where = command.partition(" ")[2] or "usage"
    param = getattr(error, "param", None)
    if param is not None and type(error).__name__ == "BadParameter":
        options = [name for name in getattr(param, "opts", ()) if name.startswith("--")]
        if options:  # the option's own value: ``imitrec: --alpha: must be ...``
            where, message = options[0], " ".join(str(error.message).split())
    return one_line(f"imitrec: {where}: {message} (see {command} --help)")


def _stdout_failed(error: OSError) -> int:
    """A write to standard output failed (a full disk, a closed pipe): one line, exit 2."""
    import os

    try:  # later writes (and the interpreter's last flush) go nowhere
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    if isinstance(error, BrokenPipeError):  # the reader left (``| head``): not an error
        return 141
    print(f"imitrec: <stdout>: cannot write ({error.strerror or error})", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit status.

    Bad input and usage errors print one line on stderr and return 2; SIGINT and SIGTERM
    unwind (temporary files removed, worker processes ended) and return 130 and 143.
    """
    import signal
    import threading

    from typer._click import exceptions as click

    _register()
    _RECEIVED.clear()
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            handlers[signum] = signal.signal(signum, _interrupt)
    try:
        try:
            code = harden(command()).main(args=argv, prog_name="imitrec", standalone_mode=False)
            sys.stdout.flush()
        except InputError as error:
            print(f"imitrec: {error}", file=sys.stderr)
            return 2
        except click.NoArgsIsHelpError as error:
            print(error.format_message())
            return 0
        except click.ClickException as error:  # usage errors: a bad option, a missing argument
            print(_usage_line(error), file=sys.stderr)
            return error.exit_code
        except KeyboardInterrupt:
            return 128 + (_RECEIVED[-1] if _RECEIVED else signal.SIGINT)
        except typer.Abort:
            return 1
        except SystemExit as done:
            code = done.code
            return code if isinstance(code, int) else (0 if code is None else 1)
        except OSError as error:
            if error.filename is None and _stdout_broken():
                return _stdout_failed(error)
            raise
        if _RECEIVED:
            return 128 + _RECEIVED[-1]
        return code if isinstance(code, int) else 0
    except OSError as error:  # the last flush of standard output
        if error.filename is None:
            return _stdout_failed(error)
        raise
    finally:
        if _RECEIVED:  # interrupted: end the workers joblib keeps for reuse, now
            from .workers import stop_workers

            stop_workers()
        for signum, handler in handlers.items():
            signal.signal(signum, handler)


def _stdout_broken() -> bool:
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        return True
    return False


if __name__ == "__main__":  # python -m imitrec.cli: run the registered app, not a copy
    from imitrec.cli import main as installed_main

    sys.exit(installed_main())
