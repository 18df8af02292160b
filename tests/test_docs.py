"""The README and the documentation pages: links that resolve, pages in the site's nav.

The site itself is built strictly by ``make docs`` (CI runs it); these checks need no MkDocs.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _local_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_readme_opens_with_the_two_commands():
    head = "\n".join(ROOT.joinpath("README.md").read_text().splitlines()[:6])
    assert "make demo" in head and "make test" in head


@pytest.mark.parametrize("page", ["README.md", *sorted(p.name for p in DOCS.glob("*.md"))])
def test_local_links_resolve_and_stay_in_the_repository(page):
    path = ROOT / page if page == "README.md" else DOCS / page
    text = path.read_text()
    assert "../shared" not in text and "SPEC" not in text
    for target in _local_links(path):
        file = (path.parent / target.split("#")[0]).resolve()
        assert file.exists(), f"{page}: link to {target} does not resolve"
        assert ROOT in file.parents or file == ROOT, f"{page}: {target} leaves the repository"


def _nav_pages(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return [p for v in node.values() for p in _nav_pages(v)]
    return [p for v in node for p in _nav_pages(v)]


def test_every_page_is_in_the_nav():
    config = yaml.safe_load(ROOT.joinpath("mkdocs.yml").read_text())
    nav = set(_nav_pages(config["nav"]))
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}
    assert pages - nav == set(), "pages missing from mkdocs.yml's nav"
    assert nav - pages == set(), "nav entries without a page"
    assert config["strict"] is True


def _whole_task_commands() -> list[list[str]]:
    """The ``imitrec`` commands of the README's whole-task section, as argument lists."""
    text = ROOT.joinpath("README.md").read_text()
    section = text[text.index("## Whole tasks") : text.index("## From datasets")]
    block = re.search(r"```sh\n(.*?)```", section, flags=re.S)[1]
    return [line.split()[1:] for line in block.splitlines() if line.startswith("imitrec ")]


@pytest.mark.parametrize(
    "index",
    [
        pytest.param(i, marks=pytest.mark.slow) if argv[0] in ("leave-one-out", "show") else i
        for i, argv in enumerate(_whole_task_commands())
    ],
)
def test_the_readme_whole_task_commands_run_on_the_shipped_example(index, tmp_path, capsys):
    from imitrec.cli import main

    argv = _whole_task_commands()[index]
    assert any(a.startswith("examples/whole_task/") for a in argv)
    argv = [str(ROOT / a) if a.startswith("examples/") else a for a in argv]
    argv = [str(tmp_path / a) if a.endswith(".png") else a for a in argv]
    assert main(argv) == 0, capsys.readouterr().err
    out, err = capsys.readouterr()
    if "--explain" in argv:
        assert "Step 2 is learnt from the 7 of 8 demonstrations that show it" in out


@pytest.mark.slow
def test_the_shipped_whole_task_example_is_what_its_script_writes(tmp_path, monkeypatch):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make", ROOT / "examples/make_whole_task.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.setattr(script, "HERE", tmp_path)
    script.main()
    for name in ("pick_and_place.json", "scene.json", "after_step_1.json"):
        shipped = ROOT / "examples/whole_task" / name
        assert (tmp_path / name).read_bytes() == shipped.read_bytes(), name
