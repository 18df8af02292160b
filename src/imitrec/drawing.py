"""A decision or a plan drawn from above and from the side (matplotlib; PNG, PDF or SVG):
the pictures of ``imitrec show``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DEFAULT_RADIUS = 0.02  # m, an object of unknown size
ZOOM_REACH = (
    0.08  # m: mapped goals farther than this from the chosen one are left to the whole view
)


def mapped_goals(estimator, scene, decision) -> tuple[list[str], np.ndarray, str]:
    """Every demonstration's end mapped into ``scene`` as the chosen candidate maps it.

    For the recommender methods: the candidate of ``decision`` (template and
    binding) among ``estimator.fitted_.theta``; demonstration ``k``'s end is carried
    into the scene by that candidate's frames
    (:func:`~imitrec.method.reproduction.frame_mappings_matrix`,
    :func:`~imitrec.method.reproduction.map_goal_matrix`), as Eq. (12) does when ``k`` is
    the nearest, every demonstration at once.  For the baselines, which have no
    candidates: the ends as recorded, in the robot frame.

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
    from .method.reproduction import frame_mappings_matrix, grasp_in_scene, map_goal_matrix
    from .poses import matrix_from_pose, pose_from_matrix

    demos = estimator.demonstrations_
    names = [d.name for d in demos.demonstrations]
    gripper_name = next(iter(decision.goal))
    fitted = getattr(estimator, "fitted_", None)
    if fitted is None:
        idx = estimator.entity_index_
        held = estimator.held_.get(gripper_name)
        column = idx[held] if held in decision.goal else idx[gripper_name]
        return names, estimator.end_poses_[:, column], "demonstration ends (robot frame)"
    candidates = fitted.theta
    scored = estimator.score(scene)
    chosen = None
    for c in scored.ranking:
        candidate = candidates[int(c)]
        binding = {k: v for k, v in candidate.binding.items() if k != "robot"}
        if candidate.template.name == decision.template and binding == decision.binding:
            chosen = int(c)
            break
    if chosen is None:
        chosen = int(scored.ranking[0])
    candidate = candidates[chosen]
    idx = fitted.prepared.entity_index
    poses = scored.poses
    gripper = poses[idx[gripper_name]]
    held = estimator.held_.get(gripper_name)
    grasp = None
    if held is not None and np.isfinite(poses[idx[held]]).all():
        grasp = grasp_in_scene(gripper, poses[idx[held]])
    frames = [idx[f] for f in candidate.frames]
    weights = fitted.frame_weights(chosen, scored.entropy[None])[0]
    moves_held = candidate.template.moves_held and grasp is not None
    goals = np.full((len(names), 7), np.nan)
    ends = fitted.features.end_poses
    seen = np.flatnonzero(np.isfinite(ends[:, frames]).all(axis=(1, 2)))
    if len(seen):  # every demonstration whose frames were seen at its end, mapped at once
        ends = matrix_from_pose(ends[seen])  # (n, E, 4, 4)
        mappings = frame_mappings_matrix(ends[:, frames], matrix_from_pose(poses[frames]))
        gripper_goal, held_goal = map_goal_matrix(
            np.moveaxis(mappings, 1, 0),  # (K, n, 4, 4)
            weights,
            ends[:, idx[gripper_name]],
            ends[:, idx[held]] if moves_held else None,
            None if grasp is None else matrix_from_pose(grasp),
        )
        goals[seen] = pose_from_matrix(held_goal if moves_held else gripper_goal)
    whose = "held object" if moves_held else "gripper"
    what = f"{whose} goal of each demonstration, mapped by {', '.join(candidate.frames)}"
    return names, goals, what


ROUND = ("cup", "coaster", "plate")
"""Categories drawn round (a cylinder) when a ``size`` property gives their extent."""

FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}
"""Picture formats by the output's suffix."""


def shape_of(properties, source: str = "", where: str = ""):
    """The :class:`~imitrec.sim.tabletop.Shape` drawn for an object, or None (unknown).

    ``category`` picks a known shape (:data:`imitrec.physics.SHAPES`); a ``size``
    property overrides its size, in metres: a number ``s`` is the diameter of a round
    category (cup, coaster, plate: a cylinder ``s`` wide, as high as the category's
    shape or ``s``) and otherwise the edge of a cube; ``[x, y, z]`` is a box
    ``x`` long along the object's own x axis, ``y`` wide and ``z`` high, or for a
    round category a cylinder of diameter ``x`` and height ``z``.

    Raises
    ------
    InputError
        For a ``size`` that is not a positive number or three of them (``source``
        and ``where`` name the file and the place).
    """
    from .errors import InputError
    from .physics import SHAPES
    from .sim.tabletop import Shape

    category = str(properties.get("category", ""))
    known = SHAPES.get(category)
    if "size" not in properties:
        return known
    size = properties["size"]
    values = size if isinstance(size, list | tuple) else [size]
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if len(values) not in (1, 3) or not numbers or not all(np.isfinite(values)) or min(values) <= 0:
        raise InputError(
            source, where, f"size must be a positive number or [x, y, z] in metres, got {size!r}"
        )
    values = [float(v) for v in values]
    if len(values) == 1:
        s = values[0]
        if category in ROUND:
            return Shape(height=known.height if known else s, radius=s / 2)
        return Shape(height=s, length=s, width=s)
    x, y, z = values
    if category in ROUND:
        return Shape(height=z, radius=x / 2)
    return Shape(height=z, length=x, width=y)


def _solid(shape, pose: np.ndarray) -> np.ndarray:
    """Points ``(N, 3)`` whose convex hull is ``shape`` at ``pose``; a small ball if unknown."""
    from scipy.spatial.transform import Rotation

    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1)
    if shape is None:
        sphere = np.vstack([ring, ring[:, [0, 2, 1]], ring[:, [2, 0, 1]]])
        return pose[:3] + DEFAULT_RADIUS * sphere
    if shape.radius is not None:
        local = np.vstack(
            [shape.radius * ring + [0, 0, h] for h in (-0.5, 0.5) * np.array(shape.height)]
        )
    else:
        half = np.array([shape.length, shape.width, shape.height]) / 2
        local = half * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
    return Rotation.from_quat(pose[3:]).apply(local) + pose[:3]


VIEWS = {"top": (1, 0), "side": (0, 2)}
"""Which robot-frame axes a view draws (horizontal, vertical): from above, y (left on
the left) across and x (forward) up; from the robot's right side, x across and z up."""


def _outline(shape, pose: np.ndarray, view: str = "top") -> np.ndarray:
    """The silhouette ``(N, 2)`` of ``shape`` at ``pose`` in ``view``'s coordinates."""
    from scipy.spatial import ConvexHull

    h, v = VIEWS[view]
    flat = _solid(shape, pose)[:, [h, v]]
    return flat[ConvexHull(flat).vertices]


class _Canvas:
    """An axis drawn in one view (:data:`VIEWS`), and every point drawn on it ``(N, 2)``
    (for the limits)."""

    def __init__(self, axis, view: str):
        self.axis, self.view = axis, view
        self.h, self.v = VIEWS[view]
        self.points: list[np.ndarray] = []

    def plot(self, poses, *args, **kwargs):
        """``axis.plot`` of poses ``(..., 7)`` in the view's two coordinates."""
        flat = np.atleast_2d(poses)[:, [self.h, self.v]]
        self.points.append(flat)
        return self.axis.plot(flat[:, 0], flat[:, 1], *args, **kwargs)


def _draw(
    axis,
    estimator,
    scene,
    decision,
    goals,
    names,
    what,
    labels: bool,
    view: str = "top",
    zoom=False,
) -> np.ndarray:
    """Draw everything on ``axis`` in ``view`` (:data:`VIEWS`); the points drawn ``(N, 2)``.

    ``zoom`` draws objects as outlines only (a large object must not fill the panel)
    and puts their names at their edges, clear of the goal.
    """
    canvas = _Canvas(axis, view)
    entities = {**estimator.demonstrations_.entities, **scene.entities}
    held = estimator.held_.get(next(iter(decision.goal)))
    _draw_objects(canvas, scene, entities, held, zoom)
    _draw_goals(canvas, decision, goals, names, what, labels)
    _draw_decision(canvas, decision, entities, held)
    return np.vstack(canvas.points)


def _draw_objects(canvas: _Canvas, scene, entities: dict, held, zoom: bool) -> None:
    """The scene's objects: silhouettes (outlines when ``zoom``) and names."""
    import matplotlib
    from matplotlib.patches import Polygon

    axis, h, v = canvas.axis, canvas.h, canvas.v
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for e, (name, pose) in enumerate(scene.poses.items()):
        entity = entities.get(name)
        if entity is None or entity.kind != "object" or not np.isfinite(pose).all():
            continue
        outline = _outline(shape_of(entity.properties), pose, canvas.view)
        canvas.points.append(outline)
        colour = entity.properties.get("color")
        known = isinstance(colour, str) and colour in matplotlib.colors.CSS4_COLORS
        colour = colour if known else colours[e % len(colours)]
        axis.add_patch(
            Polygon(
                outline,
                closed=True,
                facecolor=matplotlib.colors.to_rgba(colour, 0.08 if zoom else 0.3),
                edgecolor=colour if zoom else "black",
                lw=1.6 if zoom else 1.0,
                zorder=1,
            )
        )
        label = f"{name} (held)" if name == held else name
        if zoom:  # at the edge (top of the silhouette), away from the goal at its centre
            top = outline[np.argmax(outline[:, 1])]
            where, va = (top[0], top[1]), "bottom"
        else:
            where, va = (pose[h], pose[v]), "bottom"
        axis.annotate(
            label,
            where,
            ha="center",
            va=va,
            fontsize=8,
            color="0.15",
            xytext=(0, 2),
            textcoords="offset points",
            annotation_clip=True,
            zorder=2,
        )


def _draw_goals(canvas: _Canvas, decision, goals, names, what, labels: bool) -> None:
    """Every demonstration's mapped goal (named with ``labels``), those combined into the
    goal and the one reproduced ringed."""
    h, v = canvas.h, canvas.v
    seen = np.isfinite(goals).all(axis=1)
    if seen.any():
        canvas.plot(goals[seen], "x", color="0.2", ms=7, mew=1.5, label=what, zorder=4)
        if labels:
            for name, goal in zip(np.array(names)[seen], goals[seen], strict=True):
                canvas.axis.annotate(
                    name.replace("demo-", ""),
                    (goal[h], goal[v]),
                    xytext=(4, -4),
                    textcoords="offset points",
                    va="top",
                    fontsize=6,
                    color="0.35",
                    annotation_clip=True,
                    zorder=3,
                )
    combined = [
        names.index(n)
        for n in decision.goal_sources
        if n != decision.demonstration and n in names and seen[names.index(n)]
    ]
    if combined:
        canvas.plot(
            goals[combined],
            "o",
            mfc="none",
            mec="tab:green",
            ms=9,
            mew=1.0,
            label=f"also combined into the goal ({len(combined)})",
            zorder=4,
        )
    if decision.demonstration in names and seen[names.index(decision.demonstration)]:
        k = names.index(decision.demonstration)
        canvas.plot(
            goals[k],
            "o",
            mfc="none",
            mec="tab:purple",
            ms=12,
            mew=1.5,
            label=f"demonstration reproduced ({decision.demonstration})",
            zorder=4,
        )


def _draw_decision(canvas: _Canvas, decision, entities: dict, held) -> None:
    """The trajectory, the gripper now, the held object's goal footprint, the chosen goal
    and (from above) the gripper's heading now and at the goal."""
    gripper_name = next(iter(decision.goal))
    track = np.asarray(decision.trajectory[gripper_name])
    canvas.plot(track, "-", color="tab:orange", lw=2, label="trajectory (gripper)", zorder=5)
    start, goal = track[0], decision.goal[gripper_name]
    canvas.plot(start, "s", color="tab:orange", mec="black", ms=8, label="gripper now", zorder=6)
    if held is not None and held in decision.goal:
        entity = entities.get(held)
        shape = shape_of(entity.properties) if entity else None
        outline = _outline(shape, decision.goal[held], canvas.view)
        canvas.points.append(outline)
        closed = np.vstack([outline, outline[:1]])
        canvas.axis.plot(
            closed[:, 0],
            closed[:, 1],
            "--",
            color="tab:red",
            lw=1.4,
            label=f"chosen goal ({held})",
            zorder=7,
        )
    # the goal star above everything, a white rim so that it shows on any colour
    canvas.plot(
        goal,
        "*",
        color="tab:red",
        mec="white",
        mew=1.0,
        ms=17,
        label="chosen goal (gripper)",
        zorder=10,
    )
    if canvas.view == "top":
        _draw_headings(canvas.axis, (start, goal))


def _draw_headings(axis, poses) -> None:
    """The gripper's heading (its x axis) at each pose, as arrows from above."""
    from matplotlib.lines import Line2D

    from .poses import yaw_of

    for pose in poses:
        yaw = float(yaw_of(pose[3:]))
        axis.annotate(
            "",
            (pose[1] + 0.04 * np.sin(yaw), pose[0] + 0.04 * np.cos(yaw)),
            (pose[1], pose[0]),
            arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.3},
            zorder=9,
        )
    # the arrows are annotations: a proxy gives them their legend entry
    axis.add_line(
        Line2D(
            [],
            [],
            color="tab:red",
            marker=r"$\rightarrow$",
            ms=14,
            ls="none",
            label="gripper heading (its x axis) now and at the goal",
        )
    )


def _frame(axis, centre: np.ndarray, half, frame: str, view: str = "top") -> None:
    """Limits (``half`` a number, or per axis), equal aspect, labels of ``view``."""
    from matplotlib.ticker import MaxNLocator

    half_h, half_v = np.broadcast_to(np.asarray(half, dtype=float), (2,))
    if view == "top":  # +y (left) on the left
        axis.set_xlim(centre[0] + half_h, centre[0] - half_h)
        axis.set_xlabel(f"y in {frame} (m), left ←")
        axis.set_ylabel(f"x in {frame} (m), forward ↑")
    else:
        axis.set_xlim(centre[0] - half_h, centre[0] + half_h)
        axis.set_xlabel(f"x in {frame} (m), forward →")
        axis.set_ylabel(f"z in {frame} (m), up ↑")
    axis.set_ylim(centre[1] - half_v, centre[1] + half_v)
    axis.set_aspect("equal")
    axis.xaxis.set_major_locator(MaxNLocator(5))
    axis.yaxis.set_major_locator(MaxNLocator(5))
    axis.grid(alpha=0.3)


def draw_decision(estimator, scene, decision, path: Path, method: str) -> None:
    """Draw ``decision`` for ``scene`` and write the picture ``path`` atomically.

    Three views: the whole scene from above; from above, the few centimetres
    around the chosen goal, where the mapped demonstration goals are labelled
    with their numbers; and the same neighbourhood from the robot's right side
    (forward to the right, up), which shows heights -- a cup set *into* a box,
    *onto* a coaster.  From above, the horizontal axis is the robot frame's y
    (left is left, as seen from behind the robot) and the vertical one its x
    (forward is up).  The format follows the suffix of ``path`` (:data:`FORMATS`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = estimator.demonstrations_.frame
    names, goals, what = mapped_goals(estimator, scene, decision)
    figure, (whole, zoom, side) = plt.subplots(
        1, 3, figsize=(16.5, 6.0), gridspec_kw={"width_ratios": [1.15, 1, 1]}
    )
    points = _draw(whole, estimator, scene, decision, goals, names, what, labels=False)
    low, high = points.min(axis=0) - 0.05, points.max(axis=0) + 0.05
    _frame(whole, (low + high) / 2, (high - low).max() / 2, frame)
    whole.set_title("the scene, from above", fontsize=9)

    gripper_name = next(iter(decision.goal))
    held = estimator.held_.get(gripper_name)
    gripper_goal = decision.goal[gripper_name]
    focus = decision.goal.get(held, gripper_goal)
    seen = np.isfinite(goals).all(axis=1)
    # what must show around the goal: the mapped goals near it, the held object's silhouette
    # at its goal and the gripper's goal (above a held object)
    # mapped goals far from the chosen one (the other side of a two-sided goal) are
    # for the whole view: the close-ups stay on the chosen goal
    close = goals[seen, :3][np.linalg.norm(goals[seen, :3] - focus[:3], axis=1) < ZOOM_REACH]
    near = [focus[:3], gripper_goal[:3], *close]
    if held is not None and held in decision.goal:
        entity = {**estimator.demonstrations_.entities, **scene.entities}.get(held)
        near += list(_solid(shape_of(entity.properties) if entity else None, focus))
    near = np.array(near)
    low, high = near.min(axis=0), near.max(axis=0)
    centre = (low + high) / 2
    half = float(np.clip(0.6 * (high - low).max() + 0.01, 0.03, 0.15))
    _draw(zoom, estimator, scene, decision, goals, names, what, labels=True, zoom=True)
    _frame(zoom, centre[[1, 0]], half, frame)
    zoom.set_title("from above, around the chosen goal (demonstrations numbered)", fontsize=9)
    _draw(side, estimator, scene, decision, goals, names, what, labels=True, view="side", zoom=True)
    _frame(side, centre[[0, 2]], half, frame, view="side")
    side.set_title("from the robot's right side, around the chosen goal", fontsize=9)

    handles = {}
    for axis in (zoom, side, whole):
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    figure.legend(
        list(handles.values()),
        list(handles),
        fontsize=8,
        loc="lower center",
        ncol=3,
        frameon=False,
    )
    free = ", ".join(f"{k}={v}" for k, v in decision.binding.items())
    figure.suptitle(
        f"{decision.template} ({free})\n{method}, score {decision.score:.2f}, "
        f"reproducing {decision.demonstration}",
        fontsize=11,
    )
    figure.subplots_adjust(bottom=0.2, top=0.86, wspace=0.28)
    _save(figure, path)
    plt.close(figure)


def draw_plan(task, plan, path: Path, method: str) -> None:
    """Draw a whole task's ``plan`` top-down, one panel per step, and write the picture ``path``.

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
    from .files import save_figure

    save_figure(
        figure, path, dpi=110, bbox_inches="tight", format=FORMATS[Path(path).suffix.lower()]
    )


def check_output(path: Path) -> None:
    """:class:`~imitrec.errors.InputError` unless ``path`` ends in a picture suffix."""
    from .errors import InputError

    if Path(path).suffix.lower() not in FORMATS:
        known = ", ".join(FORMATS)
        raise InputError(str(path), "", f"unknown picture format {Path(path).suffix!r} ({known})")


def check_sizes(demonstrations, scene) -> None:
    """Every ``size`` property of the demonstrations and the scene is valid (:func:`shape_of`)."""
    for source, entities in (
        (demonstrations.source, demonstrations.entities),
        (scene.source, scene.entities),
    ):
        for name, entity in entities.items():
            shape_of(entity.properties, source, f"entities.{name}.properties.size")
