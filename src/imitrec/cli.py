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
        show,  # noqa: F401
        simulate,  # noqa: F401
        sweep,  # noqa: F401
    )


@app.callback()
def _root() -> None:
    """Infer what to imitate in manipulation actions (Abdo et al., ICRA 2014).

    Run `imitrec COMMAND --help` for a command's options.
    """


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    _register()
    try:
        app(args=argv, prog_name="imitrec", standalone_mode=True)
    except InputError as error:
        print(f"imitrec: {error}", file=sys.stderr)
        return 2
    except SystemExit as done:  # click's own exits: --help, usage errors (2), typer.Exit
        code = done.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":  # python -m imitrec.cli: run the registered app, not a copy
    from imitrec.cli import main as installed_main

    sys.exit(installed_main())
