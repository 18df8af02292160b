"""How a problem's place prints: ``FILE: line N: path.in.document: PROBLEM``."""

from __future__ import annotations

from imitrec.errors import InputError, place


def test_a_line_is_followed_by_a_colon_a_path_by_dots():
    assert place("line 3", "poses", "cup") == "line 3: poses.cup"
    assert place("line 3 column 7", "x") == "line 3 column 7: x"
    assert place("", "poses", "", "cup") == "poses.cup"
    assert place("entities", "cup", "properties", "size") == "entities.cup.properties.size"
    assert place("line 3: poses", "cup") == "line 3: poses.cup"
    assert place() == "" and place("line 2") == "line 2"


def test_relocated_nests_below_a_line():
    error = InputError("<scene>", "poses.cup", "unknown entity 'cup'").relocated(
        "<stdin>", "line 4"
    )
    assert str(error) == "<stdin>: line 4: poses.cup: unknown entity 'cup'"
