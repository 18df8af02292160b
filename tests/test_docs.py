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
