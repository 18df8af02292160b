"""Command modules of the ``imitrec`` command line; each registers on ``imitrec.cli.app``."""

from __future__ import annotations

from pathlib import Path

import typer

# Options shared by every command that decides (SPEC section 4).
METHOD = typer.Option(
    "robust",
    "--method",
    help="robust (the default: the paper's method improved) | paper (faithful) | "
    "all-features | nearest | tpgmm.",
)
ALPHA = typer.Option(
    None, "--alpha", help="Weight of the reward for more features in Eq. (10) [default: 0.5]."
)
BIN_LENGTH = typer.Option(
    None, "--bin-length", metavar="METRES", help="Bin width of length features [default: 0.02]."
)
BIN_ANGLE = typer.Option(
    None, "--bin-angle", metavar="DEGREES", help="Bin width of angle features [default: 10]."
)
EXPERTS = typer.Option(
    None,
    "--experts",
    metavar="FILE",
    help="YAML/JSON file of templates and experts added to the defaults.",
)


def build_method(method: str, alpha, bin_length, bin_angle, experts: Path | None):
    """The estimator the shared options describe; bad values raise InputError."""
    from ..errors import InputError
    from ..method.library import Library
    from ..methods import make_method, method_names

    if method not in method_names():
        raise InputError(
            "--method", "", f"unknown method {method!r} (known: {', '.join(method_names())})"
        )
    for flag, value in (("--bin-length", bin_length), ("--bin-angle", bin_angle)):
        if value is not None and not value > 0:
            raise InputError(flag, "", f"must be a positive number, got {value}")
    if bin_angle is not None and bin_angle > 360:
        raise InputError("--bin-angle", "", f"must be at most 360 degrees, got {bin_angle}")
    if alpha is not None and not (alpha == alpha and abs(alpha) != float("inf")):
        raise InputError("--alpha", "", f"must be a finite number, got {alpha}")
    library = Library.default().extended(experts) if experts is not None else None
    return make_method(
        method, alpha=alpha, bin_length=bin_length, bin_angle=bin_angle, library=library
    )
