"""Leave-one-out on a whole task (imitrec.evaluation.task_leave_one_out), through
``imitrec leave-one-out``: per step, the plan from the others against the held-out
recording -- goal error and whether the step's object was right -- and the whole task."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from factories import write_demonstrations
from taskfactory import pick_and_place, stopped_at
from test_leave_one_out import run

from imitrec.evaluation.task_leave_one_out import task_leave_one_out


@pytest.fixture(scope="module")
def task_file(tmp_path_factory):
    """Six whole pick-and-place demonstrations, the sixth stopped while carrying the cup."""
    demos = pick_and_place(np.random.default_rng(51), n=6)
    recordings = list(demos.demonstrations)
    recordings[5] = stopped_at(recordings[5], 40)
    path = tmp_path_factory.mktemp("loo") / "task.json"
    return write_demonstrations(path, replace(demos, demonstrations=recordings))


def test_every_step_is_checked_against_the_held_out_recording(capsys, task_file):
    code, out, err = run(
        capsys, "leave-one-out", task_file, "--methods", "robust,nearest", "--json",
        "--tolerance", 0.01,
    )  # fmt: skip
    assert code == 0, err
    document = json.loads(out)
    assert document["task"] is True
    assert [(s["step"], s["kind"], s["grip"]) for s in document["steps"]] == [
        (1, "reach", "close"), (2, "carry", "open"), (3, "reach", None)
    ]  # fmt: skip
    robust, nearest = document["results"]
    assert robust["method"] == "robust" and len(robust["trials"]) == 6
    for trial in robust["trials"][:5]:
        reach, carry, withdraw = trial["steps"]
        # where the person grasped, what the person grasped
        assert reach["error"] < 0.005 and reach["object"] == reach["expected_object"] == "cup"
        assert carry["object"] == carry["expected_object"] == "cup" and carry["object_right"]
        assert carry["held_error"] < 0.005  # the cup where the person put it
        assert withdraw["object"] is None and withdraw["expected_object"] is None
        assert trial["error"] == withdraw["error"] and trial["objects_right"]
    # the one that stops while carrying is checked on the step it shows
    stopped = robust["trials"][5]
    assert [s["step"] for s in stopped["steps"]] == [1]
    assert robust["steps_checked"] == 16 and robust["objects_right"] == 16
    assert robust["within_tolerance"] >= 14
    # replaying the nearest demonstration misses the cup: the check can fail
    assert np.median([t["steps"][0]["error"] for t in nearest["trials"]]) > 0.05
    assert nearest["within_tolerance"] < robust["within_tolerance"]


def test_the_table_names_each_step_and_the_whole_task(capsys, task_file):
    code, out, err = run(capsys, "leave-one-out", task_file, "--methods", "robust")
    assert code == 0, err
    text = " ".join(out.split())
    assert "a whole task" in text
    assert "demo-01 │ 1 reach, close │" in text and "demo-01 │ 2 carry, open │" in text
    assert "demo-01 │ whole task │" in text and "objects right │ │ 16/16" in text


def test_a_plan_that_cannot_be_made_is_said_so():
    # two whole recordings, two stopped while carrying: without one of the whole ones,
    # step 2 would be learnt from one recording: the paper's method makes no plan, named;
    # robust learns it from that one (ties decided by contact) and checks every step
    demos = pick_and_place(np.random.default_rng(52), n=4)
    whole, stopping = demos.demonstrations[:2], demos.demonstrations[2:]
    recordings = replace(demos, demonstrations=[*whole, *(stopped_at(d, 40) for d in stopping)])
    result = task_leave_one_out(recordings, "paper")
    first = result.trials[0]
    assert first.steps == [] and "would be learnt from it alone" in first.problem
    assert first.error == float("inf") and not first.objects_right
    assert [len(t.steps) for t in result.trials] == [0, 0, 1, 1]
    result = task_leave_one_out(recordings, "robust")
    first = result.trials[0]
    assert [s.step for s in first.steps] == [1, 2, 3] and all(s.object_right for s in first.steps)
    assert first.error < 0.01 and [len(t.steps) for t in result.trials] == [3, 3, 1, 1]
