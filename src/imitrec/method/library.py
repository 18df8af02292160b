"""The template and expert libraries: the shipped defaults plus a user's file.

A user's file (``--experts FILE``, YAML or JSON) may hold ``templates:`` and
``experts:`` lists in the forms of :mod:`imitrec.method.templates` and
:mod:`imitrec.method.experts`.  They are added to the defaults; an entry with the name of
a default replaces it.  ``replace_defaults: true`` drops the defaults altogether.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..errors import InputError
from ..files import read_document
from .experts import Expert, default_experts, expert_from_dict
from .templates import Template, default_templates, template_from_dict

_PLACE = re.compile(r"[A-Za-z_]+(\[\d+\])*(\.[A-Za-z_]+(\[\d+\])*)*")


@dataclass(frozen=True)
class Library:
    """Templates and experts, in order (the order breaks ties: :mod:`imitrec.method.selection`)."""

    templates: tuple[Template, ...]
    experts: tuple[Expert, ...]

    @classmethod
    def default(cls) -> Library:
        """The shipped libraries (parsed once per process; a Library is immutable)."""
        return _default_library()

    def template(self, name: str) -> Template:
        for template in self.templates:
            if template.name == name:
                return template
        raise KeyError(name)

    def _merged(self, data: dict, source: str, replace: bool, base: Path, resolve: bool):
        """The templates and experts by name once the file's entries are added."""
        templates = {} if replace else {t.name: t for t in self.templates}
        experts = {} if replace else {e.name: e for e in self.experts}
        for key, target in (("templates", templates), ("experts", experts)):
            items = data.get(key) or []
            if not isinstance(items, list):
                raise InputError(source, key, "expected a list")
            for i, item in enumerate(items):
                where = f"{key}[{i}]"
                if not isinstance(item, dict) or "name" not in item:
                    raise InputError(source, where, "expected a mapping with a 'name'")
                try:
                    if key == "templates":
                        built = template_from_dict(item)
                    else:
                        built = expert_from_dict(item, base, resolve)
                except KeyError as error:
                    raise InputError(source, where, f"missing field {error.args[0]!r}") from None
                except (TypeError, ValueError) as error:
                    head, colon, tail = str(error).partition(": ")
                    if colon and _PLACE.fullmatch(head):  # "rules[0].when[1]: ..."
                        raise InputError(source, f"{where}.{head}", tail) from None
                    raise InputError(source, where, str(error)) from None
                if key == "experts":
                    # the file's own place: experts[i] of the file, not of the merged library
                    for r, rule in enumerate(built.rules):
                        for name in rule.templates or ():
                            if name not in templates:
                                where = f"{where}.rules[{r}].templates"
                                raise InputError(source, where, f"unknown template {name!r}")
                target[built.name] = built
        return templates, experts

    def extended(self, path: str | Path) -> Library:
        """This library with the templates and experts of the file at ``path``."""
        source = str(path)
        data = read_document(path)
        if not isinstance(data, dict):
            raise InputError(source, "", "expected a mapping with 'templates' and/or 'experts'")
        unknown = set(data) - {"templates", "experts", "replace_defaults"}
        if unknown:
            raise InputError(source, sorted(map(str, unknown))[0][:60], "unknown field")
        replace = data.get("replace_defaults", False)
        if not isinstance(replace, bool):
            raise InputError(source, "replace_defaults", "expected true or false")
        base = Path(path).parent
        # Twice: first everything is checked and nothing imported, then it is built (a
        # "module:function" condition imports its module only if the whole file is right).
        for resolve in (False, True):
            templates, experts = self._merged(data, source, replace, base, resolve)
            if not templates or not experts:
                what = "the library needs at least one template and one expert"
                raise InputError(source, "", what)
            for expert in experts.values():
                for rule in expert.rules:
                    for name in rule.templates or ():
                        if name not in templates:  # a default expert whose template was dropped
                            what = f"expert {expert.name!r} needs the unknown template {name!r}"
                            raise InputError(source, "", what)
        return Library(tuple(templates.values()), tuple(experts.values()))


@lru_cache(maxsize=1)
def _default_library() -> Library:
    return Library(tuple(default_templates()), tuple(default_experts()))
