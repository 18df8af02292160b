"""Option values checked at the command line, before any work.

Every numeric option of every command is checked when the command line is parsed
(:func:`harden`, called by :func:`imitrec.cli.main`): a number must be finite, and an
option named in :data:`BOUNDS` must lie in its range there, whatever command it
belongs to (a new command's ``--alpha`` inherits the check).  A bad value is a usage
error: one line naming the option, exit status 2.  The ranges keep every later
computation finite (a bin width of ``1e-300`` would overflow the bin indices, an
``--alpha`` of ``1e308`` the score of Eq. 10) and reject what means nothing (a
negative ``--alpha``, a bin wider than a turn).
"""

from __future__ import annotations

from .method.parameters import BY_NAME, Bound

#: Ranges of options by name, for every command that has them (numbers in the file's unit);
#: those that set a hyper-parameter of the method come from its declaration
#: (:data:`~imitrec.method.parameters.PARAMETERS`), which ``fit`` checks again.
BOUNDS: dict[str, Bound] = {
    # the method's hyper-parameters: their ranges as the method declares them
    **{
        "--" + name.replace("_", "-"): BY_NAME[name].bound
        for name in ("alpha", "bin_length", "bin_angle")
    },
    "--tolerance": Bound(0.0, 1e9),
    "--rate": Bound(0.0, 1e6, low_open=True, unit="Hz"),
    "--scale": Bound(0.0, 1e6, low_open=True),
    "--max-gap": Bound(0.0, 1e6, unit="s"),
    "--standstill-speed": Bound(0.0, 1e6, low_open=True),
    "--standstill-duration": Bound(0.0, 1e6, unit="s"),
    "--min-motion": Bound(0.0, 1e6, unit="s"),
    "--trials": Bound(1, 10_000_000),
    "--physics-trials": Bound(0, 10_000_000),
    "--subsets": Bound(1, 100_000),
    "--jobs": Bound(1, 4096),
    "--seed": Bound(0, 2**63 - 1),
}


def _numeric(param) -> bool:
    """True if the option's value is a number (``float`` or ``int``, maybe optional)."""
    import typing

    descriptor = getattr(param, "type_descriptor", None)
    annotation = getattr(descriptor, "annotation", None)
    kinds = typing.get_args(annotation) or (annotation,)
    return any(kind in (float, int) for kind in kinds) and bool not in kinds


def _checked(bound: Bound, callback):
    """A parameter callback: ``callback``'s value, finite and within ``bound``."""
    from typer._click.exceptions import BadParameter

    def check(ctx, param, value):
        if callback is not None:
            value = callback(ctx, param, value)
        if value is None or isinstance(value, bool):
            return value
        problem = bound.problem(float(value))
        if problem:
            raise BadParameter(problem, ctx=ctx, param=param)
        return value

    check.imitrec_checked = True
    return check


def check_value(option: str, value: float) -> None:
    """:class:`~imitrec.errors.InputError` if ``value`` is out of ``option``'s range
    (for values given in other forms, e.g. the comma lists of ``imitrec sweep``)."""
    from .errors import InputError

    problem = BOUNDS.get(option, Bound()).problem(float(value))
    if problem:
        raise InputError(option, "", problem)


def harden(command):
    """Check every numeric option of ``command`` and its subcommands when the command line
    is parsed: finite, and within :data:`BOUNDS` where the option is named there."""
    for param in getattr(command, "params", ()):
        if getattr(param.callback, "imitrec_checked", False) or not _numeric(param):
            continue
        names = [name for name in param.opts if name.startswith("--")]
        bound = next((BOUNDS[name] for name in names if name in BOUNDS), Bound())
        param.callback = _checked(bound, param.callback)
    for sub in getattr(command, "commands", {}).values():
        harden(sub)
    return command
