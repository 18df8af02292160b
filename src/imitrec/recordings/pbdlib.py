"""Demonstrations from pbdlib-python's ``.npy`` files (2-D drawings with task frames).

The file is a pickled dict (``numpy.load(path, allow_pickle=True,
encoding="latin1")[()]``); each key holds one array per demonstration of ``T``
samples:

========  ==============  ==================================================
key       shape           meaning
========  ==============  ==================================================
``x``     (T, 2)          the drawn point
``A``     (T, J, 2, 2)    per sample, the 2x2 rotation of each task frame
``b``     (T, J, 2)       per sample, the origin of each task frame
``dx``    (T, 2)          the point's velocity (not used)
========  ==============  ==================================================

How it maps onto imitrec's data model:

* the reference frame is ``canvas`` (the drawing's own axes, z up out of it);
* the drawn point is the end effector ``point``: position ``(x, y, 0)``,
  identity orientation (a point has none; we do not invent one from ``dx``);
* task frame ``j`` is the object ``frame_j``: position ``(b_x, b_y, 0)``, a
  rotation about z by the angle of ``A`` (``atan2(A[1,0], A[0,0])``);
* sample ``k`` is at time ``k / rate`` seconds; the default 20 Hz is what the
  velocities of pbdlib's shipped files imply (``dx`` is about 20 times the
  displacement per sample);
* positions keep the drawing's units (about +-50 in ``reach_target.npy``),
  multiplied by ``scale`` if given -- they are *not* metres, so choose the bin
  width of ``imitrec reproduce`` (``--bin-length``) accordingly, or scale.

The file is a pickle, but it is read by a restricted unpickler
(:func:`load_pbdlib`) that builds only arrays, numbers, strings, lists and dicts: a
file naming any other class or function (the way a pickle runs code) is refused with
one line, and nothing in it runs.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files import MAX_MAGNITUDE
from ..scene import Demonstration, DemonstrationSet, Entity

CANVAS = "canvas"
POINT = "point"

#: pbdlib's GUI records at 20 Hz (its velocities are 20 x the per-sample steps).
DEFAULT_RATE = 20.0


#: The only globals a pbdlib file may name: numpy's array and dtype reconstructors.
_ALLOWED_GLOBALS = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
}


class _ArraysOnly(pickle.Unpickler):
    """An unpickler that builds arrays, numbers, strings, lists and dicts, nothing else."""

    def find_class(self, module: str, name: str):
        if (module, name) in _ALLOWED_GLOBALS:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(
            f"refused: the pickle names {module}.{name} (only arrays, numbers, strings, lists "
            "and dicts are read)"
        )

    def persistent_load(self, pid):
        raise pickle.UnpicklingError("refused: the pickle uses persistent ids")


def _read_npy(stream, source: str):
    """The content of an ``.npy`` stream; object arrays through :class:`_ArraysOnly`."""
    from numpy.lib import format as npy

    version = npy.read_magic(stream)
    if version == (1, 0):
        shape, fortran, dtype = npy.read_array_header_1_0(stream)
    else:
        shape, fortran, dtype = npy.read_array_header_2_0(stream)
    if not dtype.hasobject:
        stream.seek(0)
        return npy.read_array(stream, allow_pickle=False)
    return _ArraysOnly(stream, encoding="latin1").load()


def load_pbdlib(path: str | Path) -> dict:
    """The dict of a pbdlib-python demonstration file; :class:`InputError` if unreadable.

    The pickle inside is read by a restricted unpickler (:class:`_ArraysOnly`): nothing
    but numpy arrays and plain data is built, no code runs.
    """
    source = str(path)
    try:
        with open(path, "rb") as stream:
            loaded = _read_npy(stream, source)
    except FileNotFoundError:
        raise InputError(source, "", "no such file") from None
    except IsADirectoryError:
        raise InputError(source, "", "is a directory, not a file") from None
    except pickle.UnpicklingError as error:
        if str(error).startswith("refused"):
            raise InputError(source, "", str(error)) from None
        raise InputError(source, "", f"not a readable .npy file ({str(error)[:160]})") from None
    except RecursionError:
        raise InputError(source, "", "not a readable .npy file (nested too deeply)") from None
    except Exception as error:  # noqa: BLE001 - numpy and pickle raise many kinds
        reason = " ".join(str(error).split()) or type(error).__name__
        raise InputError(source, "", f"not a readable .npy file ({reason[:160]})") from None
    if isinstance(loaded, np.ndarray) and loaded.dtype == object and loaded.shape == ():
        loaded = loaded[()]
    if not isinstance(loaded, dict):
        raise InputError(
            source, "", "not a pbdlib demonstration file (expected a pickled dict of x, A, b)"
        )
    return loaded


def _demo_arrays(data: dict, source: str) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Validated ``(x (T,2), A (T,J,2,2), b (T,J,2))`` of every demonstration."""
    for key in ("x", "A", "b"):
        if key not in data:
            raise InputError(source, f"key {key}", "missing")
        try:
            len(data[key])
        except TypeError:
            raise InputError(source, f"key {key}", "not a list of arrays") from None
    count = len(data["x"])
    for key in ("A", "b"):
        if len(data[key]) != count:
            raise InputError(
                source, f"key {key}", f"{len(data[key])} demonstrations, but x has {count}"
            )
    out = []
    frames = None
    for d in range(count):
        try:
            x = np.asarray(data["x"][d], dtype=float)
            a = np.asarray(data["A"][d], dtype=float)
            b = np.asarray(data["b"][d], dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InputError(source, f"demonstration {d}", "not numeric arrays") from None
        if x.ndim != 2 or x.shape[1] != 2:
            raise InputError(source, f"x[{d}]", f"shape {x.shape}, expected (T, 2)")
        steps = x.shape[0]
        if steps < 2:
            raise InputError(source, f"x[{d}]", f"{steps} sample(s); need at least 2")
        if a.ndim != 4 or a.shape[0] != steps or a.shape[2:] != (2, 2):
            raise InputError(source, f"A[{d}]", f"shape {a.shape}, expected ({steps}, J, 2, 2)")
        if b.shape != (steps, a.shape[1], 2):
            raise InputError(
                source, f"b[{d}]", f"shape {b.shape}, expected ({steps}, {a.shape[1]}, 2)"
            )
        if frames is None:
            frames = a.shape[1]
        elif a.shape[1] != frames:
            raise InputError(
                source,
                f"A[{d}]",
                f"{a.shape[1]} task frames, but the first demonstration has {frames}",
            )
        for key, array in (("x", x), ("A", a), ("b", b)):
            if not np.isfinite(array).all():
                raise InputError(source, f"{key}[{d}]", "not finite (NaN or infinity)")
            if np.abs(array).max(initial=0.0) > MAX_MAGNITUDE:
                raise InputError(source, f"{key}[{d}]", f"a value beyond +-{MAX_MAGNITUDE:g}")
        det = np.linalg.det(a)
        if (det <= 1e-9).any():
            t, j = np.argwhere(det <= 1e-9)[0]
            raise InputError(source, f"A[{d}][{t}][{j}]", "not a rotation (determinant <= 0)")
        out.append((x, a, b))
    return out


def _frame_poses(a: np.ndarray, b: np.ndarray, scale: float) -> np.ndarray:
    """Poses ``(T, 7)`` of a task frame from ``A`` ``(T, 2, 2)`` and ``b`` ``(T, 2)``."""
    from scipy.spatial.transform import Rotation

    matrices = np.zeros((len(a), 3, 3))
    matrices[:, :2, :2] = a
    matrices[:, 2, 2] = 1.0
    quat = Rotation.from_matrix(matrices).as_quat()  # nearest rotation, about z
    xyz = np.column_stack([b * scale, np.zeros(len(b))])
    return np.concatenate([xyz, quat], axis=1)


def import_pbdlib(
    path: str | Path,
    *,
    rate: float = DEFAULT_RATE,
    scale: float = 1.0,
    action: str | None = None,
) -> DemonstrationSet:
    """Demonstrations from a pbdlib-python ``.npy`` file (see the module docstring).

    Parameters
    ----------
    path : str or Path
    rate : float
        Samples per second: sample ``k`` is at ``k / rate`` s.
    scale : float
        Multiplies every position (1: the drawing's own units).
    action : str, optional
        Default: the file's stem.

    Returns
    -------
    DemonstrationSet
        Frame ``canvas``; entities ``point`` (end effector) and ``frame_0``,
        ``frame_1``, ... (objects); demonstrations ``<stem>-01``, ``<stem>-02``, ...
    """
    source = str(path)
    if not (rate > 0 and np.isfinite(rate)):
        raise InputError(source, "", f"--rate must be positive (got {rate})")
    if not (scale > 0 and np.isfinite(scale)):
        raise InputError(source, "", f"--scale must be positive (got {scale})")
    arrays = _demo_arrays(load_pbdlib(path), source)
    largest = max(max(np.abs(x).max(), np.abs(b).max(initial=0.0)) for x, _, b in arrays)
    if largest * scale > MAX_MAGNITUDE:
        raise InputError(source, "", f"positions beyond +-{MAX_MAGNITUDE:g} once scaled")
    if len(arrays) < 2:
        raise InputError(source, "", f"{len(arrays)} demonstration(s); need at least 2")
    stem = Path(path).stem
    frames = arrays[0][1].shape[1]
    entities = {POINT: Entity(POINT, "end_effector")}
    entities.update({f"frame_{j}": Entity(f"frame_{j}", "object") for j in range(frames)})
    width = max(2, len(str(len(arrays))))
    demos = []
    for d, (x, a, b) in enumerate(arrays):
        steps = len(x)
        point = np.zeros((steps, 7))
        point[:, :2] = x * scale
        point[:, 6] = 1.0
        poses = {POINT: point}
        for j in range(frames):
            poses[f"frame_{j}"] = _frame_poses(a[:, j], b[:, j], scale)
        demos.append(Demonstration(f"{stem}-{d + 1:0{width}d}", np.arange(steps) / rate, poses))
    return DemonstrationSet(action if action is not None else stem, CANVAS, entities, demos)
