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


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit status."""
    try:
        command().main(args=argv, prog_name="imitrec", standalone_mode=True)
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
