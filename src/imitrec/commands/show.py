"""``imitrec show DEMOS SCENE -o PICTURE``: a decision drawn from above (matplotlib, PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from ..cli import app
from . import ALPHA, BIN_ANGLE, BIN_LENGTH, EXPERTS, METHOD, STEP, check_step, decide, fit_estimator

DEFAULT_RADIUS = 0.02  # m, an object of unknown size


def mapped_goals(estimator, scene, decision) -> tuple[list[str], np.ndarray, str]:
    """Every demonstration's end mapped into ``scene`` as the chosen candidate maps it.

    For the recommender methods: the candidate of ``decision`` (template and
    binding) among ``estimator.candidates_``; demonstration ``k``'s end is carried
    into the scene by that candidate's frames (:func:`~imitrec.method.reproduction.frame_mappings`,
    :func:`~imitrec.method.reproduction.map_goal`), exactly as Eq. (12) does when ``k`` is
    the nearest.  For the baselines, which have no candidates: the ends as recorded,
    in the robot frame.

    Returns
    -------
    names : list of str
        Demonstration names.
    goals : ndarray, shape (D, 7)
        The held object's mapped goal where the template moves it, else the
        gripper's; NaN where a frame was not seen at a demonstration's end.
    what : str
        A legend text.
    """
    from ..method.reproduction import frame_mappings, grasp_in_scene, map_goal

    demos = estimator.demonstrations_
    names = [d.name for d in demos.demonstrations]
    gripper_name = next(iter(decision.goal))
    candidates = getattr(estimator, "candidates_", None)
    if candidates is None:
        idx = estimator.entity_index_
        held = estimator.held_.get(gripper_name)
        column = idx[held] if held in decision.goal else idx[gripper_name]
        return names, estimator.end_poses_[:, column], "demonstration ends (robot frame)"
    scored = estimator.score(scene)
    chosen = None
    for c in scored["ranking"]:
        candidate = candidates[int(c)]
        binding = {k: v for k, v in candidate.binding.items() if k != "robot"}
        if candidate.template.name == decision.template and binding == decision.binding:
            chosen = int(c)
            break
    if chosen is None:
        chosen = int(scored["ranking"][0])
    candidate = candidates[chosen]
    idx = estimator.entity_index_
    poses = scored["poses"]
    gripper = poses[idx[gripper_name]]
    held = estimator.held_.get(gripper_name)
    grasp = None
    if held is not None and np.isfinite(poses[idx[held]]).all():
        grasp = grasp_in_scene(gripper, poses[idx[held]])
    frames = [idx[f] for f in candidate.frames]
    weights = estimator.frame_weights(chosen, scored)
    moves_held = candidate.template.moves_held and grasp is not None
    goals = np.full((len(names), 7), np.nan)
    for k in range(len(names)):
        ends = estimator.end_poses_[k]
        if not np.isfinite(ends[frames]).all():
            continue
        mappings = frame_mappings(ends[frames], poses[frames])
        demo_held = ends[idx[held]] if moves_held else None
        gripper_goal, held_goal = map_goal(
            mappings, weights, ends[idx[gripper_name]], demo_held, grasp
        )
        goals[k] = held_goal if moves_held else gripper_goal
    whose = "held object" if moves_held else "gripper"
    what = f"{whose} goal of each demonstration, mapped by {', '.join(candidate.frames)}"
    return names, goals, what


def _shape(properties):
    from ..physics import SHAPES

    return SHAPES.get(str(properties.get("category", "")))


def _outline(shape, pose: np.ndarray) -> np.ndarray:
    """Footprint ``(N, 2)`` of ``shape`` at ``pose``; a small disc for an unknown shape."""
    if shape is None:
        angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        return pose[:2] + DEFAULT_RADIUS * np.stack([np.cos(angles), np.sin(angles)], 1)
    return shape.outline(pose)


def _draw(axis, estimator, scene, decision, goals, names, what, labels: bool) -> np.ndarray:
    """Draw everything on ``axis`` (x of the robot frame up, y to the left); the points drawn."""
    import matplotlib
    from matplotlib.patches import Polygon

    from ..poses import yaw_of

    entities = {**estimator.demonstrations_.entities, **scene.entities}
    gripper_name = next(iter(decision.goal))
    held = estimator.held_.get(gripper_name)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    points = []

    def plot_xy(xy, *args, **kwargs):
        xy = np.atleast_2d(xy)
        points.append(xy[:, :2])
        return axis.plot(xy[:, 1], xy[:, 0], *args, **kwargs)

    for e, (name, pose) in enumerate(scene.poses.items()):
        entity = entities.get(name)
        if entity is None or entity.kind != "object" or not np.isfinite(pose).all():
            continue
        outline = _outline(_shape(entity.properties), pose)
        points.append(outline)
        colour = entity.properties.get("color")
        known = isinstance(colour, str) and colour in matplotlib.colors.CSS4_COLORS
        axis.add_patch(
            Polygon(
                outline[:, ::-1],
                closed=True,
                facecolor=colour if known else colours[e % len(colours)],
                alpha=0.3,
                edgecolor="black",
                lw=1.0,
            )
        )
        label = f"{name} (held)" if name == held else name
        axis.annotate(
            label,
            (pose[1], pose[0]),
            ha="center",
            va="bottom",
            fontsize=8,
            xytext=(0, 4),
            textcoords="offset points",
            clip_on=True,
        )

    seen = np.isfinite(goals).all(axis=1)
    if seen.any():
        plot_xy(goals[seen], "x", color="0.2", ms=7, mew=1.5, label=what, zorder=5)
        if labels:
            for name, goal in zip(np.array(names)[seen], goals[seen], strict=True):
                axis.annotate(
                    name.replace("demo-", ""),
                    (goal[1], goal[0]),
                    xytext=(3, 3),
                    textcoords="offset points",
                    fontsize=6,
                    color="0.3",
                    clip_on=True,
                )
    combined = [
        names.index(n)
        for n in decision.goal_sources
        if n != decision.demonstration and n in names and seen[names.index(n)]
    ]
    if combined:
        plot_xy(
            goals[combined],
            "o",
            mfc="none",
            mec="tab:green",
            ms=9,
            mew=1.0,
            label=f"also combined into the goal ({len(combined)})",
        )
    if decision.demonstration in names and seen[names.index(decision.demonstration)]:
        k = names.index(decision.demonstration)
        plot_xy(
            goals[k],
            "o",
            mfc="none",
            mec="tab:purple",
            ms=12,
            mew=1.5,
            label=f"demonstration reproduced ({decision.demonstration})",
        )

    track = np.asarray(decision.trajectory[gripper_name])
    plot_xy(track, "-", color="tab:orange", lw=2, label="trajectory (gripper)")
    start, goal = track[0], decision.goal[gripper_name]
    plot_xy(start, "s", color="tab:orange", ms=8, label="gripper now")
    plot_xy(goal, "*", color="tab:red", ms=14, alpha=0.7, label="chosen goal (gripper)")
    for pose in (start, goal):
        yaw = float(yaw_of(pose[3:]))
        axis.annotate(
            "",
            (pose[1] + 0.04 * np.sin(yaw), pose[0] + 0.04 * np.cos(yaw)),
            (pose[1], pose[0]),
            arrowprops={"arrowstyle": "->", "color": "tab:red"},
        )
    if held is not None and held in decision.goal:
        entity = entities.get(held)
        outline = _outline(_shape(entity.properties) if entity else None, decision.goal[held])
        points.append(outline)
        closed = np.vstack([outline, outline[:1]])
        axis.plot(
            closed[:, 1], closed[:, 0], "--", color="tab:red", lw=1.2, label=f"chosen goal ({held})"
        )
    return np.vstack(points)


def _frame(axis, centre: np.ndarray, half: float, frame: str) -> None:
    from matplotlib.ticker import MaxNLocator

    axis.set_ylim(centre[0] - half, centre[0] + half)
    axis.set_xlim(centre[1] + half, centre[1] - half)  # +y (left) on the left
    axis.set_aspect("equal")
    axis.xaxis.set_major_locator(MaxNLocator(6))
    axis.yaxis.set_major_locator(MaxNLocator(6))
    axis.set_xlabel(f"y in {frame} (m), left ←")
    axis.set_ylabel(f"x in {frame} (m), forward ↑")
    axis.grid(alpha=0.3)


def draw_decision(estimator, scene, decision, path: Path, method: str) -> None:
    """Draw ``decision`` for ``scene`` top-down and write the PNG ``path`` atomically.

    Left: the whole scene; right: 10 cm around the chosen goal, where the mapped
    demonstration goals are labelled with their numbers.  The horizontal axis is
    the robot frame's y (left is left, as seen from behind the robot), the vertical
    one its x (forward is up).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = estimator.demonstrations_.frame
    names, goals, what = mapped_goals(estimator, scene, decision)
    figure, (whole, zoom) = plt.subplots(1, 2, figsize=(12.5, 6.0))
    points = _draw(whole, estimator, scene, decision, goals, names, what, labels=False)
    low, high = points.min(axis=0) - 0.05, points.max(axis=0) + 0.05
    _frame(whole, (low + high) / 2, (high - low).max() / 2, frame)
    whole.set_title("the scene", fontsize=9)
    _draw(zoom, estimator, scene, decision, goals, names, what, labels=True)
    gripper_name = next(iter(decision.goal))
    held = estimator.held_.get(gripper_name)
    focus = decision.goal.get(held, decision.goal[gripper_name])
    seen = np.isfinite(goals).all(axis=1)
    spread = np.abs(goals[seen, :2] - focus[:2]).max() if seen.any() else 0.05
    _frame(zoom, focus[:2], float(np.clip(1.3 * spread, 0.015, 0.10)), frame)
    zoom.set_title("around the chosen goal (demonstrations numbered)", fontsize=9)
    handles, labels = zoom.get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=8, loc="lower center", ncol=3, frameon=False)
    free = ", ".join(f"{k}={v}" for k, v in decision.binding.items())
    figure.suptitle(
        f"{decision.template} ({free})\n{method}, score {decision.score:.2f}, "
        f"reproducing {decision.demonstration}",
        fontsize=11,
    )
    figure.subplots_adjust(bottom=0.2, top=0.86, wspace=0.25)
    _save(figure, path)
    plt.close(figure)


def draw_plan(task, plan, path: Path, method: str) -> None:
    """Draw a whole task's ``plan`` top-down, one panel per step, and write the PNG ``path``.

    Each panel is the scene the step starts from (predicted for the later steps),
    drawn as :func:`draw_decision` draws a single decision, every panel on the same
    axes so that the objects' moves from step to step show.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = task.demonstrations_.frame
    count = len(plan.steps)
    figure, axes = plt.subplots(1, count, figsize=(5.2 * count, 5.8), squeeze=False)
    points, legend = [], {}
    for axis, step in zip(axes[0], plan.steps, strict=True):
        estimator = task.steps_[step.number - 1]
        names, goals, what = mapped_goals(estimator, step.scene, step.decision)
        points.append(_draw(axis, estimator, step.scene, step.decision, goals, names, what, False))
        kind = f"carrying {step.held}" if step.held else "reaching"
        then = {"close": ", then close", "open": ", then open"}.get(step.grip or "", "")
        free = ", ".join(
            f"{k}={v}" for k, v in step.decision.binding.items() if k not in ("gripper", "held")
        )
        axis.set_title(
            f"step {step.number}: {kind}{then}\n{step.decision.template}"
            + (f" ({free})" if free else ""),
            fontsize=9,
        )
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            legend.setdefault(label.split(" (")[0] if "reproduced" in label else label, handle)
    everything = np.vstack(points)
    low, high = everything.min(axis=0) - 0.05, everything.max(axis=0) + 0.05
    for axis in axes[0]:
        _frame(axis, (low + high) / 2, (high - low).max() / 2, frame)
    figure.legend(
        list(legend.values()), list(legend), fontsize=8, loc="lower center", ncol=4, frameon=False
    )
    figure.suptitle(
        f"{method}: a plan of {count} step{'s' if count > 1 else ''}, "
        f"score {plan.score:.2f} (the later scenes predicted)",
        fontsize=11,
    )
    figure.subplots_adjust(bottom=0.22, top=0.84, wspace=0.3)
    _save(figure, path)
    plt.close(figure)


def _save(figure, path: Path) -> None:
    """``figure.savefig`` to a temporary file beside ``path``, then a rename."""
    from ..files import save_figure

    save_figure(figure, path, dpi=110, bbox_inches="tight")


@app.command("show")
def show(
    demos: Path = typer.Argument(..., help="Demonstrations file (imitrec/demonstrations@1)."),
    scene: str = typer.Argument(..., help="Scene file, or JSON Lines file of scenes (.jsonl)."),
    output: Path = typer.Option(..., "-o", "--output", help="The picture to write (PNG)."),
    scene_index: int = typer.Option(
        0, "--scene-index", help="Which scene of a JSON Lines file (0 = the first line)."
    ),
    method: str = METHOD,
    alpha: float = ALPHA,
    bin_length: float = BIN_LENGTH,
    bin_angle: float = BIN_ANGLE,
    experts: Path = EXPERTS,
    step: int = STEP,
) -> None:
    """Draw a decision from above: the objects, every demonstration's goal mapped into
    the scene for the chosen candidate, the chosen goal and the trajectory.

    For demonstrations with openings (a whole task), one panel per step of the plan."""
    from ..errors import InputError
    from ..files import iter_scenes, load_demonstrations

    if scene_index < 0:
        raise InputError("--scene-index", "", f"must be at least 0, got {scene_index}")
    if step < 1:
        raise InputError("--step", "", f"must be at least 1, got {step}")
    demonstrations = load_demonstrations(demos)
    estimator = fit_estimator(demonstrations, method, alpha, bin_length, bin_angle, experts)
    check_step(estimator, step)
    chosen = None
    count = 0
    for item in iter_scenes(scene):
        if count == scene_index:
            chosen = item
            break
        count += 1
    if chosen is None:
        raise InputError(scene, "", f"no scene at --scene-index {scene_index} ({count} scenes)")
    from ..task import Plan

    decision = decide(estimator, chosen, step)
    if isinstance(decision, Plan):
        draw_plan(estimator, decision, output, method)
    else:
        draw_decision(estimator, chosen, decision, output, method)
    typer.echo(f"wrote {output}")
