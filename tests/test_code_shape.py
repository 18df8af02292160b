"""The sizes the redesign of ``method/`` into stages set (issue 22), kept: no file of
``method/`` over 500 lines, no function of ``src/`` over 100, and imports that point one
way (``method/`` reads no file format, physics does not draw evaluation trials)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "imitrec"
MAX_METHOD_FILE_LINES = 500
MAX_FUNCTION_LINES = 100


def _modules(folder: Path):
    return sorted(p for p in folder.rglob("*.py"))


def test_no_file_of_the_method_is_over_500_lines():
    long = {
        str(p.relative_to(SRC)): n
        for p in _modules(SRC / "method")
        if (n := len(p.read_text().splitlines())) > MAX_METHOD_FILE_LINES
    }
    assert not long, f"split these (at most {MAX_METHOD_FILE_LINES} lines): {long}"


def test_no_function_is_over_100_lines():
    long = {}
    for path in _modules(SRC):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long[f"{path.relative_to(SRC)}:{node.lineno} {node.name}"] = lines
    assert not long, f"split these (at most {MAX_FUNCTION_LINES} lines): {long}"


def _imports(path: Path) -> set[str]:
    """The ``imitrec`` modules ``path`` imports, resolved to dotted names."""
    package = ".".join(("imitrec", *path.relative_to(SRC).with_suffix("").parts[:-1]))
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            names.add(module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return {n for n in names if n.startswith("imitrec")}


def test_physics_does_not_import_the_evaluation():
    bad = {
        str(p.relative_to(SRC)): sorted(
            m for m in _imports(p) if m.startswith("imitrec.evaluation")
        )
        for p in _modules(SRC / "physics")
    }
    assert not {k: v for k, v in bad.items() if v}


def test_decisions_and_plans_do_not_import_the_file_formats():
    # their documents are made with the formats (imitrec.encoding), not by them
    bad = {
        name: sorted(m for m in _imports(SRC / name) if m in ("imitrec.files", "imitrec.encoding"))
        for name in ("method/decision.py", "task/plan.py")
    }
    assert not {k: v for k, v in bad.items() if v}


def test_the_method_reads_no_file_format_but_its_library_file():
    # method/library.py reads the templates-and-experts file a user names (--experts);
    # nothing else in method/ knows a file format
    bad = {
        str(p.relative_to(SRC)): sorted(
            m for m in _imports(p) if m in ("imitrec.files", "imitrec.encoding")
        )
        for p in _modules(SRC / "method")
        if p.name != "library.py"
    }
    assert not {k: v for k, v in bad.items() if v}
