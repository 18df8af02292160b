"""The JSON text of decisions and plans (orjson): the same documents as the standard library's."""

from __future__ import annotations

import json

import numpy as np
import pytest
from taskfactory import pick_and_place, pick_and_place_scene
from test_cli_reproduce import DEMOS, SCENE

from imitrec.encoding import (
    DECISION_FIELDS,
    candidate_document,
    candidates_json,
    decision_document,
    decision_json,
    dumps_json,
    dumps_line,
    encoded_samples,
    plan_document,
    plan_json,
    samples_json,
    trajectory_samples,
)
from imitrec.files import load_demonstrations, load_scene
from imitrec.method.decision import CandidateRows, LazyCandidates
from imitrec.methods import make_method
from imitrec.task import Plan, Task


def document_of(result, fields=None) -> dict:
    """The document of a decision or of a plan."""
    make = plan_document if isinstance(result, Plan) else decision_document
    return make(result, fields)


def json_of(result, fields=None) -> bytes:
    return (plan_json if isinstance(result, Plan) else decision_json)(result, fields)


def stdlib(document) -> str:
    """What the commands wrote before (``json.dumps`` refusing NaN)."""
    return json.dumps(document, allow_nan=False)


@pytest.fixture(scope="module")
def decisions() -> dict:
    demos, scene = load_demonstrations(DEMOS), load_scene(SCENE)
    out = {m: make_method(m).fit(demos).reproduce(scene) for m in ("paper", "robust", "tpgmm")}
    rng = np.random.default_rng(5)
    task = Task(make_method("robust")).fit(pick_and_place(rng))
    out["plan"] = task.reproduce(pick_and_place_scene(rng))
    return out


@pytest.mark.parametrize("which", ["paper", "robust", "tpgmm", "plan"])
def test_read_back_it_is_the_document_the_standard_library_wrote(decisions, which):
    document = document_of(decisions[which])
    text = dumps_line(document)
    assert "\n" not in text
    assert json.loads(text) == json.loads(stdlib(document)) == document
    # the same keys in the same order, all the way down
    assert stdlib(json.loads(text)) == stdlib(document)
    assert dumps_line(document) == text  # the same document, the same text


def test_every_number_reads_back_to_the_same_double():
    values = [0.1 + 0.2, 1e-320, 5e-324, 1e22, -0.0, 1 / 3, 2.0**-1074, 1.7976931348623157e308]
    assert json.loads(dumps_line(values)) == values
    assert [np.signbit(v) for v in json.loads(dumps_line(values))] == list(np.signbit(values))


@pytest.mark.parametrize(
    "document, place",
    [
        ({"score": float("nan")}, "score"),
        ({"goal": {"cup": {"position": [0.0, float("inf"), 1.0]}}}, r"goal\.cup\.position\[1\]"),
        ({"a": [None, {"b": -float("inf")}]}, r"a\[1\]\.b"),
        ({"a": np.float64("nan")}, "a"),
        ({"a": np.array([[1.0, 2.0], [3.0, np.nan]])}, r"a\[1\]\[1\]"),
        ([float("nan")], r"\[0\]"),
        (float("nan"), "the document"),
        (
            {"held": None, "steps": [{"t": (0.5, [1.0, np.float32("inf")])}]},
            r"steps\[0\]\.t\[1\]\[1\]",
        ),
        ({"grip": None, "a": [{"b": np.array([1.0, np.nan])}]}, r"a\[0\]\.b\[1\]"),
    ],
)
def test_numbers_that_are_not_finite_are_refused_naming_the_place(document, place):
    with pytest.raises(ValueError, match=place + ": a number that is not finite"):
        dumps_line(document)
    with pytest.raises(ValueError):  # as the standard library refused them
        stdlib(json.loads(json.dumps(document, default=lambda a: a.tolist())))


def test_nulls_numpy_scalars_and_arrays():
    document = {"held": None, "n": np.int64(3), "x": np.float32(0.5), "a": np.arange(3.0)}
    assert json.loads(dumps_line(document)) == {"held": None, "n": 3, "x": 0.5, "a": [0, 1, 2]}


def test_a_plans_own_nulls_are_not_taken_for_numbers_that_are_not_finite():
    document = {"held": None, "grip": None, "steps": [{"goal": [0.5, np.float64(1.5)], "a": ()}]}
    assert json.loads(dumps_line(document))["steps"][0]["goal"] == [0.5, 1.5]


def test_text_that_is_not_ascii_is_utf8():
    document = {"binding": {"X": "Untersetzer-ä"}, "what": "\u2028"}
    assert json.loads(dumps_line(document)) == document


@pytest.mark.parametrize("which", ["robust", "plan"])
def test_fields_keep_the_documents_order_and_nothing_else(decisions, which):
    full = document_of(decisions[which])
    compact = document_of(decisions[which], ["score", "goal", "template"])
    top = [k for k in full if k in ("template", "score", "goal")]
    assert [k for k in compact if k != "steps"] == top
    assert all(compact[k] == full[k] for k in top)
    if which == "plan":
        for step, whole in zip(compact["steps"], full["steps"], strict=True):
            assert list(step) == ["step", "template", "score", "goal", "held", "grip"]
            assert all(step[k] == whole[k] for k in step)


def test_a_compact_decision_does_not_map_the_trajectory(decisions):
    demos, scene = load_demonstrations(DEMOS), load_scene(SCENE)
    decision = make_method("robust").fit(demos).reproduce(scene)
    decision_document(decision, ["goal", "binding"])
    assert decision.trajectory._items is None and decision.candidates._items is None
    assert decision_document(decision, DECISION_FIELDS) == decision_document(decision)


def random_numbers(rng, shape) -> np.ndarray:
    """Doubles of every kind: random bit patterns (finite), ordinary and round values."""
    bits = rng.integers(0, 2**63, size=shape, dtype=np.uint64).view(np.float64)
    bits = np.where(np.isfinite(bits), bits, 0.5) * rng.choice([-1.0, 1.0], size=shape)
    ordinary = rng.normal(0.0, 1.0, shape) * 10.0 ** rng.integers(-8, 9, shape)
    pick = rng.integers(0, 4, shape)
    round_ = np.round(ordinary, 2)
    return np.choose(pick, [bits, ordinary, round_, np.zeros(shape) * rng.choice([-1.0, 1.0])])


@pytest.mark.parametrize("seed", range(30))
def test_samples_are_written_from_arrays_as_from_their_dicts(seed):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 60))
    names = ["gripper", "cup", "Untersetzer-ä", 'a "quoted" 100% \\ name', "\u2028"]
    chosen = [str(n) for n in rng.choice(names, size=int(rng.integers(1, 4)), replace=False)]
    times = random_numbers(rng, (count,))
    tracks = {name: random_numbers(rng, (count, 7)) for name in chosen}
    if seed % 3 == 0:  # not float64, not contiguous
        float32 = rng.normal(0.0, 1.0, (count, 7)).astype(np.float32)
        tracks[chosen[0]] = np.asfortranarray(float32)
    expected = dumps_line(trajectory_samples(times, tracks)).encode("utf-8")
    assert samples_json(times, tracks) == expected
    assert dumps_line({"trajectory": encoded_samples(times, tracks)}) == dumps_line(
        {"trajectory": trajectory_samples(times, tracks)}
    )


@pytest.mark.parametrize(
    "times, tracks",
    [
        (np.arange(3.0), {"gripper": np.array([[0.0] * 7, [np.nan] * 7, [1.0] * 7])}),
        (np.array([0.0, np.inf]), {"gripper": np.zeros((2, 7))}),
        (np.arange(3.0), {"gripper": np.zeros((2, 7))}),  # shapes that do not match
        (np.arange(3.0), {"gripper": np.zeros((3, 6))}),
        (np.arange(0.0), {"gripper": np.zeros((0, 7))}),  # nothing to cut apart
        (np.arange(3.0), {}),
    ],
)
def test_samples_the_arrays_cannot_give_are_left_to_the_dicts(times, tracks):
    assert samples_json(times, tracks) is None
    try:
        expected: object = dumps_line({"trajectory": trajectory_samples(times, tracks)})
    except ValueError as error:  # refused as before, at its place
        expected = str(error)
    try:
        got: object = dumps_line({"trajectory": encoded_samples(times, tracks)})
    except ValueError as error:
        got = str(error)
    assert got == expected


@pytest.mark.parametrize("which", ["paper", "robust", "tpgmm", "plan"])
@pytest.mark.parametrize("fields", [None, ("goal",), ("trajectory", "score")])
def test_a_documents_json_is_the_text_of_its_dict(decisions, which, fields):
    decision = decisions[which]
    assert json_of(decision, fields) == dumps_line(document_of(decision, fields)).encode("utf-8")


def hand_made_rows(entropy: float = 0.25) -> CandidateRows:
    """Three candidates of two templates over three features, one bound by a rule."""
    parts = [
        ("place", {"gripper": "gripper", "X": "coaster"}, 3, [0, 2], ["near"]),
        ("place", None, 3, [1, 2], []),  # bound by a rule in the scene
        ("reach", {"gripper": "gripper"}, 2, [2], []),
    ]
    return CandidateRows(
        names=["d_x", "d_y", 'a "quoted" name'],
        entropy=np.array([entropy, -1.5e-7, 3.0]),
        fallback=np.array([False, True, False]),
        score=np.array([0.1 + 0.2, -2.0, 1e22]),
        log_likelihood=np.array([-1 / 3, -4.0, 0.0]),
        order=np.array([2, 0, 1]),
        parts=parts,
        bind=lambda c: ({"gripper": "gripper", "X": "red_cup"}, {"X": "color=red"}),
    )


def test_candidates_written_from_their_arrays_are_the_text_of_their_documents():
    rows = hand_made_rows()
    expected = dumps_json([candidate_document(c) for c in rows.scores()])
    assert candidates_json(rows) == expected
    assert json.loads(expected)[2]["rules"] == {"X": "color=red"}
    assert candidates_json(hand_made_rows(entropy=float("inf"))) is None  # left to the dicts
    lazy = LazyCandidates(hand_made_rows)
    assert lazy.rows() is not None and list(lazy) == rows.scores()
    assert LazyCandidates(lambda: [1, 2]).rows() is None
