"""The decisions written by ``imitrec reproduce`` stay the same, byte for byte.

Work on speed (issue 16) must not change a single decision.  The SHA-256 digest of
``imitrec reproduce``'s output -- the whole documents: choice, scores, goal, trajectory,
candidates -- on the shipped examples and on JSON Lines files of simulated scenes, for
``paper`` and ``robust``, was recorded before that work and is compared here.

The last bits of floating-point results depend on the numerical libraries and on the
instructions numpy and OpenBLAS dispatch to on this processor (numpy's AVX-512
exponentials and sines, OpenBLAS's kernels), and those bits reach the drawn scenes
and the decisions: the digests are recorded per instruction set (:func:`instruction_set`)
and hold for the library versions recorded with them; elsewhere the test is skipped,
saying so.  To record them after a change that is *meant* to change decisions, on each
kind of machine: ``python tests/test_decisions_unchanged.py``.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy
from marks import fast_first

from imitrec.cli import main

EXAMPLES = Path(__file__).parents[1] / "examples"

#: numpy and scipy versions the digests were recorded with.
VERSIONS = {"numpy": "2.4.6", "scipy": "1.17.1"}

#: instruction set -> (what, method) -> SHA-256 of the output of ``imitrec reproduce``.
DIGESTS = {
    # recorded on main at f65617f, before issue 16's work on the decision's cost
    # (an Intel Xeon with AVX-512)
    "avx512": {
        ("example", "paper"): "5f65b0cdd30b0ec8e8499a22c7e7645ac419900528631a45cd34b396e8eddd78",
        ("example", "robust"): "99483dcf3208fed4d4fa4acb9870aceed8964d28db089a78cadd833724fa2843",
        (
            "handwritten",
            "paper",
        ): "114eb8d0ad0b3dc19f60f211438b9fc4d7f6c516e267298b9b3a163122438d03",
        (
            "handwritten",
            "robust",
        ): "1692edfb2c2a6b7079ce773681240305aad8d284e011aee54b64cc64791f86c1",
        (
            "place_on_coaster",
            "paper",
        ): "0c0c3e7b0afa457acd34d069291b0c81941daaaa0668e53806b881c88464a12b",
        (
            "place_on_coaster",
            "robust",
        ): "b8752ebcca4a84717c384812b360a029f0859f1aeae82bf4293b2370eff434ad",
        ("set_table", "paper"): "32264fde02af2b055d94d047ad72ef3ecc8366ac4495a74b7f12568dd746d249",
        # ("set_table", "robust"): changed by contact_ties' resolution, not recorded again
        # on an AVX-512 machine yet (skipped there)
        (
            "mug_on_saucer",
            "paper",
        ): "47ef569d203a84039e06144556419cd8640da7e3279ca02a195579b7eaa4851a",
        (
            "mug_on_saucer",
            "robust",
        ): "574cace803b287b96cf0e4b0a31eba4f0bfe80bbace24201c89d31ca8bcbd3f6",
        (
            "sort_red_block",
            "paper",
        ): "4513d33f8738aa7f05422c0dddcfb11499c4e6f05e9fa3147b0e4302b4e4f9de",
        (
            "sort_red_block",
            "robust",
        ): "a19664e1d81cb38402cf0de4227977b5be9936f0f6287690fc2807d5c99759fd",
        (
            "pour_into_bowl",
            "paper",
        ): "32f8055a35dc2def2c1d2cc8836b5db3be6ab543c97f8742de1504044ba86272",
        (
            "pour_into_bowl",
            "robust",
        ): "c7ead6681edde3b9fa7e74f95be849530df126a6efa02eb0eec1a61462ad2a3f",
        (
            "new_red_cup",
            "paper",
        ): "2711dca28472920b91814261073076e4dbf7e467184ad33fcff1df8f2633e2a8",
        (
            "new_red_cup",
            "robust",
        ): "72b3580a80eef95e520d3c38dd1803e1b0dfd1e5b7505c16c58e5168fe799553",
        (
            "task_pick_place",
            "paper",
        ): "0eb6c1f0b3f6ae5440c66430fc984e653da9bbc1ab7829fb8734783ffcec4b8c",
        # ("task_pick_place", "robust"): changed by released_frame, not recorded again
        # on an AVX-512 machine yet (skipped there)
    },
    # recorded on main at 3ffa9c6, before the work of 2026-12-18 (an AMD EPYC, AVX2)
    "avx2": {
        ("example", "paper"): "5f65b0cdd30b0ec8e8499a22c7e7645ac419900528631a45cd34b396e8eddd78",
        ("example", "robust"): "7d8b73b440723e62c5f13d58973a467ad650b7d01811a89bfd4a17fdc334b0c9",
        (
            "handwritten",
            "paper",
        ): "3c52e941df358e27f20712be3766e4bb29f6b3ccefe7d9adb509ffdc87e88857",
        (
            "handwritten",
            "robust",
        ): "695be3f3a55482ce23ca7bfc50c109d1006c819a7067773349c2dd337a1b19b2",
        (
            "place_on_coaster",
            "paper",
        ): "32d857a33f4b8d210dbcf2f381e3b6e49113715831b9e553fc45d9ed679c69a1",
        (
            "place_on_coaster",
            "robust",
        ): "80e5a4cb856339b6c74fb25b8b7a9f60f2a1758cb5ab72b06cc90a35193b482a",
        ("set_table", "paper"): "3dea15564b87577648db344abea8ed0fb122e97f339bf0707f70a5539d0a266d",
        # recorded again with contact_ties' ties at the demonstrations' resolution (a
        # scene's cup relative to the plate where the fork's frame led by a hair)
        ("set_table", "robust"): "2fb7b8bb09a8ba5467ed1943af953857b9e814020c91224903106aae5c31f5ef",
        (
            "mug_on_saucer",
            "paper",
        ): "4f2d28b29421dd91bcb2bbc5acbecd80ac9e0f3e8ce3193953298b7dbcd2209c",
        (
            "mug_on_saucer",
            "robust",
        ): "c24df10bb2b83bf71a21ec00c9bd383d559ffcf30ca58b1faaf3218cd3a8bd98",
        (
            "sort_red_block",
            "paper",
        ): "ba38c6d2b5fe2dda522441e411818a377528bb19737bce075f73130ac2942977",
        (
            "sort_red_block",
            "robust",
        ): "f2a89b5251ed01a6c08d19cf13e43bff8a0d243ef99f0367fcccd0083e61fed7",
        (
            "pour_into_bowl",
            "paper",
        ): "10fb5e4d7a95a591cdb97aa286735a1d043ae38ed38be6b53ebdc70677486efe",
        (
            "pour_into_bowl",
            "robust",
        ): "e87c81a4bcb99c6fd30b314dc0734662afc26a56f9fdc1c89f273b61e69ede73",
        (
            "new_red_cup",
            "paper",
        ): "1e90148f24911d03274eeb3bafc53213e71b663c6109e7e96215785e2c702750",
        (
            "new_red_cup",
            "robust",
        ): "e302906fce7b7efad17efc439ddc627257279fa81c214397a8282ddcad59ab08",
        (
            "task_pick_place",
            "paper",
        ): "f5c70fdfe417a598be04dbb5cc06b41b2cc77f1ad30e04170b9dc82f0b36fe34",
        # recorded again with released_frame (robust's withdrawals in the frame of the
        # object just let go of: the step's candidates and bins change, its goals by
        # under a millimetre)
        (
            "task_pick_place",
            "robust",
        ): "7471432045b0ce8d891ea09a82feb5c47703b224d0738077bf4b295bb4ee171d",
    },
}

CASES = {
    "example": (EXAMPLES / "place_cup_on_coaster.json", EXAMPLES / "scene.json"),
    "handwritten": (
        EXAMPLES / "handwritten" / "put_block_in_box.json",
        EXAMPLES / "handwritten" / "scene.json",
    ),
}
#: Simulated scenarios: demonstrations (seed 3) and 20 scenes (seed 4) each.
SCENARIOS = [
    "place_on_coaster",
    "set_table",
    "mug_on_saucer",
    "sort_red_block",
    "pour_into_bowl",
    "new_red_cup",
    "task_pick_place",
]
SCENES = 20


def decisions_digest(what: str, method: str, where: Path) -> str:
    """SHA-256 of ``imitrec reproduce``'s output for case ``what`` with ``method``."""
    if what in CASES:
        demos, scenes = CASES[what]
    else:
        demos, scenes = where / f"{what}.json", where / f"{what}.jsonl"
        if not demos.exists():
            assert main(["simulate", what, "--demos", "10", "--seed", "3", "-o", str(demos)]) == 0
            command = ["simulate", what, "--scenes", str(SCENES), "--seed", "4", "-o", str(scenes)]
            assert main(command) == 0
    out = where / f"{what}.{method}.out"
    assert main(["reproduce", str(demos), str(scenes), "--method", method, "-o", str(out)]) == 0
    return hashlib.sha256(out.read_bytes()).hexdigest()


def instruction_set() -> str:
    """``"avx512"`` where numpy (and OpenBLAS) dispatch to AVX-512 here, else ``"avx2"``."""
    from numpy._core._multiarray_umath import __cpu_features__

    return "avx512" if __cpu_features__.get("AVX512F") else "avx2"


def _recorded_versions() -> bool:
    return np.__version__ == VERSIONS["numpy"] and scipy.__version__ == VERSIONS["scipy"]


@pytest.mark.parametrize("what", fast_first([*CASES, *SCENARIOS], fast="example"))
@pytest.mark.parametrize("method", ["paper", "robust"])
def test_decisions_are_byte_identical_to_the_recorded_ones(tmp_path, what, method):
    if not _recorded_versions():
        pytest.skip(f"digests recorded with {VERSIONS}; here numpy {np.__version__}")
    if instruction_set() not in DIGESTS:
        pytest.skip(f"no digests recorded for {instruction_set()}")
    if (what, method) not in DIGESTS[instruction_set()]:
        pytest.skip(f"{what} {method}: not recorded again for {instruction_set()} since a change")
    assert decisions_digest(what, method, tmp_path) == DIGESTS[instruction_set()][(what, method)]


if __name__ == "__main__":  # record the digests again (prints the DIGESTS dict)
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        print(f"# {instruction_set()}:")
        print("DIGESTS = {")
        for what in [*CASES, *SCENARIOS]:
            for method in ("paper", "robust"):
                digest = decisions_digest(what, method, Path(folder))
                print(f"    ({what!r}, {method!r}): {digest!r},")
        print("}")
    sys.exit(0)
