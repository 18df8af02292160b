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

from ..methods import register
from ..poses import compose, inverse, pose_is_missing, relative_pose, wrap_angle, yaw_of
from ..scene import Scene
from .common import Baseline


def gaussian_product(means: np.ndarray, covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Product of ``K`` Gaussians ``(K, n)``, ``(K, n, n)``: its mean ``(n,)`` and covariance."""
    precisions = np.linalg.inv(covariances)
    covariance = np.linalg.inv(precisions.sum(axis=0))
    mean = covariance @ np.einsum("kij,kj->i", precisions, means)
    return mean, covariance


@register("tpgmm", "baseline after Calinon 2016: product of per-frame Gaussians of the goal")
class TaskParameterizedGaussian(Baseline):
    name = "tpgmm"

    def __init__(self, regularisation: float = 0.005):
        self.regularisation = regularisation

    def _fit(self) -> None:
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

    def reproduce(self, scene: Scene):
        poses = self.scene_poses(scene)
        means, covariances = [], []
        reference = None
        for j, mean, covariance, usable in zip(
            self.frames_, self.means_, self.covariances_, self.usable_, strict=True
        ):
            if not usable or pose_is_missing(poses[j]):
                continue
            A = np.eye(4)
            A[:3, :3] = Rotation.from_quat(poses[j, 3:]).as_matrix()
            frame_yaw = yaw_of(poses[j, 3:])
            mu = A @ mean + np.concatenate([poses[j, :3], [frame_yaw]])
            reference = mu[3] if reference is None else reference
            mu[3] = reference + wrap_angle(mu[3] - reference)
            means.append(mu)
            covariances.append(A @ covariance @ A.T)
        k = self.nearest_in_robot_frame(poses, among=self.moving_seen_)
        g = self.entity_index_[self.gripper_]
        if not means:
            return self.decide(scene, poses, k, self.end_poses_[k, g])
        mean, _ = gaussian_product(np.array(means), np.array(covariances))
        m = self.entity_index_[self.moving_]
        demo_end = self.end_poses_[k, m]
        tilt = Rotation.from_euler("z", -yaw_of(demo_end[3:])) * Rotation.from_quat(demo_end[3:])
        rotation = Rotation.from_euler("z", mean[3]) * tilt
        moving_goal = np.concatenate([mean[:3], rotation.as_quat()])
        if self.moving_ == self.gripper_:
            return self.decide(scene, poses, k, moving_goal)
        _, grasp = self.held_grasp(poses)
        if grasp is None:
            return self.decide(scene, poses, k, self.end_poses_[k, g])
        return self.decide(scene, poses, k, compose(moving_goal, inverse(grasp)))
