"""Demonstrations from HDF5 files in robomimic's layout, and raw robosuite recordings.

The layout (robomimic, MimicGen, LIBERO, RoboCasa; robosuite's ``demo.hdf5``)::

    data/                      attrs: env_args or env_info (JSON, with control_freq)
      demo_0/                  attrs: model_file (MuJoCo XML), num_samples
        obs/robot0_eef_pos     (T, 3)     observations, one row per step
        obs/...
        states                 (T, 1 + nq + nv)  MuJoCo states [time, qpos, qvel]
        actions                (T, A)
      demo_1/ ...
    mask/train, mask/valid     names of demonstrations (filter keys)

A map (:mod:`.hdf5_mapping`) says where each entity's pose is: keys of every
demonstration (observations, slices of a flat key, homogeneous matrices) or MuJoCo
bodies and sites posed by forward kinematics from ``states`` (:mod:`.robosuite`).
Every dataset is read whole, once per demonstration.

Step ``k`` of a demonstration is at ``k * dt`` seconds; ``dt`` is ``1 /
control_freq`` of the file's ``env_args``/``env_info``, else the time column of
``states`` (when the map reads states), else ``--dt``.  Each demonstration is then
resampled and cut like a bag (:mod:`.cutting`): by default at the file's own rate
(every step kept), or at ``--rate``; ``--split`` as import-bag has, ranges naming
the demonstration as their ``bag``.

Bad files raise :class:`~imitrec.errors.InputError` naming the file, the
demonstration and the key (a missing key lists the keys there are).
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError, one_line
from ..files import MAX_TIME, parse_json, printable, string_problem
from ..limits import how_to_raise, limit
from ..poses import pose_from_matrix, relative_pose
from ..scene import Demonstration, DemonstrationSet
from . import hdf5_checks as checks
from .cutting import (
    CutOptions,
    EntityTrack,
    Progress,
    Recording,
    UniqueNames,
    Warn,
    demonstrations_from_recording,
)
from .hdf5_mapping import (
    Hdf5Map,
    KeyRef,
    PoseSource,
    check_maps_agree,
    hdf5_map_from_dict,
    parse_key,
)
from .robosuite import StateKinematics, model_without_assets
from .robosuite_files import FRAME as FRAME_NAME
from .robosuite_files import Layout, RecordingInfo, find_layout, recording_info
from .tracks import PoseTrack, ValueTrack

#: Quaternion norms further than this from 1 are refused (a wrong slice, most likely).
QUATERNION_TOLERANCE = 1e-2


@dataclass
class Hdf5Options(CutOptions):
    """How ``import-hdf5`` reads and cuts a file (the command's options).

    The cutting options (``split``, standstills, ranges) are :class:`~.cutting.CutOptions`'.

    Attributes
    ----------
    rate : float or None
        Resampling rate, Hz; None keeps every step (the file's own rate, ``1 / dt``).
    dt : float or None
        Seconds per step, used when the file holds none (see the module docstring).
    mask : str or None
        Only the demonstrations named by ``mask/<mask>`` (robomimic's filter keys).
    demos : list of str
        Only these: names (``demo_7``), numbers (``7`` for ``demo_7``) or inclusive
        ranges of numbers (``0-49``).  Empty: all (of the mask).
    model : Path or None
        One MuJoCo XML for every demonstration, instead of the file's own.
    allow_external : bool
        Follow external links and read external and virtual datasets (other files):
        only for files the user trusts (:mod:`.hdf5_checks`).
    """

    rate: float | None = None
    dt: float | None = None
    mask: str | None = None
    demos: list[str] = field(default_factory=list)
    model: Path | None = None
    allow_external: bool = False


# --------------------------------------------------------------------------- the file


def _h5py(source: str):
    try:
        import h5py
    except ImportError:  # pragma: no cover - the hdf5 extra is missing
        raise InputError(
            source, "", "reading HDF5 files needs the h5py package (pip install 'imitrec[hdf5]')"
        ) from None
    return h5py


def _reason(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def open_file(path: str | Path):
    """The open :class:`h5py.File` (read only); :class:`InputError` if it is not one."""
    source = str(path)
    h5py = _h5py(source)
    checks.check_regular_file(path, source)
    try:
        return h5py.File(path, "r")
    except Exception as error:  # noqa: BLE001 - h5py raises OSError of many kinds
        raise InputError(source, "", f"not a readable HDF5 file ({_reason(error)})") from None


def _listing(names: Sequence[str], limit: int = 16) -> str:
    names = list(names)
    return ", ".join(names[:limit]) + (", ..." if len(names) > limit else "") or "none"


#: Digits of a demonstration's number at most (``demo_7``; longer runs are no number).
MAX_DIGITS = 18


def _number(name: str) -> int | None:
    match = re.search(r"(\d+)$", name)
    return int(match[1]) if match and len(match[1]) <= MAX_DIGITS else None


def _natural(name: str):
    number = _number(name)
    return (name[: len(name) - len(str(number))] if number is not None else name, number or 0)


def _data(file, source: str, allow_external: bool = False):
    h5py = _h5py(source)
    data = checks.child(file, "data", source, "data", allow_external)
    if not isinstance(data, h5py.Group):
        raise InputError(
            source,
            "",
            "no group 'data' (not robomimic's layout; the file holds: "
            f"{_listing(sorted(file.keys()))})",
        )
    return data


def demonstration_names(file, source: str, allow_external: bool = False) -> list[str]:
    """The demonstrations under ``data/``, in natural order (``demo_2`` before ``demo_10``).

    A demonstration's name becomes a name in the output: one with a control character
    or that is not UTF-8 is refused."""
    h5py = _h5py(source)
    data = _data(file, source, allow_external)
    groups = checks.members(data, source, "data", allow_external)
    names = sorted((n for n, g in groups.items() if isinstance(g, h5py.Group)), key=_natural)
    for name in names:
        problem = string_problem(name)
        if problem:
            raise InputError(source, f"data/{one_line(name)}", f"the name {problem}")
    if not names:
        raise InputError(source, "data", "holds no demonstration (no group under data/)")
    return names


def _text(value) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def _mask_names(node, source: str, where: str) -> list[str]:
    """The names of a mask dataset, its size checked before it is read."""
    checks.check_dataset(node, source, where)
    count = int(np.prod(node.shape))
    if count > limit("MASK_NAMES"):
        raise InputError(
            source, where, f"lists {count:,} names, beyond {how_to_raise('MASK_NAMES')}"
        )
    if node.dtype.kind not in "SUO":
        raise InputError(source, where, f"is not a list of names (dtype {node.dtype})")
    try:
        return [_text(v) for v in np.atleast_1d(node[()])]
    except Exception as error:  # noqa: BLE001 - a damaged file
        raise InputError(source, where, f"cannot read ({_reason(error)})") from None


def _mask(file, source: str, mask: str, allow_external: bool = False) -> list[str]:
    h5py = _h5py(source)
    masks = checks.child(file, "mask", source, "mask", allow_external)
    if not isinstance(masks, h5py.Group):
        raise InputError(
            source, "--mask", f"the file has no mask/ group (asked for {printable(mask)})"
        )
    node = checks.child(masks, mask, source, f"mask/{one_line(mask)}", allow_external)
    if isinstance(node, h5py.Group):
        raise InputError(source, f"mask/{one_line(mask)}", "is a group, not a list of names")
    if not isinstance(node, h5py.Dataset):
        listed = _listing(sorted(map(one_line, checks.member_names(masks, source, "mask"))))
        raise InputError(source, "--mask", f"no mask {printable(mask)} (masks: {listed})")
    return _mask_names(node, source, f"mask/{one_line(mask)}")


def select_demonstrations(file, source: str, options: Hdf5Options) -> list[str]:
    """The demonstrations ``options`` ask for, in the file's natural order."""
    names = demonstration_names(file, source, options.allow_external)
    chosen = list(names)
    if options.mask is not None:
        listed = _mask(file, source, options.mask, options.allow_external)
        missing = [n for n in listed if n not in names]
        if missing:
            raise InputError(
                source,
                f"mask/{options.mask}",
                f"names {printable(missing[0])}, which is not under data/",
            )
        chosen = [n for n in names if n in set(listed)]
    if options.demos:
        by_number = {_number(n): n for n in names}
        wanted: set[str] = set()
        for item in options.demos:
            item = item.strip()
            span = re.fullmatch(rf"(\d{{1,{MAX_DIGITS}}})-(\d{{1,{MAX_DIGITS}}})", item)
            if item in names:
                wanted.add(item)
            elif item.isdigit() and len(item) <= MAX_DIGITS and int(item) in by_number:
                wanted.add(by_number[int(item)])
            elif span and int(span[1]) <= int(span[2]):
                inside = [
                    n
                    for k, n in by_number.items()
                    if k is not None and int(span[1]) <= k <= int(span[2])
                ]
                if not inside:
                    raise InputError(
                        source, "--demos", f"no demonstration numbered {item} ({_span(names)})"
                    )
                wanted.update(inside)
            else:
                raise InputError(
                    source,
                    "--demos",
                    f"no demonstration {printable(item)} (give names, numbers or ranges such as "
                    "0-9; "
                    f"{_span(names)})",
                )
        chosen = [n for n in chosen if n in wanted]
        if not chosen:
            raise InputError(
                source,
                "--demos",
                f"none of the demonstrations asked for is in mask {options.mask!r}",
            )
    return chosen


def _span(names: list[str]) -> str:
    first, last = (printable(n, 40)[1:-1] for n in (names[0], names[-1]))
    if len(names) == 1:
        return f"the file holds {first}"
    return f"the file holds {len(names)}: {first} to {last}"


def _attribute(node, name: str, source: str, where: str):
    """An attribute's value, None if there is none; :class:`InputError` if unreadable."""
    try:
        if name not in node.attrs:
            return None
        return node.attrs[name]
    except Exception as error:  # noqa: BLE001 - an attribute of a type h5py cannot read
        raise InputError(source, f"{where}: {name}", f"cannot read ({_reason(error)})") from None


def _attribute_json(data, name: str, source: str = "<hdf5>"):
    """The JSON document of an attribute (nesting and size checked), None if it is none."""
    value = _attribute(data, name, source, "data")
    if value is None:
        return None
    try:
        return parse_json(_text(value), source)
    except InputError as error:
        if "nested deeper" in error.what or "more than" in error.what:
            raise InputError(source, f"data: {name}", error.what) from None
        return None


def _find(document, key: str):
    """The first value of ``key`` anywhere in a parsed JSON document."""
    if isinstance(document, dict):
        if key in document:
            return document[key]
        for value in document.values():
            if (found := _find(value, key)) is not None:
                return found
    elif isinstance(document, list):
        for value in document:
            if (found := _find(value, key)) is not None:
                return found
    return None


#: The rates (Hz) a file's ``control_freq`` may give: beyond them it is not a rate.
CONTROL_FREQ_RANGE = (1e-3, 1e6)


def file_time_step(file, source: str, allow_external: bool = False) -> tuple[float | None, str]:
    """``(dt, where)``: seconds per step from ``control_freq`` in ``data``'s attributes."""
    data = _data(file, source, allow_external)
    for name in ("env_args", "env_info"):
        frequency = _find(_attribute_json(data, name, source), "control_freq")
        if isinstance(frequency, int | float) and not isinstance(frequency, bool) and frequency > 0:
            low, high = CONTROL_FREQ_RANGE
            if not low <= frequency <= high:
                raise InputError(
                    source,
                    f"data: {name}",
                    f"control_freq {float(frequency):g} Hz is not a rate of {low:g} to {high:g} "
                    "Hz (give --dt)",
                )
            return 1.0 / float(frequency), f"control_freq {frequency:g} Hz in data's {name}"
    return None, ""


# --------------------------------------------------------------------------- one demonstration


class _Reader:
    """Reads the datasets of one demonstration, each once, checked."""

    def __init__(self, file, source: str, name: str, allow_external: bool = False):
        self.h5py = _h5py(source)
        self.allow_external = allow_external
        self.group = checks.resolve(file, f"data/{name}", source, f"data/{name}", allow_external)
        self.source = source
        self.name = name
        self.where = f"data/{name}"
        self.cache: dict[str, np.ndarray] = {}
        self.steps: tuple[int, str] | None = None

    def place(self, path: str) -> str:
        return f"{self.where}/{path}"

    def dataset(self, path: str) -> np.ndarray:
        """The whole dataset at ``path`` (relative to the demonstration) as floats."""
        if path in self.cache:
            return self.cache[path]
        where = self.place(path)
        node = checks.resolve(self.group, path, self.source, where, self.allow_external)
        if not isinstance(node, self.h5py.Dataset):
            raise InputError(self.source, where, self._missing(path, node))
        if node.dtype.kind not in "fiub":
            raise InputError(self.source, where, f"is not numeric (dtype {node.dtype})")
        checks.check_dataset(node, self.source, where, self.allow_external)
        try:
            raw = node[()]
        except Exception as error:  # noqa: BLE001 - a damaged file
            raise InputError(self.source, where, f"cannot read ({_reason(error)})") from None
        with np.errstate(over="ignore", invalid="ignore"):  # float16's inf, checked below
            values = np.asarray(raw, dtype=float)
        if len(values) == 0:
            raise InputError(self.source, where, "has no steps (length 0)")
        if self.steps is None:
            self.steps = (len(values), path)
        elif len(values) != self.steps[0]:
            raise InputError(
                self.source,
                self.place(path),
                f"has {len(values)} steps, {self.steps[1]} has {self.steps[0]}",
            )
        bad = ~np.isfinite(values.reshape(len(values), -1)).all(axis=1)
        if bad.any():
            raise InputError(
                self.source, self.place(path), f"not finite at step {int(np.argmax(bad))}"
            )
        self.cache[path] = values
        return values

    def _missing(self, path: str, node) -> str:
        if node is not None:
            return "is a group, not a dataset"
        parent, _, _ = path.rpartition("/")
        group = (
            checks.resolve(self.group, parent, self.source, self.where, self.allow_external)
            if parent
            else self.group
        )
        if not isinstance(group, self.h5py.Group):
            here = sorted(map(one_line, checks.member_names(self.group, self.source, self.where)))
            return f"no such key: no group {parent}/ (the demonstration holds: {_listing(here)})"
        keys = sorted(map(one_line, checks.member_names(group, self.source, self.where)))
        return f"no such key ({parent or 'the demonstration'} holds: {_listing(keys, 40)})"

    def columns(self, key: KeyRef, width: int | None = None) -> np.ndarray:
        """The values ``(T, C)`` of a key (its columns if it names some)."""
        values = self.dataset(key.path)
        if values.ndim == 1:
            values = values[:, None]
        if values.ndim != 2:
            raise InputError(
                self.source,
                self.place(key.path),
                f"has shape {values.shape}; {key.text} needs one row of numbers per step",
            )
        if key.columns is not None:
            a, b = key.columns
            if b > values.shape[1]:
                raise InputError(
                    self.source,
                    self.place(key.path),
                    f"has {values.shape[1]} columns; {key.text} needs columns {a} to {b - 1}",
                )
            values = values[:, a:b]
        if width is not None and values.shape[1] != width:
            raise InputError(
                self.source,
                self.place(key.path),
                f"has {values.shape[1]} columns, a {'position' if width == 3 else 'quaternion'} "
                f"{width}: give columns, e.g. {key.text}[0:{width}]",
            )
        return values

    def quaternions(self, key: KeyRef, order: str) -> np.ndarray:
        """Unit quaternions ``(T, 4)`` scalar last from a key in ``order``."""
        quat = self.columns(key, 4)
        if order == "wxyz":
            quat = np.roll(quat, -1, axis=1)
        norm = np.linalg.norm(quat, axis=1)
        far = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
        if far.any():
            step = int(np.argmax(far))
            problem = "a zero quaternion" if norm[step] < 1e-9 else "not a unit quaternion"
            raise InputError(
                self.source,
                self.place(key.path),
                f"{problem} at step {step} (norm {norm[step]:.3g}): are {key.text}'s columns "
                "the quaternion?",
            )
        return quat / norm[:, None]

    def matrices(self, key: KeyRef) -> np.ndarray:
        """Poses ``(T, 7)`` from homogeneous matrices ``(T, 4, 4)`` or ``(T, 16)``."""
        values = self.dataset(key.path)
        if values.shape[1:] == (16,):
            values = values.reshape(-1, 4, 4)
        if values.shape[1:] != (4, 4):
            raise InputError(
                self.source,
                self.place(key.path),
                f"has shape {values.shape}, not (T, 4, 4) homogeneous matrices",
            )
        rotation = values[:, :3, :3]
        error = np.abs(rotation @ np.swapaxes(rotation, 1, 2) - np.eye(3)).max(axis=(1, 2))
        if (error > 1e-3).any() or not np.allclose(values[:, 3], [0, 0, 0, 1], atol=1e-6):
            step = int(np.argmax((error > 1e-3) | ~np.isclose(values[:, 3], [0, 0, 0, 1]).all(1)))
            raise InputError(
                self.source, self.place(key.path), f"not a rigid transform at step {step}"
            )
        return pose_from_matrix(values)


def _model_xml(file, source: str, name: str, options: Hdf5Options) -> tuple[str, str]:
    """``(xml, where)``: the MuJoCo model of a demonstration.

    From ``--model``, from the ``model_file`` attribute (XML text), or from a file in
    the ``models/`` folder beside the HDF5 file that the attribute names (or
    ``models/<demonstration>.xml``): never from anywhere else (no absolute path, no
    ``..``, no symlink leading out of the folder).
    """
    if options.model is not None:
        return _read_model(Path(options.model), str(options.model)), str(options.model)
    where = f"data/{name}"
    group = checks.resolve(file, where, source, where, options.allow_external)
    folder = Path(source).parent / "models"
    value = _attribute(group, "model_file", source, where)
    if value is not None:
        text = _text(value)
        if text.lstrip().startswith("<"):
            if len(text.encode("utf-8", "surrogatepass")) > limit("MODEL_BYTES"):
                raise InputError(
                    source,
                    f"{where}: model_file",
                    f"{len(text):,} characters of XML, beyond {how_to_raise('MODEL_BYTES')}",
                )
            return text, f"{where}: model_file"
        candidate = _in_models(folder, text, source, f"{where}: model_file")
        return _read_model(candidate, str(candidate)), str(candidate)
    candidate = folder / f"{name}.xml"
    if candidate.is_file() and _inside(folder, candidate):
        return _read_model(candidate, str(candidate)), str(candidate)
    raise InputError(
        source,
        where,
        f"no MuJoCo model: no model_file attribute and no {candidate} (give one with --model)",
    )


def _in_models(folder: Path, text: str, source: str, where: str) -> Path:
    """The file of ``models/`` that a ``model_file`` attribute names, or :class:`InputError`."""
    shown = printable(text)
    if len(text) > 255 or string_problem(text) or "\x00" in text:
        raise InputError(source, where, f"is neither MuJoCo XML nor a file name ({shown})")
    relative = Path(text)
    if relative.is_absolute() or ".." in relative.parts:
        raise InputError(
            source,
            where,
            f"names {shown}: a model is read only from the models/ folder beside the file "
            "(no absolute path, no ..): give --model to use another",
        )
    candidate = folder / relative
    if not candidate.is_file():
        raise InputError(
            source, where, f"names {shown}, which is neither MuJoCo XML nor a file in {folder}"
        )
    if not _inside(folder, candidate):
        raise InputError(
            source,
            where,
            f"names {shown}, a symlink out of {folder}: give --model to use another model",
        )
    return candidate


def _inside(folder: Path, path: Path) -> bool:
    """Whether ``path``, symlinks resolved, lies in ``folder`` (symlinks resolved)."""
    try:
        return path.resolve().is_relative_to(folder.resolve())
    except (OSError, RuntimeError):  # a symlink loop
        return False


def _read_model(path: Path, source: str) -> str:
    """The XML text of a model file: a regular file of at most ``MODEL_BYTES``, UTF-8."""
    checks.check_regular_file(path, source, "a MuJoCo XML file")
    size = path.stat().st_size
    if size > limit("MODEL_BYTES"):
        raise InputError(source, "", f"{size:,} bytes, beyond {how_to_raise('MODEL_BYTES')}")
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(
            source, "", f"not MuJoCo XML (not UTF-8 text at byte {error.start})"
        ) from None
    except OSError as error:
        raise InputError(source, "", f"cannot read ({error.strerror})") from None


class _Models:
    """Compiled models by their XML text: each distinct model is compiled once."""

    def __init__(self):
        self.by_xml: dict[str, StateKinematics] = {}

    def kinematics(self, file, source: str, name: str, options: Hdf5Options) -> StateKinematics:
        xml, where = _model_xml(file, source, name, options)
        if xml not in self.by_xml:
            # a model_file attribute is a place in the file; a model file is its own source
            inside = where.startswith("data/")
            model = model_without_assets(xml, source if inside else where, where if inside else "")
            self.by_xml[xml] = StateKinematics(model, source, where)
        return self.by_xml[xml]


def _mujoco_frames(mapping: Hdf5Map) -> list[tuple[str, str]]:
    frames = [
        (source.source_kind, getattr(source, source.source_kind))
        for source in mapping.sources().values()
        if source.source_kind in ("body", "site")
    ]
    return frames


def read_demonstration(
    file,
    source: str,
    name: str,
    mapping: Hdf5Map,
    dt: float | None,
    options: Hdf5Options,
    models: _Models | None = None,
    warn: Warn | None = None,
) -> tuple[Recording, float]:
    """One demonstration of an open file as a :class:`~.cutting.Recording`, and its ``dt``.

    Parameters
    ----------
    file : h5py.File
    source : str
        The file as the user named it.
    name : str
        The demonstration (``demo_0``).
    mapping : Hdf5Map
    dt : float or None
        Seconds per step if known (the file's ``control_freq`` or ``--dt``); None:
        from the time column of ``states``.
    options : Hdf5Options
    """
    reader = _Reader(file, source, name, options.allow_external)
    kinematics = qpos = None
    world: dict[tuple[str, str], np.ndarray] = {}
    if mapping.uses_states():
        models = models or _Models()
        kinematics = models.kinematics(file, source, name, options)
        states = reader.dataset("states")
        qpos = kinematics.qpos(states, reader.place("states"))
        frames = _mujoco_frames(mapping)
        for entity in mapping.entities.values():
            if entity.opening is not None and entity.opening.between is not None:
                for other in entity.opening.between:
                    frames.append((kinematics.frame_kind(other, f"{reader.where}: opening"), other))
        world = kinematics.poses(qpos, frames, f"{reader.where}: model")
    times = None
    states_node = checks.child(reader.group, "states", source, reader.place("states"))
    if dt is None and isinstance(states_node, reader.h5py.Dataset):
        times = _states_times(reader.dataset("states"))
    poses = {
        entity: _pose(reader, mapping, src, world) for entity, src in mapping.sources().items()
    }
    steps = reader.steps[0] if reader.steps else 0
    if steps < 2:
        raise InputError(source, reader.where, f"has {steps} step; a demonstration needs 2")
    if dt is None and times is None:
        raise InputError(
            source,
            "data",
            "holds no time step (no control_freq in the attributes env_args or env_info, "
            "no time column in states): give --dt, seconds per step",
        )
    if times is None:
        if (steps - 1) * dt > MAX_TIME:
            raise InputError(
                source,
                reader.where,
                f"{steps:,} steps of {dt:g} s last beyond {MAX_TIME:g} s, the longest time a "
                "demonstrations file holds (is --dt or control_freq right?)",
            )
        times = np.arange(steps) * dt
    else:
        if times[-1] > MAX_TIME:
            raise InputError(
                source,
                reader.place("states"),
                f"its time column spans {times[-1]:g} s, beyond {MAX_TIME:g} s, the longest "
                "time a demonstrations file holds (give --dt)",
            )
        dt = float(np.median(np.diff(times)))
    frame = mapping.frame_source
    if frame is not None:
        frame_poses = poses.pop(mapping.frame_name)
        poses = {n: relative_pose(p, frame_poses) for n, p in poses.items()}
    tracks = {
        entity: EntityTrack(
            entity,
            src.label(),
            PoseTrack(times, poses[entity]),
            src.offset_pose(),
        )
        for entity, src in mapping.entities.items()
    }
    openings = {}
    for entity, src in mapping.entities.items():
        if src.opening is not None:
            values = _opening(reader, src, kinematics, qpos, world, entity, warn)
            openings[entity] = ValueTrack(times, values)
    return Recording(source, name, float(times[-1]), tracks, openings, times), dt


def _states_times(states: np.ndarray) -> np.ndarray | None:
    """Seconds from the first step ``(T,)``: the time column of robosuite states
    ``(T, 1 + nq + nv)`` as it is (jitter and all), or None if it does not increase."""
    if states.ndim != 2 or states.shape[1] < 1 or len(states) < 2:
        return None
    column = states[:, 0]
    if not (np.diff(column) > 0).all():
        return None
    return column - column[0]


def _time_column_text(group, source: str = "<hdf5>") -> str:
    """The ``time step:`` line of :func:`list_keys` for a demonstration without
    ``control_freq``: its states' time column, or none."""
    states = checks.child(group, "states", source, "states")
    try:
        if states is not None:
            checks.check_dataset(states, source, "states")
        times = _states_times(np.asarray(states[()], dtype=float)) if states is not None else None
    except (TypeError, ValueError, OSError, InputError):
        times = None
    if times is None:
        return "time step: none in the file (give --dt)"
    steps = np.diff(times)
    if regular(times):
        return f"time step: {steps.mean():g} s (the time column of states)"
    return (
        f"time step: {steps.min():.3g}-{steps.max():.3g} s (the time column of states, "
        "kept as it is)"
    )


def regular(times: np.ndarray) -> bool:
    """Whether ``times`` ``(T,)`` are steps of one length (to a millionth of it)."""
    steps = np.diff(times)
    return bool(len(steps) and np.ptp(steps) <= 1e-6 * steps.mean())


def _pose(reader: _Reader, mapping: Hdf5Map, src: PoseSource, world) -> np.ndarray:
    """Poses ``(T, 7)`` of one source, in the file's (or MuJoCo's world) frame."""
    kind = src.source_kind
    if kind in ("body", "site"):
        return world[(kind, getattr(src, kind))]
    if kind == "matrix":
        return reader.matrices(parse_key(src.matrix))
    position = reader.columns(parse_key(src.position), 3)
    if src.orientation is None:
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(position), 1))
    else:
        quat = reader.quaternions(parse_key(src.orientation), mapping.order(src))
        if len(quat) != len(position):  # pragma: no cover - dataset() checks the steps
            raise InputError(reader.source, reader.where, "keys of different lengths")
    return np.concatenate([position, quat], axis=1)


def _opening(reader: _Reader, src, kinematics, qpos, world, entity: str, warn) -> np.ndarray:
    """The opening ``(T,)`` of an end effector, negative values set to 0."""
    opening = src.opening
    where = f"{reader.where}: {entity}.opening"
    if opening.between is not None:
        a, b = (world[(kinematics.frame_kind(n, where), n)][:, :3] for n in opening.between)
        values = np.linalg.norm(a - b, axis=1) * opening.scale
    else:
        if opening.key is not None:
            key = parse_key(opening.key)
            columns = reader.columns(key)
            place = reader.place(key.path)
        else:
            columns = kinematics.joint_positions(qpos, opening.joints, where)
            place = where
        weights = opening.weights_for(columns.shape[1])
        if weights is None:
            raise InputError(
                reader.source,
                place,
                f"has {columns.shape[1]} columns and the opening {len(opening.weights or [])} "
                "weights: give one weight per column (or name columns, e.g. "
                f"{opening.label()}[0:2])",
            )
        values = columns @ weights * opening.scale
    negative = values < 0
    if negative.any():
        if warn and values.min() < -1e-4:
            warn(
                f"{reader.source}: {reader.where}: {entity}: the opening ({opening.label()}) is "
                f"negative at {int(negative.sum())} steps (down to {values.min():.4g}): set to 0 "
                "there; are the weights' signs right?"
            )
        values = np.where(negative, 0.0, values)
    return values


# --------------------------------------------------------------------------- robosuite's files


def robosuite_layout(
    path: str | Path, options: Hdf5Options | None = None
) -> tuple[RecordingInfo, Layout] | None:
    """What a robosuite recording is and where its entities are, or None if not one.

    The layout is looked up in the model of the first demonstration chosen
    (:func:`~.robosuite_files.find_layout`); see :mod:`.robosuite_files`.

    Raises
    ------
    InputError
        For a robosuite recording of an environment without a built-in map, or
        whose model lacks the bodies it should have.
    """
    options = options or Hdf5Options()
    source = str(path)
    with open_file(path) as file:
        info = recording_info(_data(file, source, options.allow_external).attrs)
        if info is None:
            return None
        first = select_demonstrations(file, source, options)[0]
        kinematics = _Models().kinematics(file, source, first, options)
    mujoco, model = kinematics.mujoco, kinematics.model

    def has(kind):
        return lambda name: mujoco.mj_name2id(model, kind, name) >= 0

    where = f"data/{first}: model ({info.environment})"
    layout = find_layout(
        info.environment,
        has(mujoco.mjtObj.mjOBJ_BODY),
        has(mujoco.mjtObj.mjOBJ_SITE),
        source,
        where,
    )
    return info, layout


def robosuite_map(paths: Sequence[str | Path], options: Hdf5Options | None = None) -> Hdf5Map:
    """The map of robosuite recordings, for ``import-hdf5`` without ``--map``.

    Every file must be a robosuite recording of the same environment whose
    models name the same bodies.

    Raises
    ------
    InputError
        If a file is not a robosuite recording (give ``--map``), or the files differ.
    """
    if not paths:
        raise InputError("import-hdf5", "", "no file given")
    first: tuple[str, Layout] | None = None
    for path in paths:
        found = robosuite_layout(path, options)
        if found is None:
            raise InputError(
                str(path),
                "data",
                "not a robosuite recording (no env or env_info attribute): give --map MAP "
                "(--list-keys shows what the file holds)",
            )
        if first is None:
            first = (str(path), found[1])
        elif found[1] != first[1]:
            raise InputError(
                str(path),
                "data",
                f"a robosuite {found[1].environment} recording with other bodies than "
                f"{first[0]}'s ({first[1].environment}): import them separately",
            )
    return hdf5_map_from_dict(first[1].hdf5_map(), f"{first[0]} (robosuite {first[1].environment})")


def robosuite_maps(
    paths: Sequence[str | Path], options: Hdf5Options | None = None
) -> tuple[list[Hdf5Map], list[str]]:
    """The map of each robosuite recording (:func:`robosuite_map` per file), and how
    messages name them: recordings of two robots (a Sawyer's and a Panda's Lift) in one
    import, their maps naming the same entities (:func:`~.hdf5_mapping.check_maps_agree`).

    Raises
    ------
    InputError
        If a file is not a robosuite recording (give ``--map``).
    """
    if not paths:
        raise InputError("import-hdf5", "", "no file given")
    maps, names = [], []
    for path in paths:
        maps.append(robosuite_map([path], options))
        found = robosuite_layout(path, options)
        names.append(f"{path} (robosuite {found[1].environment})")
    return maps, names


# --------------------------------------------------------------------------- every file


def file_labels(paths: Sequence[str | Path]) -> list[str]:
    """What each file's demonstrations are prefixed with when several are imported:
    its stem, or, where stems repeat (robosuite names every file ``demo.hdf5``), its
    folder's name and then its stem as needed to tell them apart."""
    paths = [Path(p) for p in paths]
    stems = [p.stem for p in paths]
    if len(set(stems)) == len(stems):
        return stems
    for depth in range(1, max(len(p.parent.parts) for p in paths) + 1):
        labels = ["-".join(p.parent.parts[-depth:]) for p in paths]
        if len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]


def _file_demonstrations(
    path: str | Path,
    mapping: Hdf5Map,
    options: Hdf5Options,
    warn: Warn | None,
    progress: Progress | None,
) -> Iterator[Demonstration]:
    """The demonstrations of one file of :func:`import_hdf5`, in the file's order.

    Each selected ``data/demo_N`` is read with the file's time step (or ``--dt``'s,
    with a warning when they differ), then cut by ``options``' split; samples keep
    their own times when the file's are irregular and no rate is asked for.
    """
    source = str(path)
    with open_file(path) as file:
        names = select_demonstrations(file, source, options)
        dt, _ = file_time_step(file, source, options.allow_external)
        if options.dt is not None:
            if dt is not None and warn and abs(dt - options.dt) > 1e-9 * dt:
                warn(f"{source}: --dt {options.dt:g} s overrides the file's {dt:g} s per step")
            dt = options.dt
        models = _Models()
        if progress:
            progress(source, 0, len(names))
        for done, name in enumerate(names, start=1):
            recording, step = read_demonstration(
                file, source, name, mapping, dt, options, models, warn
            )
            cut = replace(options, rate=options.rate or 1.0 / step)
            if options.rate is None and not regular(recording.times):
                cut.times = recording.times  # every step at its own time
            yield from demonstrations_from_recording(
                recording, mapping, cut, warn, prefix_range_names=True
            )
            if progress:
                progress(source, done, len(names))


def import_hdf5(
    paths: Sequence[str | Path],
    mapping: Hdf5Map | Sequence[Hdf5Map],
    options: Hdf5Options | None = None,
    *,
    action: str | None = None,
    warn: Warn | None = None,
    progress: Progress | None = None,
    map_names: Sequence[str] | None = None,
) -> DemonstrationSet:
    """Demonstrations from HDF5 files, as ``imitrec import-hdf5`` makes them.

    Parameters
    ----------
    paths : sequence of str or Path
        robomimic-layout files (``data/demo_N/...``).
    mapping : Hdf5Map or sequence of Hdf5Map
        Which key, body or site is which entity (see :mod:`.hdf5_mapping`): one map
        for every file, or one per file (files of different robots), which must name
        the same entities, of the same kinds and properties, in the same frame
        (:func:`~.hdf5_mapping.check_maps_agree`).
    options : Hdf5Options, optional
    action : str, optional
        The action's name; default the map's ``action``.
    warn : callable, optional
        Receives one line per problem that does not stop the import.
    progress : callable, optional
        ``progress(source, done, total)`` as demonstrations are read.
    map_names : sequence of str, optional
        The maps' files, for messages (default ``map 1``, ``map 2``, ...).

    Returns
    -------
    DemonstrationSet
        One demonstration or more (robosuite's Panda files hold one; join files with
        ``imitrec join``), uniquely named (``<file stem>-<name>`` when several files
        are given), with openings where the map names them.

    Raises
    ------
    InputError
        Naming the file, the demonstration and the key.
    """
    options = options or Hdf5Options()
    if not paths:
        raise InputError("import-hdf5", "", "no file given")
    maps = [mapping] if isinstance(mapping, Hdf5Map) else list(mapping)
    if len(maps) > 1:
        if len(maps) != len(paths):
            raise InputError(
                "--map", "", f"{len(maps)} maps for {len(paths)} files: give one, or one per file"
            )
        check_maps_agree(maps, list(map_names or [f"map {i + 1}" for i in range(len(maps))]))
    maps = maps * len(paths) if len(maps) == 1 else maps
    labels = file_labels(paths)
    kept = UniqueNames("files")
    for path, mapping, label in zip(paths, maps, labels, strict=True):
        for demo in _file_demonstrations(path, mapping, options, warn, progress):
            if len(paths) > 1:
                demo.name = f"{label}-{demo.name}"
            kept.add(demo, str(path))
    demos = kept.demonstrations
    if not demos:  # pragma: no cover - every selection and split above refuses to be empty
        raise InputError(", ".join(map(str, paths)), "", "no demonstration")
    return DemonstrationSet(
        action if action is not None else maps[0].action,
        maps[0].frame_name,
        maps[0].entity_objects(),
        demos,
        ", ".join(map(str, paths)),
    )


# --------------------------------------------------------------------------- discovering keys


def list_keys(path: str | Path, options: Hdf5Options | None = None) -> str:
    """What a file holds, for writing its map: demonstrations, masks, keys, the MuJoCo model.

    The keys are those of the first selected demonstration, with their shape per
    step and type; the model's bodies, sites and joints are listed when the
    demonstration has a model and the ``mujoco`` package is installed.  Every name
    is printed escaped (no control character reaches the terminal), links are
    checked as an import checks them and dangling ones left out.
    """
    options = options or Hdf5Options()
    source = str(path)
    h5py = _h5py(source)
    external = options.allow_external
    lines = []
    with open_file(path) as file:
        names = select_demonstrations(file, source, options)
        all_names = demonstration_names(file, source, external)
        data = _data(file, source, external)
        steps = []
        for name in all_names:
            group = checks.child(data, name, source, f"data/{name}", external)
            states = None
            for key in ("actions", "states"):
                node = checks.child(group, key, source, f"data/{name}/{key}", external)
                if isinstance(node, h5py.Dataset) and node.shape:
                    states = node
                    break
            steps.append(int(states.shape[0]) if states is not None else 0)
        lines.append(
            f"{source}: {len(all_names)} demonstrations "
            f"({all_names[0]}{f' to {all_names[-1]}' if len(all_names) > 1 else ''})"
            + (f", {sum(steps)} steps" if any(steps) else "")
        )
        env = _find(_attribute_json(data, "env_args", source), "env_name") or _text(
            _attribute(data, "env", source, "data") or ""
        )
        dt, why = file_time_step(file, source, external)
        if env:
            lines.append(f"environment: {_text(env)}")
        info = recording_info(data.attrs)
        lines.append(
            f"time step: {dt:g} s ({why})" if dt else _time_column_text(data[names[0]], source)
        )
        masks = checks.child(file, "mask", source, "mask", external)
        counts = []
        if isinstance(masks, h5py.Group):
            for m, node in sorted(checks.members(masks, source, "mask", external).items()):
                if isinstance(node, h5py.Dataset):
                    count = int(np.prod(node.shape)) if node.shape else 0
                    counts.append(f"{m} ({count})")
        lines.append("masks: " + (", ".join(counts) or "none"))
        first = names[0]
        lines.append(f"keys of data/{first} (shape per step, type):")
        entries: list[tuple[str, str, str]] = []

        def visit(key, node):  # hard links only: external and soft links are not followed
            if isinstance(node, h5py.Dataset):
                shape = "()" if not node.shape else str(tuple(node.shape[1:]))
                entries.append((key, shape, str(node.dtype)))

        group = checks.resolve(file, f"data/{first}", source, f"data/{first}", external)
        group.visititems(visit)
        width = max((len(k) for k, _, _ in entries), default=0)
        for key, shape, dtype in entries:
            lines.append(f"  {key:<{width}}  {shape:<10} {dtype}")
        attrs = sorted(group.attrs.keys())
        if attrs:
            lines.append(f"attributes of data/{first}: {', '.join(attrs)}")
        try:
            xml, where = _model_xml(file, source, first, options)
        except InputError:
            xml = None
        if xml is not None:
            try:
                model = model_without_assets(xml, source, where)
                lines.append(f"MuJoCo model ({where}):")
                lines += [f"  {line}" for line in StateKinematics(model, source, where).describe()]
            except InputError as error:
                lines.append(f"MuJoCo model ({where}): {error.what}")
    if info is not None:
        lines.append(_robosuite_lines(path, info, options))
    return "\n".join(one_line(line) for text in lines for line in text.split("\n"))


def _robosuite_lines(path, info: RecordingInfo, options: Hdf5Options) -> str:
    """What ``--list-keys`` says of a robosuite recording: its built-in map, or why none."""
    robot = f", {info.robot}" if info.robot else ""
    version = f", robosuite {info.version}" if info.version else ""
    head = f"robosuite recording: {info.environment}{robot}{version}"
    try:
        found = robosuite_layout(path, options)
    except InputError as error:
        return f"{head}: no built-in map ({error.what})"
    layout = found[1]
    objects = ", ".join(f"{e} (body {b})" for e, b in layout.objects.items())
    return (
        f"{head}: no map needed\n"
        f"  frame {FRAME_NAME} (body {layout.base}); gripper (site {layout.grip_site}, opening "
        f"between {layout.fingers[0]} and {layout.fingers[1]}); {objects}"
    )
