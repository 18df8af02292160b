"""``tpgmm``: a task-parameterized Gaussian model of the goal, after Calinon (2016).

Every entity the demonstrations and the scene share (objects, the robot frame) is
a candidate *task frame* ``j`` with orientation ``A_j`` and origin ``b_j``.  In each
frame, the end state of the moving entity (the held object if the gripper holds
one, else the gripper) -- its position and yaw -- is modelled by one Gaussian
``N(mu_j, Sigma_j)`` fitted to the demonstrations' ends expressed in that frame
(Calinon, "A tutorial on task-parameterized movement learning and retrieval",
Intelligent Service Robotics 2016, Eq. 1-5 with one component at the end point).
For a new scene each Gaussian is carried into the robot frame,
``mu_j' = A_j mu_j + b_j`` and ``Sigma_j' = A_j Sigma_j A_j^T``, and the goal is the
mean of their product:

.. math:: \\hat\\Sigma = (\\sum_j \\Sigma_j'^{-1})^{-1}, \\quad
          \\hat\\mu = \\hat\\Sigma \\sum_j \\Sigma_j'^{-1} \\mu_j'

Frames in which the end varied little dominate.  Covariances are regularised by
adding ``(regularisation)^2`` to their diagonal (metres for positions, radians for
yaw), as the tutorial recommends.  The trajectory is the nearest demonstration's
(robot frame) among those that end with the moving entity seen, warped to the goal.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..method.parameters import Bound, Parameter
from ..method.reproduction import grasp_in_scene
from ..poses import (
    compose,
    inverse,
    matrix_from_quat,
    pose_is_missing,
    relative_pose,
    wrap_angle,
    yaw_of,
)
from .common import Baseline


def gaussian_product(
    means: np.ndarray, covariances: np.ndarray, shown: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Product of ``K`` Gaussians ``(..., K, n)``, ``(..., K, n, n)``: its mean ``(..., n)``
    and covariance ``(..., n, n)``.

    ``shown`` ``(..., K)``, if given, keeps only those Gaussians (each batch needs one).
    """
    precisions = np.linalg.inv(covariances)
    if shown is not None:
        precisions = np.where(shown[..., None, None], precisions, 0.0)
    covariance = np.linalg.inv(precisions.sum(axis=-3))
    weighted = (precisions @ means[..., None]).sum(axis=-3)  # (..., n, 1)
    mean = (covariance @ weighted)[..., 0]
    return mean, covariance


#: The regularisation's declaration: a positive length (a covariance of two equal ends
#: is singular without it).
REGULARISATION = Parameter(
    "regularisation", 0.005, 0.005, "baseline", "number",
    Bound(0.0, 1e6, low_open=True, unit="(length unit)"),
    "Added squared to the diagonal of every frame's covariance",
)  # fmt: skip


class TaskParameterizedGaussian(Baseline):
    name = "tpgmm"

    def __init__(self, *, regularisation: float = 0.005):
        self.regularisation = regularisation

    def _fit(self) -> None:
        problem = REGULARISATION.problem(self.regularisation)  # as WhatToImitate's ranges
        if problem:
            raise InputError("regularisation", "", problem)
        held = self.held_.get(self.gripper_)
        self.moving_ = held or self.gripper_
        m = self.entity_index_[self.moving_]
        end = self.end_poses_
        # the demonstrations that end with the moving entity seen: only these can give its
        # end's tilt (a held object may be another one in each demonstration, or unseen)
        self.moving_seen_ = ~pose_is_missing(end[:, m])
        self.frames_ = [
            j
            for j, name in enumerate(self.entity_names_)
            if name not in (self.gripper_, self.moving_)
            and self.demonstrations_.entity(name).kind != "end_effector"
        ]
        self.means_, self.covariances_, self.usable_ = [], [], []
        for j in self.frames_:
            rel = relative_pose(end[:, m], end[:, j])  # (D, 7)
            ok = ~pose_is_missing(rel)
            if ok.sum() < 2:
                self.usable_.append(False)
                self.means_.append(np.zeros(4))
                self.covariances_.append(np.eye(4))
                continue
            yaw = yaw_of(rel[ok, 3:])
            centre = np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())
            data = np.column_stack([rel[ok, :3], centre + wrap_angle(yaw - centre)])
            covariance = np.cov(data, rowvar=False) + self.regularisation**2 * np.eye(4)
            self.means_.append(data.mean(axis=0))
            self.covariances_.append(covariance)
            self.usable_.append(True)

    def goals(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest demonstrations ``(M,)`` and the gripper goals ``(M, 7)`` of ``M``
        scenes: the mean of the product of every frame's Gaussian the scene shows
        (one batch per frame), the tilt of the nearest demonstration's end."""
        m_scenes = len(poses)
        g, m = self.entity_index_[self.gripper_], self.entity_index_[self.moving_]
        nearest = self.nearest_in_robot_frame_many(poses, among=self.moving_seen_)
        fallback = self.end_poses_[nearest, g]
        frames = [j for j, usable in zip(self.frames_, self.usable_, strict=True) if usable]
        if not frames:
            return nearest, fallback
        chosen = [self.frames_.index(j) for j in frames]
        shown = ~pose_is_missing(poses[:, frames])  # (M, K)
        frame_poses = np.where(shown[..., None], poses[:, frames], [0, 0, 0, 0, 0, 0, 1.0])
        A = np.zeros((m_scenes, len(frames), 4, 4))
        A[..., :3, :3] = matrix_from_quat(frame_poses[..., 3:])
        A[..., 3, 3] = 1.0
        means = np.array([self.means_[c] for c in chosen])  # (K, 4)
        covariances = np.array([self.covariances_[c] for c in chosen])  # (K, 4, 4)
        origin = np.concatenate([frame_poses[..., :3], yaw_of(frame_poses[..., 3:])[..., None]], -1)
        mu = (A @ means[None, :, :, None])[..., 0] + origin  # (M, K, 4)
        # yaws on the branch of the first frame shown
        first = shown.argmax(axis=1)
        reference = mu[np.arange(m_scenes), first, 3][:, None]
        mu[..., 3] = reference + wrap_angle(mu[..., 3] - reference)
        carried = A @ covariances[None] @ np.swapaxes(A, -1, -2)  # (M, K, 4, 4)
        carried[~shown] = np.eye(4)
        any_shown = shown.any(axis=1)  # the others keep the fallback (their product unused)
        mean, _ = gaussian_product(mu, carried, shown | ~any_shown[:, None])
        demo_end = self.end_poses_[nearest, m]
        tilt = Rotation.from_euler("z", -yaw_of(demo_end[:, 3:])[:, None]) * Rotation.from_quat(
            demo_end[:, 3:]
        )
        rotation = Rotation.from_euler("z", mean[:, 3:4]) * tilt
        moving_goal = np.concatenate([mean[:, :3], rotation.as_quat()], axis=-1)
        if self.moving_ == self.gripper_:
            goals = moving_goal
        else:
            # the gripper's goal from the held object's, through its grasp in the scene
            seen = ~pose_is_missing(poses[:, m])
            goals = fallback.copy()
            if seen.any():
                grasp = grasp_in_scene(poses[seen, g], poses[seen, m])
                goals[seen] = compose(moving_goal[seen], inverse(grasp))
        return nearest, np.where(any_shown[:, None], goals, fallback)
