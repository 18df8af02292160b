"""Demonstrations from real recordings: ROS bags, HDF5 data sets and pbdlib-python files.

* :func:`~imitrec.recordings.bags.import_bags` -- ROS 1 ``.bag`` and ROS 2
  (sqlite3 or mcap) recordings, through a map file (:mod:`.mapping`) saying which
  tf frame, marker or topic is which entity;
* :func:`~imitrec.recordings.hdf5.import_hdf5` -- HDF5 files in robomimic's layout
  (robomimic, MimicGen, LIBERO, RoboCasa) and robosuite recordings, through a map
  (:mod:`.hdf5_mapping`) naming keys or MuJoCo bodies and sites (:mod:`.robosuite`);
* :func:`~imitrec.recordings.pbdlib.import_pbdlib` -- pbdlib-python's ``.npy``
  demonstrations (2-D drawings with task frames).

Both share the resampling and ``--split`` of :mod:`.cutting`.  ``rosbags`` (the
``bags`` extra), ``h5py`` (``hdf5``) and ``mujoco`` (``sim``) are imported only when
a file needs them.
"""

from .bags import BagOptions, import_bags, read_recording
from .hdf5 import Hdf5Options, import_hdf5, list_keys
from .hdf5_mapping import Hdf5Map, load_hdf5_map
from .mapping import RecordingMap, TimeRange, load_map, load_ranges
from .pbdlib import import_pbdlib

__all__ = [
    "BagOptions",
    "Hdf5Map",
    "Hdf5Options",
    "RecordingMap",
    "TimeRange",
    "import_bags",
    "import_hdf5",
    "import_pbdlib",
    "list_keys",
    "load_hdf5_map",
    "load_map",
    "load_ranges",
    "read_recording",
]
