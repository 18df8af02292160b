"""Pictures and short videos of robosuite episodes, rendered offscreen.

:class:`Recorder` is an :class:`~.execute.Executor` frame callback: it keeps a
still at the start and end of every step (one panel each, like ``paper --physics``'s
pictures) and, for a video, every :data:`VIDEO_EVERY`-th control step.  The video
is written with OpenCV's MP4 encoder (``cv2``, which robosuite needs anyway); where
no encoder can be opened there is no video and :meth:`save_video` says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

WIDTH, HEIGHT = 320, 240
VIDEO_EVERY = 2
CAMERA = "agentview"


def render(env, width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """The offscreen picture ``(H, W, 3)`` of robosuite's agentview camera, upright."""
    return env.sim.render(width=width, height=height, camera_name=CAMERA)[::-1]


class Recorder:
    """Stills at the steps' starts and ends, and video frames.

    Parameters
    ----------
    video : bool
        Keep video frames too.
    """

    def __init__(self, video: bool = False):
        self.video = video
        self.stills: list[tuple[str, np.ndarray]] = []
        self.frames: list[np.ndarray] = []
        self.count = 0

    def __call__(self, label: str, env) -> None:
        if label:
            self.stills.append((label, render(env)))
            return
        self.count += 1
        if self.video and self.count % VIDEO_EVERY == 0:
            self.frames.append(render(env))

    def save_panels(self, path: Path, title: str) -> Path:
        """One row of the stills, titled, as PNG."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        count = max(1, len(self.stills))
        figure, axes = plt.subplots(1, count, figsize=(2.2 * count, 2.0), squeeze=False)
        for axis, (label, image) in zip(axes[0], self.stills, strict=False):
            axis.imshow(image)
            axis.set_title(label, fontsize=8)
            axis.axis("off")
        for axis in axes[0][len(self.stills) :]:
            axis.axis("off")
        figure.suptitle(title, fontsize=9)
        figure.tight_layout()
        figure.savefig(path, dpi=100)
        plt.close(figure)
        return path

    def save_video(self, path: Path, fps: float = 10.0) -> Path | None:
        """The video frames as MP4; None if there are none or no encoder opens."""
        if not self.frames:
            return None
        try:
            import cv2
        except ImportError:
            return None
        height, width = self.frames[0].shape[:2]
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
        if not writer.isOpened():
            return None
        for frame in self.frames:
            writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
        writer.release()
        return path if path.exists() and path.stat().st_size > 0 else None
