"""A readable explanation of a decision (``imitrec reproduce --explain``), with rich."""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.table import Table

from .poses import yaw_of


def _pose_text(pose: np.ndarray) -> str:
    x, y, z = pose[:3]
    return f"({x:+.3f}, {y:+.3f}, {z:+.3f}) m, yaw {np.degrees(yaw_of(pose[3:])):+.1f}°"


def role_sentences(estimator, decision) -> list[str]:
    """One sentence per role of the decision: which object it took, and why (name or rule)."""
    rules = dict(getattr(estimator, "rules_", {}) or {})
    rules |= {r.name: r for r in (getattr(estimator, "aliases_", {}) or {}).values()}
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

    Works for every method whose estimator has ``all_candidates_`` and
    ``rating_matrix_`` (the recommender methods); others print the decision only.
    """
    console = console or Console(width=max(Console().width, 120))
    if hasattr(estimator, "rating_matrix_"):
        table = Table(title="Rating matrix E (Eq. 9): candidates × experts", title_justify="left")
        table.add_column("candidate")
        for name in estimator.expert_names_:
            table.add_column(name, justify="center")
        table.add_column("in Θ", justify="center")
        for candidate, row in zip(estimator.all_candidates_, estimator.rating_matrix_, strict=True):
            marks = ["1" if r else "·" for r in row]
            table.add_row(candidate.label(), *marks, "yes" if row.any() else "no")
        console.print(table)
    ranked = Table(
        title=f"Candidates for {scene.source}{' ' + scene.where if scene.where else ''}, "
        "best first "
        "(β = -2 ln p - α L ln|D|, Eq. 10)",
        title_justify="left",
    )
    for column, justify in (
        ("#", "right"),
        ("candidate", "left"),
        ("β", "right"),
        ("ln p", "right"),
        ("L", "right"),
        ("features: entropy H (* = empty column, fallback)", "left"),
    ):
        ranked.add_column(column, justify=justify)
    for rank, c in enumerate(decision.candidates, start=1):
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
    binding = ", ".join(f"{k}={v}" for k, v in decision.binding.items())
    console.print(
        f"[bold]Decision[/bold] ({decision.method}): "
        f"[green]{decision.template}[/green] ({binding}), "
        f"score {decision.score:.2f}, reproducing [bold]{decision.demonstration}[/bold]"
    )
    sources = decision.goal_sources or [decision.demonstration]
    if len(sources) > 1:
        how = (
            "the mean of"
            if decision.goal_penalty is None or decision.goal_penalty == float("inf")
            else f"regressed on the start (ridge penalty {decision.goal_penalty:g} N) over"
        )
        console.print(
            f"  goal: {how} the goals of {len(sources)} agreeing demonstrations "
            f"({', '.join(sources)})"
        )
    for sentence in role_sentences(estimator, decision):
        console.print(f"  {sentence}")
    for name, pose in decision.goal.items():
        console.print(f"  goal of {name}: {_pose_text(pose)}")
    console.print(f"  trajectory: {len(decision.times)} samples over {decision.times[-1]:.2f} s")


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

    console = console or Console(width=max(Console().width, 120))
    count = len(task.steps_)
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
