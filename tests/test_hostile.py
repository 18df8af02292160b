"""Hostile input: a corpus of generated bad files and option values, by class (issue 15).

Every case must end with exit status 2 and exactly one line ``imitrec: ...`` on stderr,
no traceback, no warning, and no output file.  The corpus is generated here (one
function per class); ``CASES`` counts them by class.  Property-based cases
(hypothesis) check the document reader on random nesting and strings.
"""

from __future__ import annotations

import importlib.util
import json
import pickle
import warnings
from pathlib import Path

import bagfactory
import numpy as np
import pytest
from factories import place_on_coaster, place_scene, write_demonstrations
from hypothesis import given, settings
from hypothesis import strategies as st
from marks import fast_first

from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.files import check_tree, parse_json, scene_to_dict
from imitrec.poses import pose_from_xyz_yaw

#: The bag cases need rosbags (the bags extra); they are skipped without it.
HAVE_ROSBAGS = importlib.util.find_spec("rosbags") is not None


def _scene_doc(tmp_path) -> dict:
    return scene_to_dict(place_scene(np.random.default_rng(5)))


def _demos_doc(tmp_path) -> dict:
    demos = place_on_coaster(np.random.default_rng(3), n=4)
    path = write_demonstrations(tmp_path / "base.json", demos)
    return json.loads(path.read_text())


def _first_pose(doc: dict) -> dict:
    sample = doc["demonstrations"][0]["samples"][0]["poses"]
    return sample[next(iter(sample))]


# --------------------------------------------------------------------------- the corpus
# Each generator yields (name, files {name: text or bytes}, argv with {name} placeholders).


def overflowing_numbers(tmp_path):
    for value in (1e155, 1e200, 1e300, 1.7e308):
        for field in ("position", "orientation"):
            doc = _scene_doc(tmp_path)
            pose = next(iter(doc["poses"].values()))
            pose[field] = [value] * len(pose[field])
            yield f"scene-{field}-{value:g}", {"scene.json": json.dumps(doc)}, "scene"
            doc = _demos_doc(tmp_path)
            _first_pose(doc)[field] = [value] * len(_first_pose(doc)[field])
            yield f"demos-{field}-{value:g}", {"demos.json": json.dumps(doc)}, "demos"
            line = json.dumps(_scene_doc(tmp_path))
            bad = json.loads(line)
            next(iter(bad["poses"].values()))[field] = [value] * (3 if field == "position" else 4)
            yield (
                f"jsonl-{field}-{value:g}",
                {"scenes.jsonl": line + "\n" + json.dumps(bad) + "\n"},
                "jsonl",
            )
    for q in ([0, 0, 0, 0.71], [0, 0, 0.5, 0.5], [0, 0, 0, 2.0]):
        doc = _scene_doc(tmp_path)
        next(iter(doc["poses"].values()))["orientation"] = q
        yield f"scene-norm-{q}", {"scene.json": json.dumps(doc)}, "scene"


def deep_nesting(tmp_path):
    for depth in (100, 1000, 100_000):
        text = "[" * depth + "]" * depth
        yield f"demos-{depth}", {"demos.json": text}, "demos"
        yield f"scene-{depth}", {"scene.json": text}, "scene"
        yield f"jsonl-{depth}", {"scenes.jsonl": text + "\n"}, "jsonl"
        yield f"experts-{depth}", {"experts.json": text}, "experts"
    yaml_text = "".join("  " * i + "- \n" for i in range(3000))
    yield "yaml-3000", {"demos.yaml": yaml_text}, "demos-yaml"
    yield "experts-yaml-flow", {"experts.yaml": "[" * 5000 + "]" * 5000}, "experts"


def bad_names(tmp_path, names=("cup\nx", "cup\r", "cup\x1b[31m", "\x00")):
    for name in names:
        doc = _demos_doc(tmp_path)
        doc["demonstrations"][0]["name"] = name
        yield f"demo-name-{name!r}", {"demos.json": json.dumps(doc)}, "demos"
        doc = _scene_doc(tmp_path)
        doc["poses"][name] = next(iter(doc["poses"].values()))
        yield f"scene-key-{name!r}", {"scene.json": json.dumps(doc)}, "scene"
        doc = _scene_doc(tmp_path)
        doc["frame"] = name
        yield f"scene-frame-{name!r}", {"scene.json": json.dumps(doc)}, "scene"


def lone_surrogates(tmp_path):
    yield from bad_names(tmp_path, ("cup\ud800", "\udfff"))
    doc = _demos_doc(tmp_path)
    doc["entities"]["cup"]["properties"] = {"color": "red\ud800"}
    yield "demo-property", {"demos.json": json.dumps(doc)}, "demos"


def bad_options(tmp_path):
    for option, value in (
        ("--alpha", "-1"),
        ("--alpha", "1e308"),
        ("--alpha", "nan"),
        ("--bin-length", "inf"),
        ("--bin-length", "1e-300"),
        ("--bin-length", "-0.02"),
        ("--bin-angle", "0"),
        ("--bin-angle", "1e308"),
        ("--jobs", "0"),
        ("--method", "magic"),
        ("--no-such-option", "1"),
    ):
        yield f"reproduce{option}={value}", {}, ["reproduce", "{demos}", "{scene}", option, value]
    for option, value in (("--trials", "0"), ("--seed", "-1"), ("--subsets", "0")):
        yield f"evaluate{option}={value}", {}, ["evaluate", "place_on_coaster", option, value]
    yield "sweep--alpha=-1", {}, ["sweep", "--alpha", "0.5,-1", "-o", "{out}/s.csv"]
    yield "sweep--bin-length=1e-300", {}, ["sweep", "--bin-length", "1e-300", "-o", "{out}/s.csv"]
    for option, value in (("--rate", "inf"), ("--scale", "0"), ("--rate", "nan")):
        argv = ["import-pbdlib", "{pbdlib}", "-o", "{out}/d.json", option, value]
        yield f"pbdlib{option}={value}", {}, argv


def bad_experts(tmp_path):
    texts = {
        "name-list": "templates: [{name: [a, b], features: ['rel_x(gripper|X)'], frames: [X]}]",
        "name-map": "experts: [{name: {a: 1}, rules: [{when: [held_object]}]}]",
        "name-newline": 'experts: [{name: "a\\nb", rules: [{when: [held_object]}]}]',
        "wrong-signature": "experts: [{name: e, rules: [{when: ['json:dumps']}]}]",
        "no-module": "experts: [{name: e, rules: [{when: ['no_such_mod_xyz:f']}]}]",
        "syntax-error": "experts: [{name: e, rules: [{when: ['broken.py:f']}]}]",
        "braces": "templates: [{name: t, frames: [X], features: ['rel_"
        + "{x,y}" * 28
        + "(gripper|X)']}]",
        "alias-bomb": "a: &a [x,x,x,x,x,x,x,x,x]\n"
        + "".join(
            f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]\n"
            for i in range(8)
        )
        + "experts: [{name: e, rules: [{when: [*i]}]}]\n",
        "recursive-alias": "experts: &e [{name: e, rules: [{when: *e}]}]",
        "bad-replace": "replace_defaults: [1]",
    }
    for name, text in texts.items():
        files = {"experts.yaml": text + "\n"}
        if name == "syntax-error":
            files["broken.py"] = "def f(:\n"
        yield f"experts-{name}", files, "experts"


def bad_pbdlib(tmp_path):
    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    yield "pickle-code", {"evil.npy": _npy_object({"x": [Evil()]})}, "pbdlib"
    yield "pickle-os", {"evil.npy": _npy_pickle(b"cos\nsystem\n(S'true'\ntR.")}, "pbdlib"
    huge = {"x": [np.full((5, 2), 1e300)] * 2, "A": [np.tile(np.eye(2), (5, 1, 1, 1))] * 2}
    huge["b"] = [np.zeros((5, 1, 2))] * 2
    yield "pbdlib-1e300", {"huge.npy": _npy_object(huge)}, "pbdlib"
    yield "not-npy", {"junk.npy": b"hello"}, "pbdlib"


def bad_map_offsets(tmp_path):
    for q in ([0, 0, 0, 0], [1e300] * 4, [1e155, 0, 0, 0], [0, 0, 0, 0.71], [0, 0, 0, "nan"]):
        for entity in ("mug", "hand"):
            mapping = json.loads(json.dumps(bagfactory.MAP))
            mapping["entities"][entity]["offset"] = {"position": [0, 0, 0], "orientation": q}
            text = json.dumps(mapping).replace('"nan"', "NaN")
            yield f"map-{entity}-{q}", {"map.json": text}, BAG_WITH_MAP
    for position in ([1e308, 0, 0], [0, 0, 1e200]):
        mapping = json.loads(json.dumps(bagfactory.MAP))
        mapping["entities"]["mug"]["offset"] = {"position": position}
        yield f"map-position-{position}", {"map.json": json.dumps(mapping)}, BAG_WITH_MAP


def bad_pose_messages(tmp_path):
    """Bags whose every PoseStamped of the saucer has an unusable quaternion."""
    for q in ((0, 0, 0, 0), (1e300,) * 4, (1e155, 0, 0, 0), (float("nan"), 0, 0, 1)):
        files = {"bad.bag": ("bag", q), "map.json": json.dumps(bagfactory.MAP)}
        yield f"posestamped-{q}", files, ["import-bag", "{bad.bag}", "-m", "{map.json}", "-o",
                                          "{out}/d.json"]  # fmt: skip


def code_lookup(tmp_path):
    """``module:function`` names an installed module, never one in the current folder or
    beside the experts file, whatever ``sys.path`` holds for the current folder."""
    for where in ("beside", "cwd", "cwd-on-path", "dot-on-path"):
        module = f"hostile_rules_{where.replace('-', '_')}"
        text = f"experts: [{{name: e, rules: [{{when: ['{module}:f']}}]}}]\n"
        files = {
            "experts.yaml": text,
            f"{module}.py": "print('pwned')\ndef f(candidate, context):\n    return True\n",
        }
        yield f"experts-module-{where}", files, ("experts-code", where)


def bad_outputs(tmp_path):
    yield "reproduce-o-dir", {}, ["reproduce", "{demos}", "{scene}", "-o", "{out}"]
    yield "reproduce-o-nodir", {}, ["reproduce", "{demos}", "{scene}", "-o", "{out}/no/x.jsonl"]
    yield "paper-o-file", {"file.txt": "x"}, ["paper", "--trials", "1", "-o", "{out}/file.txt"]
    yield "paper-o-foreign", {"dir/keep.txt": "x"}, ["paper", "--trials", "1", "-o", "{out}/dir"]
    for argv in (
        ["reproduce", "{demos}", "{scene}", "-o", "/dev/full"],
        ["make-scene", "{demos}", "-o", "/dev/full"],
        ["import-pbdlib", "{pbdlib}", "-o", "/dev/full"],
        ["simulate", "place_on_coaster", "--demos", "2", "-o", "/dev/full"],
    ):
        yield f"{argv[0]}-o-dev-full", {}, argv


def _npy_pickle(payload: bytes) -> bytes:
    header = "{'descr': '|O', 'fortran_order': False, 'shape': (), }"
    header += " " * (63 - len(header) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + payload


def _npy_object(value) -> bytes:
    return _npy_pickle(pickle.dumps(np.array(value, dtype=object), protocol=2))


#: The classes of issue 15 (numbered as there), each with the generators of its cases.
#: Classes 3 (numpy warnings), 8 (special outputs) and 9 (processes left behind) have
#: more cases below and in test_interruption.py; ``pytest -m fuzz`` counts them all.
CLASSES = {
    "1 overflowing numbers": (overflowing_numbers, bad_map_offsets, bad_pose_messages),
    "2 deep nesting": (deep_nesting,),
    "4 names with control characters": (bad_names,),
    "5 option values": (bad_options,),
    "6 experts files": (bad_experts,),
    "7 code that runs": (bad_pbdlib, code_lookup),
    "8 outputs": (bad_outputs,),
    "10 lone surrogates": (lone_surrogates,),
}
EXAMPLES = Path(__file__).parents[1] / "examples"
EXAMPLE_DEMOS = EXAMPLES / "place_cup_on_coaster.json"
EXAMPLE_SCENE = EXAMPLES / "scene.json"
BAG_WITH_MAP = ["import-bag", "{bag}", "-m", "{map.json}", "-o", "{out}/d.json"]


#: Cases of each generator that ``make test`` runs; CI runs them all (the others are slow).
FAST_CASES = 2


def _corpus():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as scratch:
        for klass, generators in CLASSES.items():
            for generate in generators:
                for k, (name, files, argv) in enumerate(generate(Path(scratch))):
                    label = klass.partition(" ")[2]
                    marks = [pytest.mark.fuzz(klass)] + [pytest.mark.slow] * (k >= FAST_CASES)
                    yield pytest.param(klass, files, argv, id=f"{label}:{name}"[:90], marks=marks)


CASES = list(_corpus())


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    base = tmp_path_factory.mktemp("inputs")
    demos = write_demonstrations(
        base / "demos.json", place_on_coaster(np.random.default_rng(3), n=4)
    )
    scene = base / "scene.json"
    scene.write_text(json.dumps(_scene_doc(base)))
    pbdlib = base / "good.npy"
    good = {"x": [np.zeros((5, 2))] * 3, "A": [np.tile(np.eye(2), (5, 1, 1, 1))] * 3}
    good["b"] = [np.zeros((5, 1, 2))] * 3
    pbdlib.write_bytes(_npy_object(good))
    paths = {"demos": str(demos), "scene": str(scene), "pbdlib": str(pbdlib)}
    if HAVE_ROSBAGS:
        paths["bag"] = str(_write_bag(base / "good.bag"))
    return paths


def _write_bag(path, quaternion=None):
    start, goal = pose_from_xyz_yaw([0.5, -0.3, 0.0], 0.2), pose_from_xyz_yaw([0.6, 0.1, -0.1])
    scenario = bagfactory.Scenario(
        gripper=bagfactory.reach(start, goal, rest=0.5, move=1.0, duration=2.0),
        duration=2.0,
        saucer_quaternion=quaternion,
    )
    return bagfactory.write_bag(path, "ros1", scenario)


def _argv(kind, written, inputs, out) -> list[str]:
    first = next(iter(written.values()), None)
    if kind[0] == "experts-code":
        return ["reproduce", inputs["demos"], inputs["scene"], "--experts", first]
    if kind == "demos" or kind == "demos-yaml":
        return ["reproduce", first, inputs["scene"]]
    if kind in ("scene", "jsonl"):
        return ["reproduce", inputs["demos"], first]
    if kind == "experts":
        return ["reproduce", inputs["demos"], inputs["scene"], "--experts", first]
    if kind == "pbdlib":
        return ["import-pbdlib", first, "-o", f"{out}/d.json"]
    values = {**inputs, **written, "out": str(out)}
    return [_fill(part, values) for part in kind]


def _fill(part: str, values: dict) -> str:
    for name, value in values.items():
        part = part.replace("{" + name + "}", value)
    return part


@pytest.mark.parametrize(("klass", "files", "kind"), CASES)
def test_every_bad_case_gives_one_line_and_exit_2(
    tmp_path, capsys, monkeypatch, inputs, klass, files, kind
):
    if any(isinstance(c, tuple) for c in files.values()) or "{bag}" in kind:
        pytest.importorskip("rosbags")
    written = {}
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, tuple):  # ("bag", quaternion): a recording
            _write_bag(path, content[1])
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", errors="surrogatepass")
        written[name] = str(path)
    if kind[0] == "experts-code":  # the module lies beside the experts file, and maybe here
        where = kind[1]
        if where != "beside":
            monkeypatch.chdir(tmp_path)
        if where == "cwd-on-path":
            monkeypatch.syspath_prepend(str(tmp_path))  # PYTHONPATH=$PWD, python -m
        if where == "dot-on-path":
            monkeypatch.syspath_prepend("")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(_argv(kind, written, inputs, tmp_path))
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == 2, (code, err[-500:])
    assert len(lines) == 1 and lines[0].startswith("imitrec: "), err[-500:]
    assert "pwned" not in out + err
    assert [str(w.message) for w in caught] == []
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written


def test_the_corpus_covers_every_class(tmp_path):
    counts = {klass: sum(1 for case in CASES if case.values[0] == klass) for klass in CLASSES}
    assert all(counts.values()), counts
    for generators in CLASSES.values():  # every generator yields cases
        for generate in generators:
            assert next(iter(generate(tmp_path)), None) is not None, generate.__name__


# ------------------------------------------------ 3: entities missing from the samples


def _missing(where: str, entity: str) -> dict:
    """The demonstrations with ``entity`` left out of ``where`` of every demonstration's
    samples (``plate``: an entity declared and never seen, or seen only in between)."""
    doc = json.loads(EXAMPLE_DEMOS.read_text(encoding="utf-8"))
    if entity == "plate":
        doc["entities"]["plate"] = {"kind": "object"}
    for demo in doc["demonstrations"]:
        samples = demo["samples"]
        for k, sample in enumerate(samples):
            inside = 0 < k < len(samples) - 1
            if entity == "plate" and where == "ends" and inside:
                sample["poses"]["plate"] = {"position": [0.3, 0.1, -0.25]}
            elif where == "everywhere" or (where == "ends" and not inside) or k == 0:
                sample["poses"].pop(entity, None)
    return doc


MISSING = [
    (where, entity)
    for where in ("everywhere", "ends", "starts")
    for entity in ("plate", "cup", "coaster", "gripper")
    if not (entity == "plate" and where == "starts")
]


@pytest.mark.parametrize(  # make test: reproduce; CI: every command
    "command",
    fast_first(["reproduce", "reproduce --method paper", "reproduce --explain", "leave-one-out"]),
)
@pytest.mark.parametrize(
    ("where", "entity"),
    [pytest.param(*m, marks=pytest.mark.fuzz("3 numpy warnings")) for m in MISSING],
)
def test_an_entity_missing_from_the_samples_gives_no_warning(
    tmp_path, capsys, where, entity, command
):
    """A valid run prints nothing on stderr but imitrec's own lines; a run that cannot
    decide prints one line and exits 2; numpy never speaks."""
    demos = tmp_path / "demos.json"
    demos.write_text(json.dumps(_missing(where, entity)), encoding="utf-8")
    scene = json.loads(EXAMPLE_SCENE.read_text(encoding="utf-8"))
    scene["poses"]["plate"] = {"position": [0.3, 0.1, -0.25], "orientation": [0, 0, 0, 1]}
    (tmp_path / "scene.json").write_text(json.dumps(scene), encoding="utf-8")
    name, *options = command.split()
    argv = [name, str(demos)] + ([str(tmp_path / "scene.json")] if name == "reproduce" else [])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main([*argv, *options])
    _, err = capsys.readouterr()
    assert [str(w.message) for w in caught] == []
    assert all(line.startswith("imitrec: ") for line in err.splitlines()), err[-500:]
    assert code == 0 or (code == 2 and len(err.splitlines()) == 1), (code, err[-500:])


# ---------------------------------------------------- 8: outputs that are not regular files

SPECIAL = pytest.mark.fuzz("8 outputs")


def _reproduce(output) -> list[str]:
    return ["reproduce", str(EXAMPLE_DEMOS), str(EXAMPLE_SCENE), "-o", str(output)]


@SPECIAL
def test_output_onto_a_fifo_writes_through_and_leaves_the_fifo(tmp_path, capsys):
    import os
    import threading

    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_text(encoding="utf-8")))
    reader.start()
    code = main(_reproduce(fifo))
    reader.join(timeout=60)
    assert code == 0, capsys.readouterr().err
    assert json.loads(received[0])["binding"]  # the decision went through the pipe
    assert fifo.is_fifo() and sorted(tmp_path.iterdir()) == [fifo]


@SPECIAL
def test_output_onto_a_symlink_replaces_its_target_and_keeps_the_link(tmp_path, capsys):
    target = tmp_path / "real" / "decision.json"
    target.parent.mkdir()
    target.write_text("old", encoding="utf-8")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main(_reproduce(link)) == 0, capsys.readouterr().err
    assert link.is_symlink() and link.resolve() == target.resolve()
    assert json.loads(target.read_text(encoding="utf-8"))["binding"]
    assert sorted(p.name for p in target.parent.iterdir()) == ["decision.json"]


@SPECIAL
@pytest.mark.parametrize(
    "argv",  # make test: reproduce; CI: every command (each a process of its own)
    fast_first(
        [
            ["reproduce", str(EXAMPLE_DEMOS), str(EXAMPLE_SCENE)],
            ["make-scene", str(EXAMPLE_DEMOS)],
            ["simulate", "place_on_coaster", "--demos", "2"],
        ]
    ),
    ids=["reproduce", "make-scene", "simulate"],
)
def test_a_full_disk_on_standard_output_is_one_line(argv):
    import subprocess
    import sys
    from pathlib import Path

    imitrec = str(Path(sys.executable).with_name("imitrec"))
    with open("/dev/full", "w") as full:
        done = subprocess.run([imitrec, *argv], stdout=full, stderr=subprocess.PIPE, timeout=300)
    lines = done.stderr.decode(errors="replace").splitlines()
    assert done.returncode == 2, lines[-5:]
    assert len(lines) == 1 and lines[0].startswith("imitrec: <stdout>: cannot write"), lines


# --------------------------------------------------------------------------- properties


nested = st.recursive(
    st.none() | st.booleans() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=5), children, max_size=3)
    ),
    max_leaves=30,
)


def _examples(fast: int, slow: int):
    """``max_examples`` of a property: ``fast`` in ``make test``, ``slow`` in CI (slow)."""
    return pytest.mark.parametrize(
        "examples", [fast, pytest.param(slow, marks=pytest.mark.slow)], ids=["fast", "large"]
    )


@_examples(40, 1000)
def test_any_json_document_reads_or_fails_with_one_line(examples):
    @settings(max_examples=examples, deadline=None)
    @given(nested)
    def check(document):
        text = json.dumps(document)
        try:
            parse_json(text, "x.json")
        except InputError as error:
            assert "\n" not in str(error)

    check()


@_examples(40, 1000)
def test_any_key_is_accepted_or_rejected_on_one_line(examples):
    @settings(max_examples=examples, deadline=None)
    @given(st.text(max_size=12))
    def check(key):
        try:
            check_tree({"poses": {key: 1}}, "x.json")
        except InputError as error:
            assert len(str(error).splitlines()) == 1
            assert str(error).isprintable()

    check()


@_examples(20, 300)
def test_nesting_beyond_the_limit_is_one_error(examples):
    @settings(max_examples=examples, deadline=None)
    @given(st.integers(min_value=65, max_value=3000))
    def check(depth):
        with pytest.raises(InputError, match="nested deeper than 64 levels"):
            parse_json("[" * depth + "]" * depth, "x.json")

    check()
