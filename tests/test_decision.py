"""Decisions: built on first use, the same when built, and plain when pickled."""

from __future__ import annotations

import json
import pickle

import numpy as np
from factories import place_scene

from imitrec import WhatToImitate
from imitrec.encoding import decision_document
from imitrec.method.decision import LazyCandidates, LazyTrajectory
from imitrec.method.features import FeatureTable
from imitrec.poses import matrix_from_pose


def test_lazy_parts_are_built_once_and_only_when_read():
    calls = []

    def build():
        calls.append(1)
        return {"gripper": np.zeros((2, 7))}

    trajectory = LazyTrajectory(build)
    assert calls == []
    assert list(trajectory) == ["gripper"] and len(trajectory) == 1
    assert trajectory.get("cup") is None
    assert calls == [1]
    candidates = LazyCandidates(lambda: [1, 2, 3])
    assert candidates == [1, 2, 3] and candidates[0] == 1 and len(candidates) == 3
    # pickled (sent to a worker process) as the plain containers
    assert type(pickle.loads(pickle.dumps(trajectory))) is dict
    assert pickle.loads(pickle.dumps(candidates)) == [1, 2, 3]


def test_a_decision_read_late_equals_one_read_at_once(place_demos, rng):
    model = WhatToImitate().fit(place_demos)
    scene = place_scene(rng)
    early = model.reproduce(scene)
    document = decision_document(early)  # reads the trajectory and the candidates
    late = model.reproduce(scene)
    assert late.goal.keys() == early.goal.keys()
    for name in early.goal:
        np.testing.assert_array_equal(late.goal[name], early.goal[name])
    assert json.dumps(decision_document(late)) == json.dumps(document)
    assert len(document["trajectory"]) == len(late.times)
    assert [c["template"] for c in document["candidates"]][0] == late.template
    copy = pickle.loads(pickle.dumps(late))
    assert json.dumps(decision_document(copy)) == json.dumps(document)


def test_feature_values_from_matrices_equal_those_from_poses(place_demos):
    model = WhatToImitate().fit(place_demos)
    table: FeatureTable = model.fitted_.features.table
    poses = model.fitted_.features.start_poses.copy()
    poses[0, -1] = np.nan  # a missing entity
    from_poses = table.values(poses)
    from_matrices = table.values_from_matrices(matrix_from_pose(poses))
    np.testing.assert_array_equal(np.isnan(from_poses), np.isnan(from_matrices))
    np.testing.assert_allclose(from_matrices, from_poses, atol=1e-12)
