"""A readable explanation of a decision (``imitrec reproduce --explain``), with rich."""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.table import Table

from .method.features import ANGLE, LENGTH
from .poses import wrap_angle, yaw_of


def _pose_text(pose: np.ndarray) -> str:
    # positions in the file's own unit: metres for recordings and the simulator, the
    # drawing's units for pbdlib's drawings (the file does not say which)
    x, y, z = pose[:3]
    return f"position ({x:+.3f}, {y:+.3f}, {z:+.3f}), yaw {np.degrees(yaw_of(pose[3:])):+.1f}°"


#: Printed once under the explanation: what the lengths are measured in.
UNITS = "Lengths are in the file's unit (metres for recordings and the simulator)."

#: Under the ranked candidates when an entropy is marked ``*``.
FALLBACK = (
    "* fallback: no demonstration started in this scene's bin of that feature (the "
    "column of Eq. 6 is empty), so its entropy is that of the ends of all demonstrations "
    "(section III-A). Usual with few demonstrations: a start seen exactly before is rare. "
    "0.00* means every demonstration ended in one bin, whatever its start."
)


def _length(value: float) -> str:
    if abs(value) < 1e-9:  # rounding, not a spread
        return "0"
    return f"{value:.2g}" if value < 0.01 else f"{value:.3g}"


def _names(items: list[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _end_ranges(values: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Per feature, the range (max - min) of its end values ``(D, F)`` over the
    demonstrations that saw it; angles on the circle, around their circular mean."""
    out = np.full(values.shape[1], np.nan)
    for f in range(values.shape[1]):
        seen = values[~np.isnan(values[:, f]), f]
        if not len(seen):
            continue
        if kinds[f] == ANGLE:
            centre = np.arctan2(np.sin(seen).mean(), np.cos(seen).mean())
            seen = wrap_angle(seen - centre)
        out[f] = float(seen.max() - seen.min())
    return out


def decision_sentences(estimator, decision) -> list[str]:
    """Which relation was chosen and why, in one or two plain sentences.

    Built from the decision's own numbers: the chosen features' ends across the
    demonstrations, the scores of Eq. (10) against the runner-up's, and the
    demonstrations the goal was mapped from.  Every method that decides says what
    it can: the recommender methods (``paper``, ``robust``), and the baselines,
    which have no templates, what they did instead.
    """
    if hasattr(estimator, "fitted_") and len(decision.candidates):
        return _recommender_sentences(estimator, decision)
    if hasattr(estimator, "covariances_"):
        return _tpgmm_sentences(estimator, decision)
    if hasattr(estimator, "goal_columns_"):
        return [
            f"{decision.method} has no templates: it takes the {len(estimator.features_)} "
            "features whose ends' standard deviation across the demonstrations is under one "
            "bin width as constraints and fits the goal to those on the gripper and the held "
            f"object, starting from the end of {decision.demonstration} (the nearest start under "
            "the constraints)."
        ]
    return [
        f"{decision.method} has no templates: it replays {decision.demonstration}, the "
        "demonstration whose start is nearest to this scene's in the robot frame; the goal "
        "is its end, unchanged."
    ]


def _recommender_sentences(estimator, decision) -> list[str]:
    chosen = decision.chosen
    fitted = estimator.fitted_.features
    column = {name: i for i, name in enumerate(fitted.names)}
    cols = [column[f.name] for f in chosen.features]
    features = [fitted.features[i] for i in cols]
    kinds = fitted.kinds[cols]
    ends = fitted.end_values[:, cols]
    ranges = _end_ranges(ends, kinds)
    widths = fitted.quantisation.widths(kinds)
    robot = estimator.demonstrations_.frame
    seen = int((~np.isnan(ends).any(axis=1)).sum())

    def shown(name):  # a rule entity by the object it took here
        for role, rule in decision.rules.items():
            if rule == name:
                return decision.binding[role]
        return name

    by_reference: dict[str, list[int]] = {}
    for k, f in enumerate(features):
        if f.reference is not None and kinds[k] in (LENGTH, ANGLE):
            by_reference.setdefault(f.reference, []).append(k)
    parts = []
    tight = True
    for reference, ks in by_reference.items():
        entities = _names(list(dict.fromkeys(shown(features[k].entity) for k in ks)))
        where = "the robot" if reference == robot else f"the {shown(reference)}"
        lengths = [k for k in ks if kinds[k] == LENGTH]
        angles = [k for k in ks if kinds[k] == ANGLE]
        spreads = []
        for group, text in ((lengths, _length), (angles, lambda a: f"{np.degrees(a):.2g}°")):
            if not group:
                continue
            names = ", ".join(dict.fromkeys(features[k].function for k in group))
            widest = max(group, key=lambda k: ranges[k] / widths[k])
            bins = ranges[widest] / widths[widest]
            within = "under one bin width" if bins <= 1 + 1e-9 else f"{bins:.1f} bin widths"
            spreads.append(f"{names} by at most {text(np.nanmax(ranges[group]))} ({within})")
        tight &= bool(np.all(ranges[ks] <= widths[ks] + 1e-12))
        parts.append((entities, where, _names(spreads)))
    total = estimator.fitted_.n_demonstrations
    if not by_reference:  # no pose feature (properties only): the score alone
        return [
            f"{chosen.label()} scored best (Eq. 10: entropies summing to "
            f"{-chosen.log_likelihood:.2f} over {chosen.dimensions} features)"
            + _versus_runner_up(estimator, decision)
            + ".",
            _sources_sentence(estimator, decision),
        ]
    count = f"the {seen} demonstrations" + (f" (of {total}) that show them" if seen < total else "")
    if seen <= 1:
        shows = _names([f"{entities} relative to {where}" for entities, where, _ in parts])
        frames = _names(
            ["the robot's frame" if r == robot else f"the {shown(r)}'s frame" for r in by_reference]
        )
        only = (
            f"Only {seen} of the {total} demonstrations shows"
            if total > 1
            else "One demonstration shows"
        )
        first = (
            f"{only} {shows} at its end, so these "
            "features' entropies are zero by that single demonstration, not by agreement; "
            f"with them this candidate scored best, so the goal is expressed in {frames}"
        )
        return [
            first + _versus_runner_up(estimator, decision) + ".",
            _sources_sentence(estimator, decision),
        ]
    relation = "; ".join(
        f"{entities} relative to {where} ({spread})" for entities, where, spread in parts
    )
    frames = _names(
        ["the robot's frame" if r == robot else f"the {shown(r)}'s frame" for r in by_reference]
    )
    if tight:
        first = (
            f"Across {count}, the ends of {relation} stay within one bin width of each "
            f"other: the same relation every time, so the goal is expressed in {frames}"
        )
    else:
        first = (
            f"Across {count}, the ends of {relation} vary by more than a bin width; given this "
            f"scene's start their entropies sum to {-chosen.log_likelihood:.2f}, which with "
            f"their {chosen.dimensions} features scored best (Eq. 10), so the goal is expressed "
            f"in {frames}"
        )
    first += _versus_runner_up(estimator, decision) + "."
    return [first, _sources_sentence(estimator, decision)]


def _versus_runner_up(estimator, decision) -> str:
    """Why the choice beat the next candidate: the larger part of their difference in beta."""
    if len(decision.candidates) < 2:
        return " (the only candidate this scene allows)"
    chosen, other = decision.candidates[0], decision.candidates[1]
    alpha, n = estimator.alpha, estimator.fitted_.n_demonstrations
    by_entropy = 2 * (chosen.log_likelihood - other.log_likelihood)  # -2 ln p, lower better
    by_features = alpha * np.log(n) * (chosen.dimensions - other.dimensions)
    gap = f"β {chosen.score:.2f} against {other.score:.2f} for {other.label()}"
    from .method.contact import tie_sentence

    by_contact = tie_sentence(estimator, decision)
    if by_contact:
        return by_contact
    if chosen.score == other.score:
        return f"; it ties with {other.label()} (β {chosen.score:.2f}) and comes first by order"
    if by_features >= by_entropy:
        return f"; {gap}, which explains {other.dimensions} features instead of {chosen.dimensions}"
    return (
        f"; {gap}, whose features are less predictable from this start (entropies summing "
        f"to {-other.log_likelihood:.2f} instead of {-chosen.log_likelihood:.2f})"
    )


def _sources_sentence(estimator, decision) -> str:
    sources = decision.goal_sources or [decision.demonstration]
    nearest = decision.demonstration
    if len(sources) == 1:
        text = (
            f"The goal is the end of {nearest}, mapped into this scene: its start is the "
            "nearest to this scene's in the chosen features (Eq. 12)"
        )
        if getattr(estimator, "neighbours", 1) != 1:
            text += (
                "; no other demonstration's mapped goal lands within two bins "
                f"({_length(2 * estimator.fitted_.features.bin_length)}) of it"
            )
        return text + "."
    penalty, width = decision.goal_penalty, estimator.fitted_.features.bin_length
    if penalty is None or penalty == float("inf"):
        how = "their mean"
    else:
        how = (
            "a ridge regression of the goal on the start features over them (its penalty, "
            f"{penalty:g} per demonstration, chosen by leave-one-out: the goal follows the "
            "start as the demonstrations do)"
        )
    return (
        f"The goal combines {len(sources)} demonstrations ({_names(sources)}): those whose "
        f"ends, mapped into this scene, land within two bins ({_length(2 * width)}) of that "
        f"of {nearest}, the nearest start in the chosen features; it is {how}."
    )


def _tpgmm_sentences(estimator, decision) -> list[str]:
    names = estimator.entity_names_
    frames = [
        (names[j], covariance)
        for j, covariance, usable in zip(
            estimator.frames_, estimator.covariances_, estimator.usable_, strict=True
        )
        if usable
    ]
    robot = estimator.demonstrations_.frame
    label = [("the robot" if n == robot else f"the {n}") for n, _ in frames]
    if not frames:
        return [
            f"tpgmm has no templates, and no task frame was seen at the end of two "
            f"demonstrations: the goal is the end of {decision.demonstration} (the nearest "
            "start in the robot frame), unchanged."
        ]
    spread = [float(np.sqrt(np.trace(c[:3, :3]) / 3)) for _, c in frames]
    best = int(np.argmin(spread))
    return [
        f"tpgmm has no templates: the goal of {estimator.moving_} is the product of one "
        f"Gaussian of its end in each task frame ({_names(label)}), each carried into this "
        f"scene; the tightest, {label[best]} (position spread {_length(spread[best])} per "
        "axis), weighs most.",
        f"The trajectory is that of {decision.demonstration} (the nearest start in the robot "
        "frame, among those ending with it seen), warped to the goal.",
    ]


def role_sentences(estimator, decision) -> list[str]:
    """One sentence per role of the decision: which object it took, and why (name or rule)."""
    fitted = getattr(estimator, "fitted_", None)
    rules = dict(fitted.prepared.roles.rules) if fitted is not None else {}
    rules |= {r.name: r for r in fitted.prepared.roles.aliases.values()} if fitted else {}
    demos = getattr(estimator, "demonstrations_", None)
    count = len(demos.demonstrations) if demos is not None else 0
    out = []
    for role, name in decision.binding.items():
        if role == "gripper":
            continue
        rule = decision.rules.get(role)
        if rule is not None:
            words = rules[rule].sentence() if rule in rules else rule
            out.append(
                f"Role {role} took {name} by rule ({rule}): {words}, the rule that picks "
                f"exactly one object in each of the {count} demonstrations."
            )
        elif role == "held":
            out.append(
                f"Role held took {name} by name: the object held throughout the demonstrations."
            )
        else:
            out.append(f"Role {role} took {name} by name: the object the demonstrations used.")
    return out


def explain_decision(estimator, decision, scene, console: Console | None = None) -> None:
    """Print the rating matrix, the ranked candidates and the decision.

    Works for every method whose estimator has a fitted model's candidates
    (``fitted_``: the recommender methods); others print the decision only.
    """
    console = console or Console(width=max(Console().width, 120))
    fitted = getattr(estimator, "fitted_", None)
    if fitted is not None:
        table = Table(title="Rating matrix E (Eq. 9): candidates × experts", title_justify="left")
        table.add_column("candidate")
        for name in fitted.candidates.expert_names:
            table.add_column(name, justify="center")
        table.add_column("in Θ", justify="center")
        space = fitted.candidates
        for candidate, row in zip(space.all, space.rating_matrix, strict=True):
            marks = ["1" if r else "·" for r in row]
            table.add_row(candidate.label(), *marks, "yes" if row.any() else "no")
        console.print(table)
    if len(decision.candidates):
        _print_candidates(decision, scene, console)
    binding = ", ".join(f"{k}={v}" for k, v in decision.binding.items())
    score = f", score β {decision.score:.2f}" if len(decision.candidates) else ""
    console.print(
        f"[bold]Decision[/bold] ({decision.method}): "
        f"[green]{decision.template}[/green] ({binding}){score}, "
        f"reproducing [bold]{decision.demonstration}[/bold]"
    )
    for sentence in decision_sentences(estimator, decision):
        console.print(f"  {sentence}", markup=False)
    for sentence in role_sentences(estimator, decision):
        console.print(f"  {sentence}", markup=False)
    for name, pose in decision.goal.items():
        console.print(f"  goal of {name}: {_pose_text(pose)}")
    console.print(f"  trajectory: {len(decision.times)} samples over {decision.times[-1]:.2f} s")
    console.print(f"  {UNITS}", style="dim")


def _print_candidates(decision, scene, console: Console) -> None:
    """The ranked candidates with beta, ln p, L and their features' entropies."""
    ranked = Table(
        title=f"Candidates for {scene.source}{' ' + scene.where if scene.where else ''}, "
        "best first "
        "(β = -2 ln p - α L ln|D|, Eq. 10)",
        title_justify="left",
    )
    longest = max(len(c.label()) for c in decision.candidates)
    ranked.add_column("#", justify="right")
    ranked.add_column("candidate", no_wrap=True, min_width=min(longest, 60), overflow="fold")
    for column in ("β", "ln p", "L"):
        ranked.add_column(column, justify="right")
    ranked.add_column("features: entropy H", ratio=1)
    marked = False
    for rank, c in enumerate(decision.candidates, start=1):
        marked |= any(f.fallback for f in c.features)
        features = ", ".join(
            f"{f.name} {f.entropy:.2f}{'*' if f.fallback else ''}" for f in c.features
        )
        style = "bold green" if rank == 1 else None
        ranked.add_row(
            str(rank),
            c.label(),
            f"{c.score:.2f}",
            f"{c.log_likelihood:.2f}",
            str(c.dimensions),
            features,
            style=style,
        )
    console.print(ranked)
    if marked:
        console.print(FALLBACK, style="dim", markup=False)


def explain_result(estimator, result, scene, console: Console | None = None) -> None:
    """:func:`explain_decision` for a decision, :func:`explain_plan` for a whole task's plan."""
    from .task import Plan

    if isinstance(result, Plan):
        explain_plan(estimator, result, console)
    else:
        explain_decision(estimator, result, scene, console)


def explain_plan(task, plan, console: Console | None = None) -> None:
    """Step by step: each step explained as a single decision, then the plan in one table.

    ``task`` is the fitted :class:`~imitrec.task.Task` that made ``plan``.
    """
    from dataclasses import replace

    from .task.roles import alignment_sentences
    from .task.steps import recording_sentences

    console = console or Console(width=max(Console().width, 120))
    count = len(task.steps_)
    shown = getattr(task, "shown_", [])
    for sentence in recording_sentences(task.demonstrations_, shown, count) if shown else []:
        console.print(sentence, markup=False)
    for sentence in alignment_sentences(getattr(task, "alignments_", [])):
        console.print(sentence, markup=False)
    for step in plan.steps:
        kind = f"carrying {step.held}" if step.held else "reaching"
        then = {"close": "then the gripper closes", "open": "then the gripper opens"}
        console.rule(
            f"[bold]Step {step.number} of {count}[/bold]: {kind}"
            + (f", {then[step.grip]}" if step.grip else ", the last step")
        )
        scene = step.scene
        if step is not plan.steps[0]:  # say which scene the step was planned in
            where = " ".join(p for p in (scene.where, "(predicted)") if p)
            scene = replace(scene, where=where)
        explain_decision(task.steps_[step.number - 1], step.decision, scene, console)
    table = Table(title=f"The plan ({plan.method})", title_justify="left")
    for column in ("step", "held", "decision", "reproducing", "goal of the gripper", "then"):
        table.add_column(column)
    for step in plan.steps:
        decision = step.decision
        gripper = decision.binding.get("gripper") or next(iter(decision.goal))
        label = decision.chosen.label() if len(decision.candidates) else decision.template
        table.add_row(
            str(step.number),
            step.held or "-",
            label,
            decision.demonstration,
            _pose_text(decision.goal[gripper]),
            step.grip or "-",
        )
    console.print(table)
