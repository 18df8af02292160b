"""The registry: one explicit table, every method made by name, unknown names refused."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from imitrec.methods import REGISTRY, make_method, method_class, method_names, params_for


def test_the_table_names_every_method_and_its_class():
    assert method_names() == ["paper", "all-features", "nearest", "tpgmm", "robust"]
    for name in method_names():
        assert method_class(name).name == name


def test_the_registry_imports_no_method_and_no_method_imports_it():
    code = (
        "import sys, imitrec.methods;"
        "assert not [m for m in sys.modules if m.startswith(('imitrec.method.', "
        "'imitrec.baselines'))], sorted(sys.modules);"
        "from imitrec.methods import make_method;"
        "[make_method(n) for n in imitrec.methods.method_names()]"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    for name, (module, _, _) in REGISTRY.items():
        method_class(name)
        source = Path(sys.modules[module].__file__).read_text(encoding="utf-8")
        assert "imitrec.methods" not in source and "..methods" not in source, module


def test_an_unknown_method_is_refused_with_the_known_ones():
    with pytest.raises(KeyError, match="unknown method 'magic' .known: paper, all-features"):
        make_method("magic")


@pytest.mark.parametrize("name", ["robust", "paper", "tpgmm", "nearest"])
def test_an_unknown_parameter_is_refused_with_the_known_ones(name):
    with pytest.raises(TypeError, match=r"has no parameter 'alpah' \(its parameters: "):
        make_method(name, alpah=0.3)


def test_none_is_not_given_and_shared_options_go_to_the_methods_that_have_them():
    assert make_method("robust", neighbours=None).neighbours is None
    assert make_method("paper", alpha=None).alpha == 0.5
    given = {"alpha": 1.0, "bin_length": 0.1, "library": None}
    assert params_for("paper", given) == given
    assert params_for("all-features", given) == {"bin_length": 0.1}
    assert params_for("nearest", given) == {}
