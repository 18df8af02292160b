"""Hostile data sets and models (issue 26): files read that were never named, hangs,
declared sizes, tracebacks, outputs imitrec could not read back, ambiguity, scale.

Every case is built small and fast here (HDF5 files of two ten-step demonstrations,
datasets declared large but never written) and must end with exit status 2 and one
line ``imitrec: ...``, no traceback, no warning, nothing written, within seconds.
The classes continue those of issue 15 (``tests/test_hostile.py``); ``python -m
tests.fuzz_report`` counts them.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from imitrec.physics._backend import configure_gl  # noqa: E402

configure_gl()  # before MuJoCo's first import (collected before the physics tests)
pytest.importorskip("h5py")
pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).parent))

import h5py  # noqa: E402
import hdf5factory as hf  # noqa: E402
from test_recordings_hdf5 import OBS_MAP, STATES_MAP  # noqa: E402

from imitrec.cli import main  # noqa: E402

EXAMPLES = Path(__file__).parents[1] / "examples"
#: Seconds a hostile case may take at most (the target: 10 s on inputs under 10 MB).
SECONDS = 10.0

NOT_NAMED = "11 files not named"
HANGS = "12 hangs"
SIZES = "13 declared sizes"
TRACEBACKS = "14 tracebacks"
UNREADABLE = "15 outputs imitrec cannot read"
AMBIGUITY = "16 ambiguity"
SCALE = "17 scale"


# --------------------------------------------------------------------------- building


def base_file(tmp: Path, name: str = "demo.hdf5", **write) -> Path:
    rng = np.random.default_rng(1)
    truths = [hf.demonstration(rng, steps=10) for _ in range(2)]
    return hf.write(tmp / name, truths, **write)


def secret(tmp: Path) -> Path:
    """A file beside the folder of the inputs that no case names: never to be opened."""
    folder = tmp / "elsewhere"
    folder.mkdir(exist_ok=True)
    path = folder / "secret.h5"
    with h5py.File(path, "w") as file:
        file["x"] = np.ones((10, 3))
    (folder / "secret.xml").write_text(hf.XML)
    (folder / "secret.bin").write_bytes(np.ones((10, 3)).tobytes())
    return folder


def edit(path: Path, change) -> Path:
    with h5py.File(path, "r+") as file:
        change(file)
    return path


def replace_dataset(key: str, **create):
    def change(file):
        del file[key]
        file.create_dataset(key, **create)

    return change


def write_map(tmp: Path, data=OBS_MAP, name="map.yaml") -> Path:
    path = tmp / name
    text = yaml.safe_dump(data, sort_keys=False) if name.endswith("yaml") else json.dumps(data)
    path.write_text(text)
    return path


def imports(h5: Path, mapping: Path, *options) -> list[str]:
    return ["import-hdf5", str(h5), "-m", str(mapping), "-o", str(h5.parent / "out.json"), *options]


def obs_case(change, *options):
    """A case: the observation map on the base file changed by ``change(file, tmp)``."""

    def build(tmp):
        h5 = base_file(tmp)
        with h5py.File(h5, "r+") as file:
            change(file, tmp)
        return imports(h5, write_map(tmp), *options)

    return build


def states_case(model_file, folder_files=None, *options):
    """A case: the states map, ``model_file`` (text, or ``f(tmp)``) as the first
    demonstration's attribute, ``folder_files`` (name -> text or ``f(tmp)``) in models/."""

    def build(tmp):
        h5 = base_file(tmp)
        secret(tmp)
        value = model_file(tmp) if callable(model_file) else model_file
        with h5py.File(h5, "r+") as file:
            for name in ("demo_0", "demo_1"):
                file["data"][name].attrs["model_file"] = value
        for name, content in (folder_files or {}).items():
            path = tmp / "models" / name
            path.parent.mkdir(exist_ok=True)
            content = content(tmp) if callable(content) else content
            if content == "FIFO":
                os.mkfifo(path)
            elif isinstance(content, Path):
                path.symlink_to(content)
            else:
                path.write_text(content)
        return imports(h5, write_map(tmp, STATES_MAP), *options)

    return build


def xml_with(inner: str, where: str = "worldbody") -> str:
    """The factory's model with ``inner`` added first to its ``where`` element."""
    head, _, rest = hf.XML.partition(f"<{where}")
    tag, _, tail = rest.partition(">")
    return f"{head}<{where}{tag}>{inner}{tail}"


class Succeeds:
    """A case that must succeed (exit 0) as fast, with nothing on stderr but imitrec's lines:
    what used to break is now read (``--list-keys`` past dangling links, a bounded model)."""

    def __init__(self, build):
        self.build = build

    def __call__(self, tmp):
        return self.build(tmp)


def _fifo(tmp: Path, name: str) -> Path:
    path = tmp / name
    os.mkfifo(path)
    return path


def _model_fifo(tmp):
    return ["import-hdf5", str(base_file(tmp)), "-m", str(write_map(tmp, STATES_MAP)),
            "--model", str(_fifo(tmp, "model.xml")), "-o", str(tmp / "out.json")]  # fmt: skip


def _input_fifo(tmp):
    return imports(_fifo(tmp, "demo.hdf5"), write_map(tmp))


def _map_dup(tmp, text):
    return imports(base_file(tmp), _text(tmp, "map.yaml", text))


def _text(tmp, name, text) -> Path:
    (tmp / name).write_text(text)
    return tmp / name


def _soft_cycle(file, tmp):
    del file["data/demo_0/obs/robot0_eef_pos"]
    file["data/demo_0/obs/robot0_eef_pos"] = h5py.SoftLink("/data/demo_0/obs/loop")
    file["data/demo_0/obs/loop"] = h5py.SoftLink("/data/demo_0/obs/robot0_eef_pos")


def _dangling(file, tmp):
    del file["data/demo_0/actions"]
    file["data/demo_0/actions"] = h5py.SoftLink("/nowhere")
    file["data/demo_0/obs/gone"] = h5py.ExternalLink(str(tmp / "missing.h5"), "/x")


def _list_keys(change):
    def build(tmp):
        h5 = base_file(tmp)
        with h5py.File(h5, "r+") as file:
            change(file, tmp)
        return ["import-hdf5", str(h5), "--list-keys"]

    return build


def _ext_link(target):
    def change(file, tmp):
        folder = secret(tmp)
        del file["data/demo_0/obs/robot0_eef_pos"]
        name = target if target.startswith("/") else str(folder / target)
        file["data/demo_0/obs/robot0_eef_pos"] = h5py.ExternalLink(name, "/x")

    return change


def _ext_group(file, tmp):
    folder = secret(tmp)
    file["data/demo_9"] = h5py.ExternalLink(str(folder / "secret.h5"), "/")


def _relative_ext(file, tmp):
    secret(tmp)
    del file["data/demo_0/obs/robot0_eef_pos"]
    file["data/demo_0/obs/robot0_eef_pos"] = h5py.ExternalLink("elsewhere/secret.h5", "/x")


def _external_raw(file, tmp):
    folder = secret(tmp)
    del file["data/demo_0/obs/robot0_eef_pos"]
    file.create_dataset(
        "data/demo_0/obs/robot0_eef_pos",
        shape=(10, 3),
        dtype="f8",
        external=[(str(folder / "secret.bin"), 0, 240)],
    )


def _virtual(missing: bool):
    def change(file, tmp):
        folder = secret(tmp)
        name = str(folder / ("missing.h5" if missing else "secret.h5"))
        layout = h5py.VirtualLayout(shape=(10, 3), dtype="f8")
        layout[:] = h5py.VirtualSource(name, "x", shape=(10, 3))
        del file["data/demo_0/obs/robot0_eef_pos"]
        file.create_virtual_dataset("data/demo_0/obs/robot0_eef_pos", layout, fillvalue=0)

    return change


def _declared(key="data/demo_0/obs/robot0_eef_pos", **create):
    def change(file, tmp):
        del file[key]
        file.create_dataset(key, **create)

    return change


def _mask(create):
    def change(file, tmp):
        mask = file.require_group("mask")
        create(mask)

    return change


def _attrs(key, value, where="data"):
    def change(file, tmp):
        file[where].attrs[key] = value

    return change


def _rename(new):
    def change(file, tmp):
        file["data"].move("demo_1", new)

    return change


def _big_positions(file, tmp):
    data = file["data/demo_0/obs/robot0_eef_pos"][()]
    del file["data/demo_0/obs/robot0_eef_pos"]
    file["data/demo_0/obs/robot0_eef_pos"] = data + 1e10


def _reach_scenario(**options):
    """The small recording the bag cases start from: a 2 s reach (``bagfactory``)."""
    import bagfactory

    from imitrec.poses import pose_from_xyz_yaw

    start = pose_from_xyz_yaw([0.5, -0.3, 0.0], 0.2)
    goal = pose_from_xyz_yaw([0.6, 0.1, -0.1])
    return bagfactory.Scenario(
        gripper=bagfactory.reach(start, goal, rest=0.5, move=1.0, duration=2.0),
        duration=2.0,
        **options,
    )


def _tf_bag(extra):
    def build(tmp):
        pytest.importorskip("rosbags")
        import bagfactory
        from test_hostile import _write_bag  # noqa: F401 - the same recording

        scenario = _reach_scenario(extra_statics=extra)
        bag = bagfactory.write_bag(tmp / "tf.bag", "ros1", scenario)
        mapping = write_map(tmp, bagfactory.MAP, "map.json")
        return ["import-bag", str(bag), "-m", str(mapping), "-o", str(tmp / "out.json")]

    return build


def _bag(fmt="ros1", compression="", change=None):
    """A case: a small recording (``bagfactory``), changed by ``change(path)``."""

    def build(tmp):
        pytest.importorskip("rosbags")
        import bagfactory

        scenario = _reach_scenario()
        path = tmp / ("r.bag" if fmt == "ros1" else "r")
        bag = bagfactory.write_bag(path, fmt, scenario, compression)
        if change is not None:
            change(bag)
        mapping = write_map(tmp, bagfactory.MAP, "map.json")
        return ["import-bag", str(bag), "-m", str(mapping), "-o", str(tmp / "out.json")]

    return build


def _metadata_bomb(bag: Path) -> None:
    bomb = "bomb0: &a0 [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"bomb{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]\n" for k in range(1, 9)
    )
    with open(bag / "metadata.yaml", "a") as file:
        file.write(bomb)


def _metadata_duplicate(bag: Path) -> None:
    with open(bag / "metadata.yaml", "a") as file:
        file.write("rosbag2_bagfile_information: {}\n")


def _endless_view(bag: Path) -> None:
    import sqlite3

    (database,) = bag.glob("*.db3")
    with sqlite3.connect(database) as connection:
        connection.execute(
            "CREATE VIEW endless AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL "
            "SELECT x + 1 FROM c) SELECT x FROM c"
        )


def _limited(variable, value, argv):
    def build(tmp):
        os.environ[variable] = value  # the test restores the environment
        return argv(tmp) if callable(argv) else argv

    return build


def _demos_cmd(name):
    return lambda tmp: (
        [name, str(EXAMPLES / "place_cup_on_coaster.json")]
        + ([str(EXAMPLES / "scene.json")] if name == "reproduce" else [])
    )


def _many_entities(tmp):
    doc = json.loads((EXAMPLES / "place_cup_on_coaster.json").read_text())
    for k in range(101):
        doc["entities"][f"block{k}"] = {"kind": "object"}
    path = tmp / "many.json"
    path.write_text(json.dumps(doc))
    return ["reproduce", str(path), str(EXAMPLES / "scene.json")]


BIG = dict(shape=(200_000_000, 3), dtype="i1", chunks=(1_000_000, 3), compression="gzip")

CASES = {
    NOT_NAMED: {
        "external-link-absolute": obs_case(_ext_link("/etc/passwd")),
        "external-link-beside": obs_case(_ext_link("secret.h5")),
        "external-link-relative": obs_case(_relative_ext),
        "external-link-demonstration": obs_case(_ext_group),
        "external-raw-storage": obs_case(_external_raw),
        "virtual-dataset": obs_case(_virtual(missing=False)),
        "virtual-dataset-missing-source": obs_case(_virtual(missing=True)),
        "model-file-absolute": states_case("/etc/passwd"),
        "model-file-dotdot": states_case("../elsewhere/secret.xml"),
        "model-file-dotdot-inside": states_case("sub/../../elsewhere/secret.xml"),
        "model-file-symlink-out": states_case(
            "link.xml", {"link.xml": lambda tmp: tmp / "elsewhere" / "secret.xml"}
        ),
        "model-include": states_case(
            lambda tmp: xml_with(f'<include file="{tmp}/elsewhere/secret.xml"/>', "mujoco")
        ),
        "model-include-relative": states_case(
            xml_with('<include file="elsewhere/secret.xml"/>', "mujoco")
        ),
        "model-attach": states_case(
            lambda tmp: xml_with(f'<model name="m" file="{tmp}/elsewhere/secret.xml"/>', "asset")
        ),
        "model-flexcomp-file": states_case(
            xml_with('<flexcomp name="f" type="mesh" file="/etc/passwd" dim="2"/>')
        ),
        "list-keys-external-data": _list_keys(_ext_group),
    },
    HANGS: {
        "input-fifo": _input_fifo,
        "bag-db3-endless-view": _bag("sqlite3", change=_endless_view),
        "model-file-fifo": states_case("pipe.xml", {"pipe.xml": "FIFO"}),
        "model-option-fifo": _model_fifo,
        "external-link-fifo": obs_case(
            lambda file, tmp: _ext_link(str(_fifo(tmp, "pipe.h5")))(file, tmp)
        ),
        "model-include-fifo": states_case(
            lambda tmp: xml_with(f'<include file="{_fifo(tmp, "inc.xml")}"/>', "mujoco")
        ),
        "model-100000-bodies": states_case(xml_with('<body><geom size=".01"/></body>' * 100_000)),
        "model-nested-replicate": states_case(
            xml_with(
                '<replicate count="1000" offset="0 0 .1"><replicate count="1000" offset=".1 0 0">'
                '<body><geom size=".01"/></body></replicate></replicate>'
            )
        ),
        "model-lengthrange-all": Succeeds(
            states_case(
                xml_with(
                    '<compiler><lengthrange mode="all" useexisting="false"/></compiler>', "mujoco"
                ).replace("</mujoco>", '<actuator><muscle joint="arm_x"/></actuator></mujoco>')
            )
        ),
        "model-flexcomp-grid": states_case(
            xml_with(
                '<flexcomp name="f" type="grid" count="300 300 1" spacing=".01 .01 .01" dim="2"/>'
            )
        ),
    },
    SIZES: {
        "dataset-2e8-int8": obs_case(_declared(**BIG)),
        "dataset-chunk-bomb": obs_case(
            _declared(shape=(10, 3), maxshape=(None, 3), dtype="f8", chunks=(20_000_000, 3))
        ),
        "mask-bomb": obs_case(
            _mask(lambda m: m.create_dataset("train", shape=(20_000_000,), dtype="S100")),
            "--mask",
            "train",
        ),
        "grid-rate": obs_case(lambda f, t: None, "--dt", "100", "--rate", "1e5"),
        "document-bytes": _limited("IMITREC_LIMIT_DOCUMENT_BYTES", "1000", _demos_cmd("reproduce")),
        "bag-metadata-alias-bomb": _bag("sqlite3", change=_metadata_bomb),
        "bag-bz2-chunk": _limited("IMITREC_LIMIT_BAG_CHUNK_BYTES", "1000", _bag("ros1", "bz2")),
        "bag-lz4-chunk": _limited("IMITREC_LIMIT_BAG_CHUNK_BYTES", "1000", _bag("ros1", "lz4")),
        "bag-metadata-bytes": _limited("IMITREC_LIMIT_BAG_METADATA_BYTES", "100", _bag("sqlite3")),
        "model-bytes": _limited("IMITREC_LIMIT_MODEL_BYTES", "1000", states_case(hf.XML)),
    },
    TRACEBACKS: {
        "soft-link-cycle": obs_case(_soft_cycle),
        "list-keys-dangling-links": Succeeds(_list_keys(_dangling)),
        "mask-is-a-group": obs_case(_mask(lambda m: m.create_group("train")), "--mask", "train"),
        "mask-numbers": obs_case(
            _mask(lambda m: m.create_dataset("train", data=np.arange(3.0))), "--mask", "train"
        ),
        "scalar-dataset": obs_case(_declared(data=1.0)),
        "empty-dataspace": obs_case(_declared(data=h5py.Empty("f8"))),
        "zero-length-dataset": obs_case(_declared(shape=(0, 3), dtype="f8")),
        "control-freq-1e400": obs_case(
            _attrs("env_args", '{"env_kwargs": {"control_freq": 1e400}}')
        ),
        "control-freq-5e-324": obs_case(
            _attrs("env_args", '{"env_kwargs": {"control_freq": 5e-324}}')
        ),
        "env-args-deep": obs_case(_attrs("env_args", "[" * 100_000 + "]" * 100_000)),
        "name-not-utf8": obs_case(_rename(b"demo_\xff\xfe")),
        "name-escape": obs_case(_rename("demo_\x1b[31m1")),
        "demo-number-5000-digits": obs_case(_rename("demo_" + "9" * 5000), "--demos", "0,1"),
        "demos-option-5000-digits": obs_case(lambda f, t: None, "--demos", "9" * 5000),
        "demos-range-5000-digits": obs_case(lambda f, t: None, "--demos", "0-" + "9" * 5000),
        "model-file-binary": states_case(np.void(b"\x00\xff\xfe<mujoco")),
        "model-file-long": states_case("a" * 10_000),
        "model-option-binary": lambda tmp: [
            "import-hdf5",
            str(base_file(tmp)),
            "-m",
            str(write_map(tmp, STATES_MAP)),
            "--model",
            shutil.which("ls") or "/bin/ls",
            "-o",
            str(tmp / "out.json"),
        ],  # fmt: skip
    },
    UNREADABLE: {
        "positions-1e10": obs_case(_big_positions),
        "times-beyond-1e12": obs_case(lambda f, t: None, "--dt", "1e12"),
        "action-control-character": obs_case(lambda f, t: None, "--action", "lift\x1b[2J"),
        "frame-control-character": lambda tmp: imports(
            base_file(tmp), write_map(tmp, {**OBS_MAP, "frame": "world\x07"})
        ),
        "property-control-character": lambda tmp: imports(
            base_file(tmp),
            write_map(
                tmp,
                {
                    **OBS_MAP,
                    "entities": {
                        **OBS_MAP["entities"],
                        "cube": {**OBS_MAP["entities"]["cube"], "properties": {"c": "a\rb"}},
                    },
                },
            ),
        ),
    },
    AMBIGUITY: {
        "yaml-map-duplicate-key": lambda tmp: _map_dup(
            tmp, yaml.safe_dump(OBS_MAP, sort_keys=False) + "frame: base\n"
        ),
        "json-map-duplicate-key": lambda tmp: imports(
            base_file(tmp), _text(tmp, "map.json", json.dumps(OBS_MAP)[:-1] + ', "frame": "b"}')
        ),
        "demonstrations-duplicate-key": lambda tmp: [
            "reproduce",
            str(
                _text(
                    tmp,
                    "d.json",
                    (EXAMPLES / "place_cup_on_coaster.json").read_text()[:-2]
                    + ', "frame": "world"}\n',
                )
            ),  # fmt: skip
            str(EXAMPLES / "scene.json"),
        ],
        "bag-metadata-duplicate-key": _bag("sqlite3", change=_metadata_duplicate),
        "tf-cycle": _tf_bag((("head_tilt_link", "base_link"),)),
        "tf-two-parents": _tf_bag((("head_pan_link", "r_shoulder_pan_link"),)),
    },
    SCALE: {
        "entities-101": _many_entities,
        "pairs-by-demonstrations": _limited(
            "IMITREC_LIMIT_PAIRS_BY_DEMONSTRATIONS", "10", _demos_cmd("reproduce")
        ),
        "leave-one-out-demonstrations": _limited(
            "IMITREC_LIMIT_LEAVE_ONE_OUT_DEMONSTRATIONS", "3", _demos_cmd("leave-one-out")
        ),
    },
}

#: What the line of a case must say, where exit 2 could come from elsewhere (a bag of one
#: demonstration is refused at its end anyway).
EXPECT = {
    "bag-db3-endless-view": "holds a view",
    "bag-metadata-alias-bomb": "more than 20,000,000 values",
    "bag-bz2-chunk": "a chunk decompresses to more than",
    "bag-lz4-chunk": "a chunk decompresses to more than",
    "bag-metadata-bytes": "IMITREC_LIMIT_BAG_METADATA_BYTES",
    "bag-metadata-duplicate-key": "is given twice",
    "tf-cycle": "form a cycle",
    "tf-two-parents": "has two parents",
}

#: Cases of each class that ``make test`` runs; CI runs them all (the others are slow).
FAST_CASES = 3


def _params():
    for klass, cases in CASES.items():
        for k, (name, build) in enumerate(cases.items()):
            marks = [pytest.mark.fuzz(klass)] + [pytest.mark.slow] * (k >= FAST_CASES)
            build.expect = EXPECT.get(name, "")
            yield pytest.param(build, id=f"{klass.partition(' ')[2]}:{name}", marks=marks)


@pytest.mark.parametrize("build", list(_params()))
def test_every_hostile_recording_gives_one_line_and_exit_2(tmp_path, capsys, monkeypatch, build):
    monkeypatch.setattr(os, "environ", dict(os.environ))  # a case may set a limit
    argv = build(tmp_path)
    capsys.readouterr()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    started = time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(argv)
    seconds = time.process_time() - started
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert "Traceback" not in out + err
    assert [str(w.message) for w in caught] == []
    assert seconds < SECONDS, seconds
    assert all(line.isprintable() for line in (out + err).splitlines()), (out + err)[-500:]
    if isinstance(build, Succeeds):
        assert code == 0, err[-500:]
        assert all(line.startswith("imitrec: ") for line in lines), err[-500:]
        return
    assert code == 2, (code, err[-500:])
    assert len(lines) == 1 and lines[0].startswith("imitrec: "), err[-500:]
    assert build.expect in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written


def test_every_class_has_cases():
    assert all(len(cases) >= 3 for cases in CASES.values())


# ----------------------------------------------- no file outside those named is opened

STRACE = shutil.which("strace")
IMITREC = Path(sys.executable).with_name("imitrec")


def _opened(log: Path) -> set[str]:
    """Paths that the traced processes opened (successfully or not)."""
    out = set()
    for line in log.read_text(errors="replace").splitlines():
        if '"' in line and ("open(" in line or "openat(" in line or "openat2(" in line):
            out.add(line.split('"')[1])
    return out


@pytest.mark.skipif(STRACE is None, reason="needs strace to record the opens of C libraries")
@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=[pytest.mark.fuzz(NOT_NAMED)] + [pytest.mark.slow] * (k > 0))
        for k, n in enumerate(CASES[NOT_NAMED])
    ],
)
def test_a_hostile_import_opens_no_file_but_those_named(tmp_path, name):
    """Every ``open`` of the import -- Python's, HDF5's and MuJoCo's, in every process --
    is recorded (``strace -f``): none is of a file below the inputs' folder that the
    command line does not name, nor of ``/etc/passwd``."""
    argv = CASES[NOT_NAMED][name](tmp_path)
    named = {str(Path(a)) for a in argv if a.startswith(str(tmp_path))}
    log = tmp_path.parent / f"{tmp_path.name}.strace"
    done = subprocess.run(
        [STRACE, "-f", "-qq", "-e", "trace=open,openat,openat2", "-o", str(log), str(IMITREC)]
        + argv,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2, done.stderr[-500:]
    opened = {str(Path(p)) for p in _opened(log)}
    inside = {p for p in opened if p.startswith(str(tmp_path))}
    output = str(tmp_path / "out.json")
    unnamed = {p for p in inside - named if not Path(p).name.startswith(".out.json.")}
    unnamed -= {str(tmp_path), str(tmp_path / "models"), output}
    assert unnamed == set(), unnamed
    assert "/etc/passwd" not in opened
    assert not any("elsewhere" in p for p in opened)
