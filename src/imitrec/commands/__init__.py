"""Command modules of the ``imitrec`` command line; each registers on ``imitrec.cli.app``."""

from __future__ import annotations

from pathlib import Path

import typer

from ..method.parameters import BY_NAME


def _shared(name: str, metavar: str | None = None):
    """The option that sets the hyper-parameter ``name``: its help and default from the
    declaration (:data:`~imitrec.method.parameters.PARAMETERS`), its range checked at
    parse time (:func:`~imitrec.options.harden`) and again by ``fit``."""
    parameter = BY_NAME[name]
    return typer.Option(
        None,
        "--" + name.replace("_", "-"),
        metavar=metavar,
        help=f"{parameter.help} [default: {parameter.paper:g}].",
    )


# Options shared by every command that decides (SPEC section 4).
METHOD = typer.Option(
    "robust",
    "--method",
    metavar="NAME",
    help="robust (the default: the paper's method improved) | paper (faithful) | "
    "all-features | nearest | tpgmm.",
)
ALPHA = _shared("alpha")
BIN_LENGTH = _shared("bin_length", "METRES")
BIN_ANGLE = _shared("bin_angle", "DEGREES")
EXPERTS = typer.Option(
    None,
    "--experts",
    metavar="FILE",
    help="YAML/JSON file of templates and experts added to the defaults.",
)


def build_method(
    method: str, alpha, bin_length, bin_angle, experts: Path | None, quiet: bool = False
):
    """The estimator the shared options describe; bad values raise InputError.

    Warns (unless ``quiet``) of every option given that the method does not use.
    """
    from ..errors import InputError
    from ..method.library import Library
    from ..methods import make_method, method_names, params_for

    if method not in method_names():
        raise InputError(
            "--method", "", f"unknown method {method!r} (known: {', '.join(method_names())})"
        )
    library = Library.default().extended(experts) if experts is not None else None
    given = {"alpha": alpha, "bin_length": bin_length, "bin_angle": bin_angle, "library": library}
    estimator = make_method(method, **params_for(method, given))
    for line in [] if quiet else unused_options(method, estimator, given):
        warn(line)
    return estimator


STEP = typer.Option(
    1,
    "--step",
    metavar="K",
    help="Whole tasks: plan from step K (1-based) in a scene observed after step K-1 "
    "(closing the loop); the steps before are left out.",
)


def fit_estimator(
    demonstrations, method: str, alpha, bin_length, bin_angle, experts, quiet: bool = False
):
    """The fitted estimator for ``demonstrations``: the method itself, or for
    demonstrations with openings a :class:`~imitrec.task.Task` of it (one per step).

    Demonstrations too large to decide on in bounded memory are refused first
    (:func:`~imitrec.limits.check_decision_size`)."""
    from ..consistency import check_demonstrations
    from ..limits import check_decision_size

    check_decision_size(demonstrations)
    check_demonstrations(demonstrations)
    estimator = build_method(method, alpha, bin_length, bin_angle, experts, quiet)
    if demonstrations.has_openings:
        from ..task import Task

        return Task(estimator).fit(demonstrations)
    return estimator.fit(demonstrations)


def warn_after(demonstrations, estimator) -> None:
    """The warnings about the demonstrations that are said once the decisions are
    written (so that an error is never preceded by one): a single-motion file that
    looks like a whole task without openings
    (:func:`~imitrec.consistency.moved_without_being_held`); a whole task whose later
    steps only one demonstration shows (:func:`~imitrec.task.steps.alone_warning`)."""
    from ..consistency import moved_without_being_held

    warning = moved_without_being_held(demonstrations)
    if is_task(estimator):
        from ..task.steps import alone_warning

        warning = alone_warning(estimator.step_demonstrations_) or warning
    if warning:
        warn(warning)


def is_task(estimator) -> bool:
    """Whether ``estimator`` is a :class:`~imitrec.task.Task`, without importing
    :mod:`imitrec.task` (and scipy.ndimage) for a single action: a Task exists only
    once its module has been imported."""
    import sys

    task = sys.modules.get("imitrec.task")
    return task is not None and isinstance(estimator, task.Task)


def check_step(estimator, step: int) -> None:
    """``--step`` must name a step of the task (1 for a single action)."""
    from ..errors import InputError

    count = len(estimator.steps_) if is_task(estimator) else 1
    if step < 1:
        raise InputError("--step", "", f"must be at least 1, got {step}")
    if step > count:
        if count == 1 and not is_task(estimator):
            what = "the demonstrations have no openings, so a single step"
        else:
            what = f"the task has {count} step{'s' if count > 1 else ''}"
        raise InputError("--step", "", f"{what}; got {step}")


def decide(estimator, scene, step: int = 1, demonstrations=None):
    """The decision for ``scene``, or for a :class:`~imitrec.task.Task` the plan from ``step``.

    Given the ``demonstrations`` (as loaded), the scene is first checked against them
    (:func:`~imitrec.consistency.check_scene`: unit, quaternion order), and a decision
    made without the object every demonstration's own choice uses is warned about
    (:func:`~imitrec.consistency.fallback_warning`; for a whole task per step, each
    step against its own demonstrations, from the scene it starts from).
    """
    if demonstrations is None:
        if is_task(estimator):
            return estimator.reproduce(scene, step=step)
        return estimator.reproduce(scene)
    from ..consistency import check_scene, fallback_warning

    check_scene(demonstrations, scene)
    if is_task(estimator):
        plan = estimator.reproduce(scene, step=step)
        count = len(estimator.steps_)
        warnings = [
            fallback_warning(
                estimator.steps_[s.number - 1],
                s.scene,
                s.decision,
                s.number if count > 1 else None,
            )
            for s in plan.steps
        ]
    else:
        plan = estimator.reproduce(scene)
        warnings = [fallback_warning(estimator, scene, plan)]
    for warning in filter(None, warnings):
        warn(warning)
    return plan


#: The shared options, by the hyper-parameter each one sets.
FLAGS = {"alpha": "--alpha", "bin_length": "--bin-length", "bin_angle": "--bin-angle"}
FLAGS["library"] = "--experts"


def unused_options(method: str, estimator, given: dict) -> list[str]:
    """Why each shared option the user gave does nothing for ``estimator`` (one line each).

    An option acts when the method has the hyper-parameter it sets (``get_params``),
    except ``--bin-length`` when the method scales its length bins to the data
    (``bin_scale``, as ``robust`` does).  Options given as None were not given.
    """
    params = estimator.get_params()
    lines, absent = [], []
    for name, value in given.items():
        if value is None:
            continue
        flag = FLAGS.get(name, "--" + name.replace("_", "-"))
        if name not in params:
            absent.append(flag)
        elif name == "bin_length" and params.get("bin_scale"):
            lines.append(
                f"{flag}: not used by --method {method}, which scales its length bins to the "
                f"data ({params['bin_scale']:g} of the length features' median spread; the "
                "fixed width only where nothing varies); --method paper uses fixed widths"
            )
    if absent:
        has = "no such parameter" if len(absent) == 1 else "no such parameters"
        lines.insert(
            0,
            f"{', '.join(absent)}: not used by --method {method}, which has {has} "
            f"(its parameters: {', '.join(params) or 'none'})",
        )
    return lines


def warn(message: str) -> None:
    """One warning line on stderr: ``imitrec: warning: MESSAGE``."""
    import sys

    print(f"imitrec: warning: {message}", file=sys.stderr)
