"""Pictures of executed trials: the start and the settled state, rendered offscreen.

MuJoCo renders on the CPU through OSMesa (``MUJOCO_GL=osmesa``, Debian package
``libosmesa6``; :mod:`._backend` picks it).  The start picture shows the gripper's
planned path (yellow) and, translucent green, where the held object would stand
at the goal (a small disc at the gripper's goal when nothing is held); the settled
one what physics left.  Each picture is titled with the trial, the settled one
with the verdicts, and written atomically (a temporary file in the same directory,
then a rename).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import save_figure
from ..poses import compose
from ..sim.scenario import GRIPPER

WIDTH, HEIGHT = 560, 420
CAMERA = {"distance": 1.05, "azimuth": 0.0, "elevation": -42.0}
"""A view from behind and above the robot, looking forward (+x) at the table."""


def _camera(mujoco, table_z: float):
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = [0.62, 0.0, table_z + 0.05]
    camera.distance = CAMERA["distance"]
    camera.azimuth = CAMERA["azimuth"]
    camera.elevation = CAMERA["elevation"]
    return camera


def _add_path(mujoco, scene, points: np.ndarray, rgba) -> None:
    """Line segments through ``points`` ``(N, 3)`` appended to an ``MjvScene``."""
    for a, b in zip(points[:-1], points[1:], strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).flatten(),
            np.asarray(rgba, dtype=np.float32),
        )
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.004, a, b)
        scene.ngeom += 1


def _add_ghost(mujoco, scene, pose: np.ndarray, radius: float, height: float) -> None:
    """A translucent cylinder at ``pose`` ``(7,)`` appended to an ``MjvScene``."""
    from scipy.spatial.transform import Rotation

    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        np.array([radius, radius, height / 2]),
        pose[:3],
        Rotation.from_quat(pose[3:]).as_matrix().flatten(),
        np.array([0.2, 0.8, 0.3, 0.35], dtype=np.float32),
    )
    scene.ngeom += 1


def save_png(image: np.ndarray, path: Path, title: str) -> Path:
    """Write ``image`` ``(H, W, 3)`` with ``title`` to ``path`` atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(image.shape[1] / 100, image.shape[0] / 100 + 0.35), dpi=100)
    axis = figure.add_axes((0, 0, 1, image.shape[0] / (image.shape[0] + 35)))
    axis.imshow(image)
    axis.set_axis_off()
    figure.suptitle(title, fontsize=9, y=0.995, va="top")
    path = Path(path)
    try:
        save_figure(figure, path, dpi=100)
    finally:
        plt.close(figure)
    return path


class TrialRenderer:
    """Renders the ``on_frame`` callbacks of :func:`~._execute.execute` to images."""

    def __init__(self, case, decision, width: int = WIDTH, height: int = HEIGHT):
        from ._backend import import_mujoco

        self.mujoco = import_mujoco()
        self.case = case
        self.decision = decision
        self.size = (height, width)
        self.images: dict[str, np.ndarray] = {}

    def __call__(self, label: str, model, data) -> None:
        mujoco = self.mujoco
        renderer = mujoco.Renderer(model, *self.size)
        try:
            renderer.update_scene(data, camera=_camera(mujoco, self.case.truth.table_z))
            if label == "start":
                track = np.asarray(self.decision.trajectory.get(GRIPPER), dtype=float)
                if track.ndim == 2 and np.isfinite(track).all():
                    _add_path(mujoco, renderer.scene, track[:, :3], (1.0, 0.85, 0.1, 1.0))
                    truth = self.case.truth
                    if truth.held is not None:
                        from ._mjcf import SHAPES

                        shape = SHAPES["cup"]
                        goal = compose(track[-1], truth.grasp)
                        _add_ghost(mujoco, renderer.scene, goal, shape.radius, shape.height)
                    else:  # the gripper's goal, a small translucent disc
                        _add_ghost(mujoco, renderer.scene, track[-1], 0.015, 0.01)
            self.images[label] = renderer.render().copy()
        finally:
            renderer.close()


def render_trials(
    scenario_name: str, out_dir, seed: int = 0, n: int = 3, method: str = "paper"
) -> list[tuple[Path, Path]]:
    """Execute and picture the first ``n`` trials of the evaluation of ``scenario_name``.

    Trial ``t`` is the evaluation's (:mod:`imitrec.evaluation.trials`, same ``seed``): test
    case ``t``, learnt from the demo subset ``t mod 10`` at the scenario's largest
    number of demonstrations.  Trials the method cannot decide are skipped.

    Parameters
    ----------
    scenario_name : str
    out_dir : path
        Created if needed; pictures ``physics_{scenario}_{t}_start.png`` and
        ``physics_{scenario}_{t}_settled.png`` (``t`` from 1).
    seed : int
    n : int
        Number of trials.
    method : str
        Any ``--method`` name, or ``oracle``.

    Returns
    -------
    list of (start_png, settled_png) paths
    """
    from ..errors import InputError
    from ..evaluation.trials import DEFAULT_SUBSETS, draw, make_estimator, subset, subset_indices
    from ..sim import get_scenario
    from . import run_trial

    scenario = get_scenario(scenario_name)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = max(scenario.demo_counts)
    pool, cases = draw(scenario, n, seed)
    fitted: dict[int, object] = {}
    pictures = []
    for t, case in enumerate(cases):
        j = t % DEFAULT_SUBSETS
        if j not in fitted:
            indices = subset_indices(seed, scenario.pool_size, demos, j)
            estimator = make_estimator(method, scenario, {})
            fitted[j] = estimator.fit(subset(pool, indices))
        try:
            decision = fitted[j].reproduce(case.scene)
        except InputError:
            continue
        renderer = TrialRenderer(case, decision)
        physical, _ = run_trial(scenario, case, decision, on_frame=renderer)
        geometric = scenario.success(case, decision.goal)
        verdict = lambda ok: "success" if ok else "failure"  # noqa: E731
        stem = f"physics_{scenario.name}_{t + 1}"
        head = f"{scenario.name}, trial {t + 1} ({method}, {demos} demos): {decision.template}"
        start = save_png(renderer.images["start"], out_dir / f"{stem}_start.png", f"{head}: start")
        settled = save_png(
            renderer.images["settled"],
            out_dir / f"{stem}_settled.png",
            f"settled: physical {verdict(physical)}, geometric {verdict(geometric)}",
        )
        pictures.append((start, settled))
    return pictures
