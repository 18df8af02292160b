"""A recorded tf tree: frames joined by static and time-varying transforms.

Every edge of the tree is a ``parent -> child`` transform, the pose of the child
frame in the parent frame (what a ``geometry_msgs/TransformStamped`` says).  Edges
from ``/tf_static`` hold at all times (:class:`~.tracks.StaticPose`); edges from
``/tf`` are :class:`~.tracks.PoseTrack` s, interpolated between their samples
(linear translation, slerp rotation) and bridged over gaps up to ``max_gap``.

:meth:`TfTree.chain` finds the path between two frames (walking edges either way,
as tf does); :meth:`TfChain.at` gives the pose of the source frame in the target
frame at any times, NaN where some moving edge of the path is not known.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..files import printable
from ..poses import compose, inverse
from .tracks import Gap, Intervals, PoseTrack, StaticPose, identity_at, intersect


@dataclass(frozen=True)
class Edge:
    """One transform of the tree: the pose of ``child`` in ``parent``."""

    parent: str
    child: str
    track: PoseTrack | StaticPose

    @property
    def static(self) -> bool:
        return isinstance(self.track, StaticPose)


@dataclass(frozen=True)
class TfChain:
    """The path from ``target`` to ``source``: a list of (edge, forward) steps.

    ``forward`` is True when the step goes from the edge's parent to its child.
    """

    target: str
    source: str
    steps: tuple[tuple[Edge, bool], ...]

    def at(self, times, max_gap: float) -> np.ndarray:
        """Poses ``(N, 7)`` of ``source`` in ``target`` at ``times`` ``(N,)``, NaN if unknown."""
        times = np.asarray(times, dtype=float).reshape(-1)
        out = identity_at(times)
        if len(times) == 0:
            return out
        for edge, forward in self.steps:
            step = edge.track.at(times, max_gap)
            out = compose(out, step if forward else inverse(step))
        return out

    def intervals(self, max_gap: float) -> Intervals:
        """When every moving edge of the path is known."""
        out: Intervals = [(-np.inf, np.inf)]
        for edge, _ in self.steps:
            out = intersect(out, edge.track.intervals(max_gap))
        return out

    def gaps(self, longer_than: float) -> list[Gap]:
        """Gaps of the moving edges, each longer than ``longer_than`` and their own rhythm."""
        out: list[Gap] = []
        for edge, _ in self.steps:
            if isinstance(edge.track, PoseTrack):
                threshold = max(longer_than, 2 * edge.track.typical_interval())
                out.extend(edge.track.gaps(threshold))
        return sorted(out, key=lambda g: g.start)

    @property
    def moving(self) -> bool:
        return any(not edge.static for edge, _ in self.steps)

    def describe_span(self) -> str:
        """The time span over which the moving edges were sampled, for messages."""
        spans = [e.track for e, _ in self.steps if isinstance(e.track, PoseTrack)]
        if not spans:
            return "always (static)"
        first = max(t.first for t in spans)
        last = min(t.last for t in spans)
        return f"{first:.2f} s to {last:.2f} s" if first <= last else "never all at once"


class TfTree:
    """The frames and transforms of one recording.

    Parameters
    ----------
    static : dict of (str, str) to ndarray, shape (7,)
        ``(parent, child)`` to the pose of ``child`` in ``parent``.
    dynamic : dict of (str, str) to PoseTrack
        ``(parent, child)`` to its poses over time.  An edge both static and
        dynamic keeps its dynamic samples.
    source : str
        The recording, for messages.

    Raises
    ------
    InputError
        If a frame has two parents or the transforms form a cycle: tf's tree is a
        tree, and a path through such a graph would be whichever the search finds first.
    """

    def __init__(
        self,
        static: dict[tuple[str, str], np.ndarray],
        dynamic: dict[tuple[str, str], PoseTrack],
        source: str = "<tf>",
    ):
        self.edges: dict[tuple[str, str], Edge] = {}
        for (parent, child), pose in static.items():
            self.edges[parent, child] = Edge(parent, child, StaticPose(pose))
        for (parent, child), track in dynamic.items():
            self.edges[parent, child] = Edge(parent, child, track)
        _check_tree(self.edges, source)
        self._neighbours: dict[str, list[tuple[str, Edge, bool]]] = {}
        for edge in self.edges.values():
            self._neighbours.setdefault(edge.parent, []).append((edge.child, edge, True))
            self._neighbours.setdefault(edge.child, []).append((edge.parent, edge, False))

    @property
    def frames(self) -> set[str]:
        return set(self._neighbours)

    def chain(self, target: str, source: str) -> TfChain | None:
        """The shortest path of transforms from ``target`` to ``source``, or None.

        ``chain(target, source).at(t)`` is the pose of ``source`` in ``target``.
        """
        if target == source:
            return TfChain(target, source, ())
        if target not in self._neighbours or source not in self._neighbours:
            return None
        previous: dict[str, tuple[str, Edge, bool] | None] = {target: None}
        queue = deque([target])
        while queue:
            frame = queue.popleft()
            if frame == source:
                break
            for other, edge, forward in self._neighbours[frame]:
                if other not in previous:
                    previous[other] = (frame, edge, forward)
                    queue.append(other)
        if source not in previous:
            return None
        steps = []
        frame = source
        while (link := previous[frame]) is not None:
            frame, edge, forward = link
            steps.append((edge, forward))
        return TfChain(target, source, tuple(reversed(steps)))


def _check_tree(edges, source: str) -> None:
    """:class:`InputError` naming the frames if a frame has two parents or a cycle exists."""
    parent_of: dict[str, str] = {}
    for parent, child in sorted(edges):
        if child in parent_of and parent_of[child] != parent:
            raise InputError(
                source,
                "tf",
                f"frame {printable(child)} has two parents, {printable(parent_of[child])} and "
                f"{printable(parent)}: tf's transforms must form a tree",
            )
        parent_of[child] = parent
    done: set[str] = set()
    for start in sorted(parent_of):
        path, frame = [], start
        while frame in parent_of and frame not in done:
            if frame in path:
                cycle = path[path.index(frame) :] + [frame]
                shown = " -> ".join(printable(f) for f in reversed(cycle))
                raise InputError(
                    source, "tf", f"the transforms form a cycle ({shown}): tf's must form a tree"
                )
            path.append(frame)
            frame = parent_of[frame]
        done.update(path)
