"""The whole-task section of ``imitrec paper``: per-step and whole-task success, a figure per task.

For every whole-task scenario (:data:`imitrec.sim.TASK_SCENARIOS`) and every method
of :data:`~imitrec.evaluation.tasks.TASK_METHODS` asked for, applied step by step
by :class:`imitrec.task.Task`, :func:`task_section` runs
:func:`~imitrec.evaluation.tasks.evaluate_tasks` at 5 and 10 demonstrations and
writes one table per task (closed loop per step, whole task closed and open loop,
physics) and one figure (:func:`plot_task_steps`): the first test case planned by
``robust`` (or the first method) from five demonstrations, seen from above; with
physics, the same case executed in MuJoCo and rendered step by step
(:func:`physics_pictures`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import save_figure
from .tasks import TASK_METHODS, TaskEvaluation, TaskSpec, evaluate_tasks, make_task

STEP_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _percent(value: float | None) -> str:
    return "" if value is None or value != value else f"{100 * value:.1f}"


def task_table(scenario, evaluations: list[TaskEvaluation]) -> list[str]:
    """Markdown rows: method x demo count, per step (successes/attempts), whole task."""
    physical = any(r.physical_trials for e in evaluations for r in e.results)
    header = ["method", "demos"]
    header += [f"{k + 1}. {step.label}" for k, step in enumerate(scenario.steps)]
    header += ["whole task", "open loop"]
    if physical:
        header += ["physics (whole)", "physics trials"]
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    for evaluation in evaluations:
        for r in evaluation.results:
            row = [evaluation.method, str(r.demos)]
            row += [f"{s}/{a}" for s, a in r.step_counts()]
            row += [_percent(r.success_rate), _percent(r.open_loop_rate)]
            if physical:
                row += [_percent(r.physical_rate), str(r.physical_trials or "")]
            lines.append("| " + " | ".join(row) + " |")
    return lines


def plot_task_steps(scenario, case, task, path: Path, seed: int = 0) -> str:
    """Top view of one closed-loop trial: objects at the start (filled) and at the end
    (outlined), each step's gripper path in its colour, its goal numbered.  Returns a
    caption."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..sim.scenario import GRIPPER
    from ..sim.tabletop import TABLE_X, TABLE_Y

    state, scene = case.truth, case.scene
    figure, axis = plt.subplots(figsize=(6.0, 5.2))
    axis.add_patch(
        plt.Rectangle(
            (TABLE_Y[0], TABLE_X[0]),
            TABLE_Y[1] - TABLE_Y[0],
            TABLE_X[1] - TABLE_X[0],
            color="0.93",
            zorder=0,
        )
    )

    def outline(poses, filled):
        for name in scenario.objects():
            if name not in poses:
                continue
            shape = scenario.shape(name)
            xy = shape.outline(poses[name])
            colour = str(scenario.entities[name].properties.get("color", "0.5"))
            colour = colour if colour in ("red", "green", "blue") else "0.45"
            closed = np.vstack([xy, xy[:1]])
            if filled:
                axis.fill(closed[:, 1], closed[:, 0], color=colour, alpha=0.35, lw=0)
                axis.annotate(name, (poses[name][1], poses[name][0]), fontsize=6, ha="center")
            else:
                axis.plot(closed[:, 1], closed[:, 0], color=colour, lw=1.2, ls="--")

    outline(state.poses, True)
    words = []
    for k, step in enumerate(scenario.steps, start=1):
        try:
            planned = task.reproduce(scene, step=k).steps[0]
        except Exception as error:  # an undecidable step ends the picture
            words.append(f"{k}: no plan ({error})")
            break
        track = np.asarray(planned.decision.trajectory.get(GRIPPER), dtype=float)
        colour = STEP_COLOURS[(k - 1) % len(STEP_COLOURS)]
        axis.plot(track[:, 1], track[:, 0], color=colour, lw=1.5, label=f"{k}. {step.label}")
        goal = planned.decision.goal[GRIPPER]
        axis.plot(goal[1], goal[0], "o", color=colour, ms=9, mfc="white")
        axis.annotate(str(k), (goal[1], goal[0]), fontsize=7, ha="center", va="center")
        after = scenario.apply(state, goal, planned.grip)
        ok = scenario.step_success(k - 1, state, after)
        words.append(f"{k} {'ok' if ok else 'FAILED'}")
        state = after
        if not ok:
            break
        scene = scenario.perceive(state, np.random.default_rng([seed, 3, 0, k + 1]))
    outline(state.poses, False)
    axis.set_xlim(TABLE_Y[1] + 0.12, TABLE_Y[0] - 0.12)  # y to the left, as seen from behind
    axis.set_ylim(TABLE_X[0] - 0.2, TABLE_X[1] + 0.05)
    axis.set_aspect("equal")
    axis.set_xlabel("y (m, torso frame; left is +y)")
    axis.set_ylabel("x (m, forward)")
    axis.set_title(f"{scenario.name}: {task.method_name}, steps {', '.join(words)}", fontsize=9)
    axis.legend(fontsize=7, loc="lower left")
    axis.grid(alpha=0.3)
    save_figure(figure, path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return ", ".join(words)


def task_section(
    names: list[str],
    methods: list[str],
    trials: int,
    seed: int,
    n_jobs: int,
    output: Path,
    physics_trials: int = 0,
    physics_methods: tuple[str, ...] = ("paper", "robust"),
    demo_counts: tuple[int, ...] = (5, 10),
    figures: dict | None = None,
    expected: float | None = None,
) -> tuple[list[str], list[dict]]:
    """The Markdown of the whole-task section, its figures in ``output``, and its numbers.

    ``figures`` maps a task's name to a function giving the lines of its figure
    (:func:`task_figure`'s, drawn beforehand); without, each is drawn here.  ``expected``:
    the seconds the section should take (for the progress lines).
    """
    from ..progress import progress_bar
    from ..sim import get_scenario
    from .intervals import precision

    chosen = [m for m in TASK_METHODS if m in methods] or list(TASK_METHODS)
    scenarios = [get_scenario(name) for name in names]
    specs = [
        TaskSpec(
            s.name,
            m,
            demo_counts=list(demo_counts),
            physics_trials=physics_trials if m in physics_methods else 0,
        )
        for s in scenarios
        for m in chosen
    ]
    total = trials * len(demo_counts) * len(specs)
    description = "imitrec paper: whole tasks, trials"
    with progress_bar(total, description, lines=True, expected=expected) as advance:
        evaluations = evaluate_tasks(specs, trials, seed, n_jobs=n_jobs, progress=advance)
    lines = [
        "## Whole tasks: grasp, carry, release, step by step",
        "",
        f"Recordings with the gripper's opening; every method is applied step by step by the "
        f"task layer (`imitrec.task.Task`). {trials} test start states per demo count "
        f"({precision(trials)}), seed "
        f"{seed}, closed loop: after each step the robot observes the new state (with the "
        "same marker noise) and plans from the next step. Each step gives successes out of "
        "the trials that reached it (a trial stops at its first failed step); 'whole task' "
        "is the closed-loop success rate in percent (the reported number), 'open loop' the "
        "plan made once from the start."
        + (
            f" Physics: the first {min(physics_trials, trials)} trials "
            f"({precision(min(physics_trials, trials))}) of "
            f"{', '.join(m for m in chosen if m in physics_methods)} run closed loop in MuJoCo "
            "(fingers that close, a grasp only within the tolerance, judged settled)."
            if physics_trials
            else ""
        ),
        "",
    ]
    for scenario in scenarios:
        group = [e for e in evaluations if e.scenario == scenario.name]
        steps = ", ".join(f"{k + 1}. {s.label}" for k, s in enumerate(scenario.steps))
        lines += [f"### {scenario.name}", "", f"{scenario.description} ({steps}).", ""]
        lines += task_table(scenario, group)
        lines.append("")
        if figures is not None:
            lines += figures[scenario.name]()
        else:
            lines += task_figure(scenario.name, methods, seed, output, physics_trials > 0)
    return lines, [e.to_dict() for e in evaluations]


def task_figure(
    name: str, methods: list[str], seed: int, output: Path, physics: bool, demos: int = 5
) -> list[str]:
    """The figure of whole task ``name`` (:func:`plot_task_steps`: its first test case
    planned by ``robust``, or the first of ``methods`` the section shows, from ``demos``
    demonstrations) and with ``physics`` its MuJoCo pictures: the Markdown lines."""
    from ..sim import get_scenario
    from .trials import _draw_cases, _draw_pool, subset, subset_indices

    chosen = [m for m in TASK_METHODS if m in methods] or list(TASK_METHODS)
    shown = "robust" if "robust" in chosen else chosen[0]
    scenario = get_scenario(name)
    pool, case = _draw_pool(scenario, seed), _draw_cases(scenario, seed, 0, 1)[0]
    indices = subset_indices(seed, scenario.pool_size, demos, 0)
    task = make_task(shown, {}).fit(subset(pool, indices))
    png = f"task_{scenario.name}.png"
    words = plot_task_steps(scenario, case, task, output / png, seed)
    lines = [
        f"![{scenario.name}: the steps]({png})",
        "",
        f"The first test case planned closed loop by `{shown}` from {demos} demonstrations "
        f"(steps {words}); objects filled at the start, dashed at the end.",
        "",
    ]
    if physics:
        lines += physics_pictures(scenario, case, task, output, seed, shown, demos)
    return lines


def physics_pictures(scenario, case, task, output: Path, seed: int, method: str, n: int):
    """Markdown lines of the MuJoCo pictures of the first physics trial of ``scenario``
    (:func:`imitrec.physics.render_task`): the start and every step settled."""
    from ..physics import render_task

    png = f"task_{scenario.name}_physics.png"
    title = f"{scenario.name}, trial 1 in MuJoCo ({method}, {n} demonstrations), closed loop"
    try:
        _, verdicts = render_task(
            scenario, case, task, output / png, lambda k: np.random.default_rng([seed, 4, 0, k]),
            title,
        )  # fmt: skip
    except Exception as error:  # noqa: BLE001 - no offscreen OpenGL here (OSMesa or EGL)
        return [
            f"(No MuJoCo pictures: it could not render offscreen here -- {error}. Install "
            "Debian's `libosmesa6`; the physical success rates above do not need it.)",
            "",
        ]
    done = sum(v is not None for v in verdicts)
    return [
        f"![{scenario.name} in MuJoCo: every step settled]({png})",
        "",
        f"The same case executed in MuJoCo, closed loop (the physics column's trial 1): the "
        f"start, then the scene after each step settled ({done} of {len(verdicts)} steps "
        "executed), the step's planned gripper path in yellow and its goal a magenta disc; "
        "each panel's title gives the step's verdict on the settled state.",
        "",
    ]
