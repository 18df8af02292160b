"""Steps by role (imitrec.task.roles), through the command line: demonstrations that take
the objects in different orders -- the red block onto the red pad first, or the blue one --
are lined up by what each step does."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from factories import write_demonstrations, write_scene
from taskfactory import ON_PAD, two_blocks, two_blocks_scene, two_nuts, two_nuts_scene
from test_cli_reproduce import run

from imitrec.files import load_scene
from imitrec.poses import compose
from imitrec.task import Task, task_events
from imitrec.task.roles import align_roles


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Four demonstrations red block first, two blue first; a new scene."""
    folder = tmp_path_factory.mktemp("roles")
    demos = write_demonstrations(
        folder / "demos.json", two_blocks(np.random.default_rng(5), "rrbrrb")
    )
    scene = write_scene(folder / "scene.json", two_blocks_scene(np.random.default_rng(9)))
    return demos, scene


def test_orders_that_differ_line_up_and_each_block_goes_onto_its_pad(capsys, files):
    demos, scene = files
    code, out, err = run(capsys, "reproduce", demos, scene)
    assert code == 0, err
    steps = json.loads(out)["steps"]
    assert [s["held"] for s in steps] == [None, "red_block", None, "blue_block", None]
    given = load_scene(scene)
    for step, colour in ((steps[1], "red"), (steps[3], "blue")):
        placed = np.array(step["goal"][f"{colour}_block"]["position"])
        assert np.linalg.norm(placed - compose(given.poses[f"{colour}_pad"], ON_PAD)[:3]) < 0.005
    # the reaches close on the block carried next
    for step, colour in ((steps[0], "red"), (steps[2], "blue")):
        assert step["binding"]["X"] == f"{colour}_block"


def test_explain_says_which_demonstrations_were_lined_up(capsys, files):
    demos, scene = files
    code, out, _ = run(capsys, "reproduce", demos, scene, "--explain")
    text = " ".join(out.split())
    assert code == 0
    assert (
        "'demo-03' takes the objects in another order: 'blue_block' plays 'red_block''s part, "
        "'red_block' plays 'blue_block''s part, 'blue_pad' plays 'red_pad''s part" in text
    )
    assert "'demo-06' takes the objects in another order" in text
    assert "'demo-01' takes" not in text


def test_nuts_taken_in_either_order_by_two_robots_each_go_onto_their_fixed_peg(tmp_path, capsys):
    """NutAssembly as recorded: two demonstrations take the square nut first (the
    Sawyers), one the round nut (the Panda), the two nuts of one category told apart by
    their shape, the pegs fixed to the table (the same pose in every demonstration, so
    a nut's goal is as predictable relative to its peg as to the robot or to the other
    peg).  Each robot's recordings are imported on their own and joined; the plan for a
    new scene puts each nut on its own peg."""
    demos = two_nuts(np.random.default_rng(5), "ssr")
    sawyer = write_demonstrations(
        tmp_path / "sawyer.json", replace(demos, demonstrations=demos.demonstrations[:2])
    )
    panda = write_demonstrations(
        tmp_path / "panda.json", replace(demos, demonstrations=demos.demonstrations[2:])
    )
    joined = tmp_path / "nuts.json"
    code, _, err = run(capsys, "join", sawyer, panda, "-o", joined)
    assert code == 0, err
    scene = write_scene(tmp_path / "scene.json", two_nuts_scene(np.random.default_rng(9)))
    code, out, err = run(capsys, "reproduce", joined, scene, "--explain")
    text = " ".join(out.split())
    assert code == 0, err
    assert (
        "'demo-03' takes the objects in another order: 'round_nut' plays 'square_nut''s part"
        in text
    )
    code, out, err = run(capsys, "reproduce", joined, scene)
    steps = json.loads(out)["steps"]
    assert [s["held"] for s in steps] == [None, "square_nut", None, "round_nut", None]
    given = load_scene(scene)
    for step, shape in ((steps[1], "square"), (steps[3], "round")):
        placed = np.array(step["goal"][f"{shape}_nut"]["position"])
        assert np.linalg.norm(placed - compose(given.poses[f"{shape}_peg"], ON_PAD)[:3]) < 0.005
    for step, shape in ((steps[0], "square"), (steps[2], "round")):
        assert step["binding"]["X"] == f"{shape}_nut"
    # leave-one-out: the Panda's recording (round nut first) is planned square first
    # from the two Sawyers', and each nut's grasp and placement compared with the
    # Panda's own
    code, out, err = run(capsys, "leave-one-out", joined, "--methods", "robust", "--json")
    assert code == 0, err
    (robust,) = json.loads(out)["results"]
    panda = robust["trials"][2]
    assert [s["person_step"] for s in panda["steps"]] == [3, 4, 1, 2]  # the withdrawal: not
    assert all(s["object_right"] for t in robust["trials"] for s in t["steps"])
    assert max(s["error"] for t in robust["trials"] for s in t["steps"][:4]) < 0.01
    assert [s["person_step"] for s in robust["trials"][0]["steps"]] == [1, 2, 3, 4, 5]


def test_by_name_the_steps_would_not_line_up():
    # what the roles fix: learnt by name, step 2 holds nothing and misses the pad
    demos = two_blocks(np.random.default_rng(5), "rrbrrb")
    scene = two_blocks_scene(np.random.default_rng(9))
    import imitrec.task.task as task_module

    lined_up = Task("robust").fit(demos)
    assert lined_up.held_[1] == {"gripper": "red_block"}
    original = task_module.align_roles
    try:
        task_module.align_roles = lambda demos, events: (demos, [])
        by_name = Task("robust").fit(demos)
    finally:
        task_module.align_roles = original
    assert by_name.held_[1] == {"gripper": None}
    target = compose(scene.poses["red_pad"], ON_PAD)[:3]
    goal = by_name.reproduce(scene).steps[1].decision.goal["gripper"][:3]
    assert np.linalg.norm(goal - target) > 0.05


def test_one_order_is_left_as_it_is():
    demos = two_blocks(np.random.default_rng(6), "rrrr")
    same, alignments = align_roles(demos, task_events(demos))
    assert same is demos and alignments == []


def test_a_part_of_another_category_is_not_played():
    # a demonstration that carries a pad where the others carry a block is not lined up
    demos = two_blocks(np.random.default_rng(5), "rrb")
    odd = demos.demonstrations[2]
    poses = dict(odd.poses)
    poses["blue_block"], poses["blue_pad"] = odd.poses["blue_pad"], odd.poses["blue_block"]
    demos.demonstrations[2] = type(odd)(odd.name, odd.times, poses, odd.openings)
    _, (alignment,) = align_roles(demos, task_events(demos))
    assert alignment.parts == {} and "another category" in alignment.problem
