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

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..poses import pose_from_matrix, relative_pose
from ..scene import Demonstration, DemonstrationSet
from .cutting import (
    CutOptions,
    EntityTrack,
    Progress,
    Recording,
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
    """

    rate: float | None = None
    dt: float | None = None
    mask: str | None = None
    demos: list[str] = field(default_factory=list)
    model: Path | None = None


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
    path = Path(path)
    if not path.exists():
        raise InputError(source, "", "no such file")
    if path.is_dir():
        raise InputError(source, "", "is a directory, not an HDF5 file")
    try:
        return h5py.File(path, "r")
    except Exception as error:  # noqa: BLE001 - h5py raises OSError of many kinds
        raise InputError(source, "", f"not a readable HDF5 file ({_reason(error)})") from None


def _listing(names: Sequence[str], limit: int = 16) -> str:
    names = list(names)
    return ", ".join(names[:limit]) + (", ..." if len(names) > limit else "") or "none"


def _number(name: str) -> int | None:
    match = re.search(r"(\d+)$", name)
    return int(match[1]) if match else None


def _natural(name: str):
    number = _number(name)
    return (name[: len(name) - len(str(number))] if number is not None else name, number or 0)


def _data(file, source: str):
    h5py = _h5py(source)
    data = file.get("data")
    if not isinstance(data, h5py.Group):
        raise InputError(
            source,
            "",
            "no group 'data' (not robomimic's layout; the file holds: "
            f"{_listing(sorted(file.keys()))})",
        )
    return data


def demonstration_names(file, source: str) -> list[str]:
    """The demonstrations under ``data/``, in natural order (``demo_2`` before ``demo_10``)."""
    h5py = _h5py(source)
    data = _data(file, source)
    names = sorted((n for n, g in data.items() if isinstance(g, h5py.Group)), key=_natural)
    if not names:
        raise InputError(source, "data", "holds no demonstration (no group under data/)")
    return names


def _text(value) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def _mask(file, source: str, mask: str) -> list[str]:
    h5py = _h5py(source)
    masks = file.get("mask")
    if not isinstance(masks, h5py.Group):
        raise InputError(source, "--mask", f"the file has no mask/ group (asked for {mask!r})")
    if mask not in masks or not isinstance(masks[mask], h5py.Dataset):
        raise InputError(
            source, "--mask", f"no mask {mask!r} (masks: {_listing(sorted(masks.keys()))})"
        )
    return [_text(v) for v in np.atleast_1d(masks[mask][()])]


def select_demonstrations(file, source: str, options: Hdf5Options) -> list[str]:
    """The demonstrations ``options`` ask for, in the file's natural order."""
    names = demonstration_names(file, source)
    chosen = list(names)
    if options.mask is not None:
        listed = _mask(file, source, options.mask)
        missing = [n for n in listed if n not in names]
        if missing:
            raise InputError(
                source,
                f"mask/{options.mask}",
                f"names {missing[0]!r}, which is not under data/",
            )
        chosen = [n for n in names if n in set(listed)]
    if options.demos:
        by_number = {_number(n): n for n in names}
        wanted: set[str] = set()
        for item in options.demos:
            item = item.strip()
            span = re.fullmatch(r"(\d+)-(\d+)", item)
            if item in names:
                wanted.add(item)
            elif item.isdigit() and int(item) in by_number:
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
                    f"no demonstration {item!r} (give names, numbers or ranges such as 0-9; "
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
    if len(names) == 1:
        return f"the file holds {names[0]}"
    return f"the file holds {len(names)}: {names[0]} to {names[-1]}"


def _attribute_json(data, name: str):
    value = data.attrs.get(name)
    if value is None:
        return None
    try:
        return json.loads(_text(value))
    except (ValueError, TypeError):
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


def file_time_step(file, source: str) -> tuple[float | None, str]:
    """``(dt, where)``: seconds per step from ``control_freq`` in ``data``'s attributes."""
    data = _data(file, source)
    for name in ("env_args", "env_info"):
        frequency = _find(_attribute_json(data, name), "control_freq")
        if isinstance(frequency, int | float) and not isinstance(frequency, bool) and frequency > 0:
            return 1.0 / float(frequency), f"control_freq {frequency:g} Hz in data's {name}"
    return None, ""


# --------------------------------------------------------------------------- one demonstration


class _Reader:
    """Reads the datasets of one demonstration, each once, checked."""

    def __init__(self, file, source: str, name: str):
        self.h5py = _h5py(source)
        self.group = file["data"][name]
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
        node = self.group.get(path)
        if not isinstance(node, self.h5py.Dataset):
            raise InputError(self.source, self.place(path), self._missing(path, node))
        try:
            raw = node[()]
        except Exception as error:  # noqa: BLE001 - a damaged file
            raise InputError(
                self.source, self.place(path), f"cannot read ({_reason(error)})"
            ) from None
        if raw.dtype.kind not in "fiub":
            raise InputError(self.source, self.place(path), f"is not numeric (dtype {raw.dtype})")
        values = np.asarray(raw, dtype=float)
        if values.ndim == 0:
            raise InputError(self.source, self.place(path), "is a single number, not one per step")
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
        group = self.group.get(parent) if parent else self.group
        if not isinstance(group, self.h5py.Group):
            here = sorted(self.group.keys())
            return f"no such key: no group {parent}/ (the demonstration holds: {_listing(here)})"
        keys = sorted(group.keys())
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
    """``(xml, where)``: the MuJoCo model of a demonstration."""
    if options.model is not None:
        try:
            return Path(options.model).read_text(encoding="utf-8"), str(options.model)
        except OSError as error:
            raise InputError(str(options.model), "", f"cannot read ({error.strerror})") from None
    group = file["data"][name]
    where = f"data/{name}"
    folder = Path(source).parent / "models"
    value = group.attrs.get("model_file")
    if value is not None:
        text = _text(value)
        if text.lstrip().startswith("<"):
            return text, f"{where}: model_file"
        for candidate in (folder / text, Path(source).parent / text):
            if candidate.is_file():
                return candidate.read_text(encoding="utf-8"), str(candidate)
        raise InputError(
            source,
            f"{where}: model_file",
            f"names {text!r}, which is neither MuJoCo XML nor a file in {folder}",
        )
    candidate = folder / f"{name}.xml"
    if candidate.is_file():
        return candidate.read_text(encoding="utf-8"), str(candidate)
    raise InputError(
        source,
        where,
        f"no MuJoCo model: no model_file attribute and no {candidate} (give one with --model)",
    )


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
    reader = _Reader(file, source, name)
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
    if dt is None and isinstance(reader.group.get("states"), reader.h5py.Dataset):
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
        times = np.arange(steps) * dt
    else:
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


def _time_column_text(group) -> str:
    """The ``time step:`` line of :func:`list_keys` for a demonstration without
    ``control_freq``: its states' time column, or none."""
    states = group.get("states")
    try:
        times = _states_times(np.asarray(states[()], dtype=float)) if states is not None else None
    except (TypeError, ValueError, OSError):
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
        info = recording_info(_data(file, source).attrs)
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
    demos: list[Demonstration] = []
    origin: dict[str, str] = {}
    for path, mapping, label in zip(paths, maps, labels, strict=True):
        source = str(path)
        with open_file(path) as file:
            names = select_demonstrations(file, source, options)
            dt, _ = file_time_step(file, source)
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
                for demo in demonstrations_from_recording(
                    recording, mapping, cut, warn, prefix_range_names=True
                ):
                    if len(paths) > 1:
                        demo.name = f"{label}-{demo.name}"
                    if demo.name in origin:
                        raise InputError(
                            source,
                            "",
                            f"a second demonstration named {demo.name!r} (the first is from "
                            f"{origin[demo.name]}); rename one of the files",
                        )
                    origin[demo.name] = source
                    demos.append(demo)
                if progress:
                    progress(source, done, len(names))
    if not demos:  # pragma: no cover - every selection and split above refuses to be empty
        raise InputError(", ".join(map(str, paths)), "", "no demonstration")
    return DemonstrationSet(
        action if action is not None else maps[0].action,
        maps[0].frame_name,
        maps[0].entity_objects(),
        demos,
    )


# --------------------------------------------------------------------------- discovering keys


def list_keys(path: str | Path, options: Hdf5Options | None = None) -> str:
    """What a file holds, for writing its map: demonstrations, masks, keys, the MuJoCo model.

    The keys are those of the first selected demonstration, with their shape per
    step and type; the model's bodies, sites and joints are listed when the
    demonstration has a model and the ``mujoco`` package is installed.
    """
    options = options or Hdf5Options()
    source = str(path)
    h5py = _h5py(source)
    lines = []
    with open_file(path) as file:
        names = select_demonstrations(file, source, options)
        all_names = demonstration_names(file, source)
        data = file["data"]
        steps = []
        for name in all_names:
            states = data[name].get("actions") or data[name].get("states")
            steps.append(len(states) if isinstance(states, h5py.Dataset) else 0)
        lines.append(
            f"{source}: {len(all_names)} demonstrations "
            f"({all_names[0]}{f' to {all_names[-1]}' if len(all_names) > 1 else ''})"
            + (f", {sum(steps)} steps" if any(steps) else "")
        )
        env = _find(_attribute_json(data, "env_args"), "env_name") or _text(
            data.attrs.get("env", "")
        )
        dt, why = file_time_step(file, source)
        if env:
            lines.append(f"environment: {env}")
        info = recording_info(data.attrs)
        lines.append(f"time step: {dt:g} s ({why})" if dt else _time_column_text(data[names[0]]))
        masks = file.get("mask")
        if isinstance(masks, h5py.Group) and len(masks):
            counts = [f"{m} ({len(np.atleast_1d(masks[m][()]))})" for m in sorted(masks.keys())]
            lines.append("masks: " + ", ".join(counts))
        else:
            lines.append("masks: none")
        first = names[0]
        lines.append(f"keys of data/{first} (shape per step, type):")
        entries: list[tuple[str, str, str]] = []

        def visit(key, node):
            if isinstance(node, h5py.Dataset):
                entries.append((key, str(tuple(node.shape[1:])), str(node.dtype)))

        data[first].visititems(visit)
        width = max((len(k) for k, _, _ in entries), default=0)
        for key, shape, dtype in entries:
            lines.append(f"  {key:<{width}}  {shape:<10} {dtype}")
        attrs = sorted(data[first].attrs.keys())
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
    return "\n".join(lines)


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
