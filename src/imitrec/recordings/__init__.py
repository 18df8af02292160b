"""Demonstrations from real recordings: ROS bags and pbdlib-python files.

* :func:`~imitrec.recordings.bags.import_bags` -- ROS 1 ``.bag`` and ROS 2
  (sqlite3 or mcap) recordings, through a map file (:mod:`.mapping`) saying which
  tf frame, marker or topic is which entity;
* :func:`~imitrec.recordings.pbdlib.import_pbdlib` -- pbdlib-python's ``.npy``
  demonstrations (2-D drawings with task frames).

``rosbags`` (the ``bags`` extra) is imported only when a bag is read.
"""

from .bags import BagOptions, import_bags, read_recording
from .mapping import RecordingMap, TimeRange, load_map, load_ranges
from .pbdlib import import_pbdlib

__all__ = [
    "BagOptions",
    "RecordingMap",
    "TimeRange",
    "import_bags",
    "import_pbdlib",
    "load_map",
    "load_ranges",
    "read_recording",
]
