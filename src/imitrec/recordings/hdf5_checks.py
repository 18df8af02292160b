"""What an HDF5 file may ask of ``import-hdf5`` before anything in it is read.

Nothing outside the file the user named is read: an external link (to another
file), a dataset stored in external raw files and a virtual dataset (whose data is
in other datasets, of any file) are refused, naming the link and its target, unless
the user trusts the file (``--allow-external``).  Soft links are followed inside the
file, a cycle of them is an error.  Declared sizes are checked before data is read:
a dataset's values (its shape) and a chunk's bytes (what HDF5 decompresses at once),
against :mod:`imitrec.limits`.  Every problem is an :class:`~imitrec.errors.InputError`
naming the file and the place.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import InputError, one_line
from ..limits import how_to_raise, limit

#: Soft links followed one after another at most (HDF5's own limit is 16).
MAX_SOFT_LINKS = 16


def check_regular_file(path: str | Path, source: str, what: str = "an HDF5 file") -> None:
    """:class:`InputError` unless ``path`` is a regular file (a FIFO would block, a device
    would never end), following symlinks."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise InputError(source, "", "no such file") from None
    except OSError as error:
        raise InputError(source, "", f"cannot read ({error.strerror})") from None
    if stat.S_ISDIR(mode):
        raise InputError(source, "", f"is a directory, not {what}")
    if not stat.S_ISREG(mode):
        raise InputError(
            source, "", f"is not a regular file (a FIFO, a device or a socket), not {what}"
        )


def _h5py():
    import h5py

    return h5py


def _external(link, where: str, source: str) -> InputError:
    target = one_line(f"{link.filename}:{link.path}")
    return InputError(
        source,
        where,
        f"is an external link to {target}: another file is not read (give --allow-external "
        "to follow links of files you trust)",
    )


def child(group, name: str, source: str, where: str, allow_external=False, hops=None):
    """The member ``name`` of ``group`` (one level), links checked; None if there is none.

    Soft links are followed inside the file (at most :data:`MAX_SOFT_LINKS` in all, a
    cycle is an error); an external link is refused unless ``allow_external``.
    """
    h5py = _h5py()
    hops = [0] if hops is None else hops
    try:
        link = group.get(name, getlink=True)
    except Exception:  # noqa: BLE001 - no such member, a damaged link
        return None
    if link is None:
        return None
    if isinstance(link, h5py.ExternalLink) and not allow_external:
        raise _external(link, where, source)
    if isinstance(link, h5py.SoftLink):
        hops[0] += 1
        if hops[0] > MAX_SOFT_LINKS:
            raise InputError(
                source, where, f"soft links lead on more than {MAX_SOFT_LINKS} times (a cycle)"
            )
        target = link.path
        start = group.file["/"] if target.startswith("/") else group
        return resolve(start, target, source, where, allow_external, hops)
    try:
        return group[name]
    except Exception as error:  # noqa: BLE001 - a damaged file, an unreachable link
        raise InputError(source, where, f"cannot open ({_reason(error)})") from None


def resolve(group, path: str, source: str, where: str, allow_external=False, hops=None):
    """The object at ``path`` (``a/b/c``) below ``group``, every link on the way checked
    (:func:`child`); None if some part is missing."""
    h5py = _h5py()
    hops = [0] if hops is None else hops
    node = group
    for part in [p for p in path.split("/") if p and p != "."]:
        if not isinstance(node, h5py.Group):
            return None
        node = child(node, part, source, where, allow_external, hops)
        if node is None:
            return None
    return node


def members(group, source: str, where: str, allow_external: bool = False) -> dict:
    """``name -> object`` of a group's members, links checked (:func:`child`); dangling
    links are left out."""
    out = {}
    for name in _names(group, source, where):
        node = child(group, name, source, f"{where}/{name}".lstrip("/"), allow_external)
        if node is not None:
            out[name] = node
    return out


def member_names(group, source: str, where: str) -> list[str]:
    """The names in a group, without opening any (a link is not followed)."""
    return _names(group, source, where)


def _names(group, source: str, where: str) -> list[str]:
    try:
        names = list(group.keys())
    except Exception as error:  # noqa: BLE001
        raise InputError(source, where, f"cannot list ({_reason(error)})") from None
    for name in names:
        if isinstance(name, bytes):  # h5py gives the names that are not UTF-8 as bytes
            raise InputError(
                source, where or "/", f"holds a name that is not UTF-8 text ({name[:60]!r})"
            )
    return names


def check_dataset(node, source: str, where: str, allow_external: bool = False) -> None:
    """Refuse a dataset before it is read: data in other files, or declared sizes beyond
    the limits (values, a chunk's bytes), an empty or scalar dataspace."""
    if not allow_external:
        external = node.external
        if external:
            files = ", ".join(one_line(str(name)) for name, _, _ in external[:3])
            raise InputError(
                source,
                where,
                f"keeps its data in external files ({files}): another file is not read "
                "(give --allow-external for files you trust)",
            )
        if node.is_virtual:
            sources = node.virtual_sources()
            named = ", ".join(one_line(f"{s.file_name}:{s.dset_name}") for s in sources[:3])
            raise InputError(
                source,
                where,
                f"is a virtual dataset of {named or 'nothing'}: other datasets are not read "
                "(give --allow-external for files you trust)",
            )
    shape = node.shape
    if shape is None:
        raise InputError(source, where, "has an empty dataspace (no values)")
    if shape == ():
        raise InputError(source, where, "is a single value, not one per step")
    values = 1
    for n in shape:
        values *= int(n)
    if values > limit("DATASET_VALUES"):
        raise InputError(
            source,
            where,
            f"declares {values:,} values (shape {shape}), beyond {how_to_raise('DATASET_VALUES')}",
        )
    size = values * node.dtype.itemsize
    if size > limit("DATASET_BYTES"):
        raise InputError(
            source,
            where,
            f"declares {size:,} bytes (shape {shape}, {node.dtype}), beyond "
            f"{how_to_raise('DATASET_BYTES')}",
        )
    chunks = node.chunks
    if chunks is not None:
        size = node.dtype.itemsize
        for n in chunks:
            size *= int(n)
        if size > limit("CHUNK_BYTES"):
            raise InputError(
                source,
                where,
                f"declares chunks of {size:,} bytes (chunks {chunks}), beyond "
                f"{how_to_raise('CHUNK_BYTES')}",
            )


def _reason(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return one_line(text if len(text) <= 200 else text[:197] + "...")
