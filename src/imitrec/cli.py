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
    from .commands import reproduce  # noqa: F401


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    _register()
    try:
        app(args=argv, prog_name="imitrec", standalone_mode=False)
    except InputError as error:
        print(f"imitrec: {error}", file=sys.stderr)
        return 2
    except typer.Exit as done:
        return done.exit_code
    except KeyboardInterrupt:
        return 130
    except Exception as error:  # click's usage errors and friends
        import click

        if isinstance(error, click.exceptions.ClickException):
            error.show()
            return 2
        if isinstance(error, click.exceptions.Abort):
            return 1
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
