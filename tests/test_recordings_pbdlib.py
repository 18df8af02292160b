"""``imitrec import-pbdlib``: pbdlib-python's reach_target.npy as demonstrations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.files import load_demonstrations
from imitrec.poses import relative_pose, yaw_of
from imitrec.recordings import import_pbdlib

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "pbdlib" / "reach_target.npy"
needs_data = pytest.mark.skipif(not DATA.exists(), reason=f"{DATA} is not there")


def raw():
    return np.load(DATA, allow_pickle=True, encoding="latin1")[()]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@needs_data
def test_reach_target_maps_onto_point_and_frames():
    data = raw()
    demos = import_pbdlib(DATA)
    assert demos.frame == "canvas"
    assert demos.action == "reach_target"
    assert list(demos.entities) == ["point", "frame_0", "frame_1"]
    assert demos.entities["point"].kind == "end_effector"
    assert {demos.entities[f].kind for f in ("frame_0", "frame_1")} == {"object"}
    assert [d.name for d in demos.demonstrations] == [f"reach_target-{i:02d}" for i in range(1, 10)]
    for d, demo in enumerate(demos.demonstrations):
        x, a, b = data["x"][d], data["A"][d], data["b"][d]
        assert np.allclose(demo.times, np.arange(len(x)) / 20.0)
        point = demo.poses["point"]
        assert np.allclose(point[:, :2], x) and np.allclose(point[:, 2], 0.0)
        assert np.allclose(point[:, 3:], [0, 0, 0, 1])
        for j in (0, 1):
            frame = demo.poses[f"frame_{j}"]
            assert np.allclose(frame[:, :2], b[:, j]) and np.allclose(frame[:, 2], 0.0)
            assert np.allclose(yaw_of(frame[:, 3:]), np.arctan2(a[:, j, 1, 0], a[:, j, 0, 0]))
            # the point in frame j is A^T (x - b), as pbdlib defines it
            local = relative_pose(point, frame)
            expected = np.einsum("tji,tj->ti", a[:, j], x - b[:, j])
            assert np.allclose(local[:, :2], expected)
        # README: every movement ends within a few units of the target frame's origin
        end = relative_pose(point[-1], demo.poses["frame_1"][-1])
        assert np.linalg.norm(end[:3]) < 6.0
    yaws = np.degrees([yaw_of(d.poses["frame_1"][0, 3:]) for d in demos.demonstrations])
    assert yaws.min() == pytest.approx(-78.75) and yaws.max() == pytest.approx(56.25)


@needs_data
def test_command_writes_a_valid_file(tmp_path, capsys):
    out = tmp_path / "reach.json"
    code, stdout, err = run(capsys, "import-pbdlib", DATA, "-o", out)
    assert code == 0, err
    assert stdout == "" and "wrote 9 demonstrations" in err
    loaded = load_demonstrations(out)
    direct = import_pbdlib(DATA)
    for a, b in zip(loaded.demonstrations, direct.demonstrations, strict=True):
        for entity in a.poses:
            assert np.allclose(a.poses[entity], b.poses[entity])
    code, _, err = run(
        capsys, "import-pbdlib", DATA, "-o", out, "--rate", "10", "--scale", "0.01",
        "--action", "reach", "-q",
    )  # fmt: skip
    assert code == 0 and err == ""
    scaled = load_demonstrations(out)
    assert scaled.action == "reach"
    assert np.allclose(scaled.demonstrations[0].times[1], 0.1)
    assert np.allclose(scaled.demonstrations[0].poses["point"][:, :2], raw()["x"][0] * 0.01)


def _write(path: Path, data) -> Path:
    np.save(path, np.array(data, dtype=object), allow_pickle=True)
    return path


def _demos(count=2, steps=5, frames=2):
    rng = np.random.default_rng(0)
    eye = np.tile(np.eye(2), (steps, frames, 1, 1))
    return {
        "x": [rng.normal(size=(steps, 2)) for _ in range(count)],
        "A": [eye.copy() for _ in range(count)],
        "b": [rng.normal(size=(steps, frames, 2)) for _ in range(count)],
    }


def _bad_cases(tmp_path):
    text = tmp_path / "text.npy"
    text.write_text("not numpy at all\n")
    reflect = _demos()
    reflect["A"][1][3, 0] = [[1, 0], [0, -1]]
    nan = _demos()
    nan["x"][0][2, 1] = np.nan
    shape = _demos()
    shape["b"][1] = shape["b"][1][:, :1]
    missing = _demos()
    del missing["b"]
    return {
        "no such file": (tmp_path / "absent.npy", "no such file"),
        "not numpy": (text, "not a readable .npy file"),
        "a plain array": (_save_plain(tmp_path / "plain.npy"), "not a pbdlib demonstration file"),
        "missing key": (_write(tmp_path / "missing.npy", missing), "key b: missing"),
        "one demonstration": (_write(tmp_path / "one.npy", _demos(count=1)), "need at least 2"),
        "reflection": (_write(tmp_path / "reflect.npy", reflect), "A[1][3][0]: not a rotation"),
        "nan": (_write(tmp_path / "nan.npy", nan), "x[0]: not finite"),
        "shape": (
            _write(tmp_path / "shape.npy", shape),
            "b[1]: shape (5, 1, 2), expected (5, 2, 2)",
        ),
    }


def _save_plain(path: Path) -> Path:
    np.save(path, np.zeros((3, 2)))
    return path


@pytest.mark.parametrize(
    "case",
    ["no such file", "not numpy", "a plain array", "missing key", "one demonstration",
     "reflection", "nan", "shape"],
)  # fmt: skip
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, case):
    path, message = _bad_cases(tmp_path)[case]
    out = tmp_path / "out.json"
    code, stdout, err = run(capsys, "import-pbdlib", path, "-o", out)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"imitrec: {path}: "), err
    assert message in err
    assert not out.exists() and stdout == ""
    with pytest.raises(InputError):
        import_pbdlib(path)


def test_small_synthetic_file(tmp_path):
    path = _write(tmp_path / "tiny.npy", _demos(count=3, steps=4, frames=1))
    demos = import_pbdlib(path, rate=2.0)
    assert list(demos.entities) == ["point", "frame_0"]
    assert np.allclose(demos.demonstrations[2].times, [0, 0.5, 1.0, 1.5])
