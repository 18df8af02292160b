"""The file formats of SPEC section 3 and their validation."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from factories import place_on_coaster, place_scene, write_demonstrations

from imitrec.errors import InputError
from imitrec.files import (
    demonstrations_from_dict,
    demonstrations_to_dict,
    iter_scenes,
    load_demonstrations,
    load_scene,
    save_demonstrations,
    save_scenes,
    scene_from_dict,
    scene_to_dict,
)

POSE = {"position": [0.5, 0.0, 0.1], "orientation": [0.0, 0.0, 0.0, 1.0]}


def tiny_document() -> dict:
    """Two demonstrations of two samples, hand written."""

    def sample() -> dict:
        return {"gripper": copy.deepcopy(POSE), "cup": copy.deepcopy(POSE)}

    return {
        "format": "imitrec/demonstrations@1",
        "action": "tiny",
        "frame": "torso",
        "entities": {
            "gripper": {"kind": "end_effector"},
            "cup": {"kind": "object", "properties": {"color": "red", "size": 0.08}},
        },
        "demonstrations": [
            {
                "name": f"demo-{d}",
                "samples": [
                    {"time": 0.0, "poses": sample()},
                    {"time": 1.0, "poses": sample()},
                ],
            }
            for d in (1, 2)
        ],
    }


def scene_document() -> dict:
    return {"format": "imitrec/scene@1", "frame": "torso", "poses": {"gripper": POSE}}


def test_example_file_loads(example_demos_path):
    demos = load_demonstrations(example_demos_path)
    assert demos.frame == "torso"
    assert demos.entity_names == ["torso", "gripper", "cup", "coaster"]
    assert demos.entities["cup"].properties == {"color": "red", "category": "cup"}
    assert len(demos.demonstrations) == 6
    for demo in demos.demonstrations:
        assert np.all(np.diff(demo.times) > 0)
        assert demo.poses["gripper"].shape == (len(demo.times), 7)


def test_tiny_document_values():
    demos = demonstrations_from_dict(tiny_document(), "tiny.json")
    assert [d.name for d in demos.demonstrations] == ["demo-1", "demo-2"]
    np.testing.assert_array_equal(demos.demonstrations[0].times, [0.0, 1.0])
    np.testing.assert_array_equal(
        demos.demonstrations[1].pose_at("cup", -1), [0.5, 0, 0.1, 0, 0, 0, 1]
    )
    stacked = demos.stacked(0)
    assert stacked.shape == (2, 3, 7)
    np.testing.assert_array_equal(stacked[:, 0], [[0, 0, 0, 0, 0, 0, 1]] * 2)  # the frame


def test_quaternions_unit_to_rounding_are_normalised_on_reading():
    doc = tiny_document()
    # written to three decimals: the norm is 0.99985, within the tolerance
    doc["demonstrations"][0]["samples"][0]["poses"]["cup"]["orientation"] = [0, 0, 0.707, 0.707]
    demos = demonstrations_from_dict(doc, "tiny.json")
    q = demos.demonstrations[0].pose_at("cup", 0)[3:]
    np.testing.assert_allclose(q, [0, 0, np.sqrt(0.5), np.sqrt(0.5)])


@pytest.mark.parametrize("q", [[0, 0, 0, 2.0], [0, 0, 0.5, 0.5], [0, 0, 0, 0.998], [1e300] * 4])
def test_quaternions_far_from_unit_are_rejected(q):
    doc = tiny_document()
    doc["demonstrations"][0]["samples"][0]["poses"]["cup"]["orientation"] = q
    with pytest.raises(InputError, match=r"samples\[0\].poses.cup.orientation: not a unit q"):
        demonstrations_from_dict(doc, "tiny.json")


def test_an_entity_missing_from_a_sample_is_nan():
    doc = tiny_document()
    del doc["demonstrations"][1]["samples"][1]["poses"]["cup"]
    demos = demonstrations_from_dict(doc, "tiny.json")
    assert np.isnan(demos.demonstrations[1].pose_at("cup", 1)).all()
    assert not np.isnan(demos.demonstrations[1].pose_at("cup", 0)).any()


def test_round_trip_through_files(tmp_path, rng):
    demos = place_on_coaster(rng, n=3)
    save_demonstrations(demos, tmp_path / "demos.json")
    back = load_demonstrations(tmp_path / "demos.json")
    assert back.entity_names == demos.entity_names
    for a, b in zip(demos.demonstrations, back.demonstrations, strict=True):
        np.testing.assert_allclose(a.times, b.times)
        for name in a.poses:
            np.testing.assert_allclose(a.poses[name], b.poses[name], atol=1e-12)
    scenes = [place_scene(rng) for _ in range(3)]
    save_scenes(scenes, tmp_path / "scenes.jsonl")
    read = list(iter_scenes(tmp_path / "scenes.jsonl"))
    assert [s.where for s in read] == ["line 1", "line 2", "line 3"]
    for a, b in zip(scenes, read, strict=True):
        for name in a.poses:
            np.testing.assert_allclose(a.poses[name], b.poses[name], atol=1e-12)


def test_yaml_is_accepted(tmp_path):
    import yaml

    path = tmp_path / "demos.yaml"
    path.write_text(yaml.safe_dump(tiny_document()), encoding="utf-8")
    assert len(load_demonstrations(path).demonstrations) == 2


def test_scene_and_its_own_entities(tmp_path):
    doc = scene_document()
    doc["entities"] = {"vase": {"kind": "object", "properties": {"color": "blue"}}}
    doc["poses"]["vase"] = POSE
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    scene = load_scene(path)
    assert scene.entities["vase"].properties == {"color": "blue"}
    assert scene_to_dict(scene)["entities"] == doc["entities"]
    np.testing.assert_array_equal(scene.stacked(["torso", "gripper", "cup"])[2], np.full(7, np.nan))


def test_jsonl_skips_blank_lines_and_names_the_bad_one(tmp_path):
    path = tmp_path / "scenes.jsonl"
    good = json.dumps(scene_document())
    path.write_text(f"{good}\n\n{good}\n{{broken\n", encoding="utf-8")
    scenes = iter_scenes(path)
    assert next(scenes).where == "line 1"
    assert next(scenes).where == "line 3"
    with pytest.raises(InputError, match=r"scenes\.jsonl: line 4 column 2: broken JSON"):
        next(scenes)


# ------------------------------------------------------------------ bad input


def set_in(doc, path, value):
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return doc


SAMPLE = ["demonstrations", 0, "samples", 1]


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            [*SAMPLE, "poses", "cup", "orientation"],
            [0.0, 0.0, 0.0, 0.0],
            r"demonstrations\[0\]\.samples\[1\]\.poses\.cup\.orientation: zero quaternion",
        ),
        (
            [*SAMPLE, "poses", "cup", "position", 0],
            float("nan"),
            r"demonstrations\[0\]\.samples\[1\]\.poses\.cup\.position\[0\]: .*finite number",
        ),
        (
            [*SAMPLE, "poses", "cup", "position", 2],
            "0.1",
            r"demonstrations\[0\]\.samples\[1\]\.poses\.cup\.position\[2\]: .*valid number",
        ),
        ([*SAMPLE, "time"], True, r"demonstrations\[0\]\.samples\[1\]\.time: .*valid number"),
        ([*SAMPLE, "time"], 0.0, r"demonstrations\[0\]\.samples: times must increase"),
        (
            [*SAMPLE, "poses", "cup", "position"],
            [1.0, 2.0],
            r"demonstrations\[0\]\.samples\[1\]\.poses\.cup\.position: ",
        ),
        (
            [*SAMPLE, "poses", "plate"],
            POSE,
            r"demonstrations\[0\]\.samples\[1\]\.poses\.plate: unknown entity 'plate'",
        ),
        (["entities", "cup", "kind"], "mug", r"entities\.cup\.kind: "),
        (["entities", "gripper", "kind"], "object", r"entities: no entity of kind end_effector"),
        (["entities", "torso"], {"kind": "object"}, r"entities\.torso: .*name of the frame"),
        (["demonstrations", 1, "name"], "demo-1", r"demonstrations\[1\]\.name: duplicate name"),
        (["demonstrations", 0, "samples"], [], r"demonstrations\[0\]\.samples: "),
        (["format"], "imitrec/scene@1", r"format: not an imitrec file of this kind"),
        (["colour"], "red", r"colour: unknown field"),
    ],
)
def test_bad_demonstrations_name_the_place(path, value, message):
    doc = set_in(tiny_document(), path, value)
    with pytest.raises(InputError, match=rf"^tiny\.json: {message}"):
        demonstrations_from_dict(doc, "tiny.json")


def test_a_missing_field_is_named():
    doc = tiny_document()
    del doc["demonstrations"][0]["samples"][0]["time"]
    with pytest.raises(InputError, match=r"demonstrations\[0\]\.samples\[0\]\.time: missing field"):
        demonstrations_from_dict(doc, "tiny.json")


def test_one_demonstration_is_a_file_and_none_is_not():
    # robosuite's Panda recordings hold one demonstration each: a file of one is read
    # (imitrec join puts such files together); fitting still needs two
    doc = tiny_document()
    doc["demonstrations"] = doc["demonstrations"][:1]
    assert len(demonstrations_from_dict(doc, "tiny.json").demonstrations) == 1
    doc["demonstrations"] = []
    with pytest.raises(InputError, match=r"tiny\.json: demonstrations: "):
        demonstrations_from_dict(doc, "tiny.json")


def test_nan_literal_in_a_json_file_names_the_place(tmp_path):
    text = json.dumps(tiny_document()).replace('"time": 1.0', '"time": NaN', 1)
    path = tmp_path / "demos.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=r"demos\.json: demonstrations\[0\]\.samples\[1\]\.time: "):
        load_demonstrations(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(InputError, match=r"nothing\.json: no such file"):
        load_demonstrations(tmp_path / "nothing.json")
    with pytest.raises(InputError, match=r"is a directory"):
        load_demonstrations(tmp_path)
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "imitrec/demonstrations@1",\n "frame": }', encoding="utf-8")
    with pytest.raises(InputError, match=r"broken\.json: line 2 column 11: broken JSON"):
        load_demonstrations(broken)
    yaml_file = tmp_path / "broken.yaml"
    yaml_file.write_text("format: [unclosed\nframe: torso\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"broken\.yaml: line \d+ column \d+: broken YAML"):
        load_demonstrations(yaml_file)


def test_bad_scenes():
    doc = scene_document()
    doc["poses"]["gripper"] = {"position": [0, 0, 0], "orientation": [0, 0, 0, 0]}
    with pytest.raises(InputError, match=r"s\.json: line 3: poses\.gripper\.orientation: zero"):
        scene_from_dict(doc, "s.json", prefix="line 3")
    with pytest.raises(InputError, match=r"s\.json: format: not an imitrec file"):
        scene_from_dict(tiny_document(), "s.json")


def test_writers_leave_no_partial_file(tmp_path, rng):
    demos = place_on_coaster(rng, n=2)
    demos.demonstrations[0].times[1] = np.nan  # cannot be written as JSON nor read
    target = tmp_path / "demos.json"
    with pytest.raises(InputError, match="demonstration 'demo-01': a time beyond"):
        save_demonstrations(demos, target)
    assert list(tmp_path.iterdir()) == []


def test_documents_are_json_serialisable(rng):
    demos = place_on_coaster(rng, n=2)
    doc = demonstrations_to_dict(demos)
    assert demonstrations_from_dict(json.loads(json.dumps(doc))).entity_names == demos.entity_names


def test_factory_files_load(tmp_path, rng):
    path = write_demonstrations(tmp_path / "demos.json", place_on_coaster(rng, n=2))
    assert load_demonstrations(path).action == "place_cup_on_coaster"


def test_write_atomic_refuses_what_it_cannot_write(tmp_path):
    from imitrec.files import write_atomic

    with pytest.raises(InputError, match=r"nowhere/x\.json: cannot write"):
        write_atomic(tmp_path / "nowhere" / "x.json", "{}")
    with pytest.raises(InputError, match=r"is a directory"):
        write_atomic(tmp_path, "{}")
    write_atomic(tmp_path / "x.json", "{}\n")
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


# --------------------------------------------------------------------------- whole tasks


def test_openings_are_read_per_sample_and_written_back():
    document = tiny_document()
    for demo in document["demonstrations"]:
        demo["samples"][0]["opening"] = {"gripper": 0.08}
        demo["samples"][1]["opening"] = {"gripper": 0.01}
    demos = demonstrations_from_dict(document, "d.json")
    assert demos.has_openings
    np.testing.assert_array_equal(demos.demonstrations[0].openings["gripper"], [0.08, 0.01])
    again = demonstrations_from_dict(demonstrations_to_dict(demos), "again.json")
    np.testing.assert_array_equal(again.demonstrations[1].openings["gripper"], [0.08, 0.01])


def test_files_without_openings_have_none_and_write_none():
    demos = demonstrations_from_dict(tiny_document(), "d.json")
    assert not demos.has_openings
    written = demonstrations_to_dict(demos)
    assert all("opening" not in s for d in written["demonstrations"] for s in d["samples"])


@pytest.mark.parametrize(
    ("opening", "message"),
    [
        ({"cup": 0.1}, r"opening\.cup: 'cup' is an object, not an end_effector"),
        ({"hand": 0.1}, r"opening\.hand: unknown entity 'hand'"),
        ({"gripper": -0.01}, r"opening\.gripper: .*greater than or equal to 0"),
        ({"gripper": "wide"}, r"opening\.gripper: .*valid number"),
    ],
)
def test_bad_openings_name_their_place(opening, message):
    document = tiny_document()
    document["demonstrations"][1]["samples"][0]["opening"] = opening
    with pytest.raises(InputError, match=r"demonstrations\[1\]\.samples\[0\]\." + message):
        demonstrations_from_dict(document, "d.json")


def test_a_static_pose_is_given_once_per_demonstration():
    document = tiny_document()
    demo = document["demonstrations"][0]
    demo["static"] = {"cup": copy.deepcopy(POSE)}
    for sample in demo["samples"]:
        del sample["poses"]["cup"]
    demos = demonstrations_from_dict(document, "d.json")
    track = demos.demonstrations[0].poses["cup"]
    np.testing.assert_array_equal(track, np.tile([0.5, 0.0, 0.1, 0, 0, 0, 1], (2, 1)))
    demo["samples"][1]["poses"]["cup"] = copy.deepcopy(POSE)
    with pytest.raises(InputError, match=r"samples\[1\]\.poses\.cup: 'cup' is static"):
        demonstrations_from_dict(document, "d.json")


def test_a_scene_may_carry_the_current_opening():
    scene = scene_from_dict(
        {"format": "imitrec/scene@1", "frame": "torso", "poses": {}, "opening": {"gripper": 0.02}}
    )
    assert scene.openings == {"gripper": 0.02}
    assert scene_to_dict(scene)["opening"] == {"gripper": 0.02}


# ------------------------------------------------------------ orientation omitted


def without_orientation(doc: dict, name: str) -> dict:
    for demo in doc["demonstrations"]:
        for sample in demo["samples"]:
            sample["poses"][name].pop("orientation")
    return doc


def test_a_pose_may_omit_its_orientation():
    demos = demonstrations_from_dict(without_orientation(tiny_document(), "cup"))
    assert demos.entities["cup"].oriented is False and demos.entities["gripper"].oriented
    track = demos.demonstrations[0].poses["cup"]
    np.testing.assert_array_equal(track[:, 3:], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (2, 4)))
    # written back without orientation, read back the same
    again = demonstrations_from_dict(json.loads(json.dumps(demonstrations_to_dict(demos))))
    assert (
        "orientation"
        not in demonstrations_to_dict(demos)["demonstrations"][0]["samples"][0]["poses"]["cup"]
    )
    assert again.entities["cup"].oriented is False


def test_an_orientation_given_in_some_poses_only_is_refused():
    doc = tiny_document()
    doc["demonstrations"][1]["samples"][1]["poses"]["cup"].pop("orientation")
    with pytest.raises(InputError) as error:
        demonstrations_from_dict(doc, "d.json")
    assert str(error.value).startswith(
        "d.json: demonstrations[1].samples[1].poses.cup: no orientation, but "
        "demonstrations[0].samples[0].poses.cup gives one"
    )


@pytest.mark.parametrize(
    ("value", "message"),
    [(None, "orientation must be 4 numbers"), ([0, 0, 1], "at least 4"), ([0, 0, 0, 0], "zero")],
)
def test_a_bad_orientation_is_still_refused(value, message):
    doc = tiny_document()
    doc["demonstrations"][0]["samples"][0]["poses"]["cup"]["orientation"] = value
    with pytest.raises(InputError, match=message):
        demonstrations_from_dict(doc, "d.json")


def test_a_scene_may_omit_an_orientation():
    doc = scene_document()
    name = next(iter(doc["poses"]))
    doc["poses"][name].pop("orientation")
    scene = scene_from_dict(doc)
    assert scene.unoriented == {name}
    np.testing.assert_array_equal(scene.poses[name][3:], [0.0, 0.0, 0.0, 1.0])
    assert "orientation" not in scene_to_dict(scene)["poses"][name]


@pytest.mark.parametrize(
    ("size", "expected"), [([0.2, 0.15, 0.1], [0.2, 0.15, 0.1]), (0.05, [0.05, 0.05, 0.05])]
)
def test_size_is_a_number_or_three_and_written_back(tmp_path, size, expected):
    doc = tiny_document()
    doc["entities"]["cup"]["properties"]["size"] = size
    demos = demonstrations_from_dict(doc, "d.json")
    assert demos.entities["cup"].size.tolist() == expected
    again = demonstrations_from_dict(json.loads(json.dumps(demonstrations_to_dict(demos))))
    assert again.entities["cup"].size.tolist() == expected


@pytest.mark.parametrize("size", [[0.1, 0.2], [0.1, -0.2, 0.3], 0, "big", [0.1, "a", 0.3]])
def test_a_bad_size_names_the_place(size):
    doc = tiny_document()
    doc["entities"]["cup"]["properties"]["size"] = size
    with pytest.raises(InputError) as error:
        demonstrations_from_dict(doc, "d.json")
    assert "entities.cup.properties.size" in str(error.value)


def test_lists_are_only_for_size():
    doc = tiny_document()
    doc["entities"]["cup"]["properties"]["colour"] = [1, 2, 3]
    with pytest.raises(InputError, match="a list is allowed only for 'size'"):
        demonstrations_from_dict(doc, "d.json")


# --------------------------------------------------------------------------- scene lines


def test_write_atomic_writes_bytes_as_they_are(tmp_path):
    from imitrec.files import write_atomic

    write_atomic(tmp_path / "x.jsonl", '{"a":"ä"}\n'.encode())
    assert (tmp_path / "x.jsonl").read_bytes() == b'{"a":"\xc3\xa4"}\n'


def stdlib_read(text: str):
    """What :func:`~imitrec.files.parse_json` gave before it read plain lines with orjson."""
    return json.loads(text, parse_constant=float)


@pytest.mark.parametrize(
    "text",
    [
        json.dumps(scene_document()),
        "[-0.0, 0, -0, 1E5, 1e-400, 2.5e+3, 12345678901234567890, 1.0]",
        '{"x": -9999999999999999999, "y": 0.0031223391730672207}',  # json reads the integer
        '{"name": "tab\\tand \\"quotes\\" and \\\\", "t": true, "f": false, "n": null}',
        " \t[1, 2]\r\n",
    ],
)
def test_plain_lines_read_as_the_standard_library_reads_them(text):
    from imitrec.files import parse_json

    got, expected = parse_json(text, "x.jsonl", 1), stdlib_read(text)
    assert json.dumps(got) == json.dumps(expected)
    assert [type(v) for v in (got if isinstance(got, list) else got.values())] == [
        type(v) for v in (expected if isinstance(expected, list) else expected.values())
    ]


@pytest.mark.parametrize(
    "text",
    [
        '{"a": 1, "b": 2, "a": 3}',  # plain: orjson would keep the last
        '{"a": {"x\\u00e9": 1, "x\\u00e9": 2}}',  # not plain: json would keep the last
        '{"a": NaN, "a": 1}',
    ],
)
def test_a_key_given_twice_is_refused_naming_it(text):
    from imitrec.files import parse_json

    with pytest.raises(InputError, match="the key .* is given twice in one object"):
        parse_json(text, "x.jsonl", 1)


def test_a_yaml_key_given_twice_is_refused_naming_it_and_its_line(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text("frame: base\nentities: {}\nframe: world\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"d\.yaml: line 3: the key 'frame' is given twice"):
        load_demonstrations(path)
    path.write_text("a: &x {k: 1}\nb:\n  <<: *x\n  k: 2\n", encoding="utf-8")  # an override
    from imitrec.files import read_document

    assert read_document(path) == {"a": {"k": 1}, "b": {"k": 2}}


def test_plain_numbers_read_to_the_same_doubles():
    from imitrec.files import parse_json

    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**63, 20_000, dtype=np.uint64).view(np.float64)
    values = [float(v) for v in bits[np.isfinite(bits)]]
    values += [float(v) for v in rng.normal(0.0, 1.0, 20_000) * 10.0 ** rng.integers(-9, 9, 20_000)]
    texts = [repr(v) for v in values] + [f"{v:.25g}" for v in values[:5000]]
    got = parse_json("[" + ",".join(texts[:60]) + "]", "x.jsonl", 1)  # one line, plainly safe
    assert got == stdlib_read("[" + ",".join(texts[:60]) + "]")
    for text in texts:  # every number on its own line
        (a,), (b,) = parse_json(f"[{text}]", "x.jsonl", 1), stdlib_read(f"[{text}]")
        assert type(a) is type(b) and a == b, text
        assert not isinstance(a, float) or np.signbit(a) == np.signbit(b), text


@pytest.mark.parametrize(
    "text, message",
    [
        ('{"a": NaN}', None),  # read (by json) as before; validation refuses it at its place
        ('{"a": [1, 2}', r"x\.jsonl: line 7 column 12: broken JSON \(Expecting ',' delimiter\)"),
        ('{"a": 1} x', r"line 7 column 10: broken JSON \(Extra data\)"),
        ("", r"line 7 column 1: broken JSON \(Expecting value\)"),
    ],
)
def test_what_orjson_refuses_is_read_or_refused_as_before(text, message):
    from imitrec.files import parse_json

    if message is None:
        assert np.isnan(parse_json(text, "x.jsonl", 7)["a"])
    else:
        with pytest.raises(InputError, match=message):
            parse_json(text, "x.jsonl", 7)


def test_chunks_are_written_as_they_come_and_all_or_nothing(tmp_path):
    from imitrec.files import write_atomic_chunks

    target = tmp_path / "out.jsonl"
    target.write_bytes(b"old\n")

    def failing():
        yield b"a\n"
        assert [p.name for p in tmp_path.iterdir()] != ["out.jsonl"]  # a temporary file
        raise InputError("x.jsonl", "line 2", "broken")

    with pytest.raises(InputError, match="line 2"):
        write_atomic_chunks(target, failing())
    assert target.read_bytes() == b"old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.jsonl"]
    write_atomic_chunks(target, iter([b"a\n", b"", b"b\n"]))
    assert target.read_bytes() == b"a\nb\n"
    write_atomic_chunks(target, iter([b""]))  # nothing: an empty document
    assert target.read_bytes() == b"\n"
    write_atomic_chunks("/dev/null", iter([b"a\n"]))
    assert [p.name for p in tmp_path.iterdir()] == ["out.jsonl"]


def test_a_line_of_many_brackets_nests_as_deep_as_it_does():
    from imitrec.files import MAX_DEPTH, _nested_within, _plainly_safe, parse_json

    crowded = json.dumps({"poses": {f"o{i}": {"position": [0.0] * 3} for i in range(40)}})
    assert crowded.count("{") + crowded.count("[") > MAX_DEPTH and _plainly_safe(crowded)
    deep = "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1)
    assert _nested_within("[" * MAX_DEPTH + "]" * MAX_DEPTH, MAX_DEPTH)
    assert not _nested_within(deep, MAX_DEPTH) and not _plainly_safe(deep)
    # brackets inside strings do not count; alternating kinds count one level each
    assert _nested_within('{"a[[[": [1, {"b": []}]}', 4)
    assert not _nested_within('{"a[[[": [1, {"b": []}]}', 3)
    assert not _nested_within('["\\\\"]', 5)  # a backslash: the whole walk decides
    with pytest.raises(InputError, match="nested deeper than 64"):
        parse_json(json.dumps({"many": [[0]] * 40, "deep": json.loads(deep)}), "x.json")
