"""A whole task built by hand, for the tests of the task layer: pick the cup, place it.

Each demonstration: the gripper reaches the cup standing on the table (step 1),
closes on it, carries it onto the coaster (step 2), opens, and withdraws 12 cm up
(step 3).  The opening (metres between the fingers) is recorded at every sample.
Poses ``(..., 7)`` ``[x, y, z, qx, qy, qz, qw]`` in the frame ``torso``; every
builder takes an explicit ``numpy.random.Generator``.
"""

from __future__ import annotations

import numpy as np
from factories import (
    CUP_ON_COASTER,
    FRAME,
    GRASP,
    TABLE,
    jitter,
    place_entities,
    random_gripper_start,
    straight_track,
)

from imitrec.poses import compose, inverse, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene

#: The fingers wide open, and closed on the cup (metres).
OPEN, ON_CUP = 0.085, 0.065
#: The cup's centre above the table when it stands on it.
CUP_HEIGHT = 0.055
#: Sampling period (seconds).
PERIOD = 0.1
#: The withdrawal: the gripper's goal relative to where it let go.
WITHDRAW = pose_from_xyz_yaw([0.0, 0.0, 0.12])


def random_cup(rng: np.random.Generator) -> np.ndarray:
    """The cup standing anywhere on the near half of the table."""
    return pose_from_xyz_yaw(
        [rng.uniform(0.45, 0.65), rng.uniform(0.05, 0.3), TABLE + CUP_HEIGHT],
        rng.uniform(-np.pi, np.pi),
    )


def random_coaster(rng: np.random.Generator) -> np.ndarray:
    """The coaster anywhere on the far half of the table."""
    return pose_from_xyz_yaw(
        [rng.uniform(0.45, 0.75), rng.uniform(-0.3, -0.05), TABLE], rng.uniform(-np.pi, np.pi)
    )


def still(pose: np.ndarray, samples: int) -> np.ndarray:
    return np.repeat(pose[None], samples, axis=0)


def closing(samples: int, start: float, end: float) -> np.ndarray:
    """The opening going from ``start`` to ``end`` over ``samples`` samples (smoothly)."""
    s = np.linspace(0.0, 1.0, samples)
    return start + (end - start) * s**2 * (3 - 2 * s)


def pick_and_place_demonstration(
    name: str,
    rng: np.random.Generator,
    noise: float = 0.0005,
    opening_noise: float = 0.0003,
    close_samples: int = 4,
    regrip: bool = False,
    nudge: float = 0.0,
    from_above: float = 0.0,
) -> Demonstration:
    """One demonstration of the whole task (about 7 s at 10 Hz).

    ``close_samples`` is how long the fingers take to close (a slow close with many);
    ``regrip`` loosens the fingers for 0.2 s halfway through the carry and closes
    them again (a brief re-grip, no event); ``nudge`` (metres) is how far the fingers
    push the cup along their way in over the last 6 samples of the reach, before they
    close on it where it stopped (a person teleoperating a robot often does);
    ``from_above`` (metres) ends the carry coming straight down onto the coaster from that
    high over the cup's place (a third of the carry's samples).
    """
    cup, coaster = random_cup(rng), random_coaster(rng)
    gripper_start = random_gripper_start(rng)
    pushed = cup.copy()
    if nudge:
        way = cup[:3] - gripper_start[:3]
        way[2] = 0.0
        pushed[:3] += nudge * way / np.linalg.norm(way)
    at_cup = compose(pushed, inverse(GRASP))
    cup_goal = compose(coaster, CUP_ON_COASTER)
    at_coaster = compose(cup_goal, inverse(GRASP))
    away = compose(at_coaster, WITHDRAW)
    reach = straight_track(gripper_start, at_cup, 20)
    if from_above:
        over = compose(pose_from_xyz_yaw([0.0, 0.0, from_above]), at_coaster)
        over[:3] = at_coaster[:3] + [0.0, 0.0, from_above]
        carry = np.concatenate(
            [straight_track(at_cup, over, 17), straight_track(over, at_coaster, 9)[1:]]
        )
    else:
        carry = straight_track(at_cup, at_coaster, 25)
    withdraw = straight_track(at_coaster, away, 15)
    gripper = np.concatenate(
        [reach, still(at_cup, close_samples + 2), carry, still(at_coaster, 6), withdraw]
    )
    opening = np.concatenate(
        [
            np.full(len(reach), OPEN),
            closing(close_samples + 2, OPEN, ON_CUP),
            np.full(len(carry), ON_CUP),
            closing(6, ON_CUP, OPEN),
            np.full(len(withdraw), OPEN),
        ]
    )
    if regrip:
        middle = len(reach) + close_samples + 2 + len(carry) // 2
        opening[middle : middle + 2] = ON_CUP + 0.6 * (OPEN - ON_CUP)
    samples = len(gripper)
    held_from, held_to = len(reach) + close_samples + 1, len(reach) + close_samples + 2 + len(carry)
    cup_track = still(cup, samples)
    if nudge:  # pushed over the reach's last 6 samples, then still where it was grasped
        share = np.linspace(0.0, 1.0, 6)[:, None]
        cup_track[len(reach) - 6 : len(reach), :3] = cup[:3] + share * (pushed[:3] - cup[:3])
        cup_track[len(reach) :] = pushed
    cup_track[held_from:held_to] = compose(gripper[held_from:held_to], GRASP)
    cup_track[held_to:] = cup_goal
    poses = {
        "gripper": gripper,
        "cup": jitter(cup_track, rng, noise),
        "coaster": jitter(still(coaster, samples), rng, noise),
    }
    opening = np.clip(opening + rng.normal(0.0, opening_noise, samples), 0.0, None)
    return Demonstration(name, np.arange(samples) * PERIOD, poses, {"gripper": opening})


def pick_and_place(rng: np.random.Generator, n: int = 6, **options) -> DemonstrationSet:
    """``n`` demonstrations of picking the cup up and placing it on the coaster."""
    demos = [pick_and_place_demonstration(f"demo-{d + 1:02d}", rng, **options) for d in range(n)]
    return DemonstrationSet("pick_and_place", FRAME, place_entities(), demos)


def pick_and_place_scene(rng: np.random.Generator) -> Scene:
    """A new start: the gripper anywhere, open; the cup and the coaster anywhere."""
    return Scene(
        FRAME,
        {
            "gripper": random_gripper_start(rng),
            "cup": random_cup(rng),
            "coaster": random_coaster(rng),
        },
        openings={"gripper": OPEN},
    )


def expected_goals(scene: Scene) -> dict[str, np.ndarray]:
    """Where each step should end in ``scene``: the gripper at the cup, the cup on the
    coaster, the gripper withdrawn above it (positions ``(3,)``)."""
    cup_goal = compose(scene.poses["coaster"], CUP_ON_COASTER)
    return {
        "reach": compose(scene.poses["cup"], inverse(GRASP))[:3],
        "carry": cup_goal[:3],
        "withdraw": compose(compose(cup_goal, inverse(GRASP)), WITHDRAW)[:3],
    }


# ------------------------------------------------------------------ recordings as they come


def stopped_at(demo: Demonstration, last: int) -> Demonstration:
    """``demo`` as a recording stopped at sample ``last`` (included)."""
    keep = slice(0, last + 1)
    return Demonstration(
        demo.name,
        demo.times[keep].copy(),
        {name: track[keep].copy() for name, track in demo.poses.items()},
        {name: opening[keep].copy() for name, opening in demo.openings.items()},
    )


def with_reset_start(
    demo: Demonstration,
    samples: int = 10,
    opening: float | None = None,
    falling: dict[str, float] | None = None,
    fall_samples: int = 3,
) -> Demonstration:
    """``demo`` after ``samples`` samples of a simulator's reset: the hand still where it
    starts, the fingers at ``opening`` (opened to the demonstration's first opening at
    the end of the reset), and each object of ``falling`` dropping from that height
    onto where it lies over the first ``fall_samples`` samples (settling)."""
    first = {name: track[0] for name, track in demo.poses.items()}
    head = {name: np.repeat(pose[None], samples, axis=0) for name, pose in first.items()}
    for name, drop in (falling or {}).items():
        lift = np.zeros(samples)
        lift[:fall_samples] = drop * (1 - np.arange(fall_samples) / fall_samples) ** 2
        head[name] = head[name].copy()
        head[name][:, 2] += lift
    openings = {}
    for name, values in demo.openings.items():
        start = np.full(samples, values[0] if opening is None else opening)
        start[-1] = values[0]
        openings[name] = np.concatenate([start, values])
    times = np.concatenate([np.arange(samples) * PERIOD, demo.times + samples * PERIOD])
    poses = {name: np.concatenate([head[name], track]) for name, track in demo.poses.items()}
    return Demonstration(demo.name, times, poses, openings)


# ------------------------------------------------------------------ two objects, either order

#: A block's centre above its pad's when it sits on it.
ON_PAD = pose_from_xyz_yaw([0.0, 0.0, 0.03])
COLOURS = ("red", "blue")


def paired_entities(kinds: tuple[str, str], key: str, values: tuple) -> dict[str, Entity]:
    """The gripper and, for each of ``kinds`` (categories) and each of ``values`` of the
    property ``key``, one object named ``<value>_<kind>``."""
    entities = {"gripper": Entity("gripper", "end_effector")}
    for kind in kinds:
        for value in values:
            entities[f"{value}_{kind}"] = Entity(
                f"{value}_{kind}", "object", {"category": kind, key: value}
            )
    return entities


def two_blocks_entities() -> dict[str, Entity]:
    """A red and a blue block, a red and a blue pad (category and color properties)."""
    return paired_entities(("block", "pad"), "color", COLOURS)


def two_blocks_layout(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The blocks on the near half of the table, the pads on the far half, apart."""
    blocks = [[0.45, 0.1], [0.62, 0.25]]
    pads = [[0.5, -0.15], [0.7, -0.3]]
    rng.shuffle(blocks)
    rng.shuffle(pads)
    out = {}
    for colour, (x, y) in zip(COLOURS, blocks, strict=True):
        xy = [x + rng.uniform(-0.03, 0.03), y + rng.uniform(-0.03, 0.03)]
        out[f"{colour}_block"] = pose_from_xyz_yaw([*xy, TABLE + 0.03], rng.uniform(-3, 3))
    for colour, (x, y) in zip(COLOURS, pads, strict=True):
        xy = [x + rng.uniform(-0.03, 0.03), y + rng.uniform(-0.03, 0.03)]
        out[f"{colour}_pad"] = pose_from_xyz_yaw([*xy, TABLE], rng.uniform(-3, 3))
    return out


def two_blocks_demonstration(name: str, rng: np.random.Generator, first: str) -> Demonstration:
    """Each block onto the pad of its colour, ``first``'s first, then withdraw 12 cm."""
    layout = two_blocks_layout(rng)
    order = [first, *(c for c in COLOURS if c != first)]
    return placing(name, rng, layout, [(f"{c}_block", f"{c}_pad") for c in order])


def placing(
    name: str, rng: np.random.Generator, layout: dict[str, np.ndarray], order: list[tuple[str, str]]
) -> Demonstration:
    """Each ``(object, target)`` of ``order`` in turn: reach the object, close, carry it
    onto the target (``ON_PAD``), open; then withdraw 12 cm.  ``layout``: the start."""
    gripper = [random_gripper_start(rng)[None]]
    opening = [np.array([OPEN])]
    tracks = {n: [p[None]] for n, p in layout.items()}
    for block, pad in order:
        at_block = compose(layout[block], inverse(GRASP))
        placed = compose(layout[pad], ON_PAD)
        at_pad = compose(placed, inverse(GRASP))
        here = gripper[-1][-1]
        pieces = [
            (straight_track(here, at_block, 15)[1:], OPEN, None),
            (still(at_block, 6), closing(6, OPEN, ON_CUP), None),
            (straight_track(at_block, at_pad, 20)[1:], ON_CUP, block),
            (still(at_pad, 6), closing(6, ON_CUP, OPEN), "release"),
        ]
        for poses, widths, carried in pieces:
            gripper.append(poses)
            opening.append(np.broadcast_to(widths, len(poses)))
            for n in tracks:
                if n == block and carried == block:
                    tracks[n].append(compose(poses, GRASP))
                elif n == block and carried == "release":
                    tracks[n].append(still(placed, len(poses)))
                else:
                    tracks[n].append(still(tracks[n][-1][-1], len(poses)))
    here = gripper[-1][-1]
    away = straight_track(here, compose(here, WITHDRAW), 12)[1:]
    gripper.append(away)
    opening.append(np.full(len(away), OPEN))
    for n in tracks:
        tracks[n].append(still(tracks[n][-1][-1], len(away)))
    hand = np.concatenate(gripper)
    poses = {
        "gripper": hand,
        **{n: jitter(np.concatenate(t), rng, 0.0005) for n, t in tracks.items()},
    }
    widths = np.clip(np.concatenate(opening) + rng.normal(0.0, 0.0003, len(hand)), 0.0, None)
    return Demonstration(name, np.arange(len(hand)) * PERIOD, poses, {"gripper": widths})


def two_blocks(rng: np.random.Generator, firsts: str) -> DemonstrationSet:
    """One demonstration per letter of ``firsts`` (``"rrrbb"``: red first, ..., blue first)."""
    demos = [
        two_blocks_demonstration(f"demo-{d + 1:02d}", rng, "red" if c == "r" else "blue")
        for d, c in enumerate(firsts)
    ]
    return DemonstrationSet("two_blocks", FRAME, two_blocks_entities(), demos)


def two_blocks_scene(rng: np.random.Generator) -> Scene:
    layout = two_blocks_layout(rng)
    return Scene(
        FRAME, {"gripper": random_gripper_start(rng), **layout}, openings={"gripper": OPEN}
    )


#: NutAssembly's pegs: fixed to the table, the same in every demonstration and scene.
PEGS = {
    "square_peg": pose_from_xyz_yaw([0.62, -0.12, TABLE], 0.0),
    "round_peg": pose_from_xyz_yaw([0.62, -0.32, TABLE], 0.0),
}
SHAPES = ("square", "round")


def two_nuts_entities() -> dict[str, Entity]:
    """A square and a round nut (category ``nut``), each with its peg (category ``peg``)."""
    return paired_entities(("nut", "peg"), "shape", SHAPES)


def two_nuts_layout(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The nuts anywhere on the near half of the table, 10 cm apart at least; the pegs fixed."""
    while True:
        nuts = [[rng.uniform(0.45, 0.7), rng.uniform(0.05, 0.3)] for _ in SHAPES]
        if np.linalg.norm(np.subtract(*nuts)) >= 0.1:
            break
    out = {
        f"{shape}_nut": pose_from_xyz_yaw([*xy, TABLE + 0.03], rng.uniform(-3, 3))
        for shape, xy in zip(SHAPES, nuts, strict=True)
    }
    return {**out, **PEGS}


def two_nuts(rng: np.random.Generator, firsts: str) -> DemonstrationSet:
    """NutAssembly as the robots were recorded: each nut onto its peg; one demonstration per
    letter of ``firsts`` (``"ssr"``: the square nut first twice, the round nut first once)."""
    demos = []
    for d, c in enumerate(firsts):
        order = list(SHAPES) if c == "s" else list(reversed(SHAPES))
        layout = two_nuts_layout(rng)
        pairs = [(f"{shape}_nut", f"{shape}_peg") for shape in order]
        demos.append(placing(f"demo-{d + 1:02d}", rng, layout, pairs))
    return DemonstrationSet("two_nuts", FRAME, two_nuts_entities(), demos)


def two_nuts_scene(rng: np.random.Generator) -> Scene:
    layout = two_nuts_layout(rng)
    return Scene(
        FRAME, {"gripper": random_gripper_start(rng), **layout}, openings={"gripper": OPEN}
    )
