"""The hyper-parameters of :class:`~imitrec.method.what_to_imitate.WhatToImitate`, declared once.

Each :class:`Parameter` names the value the paper uses (``--method paper``), the value of
the project's ``robust`` preset, the stage of the method that reads it
(:mod:`imitrec.method.stages`), its admissible range and one line of help.  From this
table come the estimator's signature and defaults (``get_params``, ``repr``), the check
``fit`` makes of every value, the ablation's variants (:mod:`imitrec.evaluation.ablation`)
and the command line's ranges and help (:mod:`imitrec.options`, :mod:`imitrec.commands`).

This module imports nothing heavy: the command line reads it to build its help.
"""

from __future__ import annotations

import inspect
import math
import numbers
from dataclasses import dataclass
from typing import Any

from ..errors import InputError

#: Eq. (10)'s weight of the reward for more features.
DEFAULT_ALPHA = 0.5
#: Eq. (6)'s bin widths: length features (metres) and angle features (degrees).
DEFAULT_BIN_LENGTH = 0.02
DEFAULT_BIN_ANGLE = 10.0


@dataclass(frozen=True)
class Bound:
    """The admissible range ``[low, high]`` of a number (``low_open``: ``low`` excluded)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    unit: str = ""

    def problem(self, value: float) -> str:
        """Why ``value`` is out of range, or ``""``."""
        if not math.isfinite(value):
            return f"must be a finite number, got {value}"
        too_low = self.low is not None and (
            value < self.low or (self.low_open and value == self.low)
        )
        too_high = self.high is not None and value > self.high
        if not (too_low or too_high):
            return ""
        parts = []
        if self.low is not None:
            parts.append(("more than " if self.low_open else "at least ") + f"{self.low:g}")
        if self.high is not None:
            parts.append(f"at most {self.high:g}")
        unit = f" {self.unit}" if self.unit else ""
        return f"must be {' and '.join(parts)}{unit}, got {value:g}"


#: The ranges of the bin widths: length (in the file's unit) and angle (degrees).
LENGTHS = Bound(1e-6, 1e6, unit="(length unit)")
ANGLES = Bound(1e-3, 360.0, unit="degrees")


@dataclass(frozen=True)
class Parameter:
    """One hyper-parameter: its values in the two presets, where it acts, what it admits.

    Attributes
    ----------
    name : str
    paper, robust : object
        Its value in the paper's method and in the ``robust`` preset.
    stage : str
        The stage that reads it (:mod:`imitrec.method.stages`).
    kind : str
        ``"number"`` (a real number within ``bound``), ``"count"`` (a whole number within
        ``bound``), ``"flag"`` (True or False) or ``"object"`` (anything: an object its
        stage checks itself, such as a template library); ``" or None"`` appended where
        None is admitted too (its meaning is in :attr:`help`).
    bound : Bound or None
        The range of a number or count.
    help : str
        One line, as the command line's help says it.
    """

    name: str
    paper: Any
    robust: Any
    stage: str
    kind: str
    bound: Bound | None
    help: str

    def problem(self, value: Any) -> str:
        """Why ``value`` is not admissible, or ``""``."""
        kind, _, none = self.kind.partition(" or ")
        if kind == "object" or (value is None and none):
            return ""
        if kind == "flag":
            try:
                ok = not isinstance(value, str) and value in (0, 1)  # bools, numpy's too
            except (TypeError, ValueError):
                ok = False
            return "" if ok else f"must be True or False, got {value!r}"
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            what = "a whole number" if kind == "count" else "a number"
            return f"must be {what}{' or None' if none else ''}, got {value!r}"
        if kind == "count" and value != int(value):
            return f"must be a whole number, got {value!r}"
        return (self.bound or Bound()).problem(float(value))


#: One line of help per hyper-parameter (the command line's, where it has the option).
HELP = {
    "alpha": "Weight of the reward for more features in Eq. (10)",
    "bin_length": "Bin width of length features",
    "bin_angle": "Bin width of angle features",
    "library": "Templates and experts (None: the shipped defaults)",
    "held_detection": "Tolerances of the held-object test (None: the defaults)",
    "smoothing": "Pseudo-count of the end distribution mixed into every column of Eq. (6)",
    "bin_scale": "Length bins as this fraction of the lengths' median spread (None, 0: fixed)",
    "context_weight": "Weight of the other objects' arrangement in the distance of Eq. (12)",
    "neighbours": "Agreeing demonstrations whose goals are combined (None: every one)",
    "denoise": "Average static objects' poses, re-attach held objects with their mean grasp",
    "drop_unobserved_yaw": "Drop the yaw features of entities whose orientation never changes",
    "grasp_prior": "Fuse the scene's grasp with the demonstrations' grasps",
    "regression": "Regress the goal position on the start features of the agreeing ones",
    "trajectory_smoothing": "Gaussian filter of the reproduced trajectory (seconds)",
    "round_objects": "Find the objects whose heading means nothing",
    "tilt": "See roll and pitch as well as yaw",
    "fair_support": "Count a demonstration that did not see a feature as an end of its own",
    "property_roles": "Bind roles by rules over the declared properties too",
    "grasped_frame": "Reproduce a step ending with a grasp in the grasped object's frame alone",
    "released_frame": "Reproduce a withdrawal in the released object's frame, unless its "
    "ends agree far better in another",
    "tilt_reward": "Count the roll and pitch tilt adds in L of Eq. (10) too",
    "uninformative_reward": "Count features within a bin in every frame in L of Eq. (10) too",
    "nudges": "With denoise, leave an object pushed without being held as recorded",
    "contact_ties": "Rank candidates that explain equally by their frames' nearness to the mover",
}

#: Every hyper-parameter, in the order of the estimator's signature: name, the paper's
#: value, ``robust``'s, the stage that reads it, its kind and range (:class:`Parameter`).
PARAMETERS: tuple[Parameter, ...] = tuple(
    Parameter(*row, help=HELP[row[0]])
    for row in (
        ("alpha", DEFAULT_ALPHA, DEFAULT_ALPHA, "selection", "number", Bound(0.0, 1000.0)),
        ("bin_length", DEFAULT_BIN_LENGTH, DEFAULT_BIN_LENGTH, "features", "number", LENGTHS),
        ("bin_angle", DEFAULT_BIN_ANGLE, DEFAULT_BIN_ANGLE, "features", "number", ANGLES),
        ("library", None, None, "candidates", "object", None),
        ("held_detection", None, None, "preprocessing", "object", None),
        ("smoothing", 0.0, 1.0, "entropy", "number", Bound(0.0, 1e6)),
        ("bin_scale", None, 0.1, "features", "number or None", Bound(0.0, 1e6)),
        ("context_weight", 0.0, 1.0, "nearest", "number", Bound(0.0, 1e6)),
        ("neighbours", 1, None, "goal", "count or None", Bound(1, 1e9)),
        ("denoise", False, True, "preprocessing", "flag", None),
        ("drop_unobserved_yaw", False, False, "candidates", "flag", None),
        ("grasp_prior", False, True, "preprocessing", "flag", None),
        ("regression", False, True, "goal", "flag", None),
        ("trajectory_smoothing", 0.0, 0.15, "trajectory", "number", Bound(0.0, 1e3, unit="s")),
        ("round_objects", False, True, "preprocessing", "flag", None),
        ("tilt", False, True, "candidates", "flag", None),
        ("fair_support", False, True, "entropy", "flag", None),
        ("property_roles", False, True, "preprocessing", "flag", None),
        ("grasped_frame", False, True, "candidates", "flag", None),
        ("released_frame", False, True, "candidates", "flag", None),
        ("tilt_reward", True, True, "selection", "flag", None),
        ("uninformative_reward", True, True, "features", "flag", None),
        ("nudges", False, True, "preprocessing", "flag", None),
        ("contact_ties", False, True, "selection", "flag", None),
    )
)

#: Name -> its declaration.
BY_NAME: dict[str, Parameter] = {p.name: p for p in PARAMETERS}

#: The two presets: name -> every hyper-parameter's value.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {p.name: p.paper for p in PARAMETERS},
    "robust": {p.name: p.robust for p in PARAMETERS},
}


def check(values: dict[str, Any]) -> None:
    """Refuse a value of ``values`` (name -> value) outside its declared range.

    Raises
    ------
    InputError
        Naming the parameter and the problem as the command line words it
        (``alpha: must be at least 0 and at most 1000, got -1``).
    """
    for name, value in values.items():
        problem = BY_NAME[name].problem(value) if name in BY_NAME else ""
        if problem:
            raise InputError(name, "", problem)


def preset_signature(preset: str) -> inspect.Signature:
    """The signature of a preset's estimator: every hyper-parameter a keyword, in the
    order of :data:`PARAMETERS`, the preset's value its default."""
    values = PRESETS[preset]
    keyword = inspect.Parameter.KEYWORD_ONLY
    return inspect.Signature(
        [inspect.Parameter(p.name, keyword, default=values[p.name]) for p in PARAMETERS]
    )
