"""Pictures of a whole plan executed in MuJoCo: the start, then every step settled.

:func:`render_task` runs one closed-loop trial of a whole task
(:func:`~._task.run_task`) and renders the scene offscreen (OSMesa, as
:mod:`._render`) at the start and after each step has settled, the step's planned
gripper path drawn in yellow and its goal a small translucent magenta disc.  The
panels -- titled with the step, what the gripper did and the step's verdict on the
settled physical state -- go into one PNG, written atomically.  One camera for every
panel, fitted to the table and every object (:func:`~._render.fit_camera`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import save_figure
from ..sim.scenario import GRIPPER
from ._render import (
    PATH_RGBA,
    Offscreen,
    _add_ghost,
    _add_path,
    _camera,
    fit_camera,
    scene_points,
)

PANEL_WIDTH, PANEL_HEIGHT = 400, 300
COLUMNS = 3


class TaskRenderer:
    """The ``on_step`` callback of :func:`~._task.execute_task`: one image per call.

    Attributes
    ----------
    panels : list of (str, ndarray (H, W, 3))
        Each picture's title and image, in order.
    """

    def __init__(self, scenario, case, width: int = PANEL_WIDTH, height: int = PANEL_HEIGHT):
        from ._backend import import_mujoco

        self.mujoco = import_mujoco()
        self.scenario = scenario
        self.size = (height, width)
        self.lookat, self.distance = fit_camera(
            scene_points(case, None, scenario.entities), width / height
        )
        self.panels: list[tuple[str, np.ndarray]] = []

    def __call__(self, k: int, step, model, data, verdict: bool | None) -> None:
        mujoco = self.mujoco
        renderer = Offscreen(model, *self.size)
        try:
            renderer.update_scene(data, camera=_camera(mujoco, self.lookat, self.distance))
            if step is not None:
                track = np.asarray(step.decision.trajectory.get(GRIPPER, []), dtype=float)
                if track.ndim == 2 and len(track) and np.isfinite(track).all():
                    _add_path(mujoco, renderer.scene, track[:, :3], PATH_RGBA)
                    _add_ghost(mujoco, renderer.scene, track[-1], 0.015, 0.01)
            image = renderer.render().copy()
        finally:
            renderer.close()
        if step is None:
            title = "start"
        else:
            label = self.scenario.steps[k - 1].label
            grip = f", {step.grip}" if step.grip else ""
            title = f"{k}. {label}{grip}: {'success' if verdict else 'failure'}"
        self.panels.append((title, image))


def save_panels(panels: list[tuple[str, np.ndarray]], path: Path, title: str) -> Path:
    """``panels`` (title, image) in a grid of :data:`COLUMNS` under ``title``, to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = min(COLUMNS, len(panels))
    rows = -(-len(panels) // columns)
    height, width = panels[0][1].shape[:2]
    figure, axes = plt.subplots(
        rows, columns, figsize=(columns * width / 100, rows * (height + 24) / 100 + 0.3), dpi=100
    )
    axes = np.atleast_1d(axes).ravel()
    for axis in axes:
        axis.set_axis_off()
    for axis, (name, image) in zip(axes, panels, strict=False):
        axis.imshow(image)
        axis.set_title(name, fontsize=8)
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    try:
        save_figure(figure, Path(path), dpi=100)
    finally:
        plt.close(figure)
    return Path(path)


def render_task(scenario, case, task, path, observe, title: str = "") -> tuple[Path, list]:
    """Run ``task`` closed loop on ``case`` in MuJoCo and picture every step.

    Parameters
    ----------
    scenario : imitrec.sim.task_scenario.TaskScenario
    case : imitrec.sim.task_scenario.TaskCase
    task : imitrec.task.Task
        Fitted.
    path : path
        The PNG written (atomically).
    observe : callable
        ``observe(k)`` -> the generator of the observation before step ``k``, as for
        :func:`~._task.run_task`.
    title : str
        Above the panels.

    Returns
    -------
    path : Path
    verdicts : list of bool or None
        The trial's per-step verdicts (None: not reached).
    """
    from ._task import run_task

    renderer = TaskRenderer(scenario, case)
    outcome = run_task(scenario, case, task, observe, on_step=renderer)
    return save_panels(renderer.panels, path, title), outcome.verdicts
