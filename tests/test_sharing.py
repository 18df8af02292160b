"""imitrec.method.sharing: results kept only within a block, keyed by the very set."""

from __future__ import annotations

from imitrec.method.sharing import SharedResults


def test_nothing_is_kept_outside_a_block():
    shared = SharedResults(2)
    demos = object()
    shared.keep(demos, None, "result")
    assert shared.get(demos) is None and not shared.active and shared.kept == 0


def test_the_same_set_with_equal_settings_gets_its_result_until_the_outer_block_ends():
    shared = SharedResults(2)
    demos, equal_copy = [1, 2], [1, 2]
    with shared.block():
        shared.keep(demos, ("a",), "result")
        with shared.block():
            assert shared.get(demos, ("a",)) == "result"
        assert shared.active and shared.kept == 1  # the inner block's end forgets nothing
        assert shared.get(equal_copy, ("a",)) is None  # another object, though equal
        assert shared.get(demos, ("b",)) is None  # other settings
    assert shared.kept == 0 and shared.get(demos, ("a",)) is None


def test_only_the_last_size_results_are_kept():
    for size in (1, 3):
        shared = SharedResults(size)
        sets = [object() for _ in range(5)]
        with shared.block():
            for i, demos in enumerate(sets):
                shared.keep(demos, None, i)
            assert shared.kept == size
            assert [shared.get(d) for d in sets] == [None] * (5 - size) + list(range(5 - size, 5))


def test_a_later_stage_s_result_is_made_once_and_every_fit_gets_its_own_copy():
    from imitrec.method.stages.preprocessing import SHARED, shared_preprocessing
    from imitrec.method.stages.shared import Same, shared_result

    demos, made = object(), []

    def make():
        made.append([1])
        return made[-1]

    result, kept = shared_result(demos, ("x",), make, list)
    assert result is kept is made[0]  # outside a block: made, as it is
    with shared_preprocessing():
        first, kept = shared_result(demos, ("x", Same(made[0])), make, list)
        again, same = shared_result(demos, ("x", Same(made[0])), make, list)
        other, _ = shared_result(demos, ("x", Same([1])), make, list)  # an equal, not the same
    assert len(made) == 3 and same is kept is made[1]
    assert first == again == [1] and first is not again and first is not kept
    assert other is not kept and not SHARED.kept
