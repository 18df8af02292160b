"""Resting heights: objects that lie on one surface, their heights fused in a new scene.

A marker reading of an object lying on the table has the camera's noise (3 mm per
axis in the simulator), and a grasp that must close within a few millimetres of a
flat object (a fork) misses when the reading is off.  But the objects that rest on
one surface keep the same heights relative to one another in every demonstration
(the fork 1 cm tall, the plate 2 cm, the cup 10 cm, all on the table), wherever the
table is.  So in a new scene each of them says where the surface is, and the
surface, estimated from all of them, says how high each one lies: the heights are
fused, and each object's height error shrinks with the number of objects.

Learnt per step of a whole task (:class:`RestingHeights`, from the step's samples of
every demonstration; "height" is ``z`` of the file's frame, up for a robot's torso
and for the simulator):

1. For every object (not an end effector, not the held object of the step) seen in
   every demonstration, its height ``z_{i,d}`` in demonstration ``d`` is the median
   over the step's samples, and one reading's noise ``sigma_i`` is the robust
   standard deviation (1.4826 MAD) of the samples about those medians.
2. The objects' common level in demonstration ``d`` is ``L_d``, the mean of their
   heights; object ``i`` lies ``h_i = mean_d (z_{i,d} - L_d)`` above it, give or take
   ``s_i`` (the standard deviation of ``z_{i,d} - L_d - h_i`` over the demonstrations).
3. An object rests with the others if its relation is known at least twice better
   than one reading tells (``s_i <= sigma_i / 2``); the worst object is dropped
   until every one left does.  At least two must remain, else nothing is learnt
   (and nothing changes).

Fused in a new scene (:meth:`RestingHeights.fuse`): each member seen says the level
is ``u_i = z_i - h_i``; the level ``L`` is their mean weighted by
``1 / (sigma_i^2 + s_i^2)``, the member farthest from it dropped while it lies more
than three of its standard deviations away (an object put on a box, a reading gone
wrong); with two or more left, each of them is set to ``z_i = L + h_i``.  Positions
across the table and orientations are kept as read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..scene import DemonstrationSet, Scene

MAD_TO_SIGMA = 1.4826
"""A normal distribution's standard deviation per median absolute deviation."""
KNOWN_BETTER = 0.5
"""A member's relation spread at most this fraction of one reading's noise."""
OUTLIER = 3.0
"""A member more than this many standard deviations from the level is not fused."""


@dataclass(frozen=True)
class RestingHeights:
    """Objects that rest on one surface in a step, and their heights above it.

    Attributes
    ----------
    names : tuple of str
        The members, in the demonstrations' declaration order.
    offsets : ndarray, shape (M,)
        ``h_i``: each member's height above the common level (the file's length unit).
    spread : ndarray, shape (M,)
        ``s_i``: how much that height varied over the demonstrations.
    noise : ndarray, shape (M,)
        ``sigma_i``: one reading's noise of the member's height.
    """

    names: tuple[str, ...]
    offsets: np.ndarray
    spread: np.ndarray
    noise: np.ndarray

    @classmethod
    def learn(
        cls, demonstrations: DemonstrationSet, exclude: set[str] | frozenset[str] = frozenset()
    ) -> RestingHeights | None:
        """The objects resting together in ``demonstrations`` (one step of every
        demonstration), or None if fewer than two do.

        Parameters
        ----------
        demonstrations : DemonstrationSet
        exclude : set of str
            Objects not to consider (the step's held object).
        """
        demos = demonstrations.demonstrations
        if len(demos) < 2:
            return None
        names = [
            name
            for name, entity in demonstrations.entities.items()
            if entity.kind == "object"
            and name not in exclude
            and all(name in d.poses and np.isfinite(d.poses[name][:, 2]).any() for d in demos)
        ]
        if len(names) < 2:
            return None
        heights = np.empty((len(demos), len(names)))
        deviations: list[list[np.ndarray]] = [[] for _ in names]
        for d, demo in enumerate(demos):
            for i, name in enumerate(names):
                z = demo.poses[name][:, 2]
                z = z[np.isfinite(z)]
                heights[d, i] = np.median(z)
                deviations[i].append(np.abs(z - heights[d, i]))
        noise = np.array([MAD_TO_SIGMA * np.median(np.concatenate(dev)) for dev in deviations])
        members = list(range(len(names)))
        while len(members) >= 2:
            z = heights[:, members]
            level = z.mean(axis=1, keepdims=True)
            offsets = (z - level).mean(axis=0)
            residual = z - level - offsets
            spread = np.sqrt((residual**2).sum(axis=0) / (len(demos) - 1))
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(noise[members] > 0, spread / noise[members], np.inf)
            worst = int(np.argmax(ratio))
            if ratio[worst] <= KNOWN_BETTER:
                return cls(tuple(names[i] for i in members), offsets, spread, noise[members].copy())
            members.pop(worst)
        return None

    def fuse(self, scene: Scene) -> Scene:
        """``scene`` with the heights of the members it shows fused (see the module
        docstring); the same scene if fewer than two of them agree."""
        poses = scene.poses
        heights = np.array([poses[name][2] if name in poses else np.nan for name in self.names])
        seen = np.flatnonzero(np.isfinite(heights))
        if len(seen) < 2:
            return scene
        levels = heights[seen] - self.offsets[seen]
        variance = self.noise[seen] ** 2 + self.spread[seen] ** 2
        keep = np.ones(len(seen), dtype=bool)
        while keep.sum() >= 2:
            weights = np.where(keep, 1.0 / np.fmax(variance, 1e-300), 0.0)
            level = float((weights * levels).sum() / weights.sum())
            distance = np.where(keep, np.abs(levels - level) / np.sqrt(variance), -np.inf)
            worst = int(np.argmax(distance))
            if distance[worst] <= OUTLIER:
                fused = dict(poses)
                for j in seen[keep].tolist():
                    pose = np.array(fused[self.names[j]], dtype=float)
                    pose[2] = level + self.offsets[j]
                    fused[self.names[j]] = pose
                return replace(scene, poses=fused)
            keep[worst] = False
        return scene
