"""Griffe extension: a class's fields are documented once, in its ``Attributes:`` table.

A dataclass documents its fields in the ``Attributes:`` section of its docstring, and griffe
also sees each field as a member; mkdocstrings would render both, the table and then one
heading per field with nothing but its type (already in the table and in the signature),
which doubles the length of the page. This extension drops the member of a field that has no
docstring of its own and has a row in the class's ``Attributes:`` table. Methods, properties
and fields with their own docstring stay.
"""

from __future__ import annotations

from typing import Any

import griffe


def _tabled(cls: griffe.Class) -> set[str]:
    if cls.docstring is None:
        return set()
    names = set()
    for section in cls.docstring.parse(griffe.Parser.google, warnings=False):
        if section.kind is griffe.DocstringSectionKind.attributes:
            names |= {a.name for a in section.value}
    return names


class AttributesInTable(griffe.Extension):
    """Drops the field members already documented in their class's ``Attributes:`` table."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        # the dataclasses' __init__ first: griffe builds it from the field members dropped here
        # (it then leaves a class that has one alone)
        griffe.DataclassesExtension().on_package(pkg=pkg)
        self._visit(pkg)

    def _visit(self, obj: griffe.Object) -> None:
        for member in list(obj.members.values()):
            if member.is_alias:
                continue
            if member.is_class:
                self._class(member)
            if member.is_class or member.is_module:
                self._visit(member)

    def _class(self, cls: griffe.Class) -> None:
        tabled = _tabled(cls)
        for name in list(cls.members):
            m = cls.members[name]
            if m.is_alias or not m.is_attribute or name not in tabled:
                continue
            if m.docstring is None or not m.docstring.value.strip():
                del cls.members[name]
