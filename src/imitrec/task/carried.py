"""The object a carrying step holds, where it travels less than a single motion's would.

The held-object test of the single motions (:class:`~imitrec.method.held.HeldDetection`)
asks the held object to travel ``min_travel`` (5 cm) in some demonstration, so that an
object merely resting near a gripper that barely moves is not taken as held.  A step
of a whole task that starts with a grasp is known to carry something, and may carry
it less far: robosuite's Lift recordings stop once the cube is lifted, 3 cm for the
Sawyer.  Where the test finds nothing held in such a step, it is asked again with
``min_travel`` at half the distance the gripper travels in the step (the median over
the demonstrations, start to end): an object rigid in the gripper's frame that goes
half as far as the gripper is carried, an object lying still is not.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..method.held import HeldDetection
from ..scene import DemonstrationSet


def carrying_detection(
    part: DemonstrationSet, gripper: str, base: HeldDetection | None = None
) -> HeldDetection | None:
    """The held test for a carrying step whose object ``base`` does not find, or None.

    ``min_travel`` becomes half the gripper's median travel over the step's
    demonstrations (start to end); None if that is no shorter than ``base``'s, or
    ``base`` already finds the held object.
    """
    base = base or HeldDetection()
    if base.detect(part).get(gripper) is not None:
        return None
    travels = []
    for demo in part.demonstrations:
        track = demo.poses.get(gripper)
        if track is None:
            continue
        seen = np.flatnonzero(np.isfinite(track[:, :3]).all(axis=1))
        if len(seen) >= 2:
            travels.append(float(np.linalg.norm(track[seen[-1], :3] - track[seen[0], :3])))
    if not travels:
        return None
    travel = 0.5 * float(np.median(travels))
    if not 0 < travel < base.min_travel:
        return None
    detection = replace(base, min_travel=travel)
    return detection if detection.detect(part).get(gripper) is not None else None
