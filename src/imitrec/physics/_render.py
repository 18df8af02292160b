"""Pictures of executed trials: the start and the settled state, rendered offscreen.

MuJoCo renders on the CPU through OSMesa (``MUJOCO_GL=osmesa``, Debian package
``libosmesa6``; :mod:`._backend` picks it).  The start picture shows the gripper's
planned path (yellow) and, translucent magenta (a colour no object has), where
the held object would stand at the goal (a small disc at the gripper's goal when
nothing is held); the settled one what physics left.  The camera looks from
behind the robot and is placed so that the table, every object, the path and the
goal are in the frame (:func:`fit_camera`).  Each picture is titled with the
trial (wrapped to its width), the start one carries a legend, the settled one the
verdicts; written atomically (a temporary file in the same directory, then a
rename).
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np

from ..files import save_figure
from ..poses import compose
from ..sim.scenario import GRIPPER

WIDTH, HEIGHT = 560, 420
CAMERA = {"distance": 1.05, "azimuth": 0.0, "elevation": -42.0}
"""A view from behind and above the robot, looking forward (+x) at the table;
``distance`` is the nearest the camera comes (:func:`fit_camera` moves it back)."""
FOVY = 45.0  # degrees, MuJoCo's default vertical field of view
PATH_RGBA = (1.0, 0.85, 0.1, 1.0)
GOAL_RGBA = (0.85, 0.15, 0.85, 0.4)


def fit_camera(points: np.ndarray, aspect: float = WIDTH / HEIGHT, margin: float = 0.9):
    """``(lookat (3,), distance)`` of the free camera of :data:`CAMERA` that shows
    every one of ``points`` ``(N, 3)`` within ``margin`` of the picture's half-size.

    The camera looks at the centre of the points' bounding box, from the azimuth
    and elevation of :data:`CAMERA`, and backs off until every point projects
    inside the frame (a perspective camera of :data:`FOVY`).
    """
    points = np.asarray(points, dtype=float)
    points = points[np.isfinite(points).all(axis=1)]
    lookat = (points.min(axis=0) + points.max(axis=0)) / 2
    azimuth, elevation = np.radians(CAMERA["azimuth"]), np.radians(CAMERA["elevation"])
    forward = np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = np.tan(np.radians(FOVY) / 2) * margin
    tan_h = tan_v * aspect
    distance = CAMERA["distance"]
    for _ in range(200):
        eye = lookat - distance * forward
        rel = points - eye
        depth = rel @ forward
        if (depth > 0.05).all():
            x, y = (rel @ right) / depth, (rel @ up) / depth
            if (np.abs(x) <= tan_h).all() and (np.abs(y) <= tan_v).all():
                break
        distance *= 1.05
    return lookat, float(distance)


def _camera(mujoco, lookat: np.ndarray, distance: float):
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = lookat
    camera.distance = distance
    camera.azimuth = CAMERA["azimuth"]
    camera.elevation = CAMERA["elevation"]
    return camera


def scene_points(case, track: np.ndarray | None, entities=None) -> np.ndarray:
    """What a picture must show ``(N, 3)``: the table's corners, every object's true
    pose widened by its size, and the gripper's planned path."""
    from ..sim.tabletop import TABLE_X, TABLE_Y
    from ._mjcf import SHAPES

    truth = case.truth
    corners = [[x, y, truth.table_z] for x in TABLE_X for y in TABLE_Y]
    points = list(corners)
    for name, pose in truth.poses.items():
        if not np.isfinite(pose[:3]).all():
            continue
        entity = (entities or {}).get(name) or case.scene.entities.get(name)
        shape = SHAPES.get(str(entity.properties.get("category", ""))) if entity else None
        reach = 0.05 if shape is None else max(shape.radius or 0.0, (shape.length or 0) / 2)
        for dx in (-reach, reach):
            for dy in (-reach, reach):
                points.append(pose[:3] + [dx, dy, 0.0])
    if track is not None and track.ndim == 2:
        points += list(track[:, :3])
    return np.array(points, dtype=float)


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
        np.array(GOAL_RGBA, dtype=np.float32),
    )
    scene.ngeom += 1


def save_png(image: np.ndarray, path: Path, title: str, legend: bool = False) -> Path:
    """Write ``image`` ``(H, W, 3)`` with ``title`` (wrapped to the picture's width)
    to ``path`` atomically; ``legend`` adds the key of the start picture's marks."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    lines = textwrap.wrap(title, width=max(30, image.shape[1] // 7))
    head = 16 * len(lines) + 8  # pixels above the image
    figure = plt.figure(figsize=(image.shape[1] / 100, (image.shape[0] + head) / 100), dpi=100)
    axis = figure.add_axes((0, 0, 1, image.shape[0] / (image.shape[0] + head)))
    axis.imshow(image)
    axis.set_axis_off()
    figure.suptitle("\n".join(lines), fontsize=9, y=0.995, va="top")
    if legend:
        handles = [
            Line2D([], [], color=PATH_RGBA[:3], lw=3, label="planned gripper path"),
            Patch(facecolor=GOAL_RGBA[:3], alpha=0.6, label="goal of the held object"),
        ]
        axis.legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.85)
    path = Path(path)
    try:
        save_figure(figure, path, dpi=100)
    finally:
        plt.close(figure)
    return path


_GL_CONTEXTS = threading.local()  # each thread's offscreen OpenGL context, made on first use


def _current_gl_context():
    """This thread's offscreen OpenGL context, made current (made once per thread and freed
    at exit: a new context costs about six times a model's rendering context).  A context
    is current in one thread at a time, so each thread that renders has its own."""
    context = getattr(_GL_CONTEXTS, "context", None)
    if context is None:
        import atexit

        from mujoco import gl_context

        context = _GL_CONTEXTS.context = gl_context.GLContext(WIDTH, HEIGHT)
        atexit.register(context.free)
    context.make_current()
    return context


class Offscreen:
    """``mujoco.Renderer``'s RGB rendering of one model, on the process's one OpenGL
    context (:func:`_current_gl_context`) instead of a new context per renderer.

    Parameters
    ----------
    model : mujoco.MjModel
    height, width : int
        The picture's size in pixels, within the model's offscreen buffer.
    """

    def __init__(self, model, height: int, width: int):
        from ._backend import import_mujoco

        mujoco = self.mujoco = import_mujoco()
        self.model, self.size = model, (height, width)
        self.scene = mujoco.MjvScene(model=model, maxgeom=10000)
        self.option = mujoco.MjvOption()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        _current_gl_context()
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.context)
        self.context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR

    def update_scene(self, data, camera) -> None:
        """The scene of ``data`` seen by ``camera`` (a ``mujoco.MjvCamera``)."""
        mujoco = self.mujoco
        mujoco.mjv_updateScene(
            self.model, data, self.option, None, camera, mujoco.mjtCatBit.mjCAT_ALL.value,
            self.scene,
        )  # fmt: skip

    def render(self) -> np.ndarray:
        """The picture ``(height, width, 3)`` of ``uint8``, top row first."""
        _current_gl_context()
        out = np.empty((*self.size, 3), dtype=np.uint8)
        self.mujoco.mjr_render(self.rect, self.scene, self.context)
        self.mujoco.mjr_readPixels(out, None, self.rect, self.context)
        return np.flipud(out).copy()

    def close(self) -> None:
        self.context.free()


class TrialRenderer:
    """Renders the ``on_frame`` callbacks of :func:`~._execute.execute` to images."""

    def __init__(self, case, decision, width: int = WIDTH, height: int = HEIGHT, entities=None):
        from ._backend import import_mujoco

        self.mujoco = import_mujoco()
        self.case = case
        self.decision = decision
        self.size = (height, width)
        self.images: dict[str, np.ndarray] = {}
        track = np.asarray(decision.trajectory.get(GRIPPER), dtype=float)
        self.track = track if track.ndim == 2 and np.isfinite(track).all() else None
        # one camera for both pictures, fitted to the scene and the path
        self.lookat, self.distance = fit_camera(
            scene_points(case, self.track, entities), width / height
        )

    def __call__(self, label: str, model, data) -> None:
        mujoco = self.mujoco
        renderer = Offscreen(model, *self.size)
        try:
            renderer.update_scene(data, camera=_camera(mujoco, self.lookat, self.distance))
            track = self.track
            if label == "start":
                if track is not None:
                    _add_path(mujoco, renderer.scene, track[:, :3], PATH_RGBA)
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
