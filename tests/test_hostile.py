"""Hostile input: a corpus of generated bad files and option values, by class (issue 15).

Every case must end with exit status 2 and exactly one line ``imitrec: ...`` on stderr,
no traceback, no warning, and no output file.  The corpus is generated here (one
function per class); ``CASES`` counts them by class.  Property-based cases
(hypothesis) check the document reader on random nesting and strings.
"""

from __future__ import annotations

import json
import pickle
import warnings

import numpy as np
import pytest
from factories import place_on_coaster, place_scene, write_demonstrations
from hypothesis import given, settings
from hypothesis import strategies as st

from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.files import check_tree, parse_json, scene_to_dict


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


def bad_names(tmp_path):
    for name in ("cup\nx", "cup\r", "cup\x1b[31m", "cup\ud800", "\x00"):
        doc = _demos_doc(tmp_path)
        doc["demonstrations"][0]["name"] = name
        yield f"demo-name-{name!r}", {"demos.json": json.dumps(doc)}, "demos"
        doc = _scene_doc(tmp_path)
        doc["poses"][name] = next(iter(doc["poses"].values()))
        yield f"scene-key-{name!r}", {"scene.json": json.dumps(doc)}, "scene"
        doc = _scene_doc(tmp_path)
        doc["frame"] = name
        yield f"scene-frame-{name!r}", {"scene.json": json.dumps(doc)}, "scene"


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


def bad_outputs(tmp_path):
    yield "reproduce-o-dir", {}, ["reproduce", "{demos}", "{scene}", "-o", "{out}"]
    yield "reproduce-o-nodir", {}, ["reproduce", "{demos}", "{scene}", "-o", "{out}/no/x.jsonl"]
    yield "paper-o-file", {"file.txt": "x"}, ["paper", "--trials", "1", "-o", "{out}/file.txt"]
    yield "paper-o-foreign", {"dir/keep.txt": "x"}, ["paper", "--trials", "1", "-o", "{out}/dir"]


def _npy_pickle(payload: bytes) -> bytes:
    header = "{'descr': '|O', 'fortran_order': False, 'shape': (), }"
    header += " " * (63 - len(header) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + payload


def _npy_object(value) -> bytes:
    return _npy_pickle(pickle.dumps(np.array(value, dtype=object), protocol=2))


CLASSES = {
    "overflowing numbers": overflowing_numbers,
    "deep nesting": deep_nesting,
    "names": bad_names,
    "option values": bad_options,
    "experts files": bad_experts,
    "code in pbdlib files": bad_pbdlib,
    "outputs": bad_outputs,
}


def _corpus():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as scratch:
        for klass, generate in CLASSES.items():
            for name, files, argv in generate(Path(scratch)):
                yield pytest.param(klass, files, argv, id=f"{klass}:{name}"[:90])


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
    return {"demos": str(demos), "scene": str(scene), "pbdlib": str(pbdlib)}


def _argv(kind, written, inputs, out) -> list[str]:
    first = next(iter(written.values()), None)
    if kind == "demos" or kind == "demos-yaml":
        return ["reproduce", first, inputs["scene"]]
    if kind in ("scene", "jsonl"):
        return ["reproduce", inputs["demos"], first]
    if kind == "experts":
        return ["reproduce", inputs["demos"], inputs["scene"], "--experts", first]
    if kind == "pbdlib":
        return ["import-pbdlib", first, "-o", f"{out}/d.json"]
    values = {**inputs, "out": str(out)}
    return [part.format(**values) for part in kind]


@pytest.mark.parametrize(("klass", "files", "kind"), CASES)
def test_every_bad_case_gives_one_line_and_exit_2(tmp_path, capsys, inputs, klass, files, kind):
    written = {}
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", errors="surrogatepass")
        written[name] = str(path)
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


def test_the_corpus_covers_every_class():
    counts = {klass: sum(1 for case in CASES if case.values[0] == klass) for klass in CLASSES}
    assert all(counts.values()), counts


# --------------------------------------------------------------------------- properties


nested = st.recursive(
    st.none() | st.booleans() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=5), children, max_size=3)
    ),
    max_leaves=30,
)


@settings(max_examples=200, deadline=None)
@given(nested)
def test_any_json_document_reads_or_fails_with_one_line(document):
    text = json.dumps(document)
    try:
        parse_json(text, "x.json")
    except InputError as error:
        assert "\n" not in str(error)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=12))
def test_any_key_is_accepted_or_rejected_on_one_line(key):
    try:
        check_tree({"poses": {key: 1}}, "x.json")
    except InputError as error:
        assert len(str(error).splitlines()) == 1
        assert str(error).isprintable()


@settings(max_examples=50, deadline=None)
@given(st.integers(min_value=65, max_value=3000))
def test_nesting_beyond_the_limit_is_one_error(depth):
    with pytest.raises(InputError, match="nested deeper than 64 levels"):
        parse_json("[" * depth + "]" * depth, "x.json")
