"""Limits on the work and memory a file may ask for, checked before the work starts.

Every limit is named in the error that refuses an input beyond it, and each may be
raised for files one trusts by an environment variable ``IMITREC_LIMIT_<NAME>`` (a
positive whole number), e.g. ``IMITREC_LIMIT_DATASET_VALUES=100000000``.  The table
of limits, their values and what they bound is in ``docs/hostile-input.md``.
"""

from __future__ import annotations

import os

from .errors import InputError

#: Default of every limit, by name (the suffix of its environment variable).
DEFAULTS: dict[str, int] = {
    # a JSON, JSON Lines or YAML file is read only up to this size, in bytes
    "DOCUMENT_BYTES": 512_000_000,
    # numbers of one HDF5 dataset (its declared shape), its bytes, and one chunk's bytes
    "DATASET_VALUES": 20_000_000,
    "DATASET_BYTES": 160_000_000,
    "CHUNK_BYTES": 256_000_000,
    # names in one mask of an HDF5 file
    "MASK_NAMES": 10_000_000,
    # a MuJoCo model: its XML's bytes, bodies (replicates counted), flex vertices
    "MODEL_BYTES": 64_000_000,
    "MODEL_BODIES": 2_000,
    "FLEX_POINTS": 1_000,
    # samples of one demonstration on the resampling grid of an importer
    "GRID_SAMPLES": 1_000_000,
    # deciding: entities of a demonstrations file, and entities squared times
    # demonstrations (what the features of pairs of entities cost)
    "ENTITIES": 100,
    "PAIRS_BY_DEMONSTRATIONS": 1_000_000,
    # leave-one-out fits once per demonstration
    "LEAVE_ONE_OUT_DEMONSTRATIONS": 200,
    # a ROS 1 bag's chunk, decompressed, and a ROS 2 bag's metadata.yaml, in bytes
    "BAG_CHUNK_BYTES": 256_000_000,
    "BAG_METADATA_BYTES": 10_000_000,
}


def limit(name: str) -> int:
    """The value of limit ``name`` (:data:`DEFAULTS`, or its environment variable).

    Raises
    ------
    InputError
        If the environment variable is set to anything but a positive whole number.
    """
    variable = f"IMITREC_LIMIT_{name}"
    text = os.environ.get(variable)
    if text is None:
        return DEFAULTS[name]
    text = text.strip().replace("_", "")
    if not text.isdigit() or len(text) > 18 or int(text) <= 0:
        raise InputError(variable, "", f"must be a positive whole number, got {text[:40]!r}")
    return int(text)


def how_to_raise(name: str) -> str:
    """The end of a refusal's message: the limit's name and how to raise it."""
    return f"the limit IMITREC_LIMIT_{name}={limit(name):,}; raise it for files you trust"


def check_decision_size(demonstrations) -> None:
    """Refuse, before any fit, demonstrations too large to decide on in bounded memory.

    The features of pairs of entities grow with the square of the entities and
    linearly with the demonstrations (and a context feature of ``robust`` with their
    cube): at most ``ENTITIES`` entities, and entities squared times demonstrations at
    most ``PAIRS_BY_DEMONSTRATIONS``.  :class:`InputError` naming the file, the
    limit and how to subsample.
    """
    entities = len(demonstrations.entities)
    count = len(demonstrations.demonstrations)
    source = demonstrations.source or "<demonstrations>"
    if entities > limit("ENTITIES"):
        raise InputError(
            source,
            "entities",
            f"{entities:,} entities, more than can be decided on in bounded memory "
            f"({how_to_raise('ENTITIES')}): leave out the entities no action needs",
        )
    if entities * entities * count > limit("PAIRS_BY_DEMONSTRATIONS"):
        raise InputError(
            source,
            "demonstrations",
            f"{count:,} demonstrations of {entities} entities: entities squared times "
            f"demonstrations is {entities * entities * count:,}, beyond "
            f"{how_to_raise('PAIRS_BY_DEMONSTRATIONS')}: decide on a subset (import-hdf5 "
            "--demos 0-99, or fewer entities)",
        )


def check_leave_one_out_size(demonstrations) -> None:
    """:func:`check_decision_size`, and at most ``LEAVE_ONE_OUT_DEMONSTRATIONS``
    demonstrations (leave-one-out fits once per demonstration: its work grows with
    their square)."""
    check_decision_size(demonstrations)
    count = len(demonstrations.demonstrations)
    if count > limit("LEAVE_ONE_OUT_DEMONSTRATIONS"):
        raise InputError(
            demonstrations.source or "<demonstrations>",
            "demonstrations",
            f"{count:,} demonstrations: leave-one-out fits once per demonstration, "
            f"{how_to_raise('LEAVE_ONE_OUT_DEMONSTRATIONS')}: check a subset (import-hdf5 "
            "--demos 0-99)",
        )


class _Counts:
    """What :func:`check_decision_size` reads of a demonstration set, from a document."""

    def __init__(self, document, source: str):
        document = document if isinstance(document, dict) else {}
        entities = document.get("entities")
        demonstrations = document.get("demonstrations")
        self.entities = entities if isinstance(entities, dict) else {}
        self.demonstrations = demonstrations if isinstance(demonstrations, list) else []
        self.source = source


def check_document_size(document, source: str) -> None:
    """:func:`check_decision_size` on a parsed demonstrations document, before it is
    validated: a refusal within a second, whatever the size of the file."""
    check_decision_size(_Counts(document, source))


def check_leave_one_out_document(document, source: str) -> None:
    """:func:`check_leave_one_out_size` on a parsed demonstrations document."""
    check_leave_one_out_size(_Counts(document, source))
